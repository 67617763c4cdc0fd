"""Live logs re-simulate at their documented tolerance, whenever the recording started (MODEL.md section 6).

Every way of recording that the README names: the recorder started before the twin, after it (the setpoint
changes made before it started are not in the log), and ``drill-twin run --record`` with setpoints from
short-lived publishers. The fourth, ``ros2 launch drill_twin twin.launch.py record:=true``, needs the ros2 CLI and a
colcon install: test_ros2_cli.py::test_ros2_launch_twin_with_recorder. Each log is re-simulated from its first
recorded state with the applied inputs of ``drive/setpoints``; a second recorder that excludes that topic shows
what the log would be without it (a warning, and a deviation far above the tolerance).
"""
from __future__ import annotations

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from drill_twin.cli import main  # noqa: E402
from drill_twin.core.params import TORSIONAL_MODEL  # noqa: E402
from drill_twin.resimulate import LIVE_TOLERANCE, resimulate  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.recorder_node import RecorderNode  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402
from ros_helpers import WAIT_SLACK, RosHarness, twin_config, wait_until  # noqa: E402

DOMAIN_ID = 60 + os.getpid() % 40  # 60..99: per process
DRILL_TWIN = Path(sys.executable).parent / "drill-twin"
#: The distributed string (the default) with slew limits: ramps in every slot after a setpoint change.
RAMPED = {"drive.rotary_speed_rpm": 60.0, "pipe.torque_loss_n_m": 2000.0, "drive.speed_slew_rpm_s": 40.0,
          "drive.wob_slew_n_s": 20000.0, "string.elements": 20, **TORSIONAL_MODEL}  # (a fixed T_z: torsional)


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def _recorder(ros, ns: str, path: Path, exclude: str = "") -> RecorderNode:
    overrides = [Parameter("output", value=str(path)), Parameter("discovery_interval_s", value=0.2)]
    if exclude:
        overrides.append(Parameter("exclude_regex", value=exclude))
    return ros.add(RecorderNode(context=ros.context, namespace=ns, parameter_overrides=overrides))


def _recording(rec: RecorderNode, ns: str, *, setpoints: bool = True) -> bool:
    wanted = {f"{ns}/{t}" for t, _ in C.TOPICS if setpoints or t != C.SETPOINTS_TOPIC[0]}
    return bool(wait_until(lambda: wanted <= set(rec.recorder.channels), 10.0))


def _pause_and_drain(ros, rec: RecorderNode, ns: str) -> None:
    """Pause the twin, then wait until the recorder has taken every queued message (its counts stop growing): a
    loaded machine lets the recorder lag the twin, and what it has not taken when it stops is not in the log."""
    from std_srvs.srv import SetBool

    assert ros.call(SetBool, f"{ns}/pause", SetBool.Request(data=True)).success
    last, since = None, time.monotonic()
    end = time.monotonic() + 10.0 * WAIT_SLACK
    while time.monotonic() < end:
        now = sum(rec.recorder.counts().values())
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since > 0.5:
            return
        time.sleep(0.05)
    raise AssertionError("the recorder did not catch up within the wait")


def _run_for(sim: SimNode, seconds: float) -> None:
    """Let the twin advance ``seconds`` of twin time: a loaded machine runs it slower than the wall clock, so a
    wall-clock sleep would record less than the test asks for."""
    start = sim.engine.t_s()
    assert wait_until(lambda: sim.engine.t_s() - start >= seconds, 10.0 * seconds), \
        f"the twin advanced {sim.engine.t_s() - start:.2f} of {seconds} s"


def _command(ros, topic: str, value: float) -> None:
    """Publish one setpoint from a short-lived publisher (created, matched with the twin, destroyed)."""
    pub = ros.probe.create_publisher(Float64, topic, 10)
    try:
        assert wait_until(lambda: pub.get_subscription_count() >= 1, 5.0), topic
        pub.publish(Float64(data=value))
        time.sleep(0.2)  # reliable delivery to the twin before the publisher goes
    finally:
        ros.destroy_publisher(pub)


def _finish(ros, *nodes) -> list:
    """Destroy the nodes (under the harness's lock: a recorder finishes its file there); the recorders' reports."""
    for node in nodes:
        ros.remove(node)
    return [node.report for node in nodes if isinstance(node, RecorderNode)]


def _assert_passes(path: Path, late: bool | None = None):
    dev = resimulate(path)
    print(f"{path.name}: {dev.n_samples} samples from twin time {dev.start_s:.3f} s, max relative deviation "
          f"{dev.max_relative:.3e}, warnings {dev.warnings}")
    assert dev.origin == "live" and dev.tolerance == LIVE_TOLERANCE
    assert dev.max_relative <= LIVE_TOLERANCE, dev.max_abs
    assert dev.scale["bit_speed_rad_s"] > 1.0 and dev.scale["string_speed_rad_s"] > 1.0  # it did turn
    if late is not None:
        assert any("starts late" in w for w in dev.warnings) == late, dev.warnings
    assert not any("lost" in w or f"no {C.SETPOINTS_TOPIC[0]}" in w for w in dev.warnings), dev.warnings
    return dev


def test_recorder_started_before_the_twin(ros, tmp_path):
    """The rig's start (off_bottom, shortened) and a ramped speed change, recorded from before the twin existed."""
    ns, path = "/before", tmp_path / "before.mcap"
    rec = _recorder(ros, ns, path)
    time.sleep(0.5)  # the recorder polls the graph: it finds the twin's topics when they appear
    cfg = twin_config(**RAMPED, **{"sim.initial_state": "off_bottom", "sim.spinup_s": 1.0, "sim.off_bottom_s": 0.3,
                                   "sim.wob_ramp_s": 0.5})
    sim = ros.add(SimNode(cfg, context=ros.context, namespace=ns))
    try:
        assert _recording(rec, ns), rec.recorder.channels
        _run_for(sim, 2.0)
        _command(ros, f"{ns}/cmd/rotary_speed", 9.0)
        _run_for(sim, 1.0)
        _pause_and_drain(ros, rec, ns)
    finally:
        report, = _finish(ros, rec, sim)
    assert not report.error
    dev = _assert_passes(path)
    assert dev.start_s < 1.5  # the start itself is in the log, not only the steady part
    assert dev.n_samples >= 150


@pytest.fixture(scope="module")
def after(ros, tmp_path_factory):
    """A speed change before any recording, a WOB change during it, and a reset: recorded by two recorders started
    after the twin, one of them excluding drive/setpoints. (log, log without setpoints)."""
    ns, base = "/after", tmp_path_factory.mktemp("after")
    path, bare = base / "after.mcap", base / "without_setpoints.mcap"
    sim = ros.add(SimNode(twin_config(**RAMPED), context=ros.context, namespace=ns))
    recs = []
    try:
        _command(ros, f"{ns}/cmd/rotary_speed", 9.0)  # before any recorder: not in either log
        _run_for(sim, 1.5)
        recs = [_recorder(ros, ns, path), _recorder(ros, ns, bare, exclude="setpoints")]
        assert _recording(recs[0], ns) and _recording(recs[1], ns, setpoints=False)
        _run_for(sim, 0.5)
        _command(ros, f"{ns}/cmd/wob", 40000.0)
        _run_for(sim, 1.5)
        assert ros.call(Trigger, f"{ns}/reset", Trigger.Request()).success
        _run_for(sim, 1.0)
        _pause_and_drain(ros, recs[0], ns)  # what came after the reset is in the log
    finally:
        reports = _finish(ros, *recs, sim)
    assert not any(r.error for r in reports)
    return path, bare


def test_recorder_started_after_the_twin(after, capsys):
    """The log alone re-simulates (the reset inside it included), and the CLI picks the live tolerance."""
    path, _ = after
    with capsys.disabled():
        dev = _assert_passes(path, late=True)
    assert dev.start_s > 1.5 and dev.n_samples >= 200
    assert any("reset 1 time" in w for w in dev.warnings), dev.warnings
    assert main(["resimulate", str(path)]) == 0
    out = capsys.readouterr()
    assert f"tolerance {LIVE_TOLERANCE:g} (live log)" in out.out and "starts late" in out.err, out


def test_a_log_without_setpoints_says_so_and_fails(after, capsys):
    """What drive/setpoints is for: without it the log cannot be re-simulated (the speed change is not in it)."""
    _, bare = after
    without = resimulate(bare)
    with capsys.disabled():
        print(f"{bare.name}: max relative deviation {without.max_relative:.3e}, warnings {without.warnings}")
    assert any(f"no {C.SETPOINTS_TOPIC[0]}" in w for w in without.warnings), without.warnings
    assert without.max_relative > 0.1
    assert main(["resimulate", str(bare)]) == 1
    assert "FAIL" in capsys.readouterr().out


def _copy_as_live(src: Path, dst: Path, keep) -> int:
    """Copy ``src`` without its drill_twin record (a live log) and without the messages ``keep`` refuses."""
    from drill_twin.mcap_io import McapLogWriter, open_log

    dropped = 0
    with open_log(src) as log, McapLogWriter(dst) as out:
        for ch in log.channels.values():
            out.add_channel(ch.topic, ch.type_name, ch.offered_qos_profiles or None)
        for m in log.messages():
            if keep(m):
                out.write(m.topic, m.cdr, m.log_time_ns, m.publish_time_ns)
            else:
                dropped += 1
    return dropped


def _stamp_of(m) -> int | None:
    """The header stamp [ns] of a recorded message of the contract (None for other topics)."""
    from rclpy.serialization import deserialize_message

    types = {f"/after/{t}": m for t, m in C.TOPICS if t != C.CONFIG_TOPIC[0]}
    if m.topic not in types:
        return None
    st = deserialize_message(m.cdr, types[m.topic]).header.stamp
    return st.sec * 1_000_000_000 + st.nanosec


def test_a_live_log_of_the_axial_string_resimulates_exactly_from_its_checkpoints(ros, tmp_path):
    """The axial string's block (axial motion, the cut rock surface) is in no state topic: the twin publishes its
    whole kernel state on twin/checkpoint (once at the start, then every second), and the live log re-simulates
    from the first checkpoint the recorder took, exactly, hook load included (the same path carries the default
    scheme's waves: the other tests of this module)."""
    ns, path = "/axial", tmp_path / "axial.mcap"
    cfg = twin_config(**{"hoist.mode": "block_velocity", "bit.model": "rgd", "bit.wob_n": 0.0, "string.scheme": "chain",
                         "string.elements": 20, "pipe.torque_loss_n_m": -1.0, "sim.initial_state": "off_bottom",
                         "hoist.off_bottom_clearance_m": 5.0, "sim.spinup_s": 1.0, "sim.off_bottom_s": 0.5,
                         "sim.wob_ramp_s": 0.5, "drive.rotary_speed_rpm": 60.0})  # turning off bottom
    sim = ros.add(SimNode(cfg, context=ros.context, namespace=ns))
    rec = _recorder(ros, ns, path)
    try:
        assert _recording(rec, ns), rec.recorder.channels
        _run_for(sim, 1.0)
        _command(ros, f"{ns}/cmd/block_velocity", 0.05)  # lowering the block: the axial state moves
        _run_for(sim, 2.0)  # at least one checkpoint after the recorder matched
        _pause_and_drain(ros, rec, ns)
    finally:
        report, = _finish(ros, rec, sim)
    assert not report.error
    dev = resimulate(path)
    print(f"{path.name}: {dev.n_samples} samples from twin time {dev.start_s:.3f} s, max relative deviation "
          f"{dev.max_relative:.3e}, warnings {dev.warnings}")
    assert dev.origin == "live" and dev.n_samples >= 150 and dev.start_s < 1.5
    assert dev.max_relative <= LIVE_TOLERANCE, dev.max_abs
    assert dev.scale["hook_load_n"] > 1e5 and dev.scale["string_speed_rad_s"] > 1.0  # hook joint and string compared
    assert not any("axial" in w for w in dev.warnings), dev.warnings


def test_setpoints_lost_by_the_recorder_are_rebuilt_exactly(after, tmp_path):
    """Every 5th drive/setpoints message during the WOB ramp (and, separately, every 5th whole sample) removed
    from the log, as a recorder under load might lose them: the setpoints are rebuilt by the engine's slew rule,
    the re-simulation stays exact, and it says what was missing."""
    from drill_twin.mcap_io import open_log
    from rclpy.serialization import deserialize_message

    path, _ = after
    topic = f"/after/{C.SETPOINTS_TOPIC[0]}"
    with open_log(path) as log:
        msgs = [deserialize_message(m.cdr, C.SETPOINTS_TOPIC[1]) for m in log.messages([topic])]
    wob = [(_stamp_of_msg(m), C.setpoint_values(m)["target_wob_n"]) for m in msgs]
    ramp = [t for (_, w0), (t, w1) in zip(wob, wob[1:]) if w1 != w0]
    assert len(ramp) > 50, "the log has no ramp to lose messages of"
    gone = set(ramp[::5])
    for name, topics in (("setpoints", {topic}), ("samples", {f"/after/{t}" for t, _ in C.TOPICS})):
        thin = tmp_path / f"lost_{name}.mcap"
        n = _copy_as_live(path, thin, lambda m: m.topic not in topics or _stamp_of(m) not in gone)
        assert n >= len(gone)
        dev = resimulate(thin)
        print(f"{thin.name}: {n} messages removed, deviation {dev.max_relative:.3e}, {dev.warnings}")
        assert dev.max_relative <= LIVE_TOLERANCE, (name, dev.max_abs)
        assert any(f"lost the {C.SETPOINTS_TOPIC[0]} messages of" in w for w in dev.warnings), dev.warnings


def _stamp_of_msg(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_run_record_with_short_lived_publishers(ros, tmp_path):
    """`drill-twin run --record` in its own process; the setpoints come from publishers that live 0.2 s."""
    ns, path = "/runrec", tmp_path / "run.mcap"
    env = {**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    sets = [f"--set={k}={v}" for k, v in {**RAMPED, "well.survey": "", "sim.initial_state": "rest"}.items()]
    proc = subprocess.Popen([str(DRILL_TWIN), "run", "--record", str(path), "--namespace", ns, *sets], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        bit = f"{ns}/bit/angular_velocity"
        assert wait_until(lambda: ros.probe.count_publishers(bit) >= 1 and proc.poll() is None, 30.0), bit
        time.sleep(1.0)
        _command(ros, f"{ns}/cmd/rotary_speed", 9.0)
        time.sleep(0.5)
        _command(ros, f"{ns}/cmd/wob", 40000.0)
        time.sleep(1.5)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30 * WAIT_SLACK)
    assert proc.returncode == 0, out[-3000:]
    dev = _assert_passes(path)
    assert dev.n_samples >= 200
    from drill_twin.mcap_io import open_log
    from rclpy.serialization import deserialize_message

    with open_log(path) as log:  # both setpoints reached the twin, and the log says so
        msgs = [C.setpoint_values(deserialize_message(m.cdr, C.SETPOINTS_TOPIC[1]))
                for m in log.messages([f"{ns}/{C.SETPOINTS_TOPIC[0]}"])]
    assert msgs[-1]["target_rotary_speed_rad_s"] == 9.0 and msgs[-1]["target_wob_n"] == 40000.0
