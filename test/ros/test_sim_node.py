"""sim_node: rates and stamps, setpoints, parameters, services, faults, namespacing; rt_loop units (no ROS)."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 20 + os.getpid() % 40  # 20..59: per process (concurrent runs on one machine), clear of other modules

import math  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from drill_twin.config_io import dump_yaml  # noqa: E402
from drill_twin.core.errors import ParameterError  # noqa: E402
from drill_twin.core.params import rpm_to_rad_s  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.rt_loop import LoopStats, RealTimeLoop, TwinEngine  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from ros_helpers import (Collector, RosHarness, all_finite, latched_qos, tap_publisher, twin_config,  # noqa: E402
                         wait_until)

RATE_HZ = 100.0
PERIOD_NS = 10_000_000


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


def collect_all(ros):
    return {topic: Collector(ros.probe, t, topic, 200) for topic, t in C.STATE_TOPICS}


def drop(ros, collectors):
    for c in collectors.values() if isinstance(collectors, dict) else collectors:
        ros.destroy_subscription(c.sub)


def set_params(ros, *params, atomically=False):
    srv = SetParametersAtomically if atomically else SetParameters
    name = "/drill_twin/set_parameters" + ("_atomically" if atomically else "")
    res = ros.call(srv, name, srv.Request(parameters=[p.to_parameter_msg() for p in params]))
    return [res.result] if atomically else list(res.results)


def publish(ros, topic, values, pause=0.02):
    pub = ros.probe.create_publisher(Float64, topic, 10)
    wait_until(lambda: pub.get_subscription_count() > 0, 3.0)
    for v in values:
        pub.publish(Float64(data=float(v)))
        time.sleep(pause)
    return pub


def time_ns(t):
    return t.sec * 1_000_000_000 + t.nanosec


def stamp_ns(msg):
    return time_ns(msg.header.stamp)


def mean_after(col, since, getter):
    return float(np.mean([getter(m) for m in col.msgs(since)]))


# -- ROS node ---------------------------------------------------------------------------------------------------------
def published_series(twin):
    """{state topic: [(monotonic time of the publish call, header stamp [ns])]}: what the twin sends. The rates are
    measured here, not at a probe subscription, whose executor falls behind on a loaded machine (it received 86 Hz
    of a twin publishing 100 Hz in a clean-clone run with both cores busy); reception is checked separately."""
    return {topic: tap_publisher(twin, topic, lambda m: (time.monotonic(), stamp_ns(m))) for topic, _ in C.STATE_TOPICS}


def rate_and_stamp_problems(series, t0, t1):
    """What is wrong with the window [t0, t1] of every state topic ([] if nothing)."""
    problems = []
    for topic, sent in series.items():
        items = [stamp for t, stamp in list(sent) if t0 <= t <= t1]
        rate = len(items) / (t1 - t0)
        if abs(rate - RATE_HZ) > 0.05 * RATE_HZ:
            problems.append(f"{topic}: {rate:.1f} Hz")
        d = np.diff(items)
        if not ((d > 0).all() and (d % PERIOD_NS == 0).all()):
            problems.append(f"{topic}: stamp steps {sorted(set(d.tolist()))[:5]} ns")
        if np.mean(d == PERIOD_NS) < 0.98:
            problems.append(f"{topic}: only {np.mean(d == PERIOD_NS):.3f} of the stamp steps are one period")
    return problems


def test_rates_and_stamps(ros, twin):
    cols = collect_all(ros)
    series = published_series(twin)
    assert wait_until(lambda: all(c.items() for c in cols.values()), 5.0)  # every topic reaches a subscriber
    time.sleep(0.3)
    for attempt in range(2):  # one retry, only if the twin itself reports a starved loop (shared machine)
        t0, skipped0 = time.monotonic(), twin.loop.stats.skipped_slots
        time.sleep(3.0)
        t1 = time.monotonic()
        problems = rate_and_stamp_problems(series, t0, t1)
        starved = twin.loop.stats.skipped_slots > skipped0 or twin.loop.stats.slips
        if not problems or not starved:
            break
    assert not problems, problems
    assert all_finite([m for c in cols.values() for m in c.msgs()])
    js = cols["drive/joint_states"].last()
    assert list(js.name) == ["top_drive", "bit"] and len(js.position) == len(js.velocity) == len(js.effort) == 2
    vib = cols["vibration/state"].last().status[0]
    assert vib.name == "drill_twin: vibration" and vib.hardware_id == twin.engine.config.well.name
    keys = [kv.key for kv in vib.values]
    for k in ("regime", "stick_slip_severity", "stick_time_fraction", "whirl", "whirl_rate_rad_s",
              "low_side_impacts_per_min", "high_side_impacts_per_min", "normal_force_n", "friction_force_n",
              "in_contact"):
        assert k in keys
    assert vib.values[keys.index("drive")].value == "speed"  # the drive the verdict assumes (twin_config: ideal)
    drop(ros, cols)


def test_setpoints_move_bit_speed_and_torque(ros, twin):
    # 10 Hz output at RTF 5 (50 messages/s per topic): the probe's Python executor keeps up with that, not with
    # the 1000/s of 100 Hz at RTF 10, of which a clean-clone run received 9 % in the averaging window; and a busy
    # loop per core leaves the twin about 9x real time, so RTF 10 saturated it.
    assert all(r.successful for r in set_params(ros, Parameter("sim.output_rate_hz", value=10.0),
                                                Parameter("real_time_factor", value=5.0)))
    bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "bit/angular_velocity", 1000)
    js = Collector(ros.probe, C.STATE_TOPICS[4][1], "drive/joint_states", 1000)

    def run_for(seconds):  # twin time: the node reaches RTF 4-10 depending on the machine, not always 10
        start = twin.engine.t_s()
        assert wait_until(lambda: twin.engine.t_s() - start >= seconds, seconds), (twin.engine.t_s(), start)

    def command(topic, value):  # a new publisher's first message can reach the node seconds after it matched
        index = {"cmd/rotary_speed": 0, "cmd/wob": 1}[topic]  # (DDS discovery is not symmetric): at RTF 10 that
        publish(ros, topic, [value], 0.0)  # is tens of twin seconds, so the settling starts once the node has it
        assert wait_until(lambda: twin.engine.targets[index] == value, 5.0), (topic, value, twin.engine.targets)

    def settle_and_average(topic, value):
        command(topic, value)
        run_for(15.0)  # past the start-up transient
        t0 = twin.engine.t_s()
        run_for(10.0)  # about two stick-slip periods
        t1 = twin.engine.t_s()
        # The probe's executor can drain messages late (seconds, on a loaded machine), so the window is chosen by
        # stamp (epoch + twin time, sim_node._stamp), not by when a message arrived.
        lo, hi = time_ns(twin._stamp(t0)), time_ns(twin._stamp(t1))
        means = []
        for col, getter in ((bit, lambda m: m.vector.z), (js, lambda m: m.effort[1])):
            assert wait_until(lambda: any(stamp_ns(m) >= hi for m in col.msgs()), 10.0), f"{col.topic} lags"
            values = [getter(m) for m in col.msgs() if lo <= stamp_ns(m) <= hi]
            assert len(values) > 50, (col.topic, len(values))  # of 100 sent
            means.append(float(np.mean(values)))
        return tuple(means)

    command("cmd/wob", 10e3)
    slow, _ = settle_and_average("cmd/rotary_speed", 60 * math.pi / 30)
    fast, torque_low = settle_and_average("cmd/rotary_speed", 200 * math.pi / 30)
    assert fast > slow + 10.0, (slow, fast)
    _, torque_high = settle_and_average("cmd/wob", 40e3)
    assert torque_high > 2.0 * torque_low, (torque_low, torque_high)
    drop(ros, [bit, js])


def test_bad_setpoints_rejected(ros, twin):
    cols = collect_all(ros)
    diags = Collector(ros.probe, DiagnosticArray, "/diagnostics", 10)
    assert cols["bit/angular_velocity"].wait_count(5, 5.0)
    before = twin.engine.targets
    publish(ros, "cmd/rotary_speed", [math.nan, math.inf, -1.0, 1e6])
    publish(ros, "cmd/wob", [math.nan, -math.inf, -5000.0, 1e9])
    publish(ros, "cmd/top_drive_torque", [math.inf, 1e12])
    assert wait_until(lambda: twin.engine.rejected == 10, 3.0), twin.engine.rejected
    np.testing.assert_array_equal(twin.engine.targets, before)
    assert "finite" in twin.engine.last_rejection
    since = time.monotonic()
    assert cols["bit/angular_velocity"].wait_count(20, 2.0, since), "twin stopped publishing"

    def setpoint_status():
        for m in diags.msgs():
            for st in m.status:
                if st.name.endswith(": setpoints") and st.level == DiagnosticStatus.WARN:
                    return st
        return None
    st = wait_until(setpoint_status, 2.5)
    assert st is not None and "invalid" in st.message
    assert all(all_finite(c.msgs()) for c in cols.values())
    drop(ros, list(cols.values()) + [diags])


def test_parameters_valid_and_invalid(ros, twin):
    cfg = Collector(ros.probe, String, "twin/config", latched_qos())
    assert wait_until(lambda: cfg.last() is not None, 3.0)
    assert "wob_n: 25000.0" not in cfg.last().data
    res = set_params(ros, Parameter("bit.wob_n", value=25000.0))
    assert res[0].successful, res[0].reason
    assert wait_until(lambda: "wob_n: 25000.0" in cfg.last().data, 2.0)
    assert twin.engine.targets[1] == 25000.0
    before = twin.engine.config
    n_cfg = len(cfg.msgs())
    for p in (Parameter("well.inclination_deg", value=120.0),  # rclpy's range check
              Parameter("bit.wob_n", value=400000.0),  # core's validate(): past buckling
              Parameter("bit.wob_n", value=math.nan),
              Parameter("sim.dt_s", value=2e-3),  # read-only
              Parameter("drive.mode", value="warp")):
        r = set_params(ros, p)[0]
        assert not r.successful and r.reason, p.name
    r = set_params(ros, Parameter("bit.wob_n", value=400000.0))[0]
    assert "buckling" in r.reason
    r = set_params(ros, Parameter("bit.wob_n", value=30000.0), Parameter("bha.collar_id_m", value=0.5),
                   atomically=True)[0]
    assert not r.successful and "collar_id_m" in r.reason
    assert twin.engine.config == before and twin.engine.targets[1] == 25000.0
    assert twin.get_parameter("bit.wob_n").value == 25000.0
    time.sleep(0.2)
    assert len(cfg.msgs()) == n_cfg  # nothing republished
    d = twin.describe_parameter("bit.wob_n")
    assert "[N]" in d.description and d.floating_point_range[0].to_value == 1e6
    assert twin.describe_parameter("sim.dt_s").read_only
    drop(ros, [cfg])


def test_setpoint_parameters_follow_the_accepted_commands(ros, twin):
    """cmd/* accepted -> the setting parameter shows it (rpm for the speed), one parameter event per change and
    none for a repeat or a rejection, no reconfiguration (twin/config is not republished); a parameter set still
    sets the setpoint, and stays as typed."""
    from rcl_interfaces.msg import ParameterEvent

    cfg = Collector(ros.probe, String, "twin/config", latched_qos())
    events = Collector(ros.probe, ParameterEvent, "/parameter_events", 100)
    speed = ros.probe.create_publisher(Float64, "cmd/rotary_speed", 10)
    wob = ros.probe.create_publisher(Float64, "cmd/wob", 10)
    try:
        assert wait_until(lambda: cfg.last() is not None and speed.get_subscription_count() >= 1
                          and wob.get_subscription_count() >= 1, 3.0)
        time.sleep(0.3)
        n_cfg, config = len(cfg.msgs()), twin.engine.config

        def changed(name):
            return [p.value.double_value for e in events.msgs() if e.node == twin.get_fully_qualified_name()
                    for p in e.changed_parameters if p.name == name]

        speed.publish(Float64(data=rpm_to_rad_s(120.0)))
        assert wait_until(lambda: twin.get_parameter("drive.rotary_speed_rpm").value == 120.0, 2.0)
        assert wait_until(lambda: changed("drive.rotary_speed_rpm") == [120.0], 2.0), changed("drive.rotary_speed_rpm")
        for msg in (rpm_to_rad_s(120.0), -1.0, math.nan):  # a repeat and two rejections: no event
            speed.publish(Float64(data=msg))
        wob.publish(Float64(data=31000.0))
        assert wait_until(lambda: changed("bit.wob_n") == [31000.0], 2.0), changed("bit.wob_n")
        time.sleep(1.2)  # past a diagnostics tick, which also mirrors
        assert changed("drive.rotary_speed_rpm") == [120.0] and changed("bit.wob_n") == [31000.0]
        assert twin.engine.targets[0] == rpm_to_rad_s(120.0) and twin.engine.targets[1] == 31000.0
        assert len(cfg.msgs()) == n_cfg and twin.engine.config == config  # no reconfiguration, no feedback
        assert set_params(ros, Parameter("drive.rotary_speed_rpm", value=90.0))[0].successful
        assert wait_until(lambda: twin.engine.targets[0] == rpm_to_rad_s(90.0), 2.0)
        time.sleep(1.2)
        assert twin.get_parameter("drive.rotary_speed_rpm").value == 90.0
        assert changed("drive.rotary_speed_rpm") == [120.0, 90.0]  # the set itself, nothing mirrored after it
    finally:
        ros.destroy_publisher(speed)
        ros.destroy_publisher(wob)
        drop(ros, [cfg, events])


def test_reset_and_pause(ros, twin):
    bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "bit/angular_velocity", 1000)
    js = Collector(ros.probe, C.STATE_TOPICS[4][1], "drive/joint_states", 1000)
    sent = tap_publisher(twin, "bit/angular_velocity", stamp_ns)  # what the twin publishes: the probe's queue
    assert bit.wait_count(100, 5.0)  # delivered 28 samples sent before the pause 0.1-0.5 s after it, under load
    r = ros.call(SetBool, "pause", SetBool.Request(data=True))
    assert r.success
    t_paused = twin.engine.t_s()
    time.sleep(0.1)
    n = len(sent)
    time.sleep(0.4)
    assert len(sent) == n and twin.engine.t_s() == t_paused  # nothing published, no time stepped while paused
    n_rx = len(bit.items())
    assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success
    assert bit.wait_count(n_rx + 20, 2.0)
    d = np.diff([stamp_ns(m) for m in bit.msgs()])
    assert (d % PERIOD_NS == 0).all() and (d > 0).all()  # the pause left no gap and no jump back
    turned = js.last().position[0]
    assert turned > 10.0  # rad: the top drive has turned for more than a second
    since = time.monotonic()
    r = ros.call(Trigger, "reset", Trigger.Request())
    assert r.success and r.message
    # samples already in flight may still arrive; the first one stamped after the reset is back at rest
    first = wait_until(lambda: next((m for m in js.msgs(since) if m.position[0] < 0.05 * turned), None), 2.0)
    assert first is not None, "no sample at rest after reset"
    stamps = [stamp_ns(m) for m in js.msgs()]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # the twin's time line continues across reset
    assert twin.get_parameter("bit.wob_n").value == twin.engine.config.bit.wob_n
    drop(ros, [bit, js])


def test_numerical_fault_reported_and_reset_recovers(ros, twin):
    cols = collect_all(ros)
    vib = cols["vibration/state"]
    assert vib.wait_count(5, 5.0)
    with twin.engine.lock:
        s = twin.engine.sim.snapshot().state.copy()
        s[3] = 1e300  # vx: the next RK4 stage overflows
        twin.engine.sim.set_state(s)
    st = wait_until(lambda: vib.last().status[0] if vib.last().status[0].level == DiagnosticStatus.ERROR
                    else None, 3.0)
    assert st is not None and "non-finite" in st.message
    assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success  # still serving
    assert all(all_finite(c.msgs()) for c in cols.values())
    assert ros.call(Trigger, "reset", Trigger.Request()).success
    since = time.monotonic()
    assert vib.wait_count(10, 2.0, since)
    assert vib.msgs(since)[-1].status[0].level != DiagnosticStatus.ERROR
    drop(ros, cols)


def test_clock_diagnostics_and_typed_overrides(ros):
    """publish_clock: /clock carries the state stamps; /diagnostics has the loop figures; an int override for a
    double parameter (``wob_n: 30000`` in a params file) is taken as 30000.0."""
    overrides = [Parameter("publish_clock", value=True), Parameter("bit.wob_n", value=30000)]
    twin = ros.add(SimNode(twin_config(), context=ros.context, parameter_overrides=overrides))
    try:
        assert twin.engine.config.bit.wob_n == 30000.0 and twin.engine.targets[1] == 30000.0
        clock = Collector(ros.probe, Clock, "/clock", 100)
        bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "bit/angular_velocity", 100)
        diags = Collector(ros.probe, DiagnosticArray, "/diagnostics", 10)
        assert clock.wait_count(50, 5.0) and bit.wait_count(50, 5.0)
        clocks = {c.clock.sec * 10**9 + c.clock.nanosec for c in clock.msgs()}
        assert sum(stamp_ns(m) in clocks for m in bit.msgs()) >= len(bit.msgs()) - 2

        def loop_statuses():
            return [{kv.key: kv.value for kv in st.values} for m in diags.msgs() for st in m.status
                    if st.name.endswith(": loop")]
        assert wait_until(lambda: len(loop_statuses()) >= 2, 4.0)
        kv = loop_statuses()[-1]  # a whole second of the running loop
        assert abs(float(kv["rate_hz"]) - RATE_HZ) < 5.0 or int(kv["skipped_slots"]) > 0, kv
        for key in ("period_err_p99_ms", "overruns", "real_time_factor_achieved", "skipped_slots"):
            assert key in kv
        drop(ros, [clock, bit, diags])
    finally:
        ros.remove(twin)


def test_drill_twin_run_status_line(tmp_path):
    params = tmp_path / "twin.yaml"
    params.write_text(dump_yaml(twin_config()))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = Path(sys.executable).with_name("drill-twin")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "drill_twin.cli"]
    proc = subprocess.Popen(cmd + ["run", "--config", str(params), "--namespace", "/rigB"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    chunks: list[bytes] = []
    reader = threading.Thread(target=lambda: chunks.extend(iter(lambda: os.read(proc.stdout.fileno(), 4096), b"")),
                              daemon=True)
    reader.start()

    def status_lines():
        text = b"".join(chunks).decode(errors="replace")
        return [ln for ln in text.replace("\r", "\n").splitlines() if ln.startswith("t ")]
    # Start-up (ROS, the kernel from numba's cache) takes seconds more on a loaded machine: wait for the lines.
    wait_until(lambda: len(status_lines()) >= 4, 20.0)
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    reader.join(5)
    out, lines = b"".join(chunks).decode(errors="replace"), status_lines()
    assert proc.returncode == 0, out
    assert len(lines) >= 3, out
    assert "top drive  150.0 rpm" in lines[-1] and "severity" in lines[-1] and "RTF" in lines[-1]


def interrupt(proc: subprocess.Popen) -> str:
    """Ctrl-C a child (killed after 10 s) and return its output."""
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


def sim_node_command():
    exe = Path(sys.executable).with_name("sim_node")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "drill_twin.ros.sim_node"]


def test_subprocess_params_file_and_namespace(ros, tmp_path):
    params = tmp_path / "twin.yaml"
    # dump_yaml writes the section '/**/drill_twin:', which rcl matches in any namespace ('drill_twin:' alone
    # would only match /drill_twin)
    text = dump_yaml(twin_config(**{"bit.wob_n": 21000.0}))
    assert "/**/drill_twin:" in text
    params.write_text(text)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(sim_node_command() + ["--ros-args", "--params-file", str(params), "-r",
                                                  "__ns:=/rigA"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        bit = Collector(ros.probe, C.STATE_TOPICS[2][1], "/rigA/bit/angular_velocity", 100)
        cfg = Collector(ros.probe, String, "/rigA/twin/config", latched_qos())
        assert bit.wait_count(10, 15.0), "nothing on /rigA/bit/angular_velocity"
        assert wait_until(lambda: cfg.last() is not None and "wob_n: 21000.0" in cfg.last().data, 5.0)
    finally:
        out = interrupt(proc)
    assert proc.returncode == 0, out
    drop(ros, [bit, cfg])


# -- rt_loop units (no ROS) -----------------------------------------------------------------------------------------
def test_engine_slew_and_timeout():
    now = [0.0]
    events = []
    e = TwinEngine(twin_config(**{"drive.wob_slew_n_s": 10000.0, "drive.command_timeout_s": 1.0}),
                   notify=lambda level, text: events.append((level, text)), clock=lambda: now[0])
    e.command(wob_n=30000.0)
    assert e.sim.commands[1] == 20000.0  # target accepted, applied value ramps
    e.advance(10)  # 0.1 s simulated: +1000 N
    assert e.sim.commands[1] == pytest.approx(21000.0)
    with pytest.raises(ParameterError):
        e.command(wob_n=-1.0)
    assert e.targets[1] == 30000.0
    now[0] = 1.5
    e.advance(1)
    assert e.timed_out and e.targets[1] == 0.0 and e.targets[0] == pytest.approx(150 * math.pi / 30)
    assert events and events[0][0] == "warn"
    e.command(rotary_speed_rad_s=10.0)
    assert not e.timed_out and e.targets[1] == 0.0  # WOB stays off until commanded again


def test_engine_reconfigure_is_atomic():
    e = TwinEngine(twin_config())
    before = e.config
    with pytest.raises(ParameterError, match="buckling"):
        e.reconfigure({"bit.wob_n": 4e5})
    assert e.config == before
    e.reconfigure({"drive.rotary_speed_rpm": 100.0, "sim.output_rate_hz": 50.0})
    assert e.targets[0] == pytest.approx(100 * math.pi / 30) and e.steps_per_slot == 20


def run_loop_with_a_long_tick(seconds=0.5, **kw):
    calls = []

    def tick(slots):
        calls.append(slots)
        if len(calls) == 5:
            time.sleep(0.035)  # a long tick: 3.5 periods late
        return slots * 0.01

    loop = RealTimeLoop(tick, lambda: 0.01, real_time_factor=1.0, **kw)
    loop.start()
    time.sleep(seconds)
    loop.stop()
    return calls, loop


def test_loop_merges_slots_beyond_the_tolerance():
    calls, loop = run_loop_with_a_long_tick(publish_tolerance_s=0.01)
    assert max(calls) >= 3 and loop.stats.overruns >= 1 and loop.stats.skipped_slots >= 2
    w = loop.stats.take_window(0.01)
    assert 0.97 < w["rtf"] < 1.03, w["rtf"]
    assert abs(sum(calls) * 0.01 - 0.5) < 0.05  # simulated time stayed locked to wall time


def test_loop_publishes_every_slot_within_the_tolerance():
    calls, loop = run_loop_with_a_long_tick()  # default tolerance 50 ms: caught up slot by slot
    assert set(calls) == {1} and loop.stats.skipped_slots == 0 and loop.stats.overruns >= 1
    assert abs(len(calls) * 0.01 - 0.5) < 0.05


def test_a_saturated_loop_does_not_run_ahead_of_its_factor():
    """A tick whose cost is mostly its publish (12 ms for one 10-ms slot, 0.5 ms per merged slot) saturates the loop.
    Merged slots are cheap, so a saturated loop that stopped keeping to its schedule ran at several times the factor
    asked for (bench_sim_node: 73-186x at 50 and 60 asked). It must stay at or below it."""
    calls = []

    def tick(slots):
        calls.append(slots)
        time.sleep(0.012 + 0.0005 * slots)
        return slots * 0.01

    loop = RealTimeLoop(tick, lambda: 0.01, real_time_factor=1.0)
    t0 = time.monotonic()
    loop.start()
    time.sleep(2.0)
    loop.stop()
    wall = time.monotonic() - t0
    simulated = sum(calls) * 0.01
    assert max(calls) > 1  # it merged slots: it could not publish every one
    assert simulated <= 1.05 * wall + 0.05, (simulated, wall)  # a late sleep only lowers it


def test_loop_as_fast_as_possible():
    calls = []
    loop = RealTimeLoop(lambda slots: calls.append(slots) or 0.01, lambda: 0.01, real_time_factor=0.0)
    loop.start()
    time.sleep(0.2)
    loop.stop()
    assert len(calls) > 1000 and set(calls) == {1}  # no sleeping, one slot per tick


def test_rt_loop_needs_no_ros():
    code = ("import sys; sys.modules['rclpy'] = None; import drill_twin.ros.rt_loop as m; "
            "assert not any(k.split('.')[0].endswith('_msgs') for k in sys.modules), 'a message package'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_loop_stats_window():
    s = LoopStats()
    for p in (None, 0.010, 0.011, 0.009):
        s.add(p, 0.0001, 0.01)
    w = s.take_window(0.01)
    assert w["rate_hz"] == pytest.approx(100.0) and w["period_err_max_ms"] == pytest.approx(1.0)
    assert s.take_window(0.01)["rate_hz"] == 0.0
