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
