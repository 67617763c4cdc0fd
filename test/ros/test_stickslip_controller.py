"""stickslip_controller closed around sim_node on the topics (own Context and domain): it removes the stick-slip
of the 65-degree well at 40 rpm; stale measurements, hand-back and parameter validation (docs/CONTROL.md)."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 100 + os.getpid() % 100  # 100..199, as test_mcap_io / test_node_startup (never at once in a process)

import math  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from drill_twin.config_io import load_config  # noqa: E402
from drill_twin.core.errors import ParameterError  # noqa: E402
from drill_twin.core.params import TORSIONAL_MODEL  # noqa: E402
from drill_twin.core.settings import replace_dotted  # noqa: E402
from drill_twin.core.simulator import Simulator  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402
from drill_twin.ros.stickslip_controller_node import (STATUS_TOPIC, ControllerNodeSettings,  # noqa: E402
                                                      StickSlipControllerNode)

from ros_helpers import Collector, RosHarness, wait_until  # noqa: E402

#: The shipped 65-degree well at 40 rpm / 20 kN with a shorter start (drilling from 12 s on), so that a bounded run
#: in real time shows the controller curing the stick-slip the start sets up.
#: The torsional twin's stick-slip at 40 rpm (the WOB imposed, Eq. 14: RESULTS.md's mitigation tables)
CASE = {**TORSIONAL_MODEL, "drive.rotary_speed_rpm": 40.0, "bit.wob_n": 20e3, "sim.spinup_s": 5.0,
        "sim.off_bottom_s": 2.0, "sim.wob_ramp_s": 5.0}
TWIN_S = 160.0  # twin seconds of the closed-loop run: soft-speed settles in 1.5-2.5 min (RESULTS.md)
DRILLING_S = 12.0  # the end of CASE's start: the in-loop controller is switched on then
RTF = 1.0  # real time, as on a rig: at twice real time a loaded clean-clone run (L11) starved the twin's loop
# (4341 late ticks of 16321, 139 merged slots) and the loop over the topics, so late, did not cure the stick-slip


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def kv(msg) -> dict:
    return {v.key: v.value for v in msg.status[0].values}


def in_loop(**dotted) -> dict:
    cfg = load_config(overrides={**CASE, **dotted})
    sim = Simulator(cfg)
    sim.step(int(round(TWIN_S / cfg.sim.dt_s)))
    return sim.vibration()


def controller(ros, **params):
    overrides = [Parameter(k, value=v) for k, v in {"controller.period_s": 0.0, "estimate_period": False,
                                                   **params}.items()]
    return ros.add(StickSlipControllerNode(context=ros.context, parameter_overrides=overrides))


def controller_process(**params) -> subprocess.Popen:
    """The installed ``stickslip_controller`` as its own process (its own GIL, as on a rig), on our domain."""
    exe = Path(sys.executable).parent / "stickslip_controller"
    args = [str(exe), "--ros-args"] + [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]
    return subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID)), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def set_remote(ros, name: str, value) -> bool:
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    res = ros.call(SetParameters, "stickslip_controller/set_parameters", req, timeout=10.0)
    return res is not None and res.results[0].successful


def test_the_controller_node_closes_the_loop_over_the_topics(ros):
    stiff = in_loop()
    soft = in_loop(**{"drive.controller": "softspeed"})
    # the premise: without the controller the string sticks and slips (on the characteristics default the bit here
    # slows to near zero in each cycle without being held: severity 0.96, stuck fraction 0)
    assert stiff["regime"] == "stick_slip" and stiff["severity"] > 0.8
    twin = ros.add(SimNode(load_config(overrides={**CASE, "string.output_rate_hz": 1.0}), context=ros.context,
                           parameter_overrides=[Parameter("real_time_factor", value=RTF),
                                                Parameter("start_paused", value=True),
                                                Parameter("thread_priority", value=0)]))
    # switched on once drilling, as a driller does (and as in-loop)
    proc = controller_process(**{"enabled": "false", "estimate_period": "false", "method": "softspeed"})
    # Only the 10-Hz status during the run: this process also runs the twin, and every 200-Hz subscription here
    # would take the GIL from its loop. The verdict is read from vibration/state at the end.
    status = Collector(ros.probe, DiagnosticArray, STATUS_TOPIC, 10)
    vib = None
    try:
        def tuned():
            last = status.last()
            return last is not None and kv(last)["omega_setpoint_rad_s"] != "n/a"

        assert wait_until(lambda: twin.count_subscribers("drive/joint_states") >= 1 and tuned(), 15.0), \
            "the controller did not discover the twin"
        assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success
        assert wait_until(lambda: twin.engine.t_s() >= DRILLING_S, DRILLING_S / RTF * 2.0)
        assert set_remote(ros, "enabled", True)
        t0 = time.monotonic()
        omega = 40.0 * math.pi / 30.0
        moved = [0.0]  # the largest |applied setpoint - Omega| seen during the run: the twin applies the commands

        def running() -> bool:
            moved[0] = max(moved[0], abs(twin.engine.targets[0] - omega))
            return twin.engine.t_s() >= TWIN_S - 2.0

        assert wait_until(running, TWIN_S / RTF * 1.5)
        vib = Collector(ros.probe, DiagnosticArray, "vibration/state", 10)
        done = wait_until(lambda: twin.engine.t_s() >= TWIN_S, 10.0)
        wall = time.monotonic() - t0
        assert done, f"the twin reached {twin.engine.t_s():.1f} s of {TWIN_S} in {wall:.1f} s"
        ros.call(SetBool, "pause", SetBool.Request(data=True))
        loop = twin.loop.stats
        assert wait_until(lambda: vib.last() is not None, 2.0)
        got = kv(vib.last())
        st = kv(status.last())
        context = (f"twin: {loop.ticks} ticks, {loop.skipped_slots} skipped slots, {loop.overruns} overruns; "
                   f"controller: {st['commands']} commands, processing p99 {st['processing_p99_ms']} ms; got {got}; "
                   f"in-loop stiff {stiff['severity']:.3f}, softspeed {soft['severity']:.3f}")
        # The loop itself (the controller closes it over the topics, the twin applies its setpoints), and what it
        # does: on the shipped drive (MODEL.md 3.8) it removes the stick-slip as in-loop (160 s: 0.36, normal;
        # bench_stickslip.py --ros over 240 s in real time: 0.346 against 0.345 in the node's loop offline). On the
        # former drive tuning the 4th torsional mode grew back and runs over ROS gave 0.58-1.34 (RESULTS.md).
        print(f"over ROS: severity {got['stick_slip_severity']}, stick time {got['stick_time_fraction']}, regime "
              f"{got['regime']}; " + context)
        assert got["drive"] == "pi", context  # the twin's own drive; the controller acts through its setpoint
        assert int(st["commands"]) > 100, context  # it commands (at the sample rate when the machine allows)
        # and the twin applies it (over the run: once the stick-slip is gone the modulation is small, so the
        # setpoint at one instant may lie within 1e-3 rad/s of Omega, as under load in L9: 0.0006)
        assert moved[0] > 1e-3, context
        assert all(math.isfinite(float(got[k])) for k in ("stick_slip_severity", "stick_time_fraction")), context
        assert st["method"] == "softspeed" and st["period_source"] == "first torsional mode"
        assert soft["regime"] == "normal" and soft["severity"] < 0.5 * stiff["severity"], context
        assert got["regime"] == "normal", context  # over the topics as in-loop: the stick-slip is gone
        assert float(got["stick_slip_severity"]) < 0.5 * stiff["severity"], context
        assert float(got["stick_time_fraction"]) == 0.0, context

    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for c in (vib, status):
            if c is not None:
                ros.destroy_subscription(c.sub)
        ros.remove(twin)


def test_stale_measurements_and_the_hand_back(ros):
    """Paused twin -> stale -> no commands, status says why; resumed -> commands again; SIGINT -> one last setpoint =
    the driller's, then silence, exit 0."""
    twin = ros.add(SimNode(load_config(overrides={"drive.rotary_speed_rpm": 40.0, "sim.initial_state": "steady",
                                                  "string.output_rate_hz": 1.0}), context=ros.context,
                           parameter_overrides=[Parameter("thread_priority", value=0)]))
    proc = controller_process(**{"estimate_period": "false", "rotary_speed_rpm": "40.0"})
    cmds = Collector(ros.probe, Float64, "cmd/rotary_speed", 10000)
    status = Collector(ros.probe, DiagnosticArray, STATUS_TOPIC, 10)
    try:
        assert wait_until(lambda: status.last() is not None and kv(status.last())["active"] == "true", 15.0), \
            (status.last() and kv(status.last()))
        assert cmds.wait_count(50, 5.0)
        assert all(math.isfinite(m.data) and m.data >= 0.0 for m in cmds.msgs())
        assert ros.call(SetBool, "pause", SetBool.Request(data=True)).success

        def quiet_and_stale():  # samples still queued when the twin paused may be answered first (CONTROL.md)
            n = len(cmds.msgs())
            time.sleep(0.5)
            st = kv(status.last())
            return len(cmds.msgs()) == n and st["reason"] == "stale" and st["active"] == "false"

        assert wait_until(quiet_and_stale, 5.0), kv(status.last())  # no samples -> no commands, and it says why
        n = len(cmds.msgs())
        assert ros.call(SetBool, "pause", SetBool.Request(data=False)).success
        assert wait_until(lambda: kv(status.last())["active"] == "true", 3.0)
        assert cmds.wait_count(n + 20, 3.0)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=15)
        assert proc.returncode == 0, out
        assert "handed back" in out, out
        assert wait_until(lambda: cmds.msgs()[-1].data == pytest.approx(40 * math.pi / 30), 2.0)
        last = len(cmds.msgs())
        time.sleep(0.3)
        assert len(cmds.msgs()) == last  # silence after the hand-back
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for c in (cmds, status):
            ros.destroy_subscription(c.sub)
        ros.remove(twin)


def test_parameters_are_validated(ros):
    ctrl = controller(ros)
    try:
        for name, value in (("controller.period_s", -1.0), ("controller.filter_periods", 0.0),
                            ("method", "magic"), ("stale_timeout_s", 0.0)):
            res = ctrl.set_parameters([Parameter(name, value=value)])[0]
            assert not res.successful, name
        assert ctrl.set_parameters([Parameter("controller.period_s", value=7.0)])[0].successful
        assert ctrl.gains_cfg.period_s == 7.0
    finally:
        ros.remove(ctrl)
    with pytest.raises(ParameterError, match="method"):
        replace_dotted(ControllerNodeSettings(), {"method": "none"})


def test_measurements_without_a_top_drive_are_refused():
    from sensor_msgs.msg import JointState

    from drill_twin.ros.stickslip_controller_node import measurement

    assert measurement(JointState(name=["top_drive", "bit"], velocity=[4.0, 3.0], effort=[2e4, 1e3])) == (0.0, 4.0,
                                                                                                       2e4)
    assert measurement(JointState(name=["bit"], velocity=[3.0], effort=[1e3])) is None
    assert measurement(JointState(name=["top_drive"], velocity=[float("nan")], effort=[1.0])) is None
    assert C.JOINT_NAMES[0] == "top_drive"  # the contract the controller reads
