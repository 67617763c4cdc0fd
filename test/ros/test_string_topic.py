"""sim_node publishes the distributed string's profile, string/joint_states, at string.output_rate_hz."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 200 + os.getpid() % 20  # 200..219: per process, clear of the other modules

import math  # noqa: E402

import pytest  # noqa: E402

from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from ros_helpers import WAIT_SLACK, Collector, RosHarness, twin_config  # noqa: E402


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def test_string_profile_is_published_at_its_own_rate(ros):
    twin = ros.add(SimNode(twin_config(**{"string.elements": 40}), context=ros.context))
    try:
        prof = Collector(ros.probe, C.STRING_TOPIC[1], C.STRING_TOPIC[0], 100)
        bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "bit/angular_velocity", 1000)
        assert prof.wait_count(5, 10.0 * WAIT_SLACK), "no string/joint_states"
        bit.clear()
        prof.clear()
        assert prof.wait_count(11, 10.0 * WAIT_SLACK)
        msgs = prof.msgs()
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
        assert all(b - a == 100_000_000 for a, b in zip(stamps, stamps[1:]))  # 10 Hz in twin time
        assert len(bit.msgs()) >= 8 * (len(msgs) - 1)  # the state topics go ten times as often
        m = msgs[-1]
        assert list(m.name) == C.element_joint_names(40) and m.header.frame_id == C.FRAME_ID
        assert len(m.position) == len(m.velocity) == len(m.effort) == 40
        assert all(math.isfinite(v) for v in list(m.position) + list(m.velocity) + list(m.effort))
        # 5 kN*m spread evenly: no element carries more than its static share 125 * 0.35/0.30
        assert max(abs(e) for e in m.effort) <= 5000.0 / 40 * 0.35 / 0.30 + 1e-9
    finally:
        ros.remove(twin)


def test_engine_slew_limits_compose_with_the_off_bottom_start():
    from drill_twin.core import rotor as R
    from drill_twin.ros.rt_loop import TwinEngine

    cfg = twin_config(**{"sim.initial_state": "off_bottom", "sim.spinup_s": 1.0, "sim.off_bottom_s": 0.5,
                         "sim.wob_ramp_s": 1.0, "drive.wob_slew_n_s": 20000.0, "bit.wob_n": 10000.0})
    e = TwinEngine(cfg)
    e.command(wob_n=30000.0)  # slewed at 20 kN/s from 10 kN, while the start ramps the applied WOB from 0
    seen = []
    for _ in range(400):  # 4 s of 10-ms slots
        e.advance(1)
        seen.append(e.applied[R.U_WOB])
    assert max(seen[:150]) == 0.0  # off bottom for the first 1.5 s
    assert all(b >= a for a, b in zip(seen, seen[1:]))  # the WOB only rises
    assert seen[-1] == 30000.0 and e.targets[R.U_WOB] == 30000.0
