"""A live session (sim_node + recorder_node, setpoint changes) re-simulates within the documented tolerance.

The twin starts paused (``start_paused``), the recorder discovers its topics, the twin is resumed: the log then holds
the twin from its start, as `drill-twin resimulate` requires (MODEL.md section 6).
"""
from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import time  # noqa: E402

import pytest  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from drill_twin.resimulate import LIVE_TOLERANCE, resimulate  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.recorder_node import RecorderNode  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402
from ros_helpers import RosHarness, twin_config, wait_until  # noqa: E402

DOMAIN_ID = 60 + os.getpid() % 40  # 60..99: per process
NS = "/live"


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def test_live_log_resimulates_within_tolerance(ros, tmp_path):
    path = tmp_path / "live.mcap"
    cmd_speed = ros.probe.create_publisher(Float64, f"{NS}/cmd/rotary_speed", 10)
    cmd_wob = ros.probe.create_publisher(Float64, f"{NS}/cmd/wob", 10)
    sim = ros.add(SimNode(twin_config(**{"drive.rotary_speed_rpm": 60.0, "pipe.torque_loss_n_m": 2000.0}),
                          context=ros.context, namespace=NS,
                          parameter_overrides=[Parameter("start_paused", value=True)]))
    rec = ros.add(RecorderNode(context=ros.context, namespace=NS,
                               parameter_overrides=[Parameter("output", value=str(path))]))
    try:
        wanted = {f"{NS}/{t}" for t, _ in C.TOPICS} | {f"{NS}/cmd/rotary_speed", f"{NS}/cmd/wob"}
        assert wait_until(lambda: wanted <= set(rec.recorder.channels), 6.0), rec.recorder.channels
        assert wait_until(lambda: cmd_speed.get_subscription_count() >= 2 and cmd_wob.get_subscription_count() >= 2,
                          3.0)
        assert ros.call(SetBool, f"{NS}/pause", SetBool.Request(data=False)).success
        time.sleep(1.0)
        cmd_speed.publish(Float64(data=9.0))
        time.sleep(1.0)
        cmd_wob.publish(Float64(data=45000.0))
        time.sleep(1.0)
        assert ros.call(SetBool, f"{NS}/pause", SetBool.Request(data=True)).success
        time.sleep(0.5)
    finally:
        report = rec.finish()
        ros.remove(rec)
        ros.remove(sim)
    assert not report.error
    dev = resimulate(path)
    print("live re-simulation:", dev.n_samples, "samples, max relative deviation", dev.max_relative, dev.max_abs)
    assert dev.n_samples >= 250
    assert dev.max_relative <= LIVE_TOLERANCE
