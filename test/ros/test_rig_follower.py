"""The rig_follower node: rig/* in (stamped, any order, bad values), estimate/* and /diagnostics out, stale inputs.

The node runs in-process with its own Context and domain; rig data are published faster than real time (the
follower goes by the stamps, not the wall clock), from a short twin run in steady rotation.
"""
from __future__ import annotations

import math
import os

import numpy as np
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
        pubs["hook_load"].publish(vec(1000.0 + 1.0, 1.2e6))  # accepted and reported; not used (the string turns)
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
        assert innov["trip_direction"] == "none" and innov["trip_pairs"] == "0"  # turning: no trip
        # then the rig falls silent: stale, said on /diagnostics as an error
        assert wait_until(lambda: "stale" in (diag_values(diag.msgs(), "rig_follower: inputs")[0] or
                                              status).message, 5.0)
        assert diag_values(diag.msgs(), "rig_follower: inputs")[0].level == DiagnosticStatus.ERROR
    finally:
        ros.remove(node)


def test_a_recorded_twin_run_replayed_onto_rig_topics_is_followed(ros, tmp_path):
    """Issue 20's "done when": a twin run with a friction factor (0.26) and a mud the follower is not told, recorded
    to MCAP by `drill-twin simulate`, replayed onto rig/* (its drive/joint_states as rotary speed and surface torque,
    read by follow.logs.read_mcap, at the log's 10 Hz), followed live by the node: the open hole's factor within
    0.02 of the truth with a band that covers it, the bit speed within 2 % of the rotary speed (smooth rotation)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from drill_twin.cli import main
    from drill_twin.core.params import TORSIONAL_MODEL
    from drill_twin.follow.logs import read_mcap
    from drill_twin.follow.validation import HIDDEN_MUD
    from drill_twin.mcap_io import open_log

    run = tmp_path / "twin.mcap"
    hidden = {**TORSIONAL_MODEL, "sim.initial_state": "steady", "drive.rotary_speed_rpm": 150.0,
              "pipe.friction_cased": 0.26, "pipe.friction_open_hole": 0.26, **HIDDEN_MUD,
              "sim.output_rate_hz": 10.0, "string.output_rate_hz": 1.0}
    sets = [a for k, v in hidden.items() for a in ("--set", f"{k}={v}")]
    assert main(["simulate", "--duration", "60", "--out", str(run), "--no-progress", *sets]) == 0
    samples = read_mcap(run)
    truth_t, truth_w = [], []
    with open_log(run) as log:
        topic = next(t for t in log.topics if t.endswith("drive/joint_states"))
        for m in log.messages([topic]):
            js = deserialize_message(m.cdr, JointState)
            truth_t.append(js.header.stamp.sec + 1e-9 * js.header.stamp.nanosec)
            truth_w.append(js.velocity[list(js.name).index("bit")])
    truth_t = [t - truth_t[0] for t in truth_t]
    model = replace_dotted(Config(), {"drive.rotary_speed_rpm": 150.0})  # the rig's nominal: friction 0.25/0.30
    node = ros.add(RigFollowerNode(model, FollowSettings(members=12), context=ros.context, namespace=NS + "_log"))
    try:
        pubs = {n: ros.probe.create_publisher(Vector3Stamped, f"{NS}_log/rig/{n}", 2000)
                for n in ("rotary_speed", "surface_torque")}
        bit = Collector(ros.probe, TwistWithCovarianceStamped, f"{NS}_log/estimate/bit_angular_velocity")
        fric = Collector(ros.probe, DiagnosticArray, f"{NS}_log/estimate/friction")
        assert wait_until(lambda: pubs["surface_torque"].get_subscription_count() > 0, 5.0)
        def received() -> int:
            return sum(r["received"] for r in node.follower.inputs.report().values())

        for k in range(0, len(samples), 100):  # in chunks the node has taken (its queues hold 200 per topic)
            for _, name, stamp, value in samples[k:k + 100]:
                pubs[name].publish(vec(2000.0 + stamp, value))
            assert wait_until(lambda k=k: received() >= min(k + 100, len(samples)), 20.0), received()
        last = samples[-1][2] - 2.5  # the smoother's lag and the reorder window: estimates up to about here
        assert wait_until(lambda: bit.msgs() and bit.msgs()[-1].header.stamp.sec - 2000 >= last - 1.0, 60.0), \
            f"{len(bit.msgs())} bit-speed estimates"
        open_hole = fric.last().status[-1]
        values = {kv.key: float(kv.value) for kv in open_hole.values}
        err = values["friction"] - 0.26
        msgs = [m for m in bit.msgs() if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - 2000.0 > 20.0]
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - 2000.0 for m in msgs])
        w = np.array([m.twist.twist.angular.z for m in msgs])
        rms = float(np.sqrt(np.mean((w - np.interp(t, truth_t, truth_w)) ** 2))) / (150.0 * math.pi / 30.0)
        print(f"live from the log: friction {values['friction']:.4f} ± {values['hi'] - values['friction']:.4f} "
              f"(error {err:+.4f}), bit speed RMS {100 * rms:.2f} % over {len(msgs)} estimates")
        assert abs(err) <= 0.02 and values["lo"] <= 0.26 <= values["hi"], values
        assert rms <= 0.02
    finally:
        ros.remove(node)
