"""The rig_follower node: rig/* in (stamped, any order, bad values), estimate/* and /diagnostics out, stale inputs.

The node runs in-process with its own Context and domain; rig data are published faster than real time (the
follower goes by the stamps, not the wall clock), from a short twin run in steady rotation.
"""
from __future__ import annotations

import math
import os

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistWithCovarianceStamped, Vector3Stamped
from ros_helpers import Collector, RosHarness, all_finite, wait_until

from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.follow.settings import FollowSettings
from drill_twin.follow.synthetic import rig_samples, twin_truth
from drill_twin.ros import follow_conversions as F
from drill_twin.ros.rig_follower_node import RigFollowerNode

DOMAIN_ID = 100 + os.getpid() % 100  # as test_mcap_io: per process; the namespace below keeps runs apart
NS = f"/follow_test_{os.getpid()}"
SETTINGS = FollowSettings(members=8, stale_s=1.0, reorder_window_s=0.3)


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


@pytest.fixture(scope="module")
def truth():
    cfg = replace_dotted(Config(), {"sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0})
    return twin_truth(cfg, 12.0)


def vec(t_s: float, value: float) -> Vector3Stamped:
    m = Vector3Stamped()
    m.header.stamp = F.stamp_of(t_s)
    m.vector.z = value
    return m


def diag_values(msgs, name):
    for m in reversed(msgs):
        for st in m.status:
            if st.name == name:
                return st, {kv.key: kv.value for kv in st.values}
    return None, {}


def test_follows_rig_topics_and_reports_its_inputs(ros, truth):
    node = ros.add(RigFollowerNode(replace_dotted(Config(), {"drive.rotary_speed_rpm": 120.0}), SETTINGS,
                                   context=ros.context, namespace=NS))
    try:
        pubs = {n: ros.probe.create_publisher(Vector3Stamped, f"{NS}/rig/{n}", 200)
                for n in ("rotary_speed", "surface_torque", "hook_load")}
        bit = Collector(ros.probe, TwistWithCovarianceStamped, f"{NS}/estimate/bit_angular_velocity")
        fric = Collector(ros.probe, DiagnosticArray, f"{NS}/estimate/friction")
        vib = Collector(ros.probe, DiagnosticArray, f"{NS}/estimate/vibration_state")
        diag = Collector(ros.probe, DiagnosticArray, "/diagnostics")
        assert wait_until(lambda: pubs["surface_torque"].get_subscription_count() > 0, 5.0)
        samples = rig_samples(truth, 10.0, latency_s=0.0, seed=3)
        assert samples[40][1] == samples[42][1] == "rotary_speed"  # both channels at every stamp, speed first
        samples[40], samples[42] = samples[42], samples[40]  # one speed sample out of order, within the window
        for _, name, stamp, value in samples:
            pubs[name].publish(vec(1000.0 + stamp, value))
        pubs["surface_torque"].publish(vec(1000.0 + samples[-1][2] + 0.05, math.nan))  # rejected, counted
        pubs["hook_load"].publish(vec(1000.0 + 1.0, 1.2e6))  # accepted and reported, not used
        assert bit.wait_count(80, 30.0), f"{len(bit.msgs())} bit-speed estimates"
        msgs = bit.msgs()
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs]
        assert stamps == sorted(stamps) and 1000.0 < stamps[0] < 1001.0  # stamped with the data time
        assert all(m.twist.covariance[35] > 0.0 for m in msgs)
        late = [m.twist.twist.angular.z for m in msgs[-30:]]
        assert all(abs(w - 4 * math.pi) < 2.0 for w in late), late  # the bit turns with the 120-rpm surface
        assert all_finite(msgs) and all_finite(fric.msgs()) and all_finite(vib.msgs())
        cased, open_hole = fric.last().status  # one status per interval, split at the casing shoe
        values = {kv.key: float(kv.value) for kv in open_hole.values}
        assert 0.02 <= values["friction"] <= 0.6 and values["std"] > 0 and values["md_bottom_m"] == 5000.0
        assert values["observed"] == 1.0 and open_hole.level == DiagnosticStatus.OK
        values = {kv.key: float(kv.value) for kv in cased.values}  # vertical above the shoe: no wall force
        assert values["md_bottom_m"] == 2500.0 and values["observed"] == 0.0 and cased.level == DiagnosticStatus.WARN
        assert wait_until(lambda: diag_values(diag.msgs(), "rig_follower: inputs")[1].get(
            "surface_torque.rejected") == "1", 5.0)
        status, inputs = diag_values(diag.msgs(), "rig_follower: inputs")
        assert inputs["rotary_speed.reordered"] == "1" and inputs["rotary_speed.late"] == "0"
        assert float(inputs["surface_torque.rate_hz"]) == pytest.approx(10.0, rel=0.05)
        assert inputs["hook_load.received"] == "1"
        _, innov = diag_values(diag.msgs(), "rig_follower: innovation")
        assert int(innov["updates"]) > 50 and math.isfinite(float(innov["nis"]))
        assert innov["bit_speed_source"] == "waves" and int(innov["wave_estimates"]) > 50  # from the surface waves
        # then the rig falls silent: stale, said on /diagnostics as an error
        assert wait_until(lambda: "stale" in (diag_values(diag.msgs(), "rig_follower: inputs")[0] or
                                              status).message, 5.0)
        assert diag_values(diag.msgs(), "rig_follower: inputs")[0].level == DiagnosticStatus.ERROR
    finally:
        ros.remove(node)
