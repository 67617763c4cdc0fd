"""sim_node with the axial string (issue 18 item 6): cmd/block_velocity moves the block, the hook joint of
drive/joint_states and drilling/state report it, the command timeout stops the block, and a twin without the axial
string refuses a block velocity instead of ignoring it."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 200 + os.getpid() % 20  # 200..219: per process, as test_string_topic (never at once in a process)

import pytest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from ros_helpers import Collector, RosHarness, tap_publisher, twin_config, wait_for_log, wait_until  # noqa: E402

AXIAL = {"hoist.mode": "block_velocity", "bit.model": "rgd", "bit.wob_n": 0.0, "string.elements": 40,
         "string.scheme": "chain",
         "sim.initial_state": "off_bottom", "hoist.off_bottom_clearance_m": 5.0, "sim.spinup_s": 1.0,
         "sim.off_bottom_s": 0.5, "sim.wob_ramp_s": 0.5}


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def hook(js) -> tuple[float, float, float]:
    """(block travel [m], block velocity [m/s], hook load [N]) of a drive/joint_states message."""
    i = list(js.name).index(C.HOOK_JOINT)
    return js.position[i], js.velocity[i], js.effort[i]


def test_block_velocity_command_moves_the_block_and_the_timeout_stops_it(ros, capfd):
    twin = ros.add(SimNode(twin_config(**AXIAL, **{"drive.command_timeout_s": 3.0}), context=ros.context))
    try:
        sent = tap_publisher(twin, "drive/joint_states", hook)
        drilling = tap_publisher(twin, "drilling/state", lambda m: {v.key: v.value for v in m.status[0].values})
        received = Collector(ros.probe, DiagnosticArray, "drilling/state", 100)
        assert wait_until(lambda: len(sent) > 50, 10.0), "no drive/joint_states"
        z0, v0, load0 = sent[-1]
        assert v0 == 0.0 and load0 > 0.0  # the string hangs still from the hook
        pub = ros.probe.create_publisher(Float64, "cmd/block_velocity", 10)
        assert wait_until(lambda: pub.get_subscription_count() > 0, 10.0)
        pub.publish(Float64(data=-0.2))  # pick up at 0.2 m/s
        assert wait_until(lambda: sent[-1][1] == pytest.approx(-0.2, abs=1e-9), 10.0), sent[-1]
        moving = sent[-1]
        assert moving[0] < z0  # the block went up
        d = drilling[-1]
        assert float(d["block_velocity_m_s"]) == pytest.approx(-0.2, abs=1e-9) and d["on_bottom"] == "false"
        # the bit follows once the axial wave has come down (L/c_a ~ 1 s): picked up off the 5-m clearance
        assert wait_until(lambda: float(drilling[-1]["bit_depth_m"]) < float(drilling[-1]["hole_depth_m"]) - 5.05,
                          10.0), drilling[-1]
        # no setpoint for 3 s (wall): the twin stops the block (a lost link must not leave the drawworks running)
        assert wait_until(lambda: sent[-1][1] == 0.0, 10.0 + 3.0), sent[-1]
        assert wait_until(lambda: received.msgs(), 5.0), "drilling/state not received over DDS"
        assert "and stopping the block" in wait_for_log(capfd, "and stopping the block", 5.0)
    finally:
        ros.remove(twin)


def test_a_twin_without_the_axial_string_refuses_a_block_velocity(ros, capfd):
    twin = ros.add(SimNode(twin_config(), context=ros.context))
    try:
        assert "drilling/state" not in twin._pubs and "string/axial_states" not in twin._pubs
        pub = ros.probe.create_publisher(Float64, "cmd/block_velocity", 10)
        assert wait_until(lambda: pub.get_subscription_count() > 0, 10.0)
        pub.publish(Float64(data=0.1))
        assert wait_until(lambda: twin._rejected_by_topic["cmd/block_velocity"] == 1, 5.0)
        err = wait_for_log(capfd, "cmd/block_velocity rejected", 5.0)  # (the count comes before the WARN line)
        assert "cmd/block_velocity rejected" in err and "0 unless hoist.mode = block_velocity (it is wob)" in err
        assert twin.engine.targets[3] == 0.0
    finally:
        ros.remove(twin)


def test_an_offline_log_of_the_axial_string_holds_its_topics_and_resimulates_exactly(tmp_path):
    """drill-twin simulate with the axial string: drilling/state, string/axial_states and cmd/block_velocity in the
    log beside the contract, and the re-simulation from it reproduces every quantity, the hook load included."""
    from drill_twin.cli import main
    from drill_twin.mcap_io import open_log
    from drill_twin.resimulate import resimulate

    out = tmp_path / "ax.mcap"
    sets = [a for k, v in AXIAL.items() for a in ("--set", f"{k}={v}")]
    assert main(["simulate", "--duration", "2", *sets, "--out", str(out), "--no-progress"]) == 0
    with open_log(out) as log:
        topics = set(log.topics)
    assert {"/drilling/state", "/string/axial_states", "/cmd/block_velocity", "/drive/joint_states"} <= topics
    dev = resimulate(out)
    assert dev.max_relative == 0.0 and dev.scale["hook_load_n"] > 1e5  # the string's weight, compared exactly


def test_a_live_log_of_the_axial_string_resimulates_from_its_start_and_says_why(tmp_path, monkeypatch):
    """The axial block is not in the state topics: a live log (here: the offline writer's, marked live) is
    re-simulated from t = 0 with a one-line warning, not from its first recorded state with a wrong axial state."""
    from drill_twin.core.params import Config
    from drill_twin.core.settings import replace_dotted
    from drill_twin.offline import run_offline
    from drill_twin.resimulate import resimulate
    from drill_twin.ros import offline_log

    cfg = replace_dotted(Config(), AXIAL)
    monkeypatch.setattr(offline_log, "OFFLINE_ORIGIN", "live")
    sink = offline_log.ContractLogWriter(tmp_path / "live.mcap", cfg)
    try:
        run_offline(cfg, 1.0, sink=sink, keep=False)
    finally:
        sink.close()
    dev = resimulate(tmp_path / "live.mcap")
    assert dev.origin == "live" and dev.start_s == 0.0 and dev.max_relative == 0.0
    assert len(dev.warnings) == 1 and "the axial string's state" in dev.warnings[0]
