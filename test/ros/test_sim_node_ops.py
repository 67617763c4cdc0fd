"""sim_node as an operator meets it: truthful diagnostics, ROS-style logs, one validation path, services under load.

In-process twins on their own Context and domain (ros_helpers.RosHarness); the node's log lines are read from the
process's stderr (rcutils writes there), captured by pytest's ``capfd``.
"""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 220 + os.getpid() % 13  # 220..232, shared with test_ros2_cli (same process, never at once)

import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from drill_twin.config_io import load_config  # noqa: E402
from drill_twin.core.derived import follow_survey_name, steps_per_sample, well_name_of  # noqa: E402
from drill_twin.core.errors import ParameterError  # noqa: E402
from drill_twin.core.params import Config  # noqa: E402
from drill_twin.core.validation import validate  # noqa: E402
from drill_twin.core.settings import iter_settings, replace_dotted  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.params_bridge import CROSS_FIELD_RULES  # noqa: E402
from drill_twin.ros.rt_loop import LoopStats, TwinEngine, loop_health  # noqa: E402
from drill_twin.ros.sim_node import SimNode, main  # noqa: E402
from drill_twin.ros.sim_support import Throttle  # noqa: E402

from ros_helpers import Collector, RosHarness, twin_config, wait_for_log, wait_until  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


@pytest.fixture
def twin(ros):
    node = ros.add(SimNode(twin_config(), context=ros.context))
    yield node
    ros.remove(node)


def statuses(diags: Collector, suffix: str) -> list[DiagnosticStatus]:
    return [st for m in diags.msgs() for st in m.status if st.name.endswith(suffix)]


def values(st: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}


def set_params(ros, *params, atomically=False):
    srv = SetParametersAtomically if atomically else SetParameters
    name = "/drill_twin/set_parameters" + ("_atomically" if atomically else "")
    res = ros.call(srv, name, srv.Request(parameters=[p.to_parameter_msg() for p in params]))
    return [res.result] if atomically else list(res.results)


# -- diagnostics ------------------------------------------------------------------------------------------------------
def window(**kw):
    w = {"rate_hz": 100.0, "window_s": 1.0, "period_err_p99_ms": 0.2, "window_overruns": 0,
         "window_skipped_slots": 0, "window_slips": 0}
    w.update(kw)
    return w


def test_loop_health_thresholds():
    assert loop_health(window(), 0.01) == ("ok", "ok")
    level, text = loop_health(window(window_overruns=684, period_err_p99_ms=9.9), 0.01)  # the run of issue 11
    assert level == "warn" and "684 overruns" in text and "p99 period error 9.90 ms > 2.5 ms" in text
    assert loop_health(window(period_err_p99_ms=2.4), 0.01)[0] == "ok"
    assert loop_health(window(period_err_p99_ms=2.6), 0.01)[0] == "warn"
    assert "3 skipped slots" in loop_health(window(window_skipped_slots=3), 0.01)[1]
    assert "rate 90.0 Hz" in loop_health(window(rate_hz=90.0), 0.01)[1]
    assert loop_health(window(rate_hz=100.0, window_overruns=5), 0.01, paused=True) == \
        ("ok", "paused: not stepping, no state messages")
    assert loop_health(window(), 0.01, fault="non-finite vx")[0] == "error"


def test_loop_stats_window_counts_only_the_window():
    s = LoopStats()
    s.overruns, s.skipped_slots = 684, 10
    assert s.take_window(0.01)["window_overruns"] == 684
    s.overruns += 2
    w = s.take_window(0.01)
    assert w["window_overruns"] == 2 and w["overruns"] == 686 and w["window_skipped_slots"] == 0


def test_paused_status_says_paused_and_claims_no_rate(ros, twin):
    diags = Collector(ros.probe, DiagnosticArray, "/diagnostics", 50)
    assert ros.call(SetBool, "pause", SetBool.Request(data=True)).success
    since = time.monotonic()
    assert wait_until(lambda: len(diags.msgs(since)) >= 2, 4.0)
    st = [s for m in diags.msgs(since)[1:] for s in m.status if s.name.endswith(": loop")][-1]
    assert st.level == DiagnosticStatus.OK and st.message.startswith("paused"), st
    kv = values(st)
    assert float(kv["rate_hz"]) == 0.0 and kv["paused"] == "true", kv
    assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success
    since = time.monotonic()
    assert wait_until(lambda: len(diags.msgs(since)) >= 3, 5.0)
    kv = values([s for m in diags.msgs(since)[1:] for s in m.status if s.name.endswith(": loop")][-1])
    assert abs(float(kv["rate_hz"]) - 100.0) < 10.0 or int(kv["window_skipped_slots"]) > 0, kv
    assert float(kv["period_err_p99_warn_ms"]) == pytest.approx(2.5)
    ros.destroy_subscription(diags.sub)


def test_loop_status_warns_when_the_loop_overruns(ros, twin):
    diags = Collector(ros.probe, DiagnosticArray, "/diagnostics", 50)
    real_tick = twin.loop._tick

    def slow_tick(slots):  # a tick of 15 ms in a 10 ms period: every tick overruns
        time.sleep(0.015)
        return real_tick(slots)
    twin.loop._tick = slow_tick
    try:
        since = time.monotonic()
        assert wait_until(lambda: any(s.level == DiagnosticStatus.WARN
                                      for m in diags.msgs(since) for s in m.status if s.name.endswith(": loop")),
                          4.0)
    finally:
        twin.loop._tick = real_tick
    st = next(s for m in diags.msgs(since) for s in m.status if s.name.endswith(": loop")
              and s.level == DiagnosticStatus.WARN)
    # A 15-ms tick in a 10-ms slot: the loop first reports what it misses, and once the median cost of its recent
    # ticks is known to exceed the period it reports saturation (docs/ROS.md); either WARN is the truth
    behind = "behind schedule" in st.message and ("overruns" in st.message or "skipped" in st.message)
    assert behind or st.message.startswith("running as fast as possible: real_time_factor 1 asked"), st.message
    ros.destroy_subscription(diags.sub)


def test_fault_stamps_never_repeat_and_continue_after_reset(ros, twin):
    vib = Collector(ros.probe, C.STATE_TOPICS[5][1], "vibration/state", 1000)
    assert vib.wait_count(5, 5.0)
    with twin.engine.lock:
        s = twin.engine.sim.snapshot().state.copy()
        s[3] = 1e300  # vx: the next RK4 stage overflows
        twin.engine.sim.set_state(s)
    assert wait_until(lambda: sum(m.status[0].level == DiagnosticStatus.ERROR for m in vib.msgs()) >= 3, 4.0)
    assert ros.call(Trigger, "reset", Trigger.Request()).success
    since = time.monotonic()
    assert vib.wait_count(10, 3.0, since)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in vib.msgs()]
    bad = [(i, stamps[i - 1], stamps[i], vib.msgs()[i].status[0].level) for i in range(1, len(stamps))
           if stamps[i] <= stamps[i - 1]]
    assert not bad, f"repeated or backward stamps: {bad[:5]}"
    assert vib.msgs()[-1].status[0].level != DiagnosticStatus.ERROR
    ros.destroy_subscription(vib.sub)


# -- logs -------------------------------------------------------------------------------------------------------------
def test_info_lines_for_reset_pause_and_parameter_changes(ros, twin, capfd):
    assert set_params(ros, Parameter("bit.wob_n", value=25000.0))[0].successful
    assert not set_params(ros, Parameter("bit.wob_n", value=4e5))[0].successful  # rejected: no INFO line
    assert ros.call(SetBool, "pause", SetBool.Request(data=True)).success
    assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success
    assert ros.call(Trigger, "reset", Trigger.Request()).success
    time.sleep(0.2)
    err = capfd.readouterr().err
    assert len(re.findall(r"\[INFO\] .*\[drill_twin\]: parameter bit.wob_n: 20000.0 -> 25000.0", err)) == 1, err
    assert "400000" not in err
    assert len(re.findall(r"\[INFO\] .*\[drill_twin\]: pause: paused at twin time", err)) == 1, err
    assert len(re.findall(r"\[INFO\] .*\[drill_twin\]: resume: running at twin time", err)) == 1, err
    assert len(re.findall(r"\[INFO\] .*\[drill_twin\]: reset: initial state restored", err)) == 1, err


def test_rejected_setpoint_flood_is_throttled_and_counted(ros, twin, capfd):
    diags = Collector(ros.probe, DiagnosticArray, "/diagnostics", 50)
    pub = ros.probe.create_publisher(Float64, "cmd/wob", 1000)
    assert wait_until(lambda: pub.get_subscription_count() > 0, 3.0)
    t0, sent = time.monotonic(), 0
    while time.monotonic() - t0 < 2.5:  # as fast as Python publishes (several kHz)
        pub.publish(Float64(data=-1.0))
        sent += 1
    seen = [-1]

    def settled():  # the queued setpoints are all handled
        n, seen[0] = twin._rejected_by_topic["cmd/wob"], twin._rejected_by_topic["cmd/wob"]
        time.sleep(0.3)
        return n == twin._rejected_by_topic["cmd/wob"] and n > 0
    assert wait_until(settled, 5.0)
    time.sleep(1.2)  # one more diagnostics period
    got = twin._rejected_by_topic["cmd/wob"]
    assert got >= 100, (sent, got)
    lines = [ln for ln in capfd.readouterr().err.splitlines() if "cmd/wob rejected" in ln]
    print(f"sent {sent} bad WOB setpoints in 2.5 s: {got} received and rejected, {len(lines)} WARN lines")
    assert 1 <= len(lines) <= 5, lines  # ~one per second of flood
    assert any(re.search(r"\((\d+) more rejected since the last line\)", ln) for ln in lines), lines
    st = statuses(diags, ": setpoints")[-1]
    assert int(values(st)["rejected cmd/wob"]) == got and int(values(st)["rejected"]) >= got
    ros.destroy_publisher(pub)
    ros.destroy_subscription(diags.sub)


def test_a_best_effort_setpoint_publisher_gets_a_warn_naming_the_topic_and_the_fix(ros, twin, capfd):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    pub = ros.probe.create_publisher(Float64, "cmd/rotary_speed",
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        warning = "cmd/rotary_speed: a publisher offers incompatible QoS (RELIABILITY)"
        err = wait_for_log(capfd, warning, 5.0)
        assert warning in err, err
        # the twin's line (the probe's own publisher logs "requesting incompatible QoS" too, in either order)
        line = next(ln for ln in err.splitlines() if warning in ln)
        assert "[WARN]" in line and "[drill_twin]" in line
        assert "ros2 topic pub --qos-reliability reliable cmd/rotary_speed std_msgs/msg/Float64" in line
        assert twin.context.ok() and twin.loop.running  # the twin keeps running
    finally:
        ros.destroy_publisher(pub)


def test_fatal_start_up_error_through_the_node_logger():
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-m", "drill_twin.ros.sim_node", "--ros-args", "-r", "__ns:=/rigF", "-p",
                          "sim.output_rate_hz:=333.0"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stdout + out.stderr
    assert re.search(r"\[FATAL\] .*\[rigF\.drill_twin\]: cannot start the twin: sim.output_rate_hz = 333.0 is "
                     r"invalid: expected a rate whose period is a whole number of steps", out.stderr), out.stderr
    assert "Traceback" not in out.stderr


def test_help_prints_usage_and_does_not_start(capsys):
    assert main(["sim_node", "--help"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: sim_node") and "--params-file" in text and "bit/angular_velocity" in text


def test_dashboard_node_help_prints_its_parameters_and_serves_nothing(capsys):
    from drill_twin.ros.dashboard_node import main as dashboard_main

    assert dashboard_main(["dashboard_node", "--help"]) == 0  # no rclpy.init, no server: returns at once
    text = capsys.readouterr().out
    assert text.startswith("usage: ros2 run drill_twin dashboard_node")
    assert "port (default 8080; a finite value in [0, 65535])" in text and "controls_enabled" in text


# -- one validation path ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate", [10000.0, 333.0, 3000.0])
def test_output_rate_rule_is_the_same_for_the_cli_the_engine_and_live(ros, twin, rate):
    cfg = replace_dotted(Config(), {"sim.output_rate_hz": rate})
    with pytest.raises(ParameterError, match="whole number of steps") as cli:
        steps_per_sample(cfg)
    with pytest.raises(ParameterError) as start:
        TwinEngine(replace_dotted(twin_config(), {"sim.output_rate_hz": rate}))
    with pytest.raises(ParameterError) as cfg_file:
        load_config(None, {"sim.output_rate_hz": str(rate)})
    assert str(cli.value) == str(start.value) == str(cfg_file.value)
    r = set_params(ros, Parameter("sim.output_rate_hz", value=rate))[0]
    assert not r.successful and r.reason == str(cli.value)
    assert twin.get_parameter("sim.output_rate_hz").value == 100.0 and twin.engine.steps_per_slot == 10


def test_live_output_rate_change_that_is_whole_steps(ros, twin):
    bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "bit/angular_velocity", 1000)
    assert set_params(ros, Parameter("sim.output_rate_hz", value=50.0))[0].successful
    time.sleep(0.3)
    since = time.monotonic()
    assert bit.wait_count(40, 2.0, since)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in bit.msgs(since)]
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    # one sample per 20 ms of twin time (a starved loop may merge slots: whole multiples, never 10 ms)
    assert all(d > 0 and d % 20_000_000 == 0 for d in steps) and sorted(steps)[len(steps) // 2] == 20_000_000, steps
    ros.destroy_subscription(bit.sub)


def test_cross_field_rules_named_in_descriptors_are_real(twin):
    names = {n for n, *_ in iter_settings(Config())}
    assert set(CROSS_FIELD_RULES) <= names
    d = twin.describe_parameter("drive.rotary_speed_rpm")
    assert "400" in d.additional_constraints and "<= drive.max_rotary_speed_rpm" in d.additional_constraints
    with pytest.raises(ParameterError, match="max_rotary_speed_rpm"):
        validate(replace_dotted(Config(), {"drive.rotary_speed_rpm": 350.0}))
    assert "whole number" in twin.describe_parameter("sim.output_rate_hz").additional_constraints


def test_well_name_follows_the_survey_unless_set(ros):
    base = Config()
    assert well_name_of("config/wells/build_hold_25.csv") == "build_hold_25" and well_name_of("") == "none"
    moved = replace_dotted(base, {"well.survey": "build_hold_25"})
    assert follow_survey_name(moved, base).well.name == "build_hold_25"
    named = replace_dotted(base, {"well.survey": "build_hold_25", "well.name": "rig 7"})
    assert follow_survey_name(named, base).well.name == "rig 7"
    cli = load_config(None, {"well.survey": "build_hold_25", "well.inclination_deg": "25"})
    assert cli.well.name == "build_hold_25"
    assert load_config(None, {"well.survey": "build_hold_25", "well.inclination_deg": "25",
                              "well.name": "mine"}).well.name == "mine"
    cfg = twin_config(**{"well.survey": "build_hold_65", "well.name": "build_hold_65"})
    twin = ros.add(SimNode(cfg, context=ros.context))
    try:
        r = set_params(ros, Parameter("well.survey", value="build_hold_25"),
                       Parameter("well.inclination_deg", value=25.0), atomically=True)[0]
        assert r.successful, r.reason
        assert twin.get_parameter("well.name").value == "build_hold_25" == twin.engine.config.well.name
    finally:
        ros.remove(twin)


# -- services under load ----------------------------------------------------------------------------------------------
def test_300_service_calls_at_once_are_all_answered(ros, twin):
    reset = ros.probe.create_client(Trigger, "reset")
    pause = ros.probe.create_client(SetBool, "pause")
    assert reset.wait_for_service(timeout_sec=5.0) and pause.wait_for_service(timeout_sec=5.0)
    t0 = time.monotonic()
    futures = [reset.call_async(Trigger.Request()) for _ in range(150)]
    futures += [pause.call_async(SetBool.Request(data=False)) for _ in range(150)]
    done = wait_until(lambda: all(f.done() for f in futures), 30.0)
    answered = sum(f.done() for f in futures)
    print(f"300 calls fired at once: {answered} answered in {time.monotonic() - t0:.2f} s")
    assert done and all(f.result().success for f in futures), answered
    with ros._lock:
        ros.probe.destroy_client(reset)
        ros.probe.destroy_client(pause)


def test_throttle_unit():
    now = [0.0]
    t = Throttle(1.0, clock=lambda: now[0])
    assert t.event("a") == 0 and t.event("a") is None and t.event("b") == 0
    now[0] = 0.5
    assert t.event("a") is None
    now[0] = 1.01
    assert t.event("a") == 2 and t.event("a") is None


def test_replay_does_not_hand_its_argv_to_rcl():
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = Path(sys.executable).with_name("drill-twin")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "drill_twin.cli"]
    out = subprocess.run(cmd + ["replay", str(ROOT / "test" / "data" / "golden_default.mcap"), "--rate", "100",
                                "--delay", "0", "--topics", "/bit/angular_velocity", "--remap",
                                "/bit/angular_velocity:=/elsewhere"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "deprecated" not in out.stderr and "[rcl]" not in out.stderr, out.stderr
    assert "played" in out.stdout
