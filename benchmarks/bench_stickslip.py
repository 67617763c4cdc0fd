"""Stick-slip mitigation side by side: the ideal drive, the rig's stiff PI drive, each controller in-loop at 1 kHz,
and each controller as a separate ROS node at 100 Hz over DDS against a running sim_node (real time).

For the shipped 65-degree well (default configuration, off_bottom start, drilling from 25 s) at 40/60 rpm and
20/60 kN, over the classifier's last window (20 s, ending at --duration s): severity, stuck fraction, bit speed
range, surface-torque amplitude (max - min)/2, the controller's cost (mean top-drive speed error in rpm, the largest
surface and motor torques). The ROS runs start ``sim_node`` and ``stickslip_controller`` as processes (the installed
executables, their own domain id); a probe in this process records the topics and the loop latency: the time from a
``drive/joint_states`` sample to the controller's ``cmd/rotary_speed`` answer, both as received by the probe
(the twin then applies the command at its next 10-ms slot).

Usage: nice python benchmarks/bench_stickslip.py [--duration 70] [--cases 40:20,60:60] [--ros [--ros-cases 40:20]
       [--no-realtime]] [--domain-id 93] [--json OUT.json]
With --ros each case also runs the node's loop emulated offline (the same Controller fed every 10-ms sample, its
setpoint applied one slot late): what the ROS loop gives when the machine keeps real time.
Figures of docs/RESULTS.md "Stick-slip mitigation" and docs/CONTROL.md come from this script.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from drill_twin.config_io import load_config  # noqa: E402
from drill_twin.core import rotor as R  # noqa: E402
from drill_twin.core.drive_control import drive_label  # noqa: E402
from drill_twin.core.params import TORSIONAL_MODEL  # noqa: E402
from drill_twin.core.simulator import Simulator, procedure_end_s  # noqa: E402

DRIVES = ({"drive.mode": "speed"}, {}, {"drive.controller": "softspeed"}, {"drive.controller": "ztorque"})
WINDOW_S = 20.0


def window_metrics(t, w_bit, w_td, torque, motor, omega, vib) -> dict:
    return {"severity": vib["severity"], "stuck": vib["stuck_fraction"], "regime": vib["regime"],
            "bit_min": float(w_bit.min()), "bit_max": float(w_bit.max()),
            "torque_amp_knm": float(torque.max() - torque.min()) / 2e3,
            "rpm_error": float(np.mean(w_td) - omega) * 30.0 / math.pi,
            "torque_peak_knm": float(torque.max()) / 1e3,
            "motor_peak_knm": float(np.abs(motor).max()) / 1e3 if motor is not None else math.nan}


def in_loop(rpm: float, wob: float, duration: float, extra: dict) -> dict:
    cfg = load_config(overrides={**TORSIONAL_MODEL, "drive.rotary_speed_rpm": rpm, "bit.wob_n": wob, **extra})
    sim = Simulator(cfg)
    t0 = time.process_time()
    t, st, out = sim.record(int(round(duration * 100)), every=int(round(0.01 / cfg.sim.dt_s)))
    cpu = time.process_time() - t0
    k = t >= t[-1] - WINDOW_S + 1e-9
    m = window_metrics(t[k], st[k, R.S_W], st[k, R.S_WTD], out[k, R.O_TSURF], out[k, R.O_TMOTOR],
                       rpm * math.pi / 30.0, sim.vibration())
    m.update(drive=drive_label(cfg), where="in-loop 1 kHz", cpu_s=cpu)
    return m


def emulated_node(rpm: float, wob: float, duration: float, method: str, on_s: float | None = None,
                  every_s: float = 0.0) -> dict:
    """The node's loop without DDS and without a clock: the same Controller fed each 10-ms sample of the twin, its
    setpoint applied from the next slot on (what the node does when the machine keeps real time). The controller
    acts from ``on_s`` (default: when drilling begins); with ``every_s`` the result also holds the classifier's
    severity every ``every_s`` s ("trace": [(t, severity), ...])."""
    from drill_twin.core.drive_control import Controller
    from drill_twin.core.simulator import procedure_end_s

    cfg = load_config(overrides={**TORSIONAL_MODEL, "drive.rotary_speed_rpm": rpm, "bit.wob_n": wob})
    sim, ctrl = Simulator(cfg), Controller(cfg, method)
    omega, slot = rpm * math.pi / 30.0, int(round(0.01 / cfg.sim.dt_s))
    on = procedure_end_s(cfg.sim) if on_s is None else on_s
    rows, trace = [], []
    while sim.t_s < duration - 1e-9:
        sim.step(slot)
        snap = sim.snapshot()
        if every_s and round(sim.t_s / cfg.sim.dt_s) % int(round(every_s / cfg.sim.dt_s)) == 0:
            trace.append((round(sim.t_s, 3), sim.vibration()["severity"]))
        rows.append((sim.t_s, snap["w_rad_s"], snap["w_td_rad_s"], snap["surface_torque_n_m"],
                     snap["motor_torque_n_m"]))
        if sim.t_s >= on - 1e-9:
            sim.set_commands(rotary_speed_rad_s=ctrl.update(omega, snap["w_td_rad_s"], snap["surface_torque_n_m"],
                                                            slot * cfg.sim.dt_s))
    a = np.array(rows)
    k = a[:, 0] >= a[-1, 0] - WINDOW_S + 1e-9
    m = window_metrics(a[k, 0], a[k, 1], a[k, 2], a[k, 3], a[k, 4], omega, sim.vibration())
    m.update(drive=f"pi+{method} (node's loop)", where="emulated 100 Hz, one slot late, no DDS", trace=trace)
    return m


def ros_run(rpm: float, wob: float, duration: float, method: str, domain_id: int) -> dict:
    """sim_node + stickslip_controller as processes; the probe here records the topics for ``duration`` twin s."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    bindir = Path(sys.executable).parent
    twin = subprocess.Popen([str(bindir / "sim_node"), "--ros-args", "-p", f"drive.rotary_speed_rpm:={rpm}",
                             "-p", f"bit.wob_n:={wob}", "-p", "start_paused:=true"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctrl = subprocess.Popen([str(bindir / "stickslip_controller"), "--ros-args", "-p", f"method:={method}",
                             "-p", "estimate_period:=false", "-p", "enabled:=false"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("bench_probe", context=ctx)
    lock = threading.Lock()
    samples, cmds, latency, vib, status = [], [], [], [None], [None]
    last_rx = [None]

    def on_js(msg):
        now = time.monotonic()
        with lock:
            last_rx[0] = now
            s = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            samples.append((s, msg.velocity[0], msg.velocity[1], msg.effort[0]))

    def on_cmd(msg):
        now = time.monotonic()
        with lock:
            cmds.append(msg.data)
            if last_rx[0] is not None:
                latency.append(now - last_rx[0])

    node.create_subscription(JointState, "drive/joint_states", on_js, 100)
    node.create_subscription(Float64, "cmd/rotary_speed", on_cmd, 100)
    node.create_subscription(DiagnosticArray, "vibration/state", lambda m: vib.__setitem__(0, m), 10)
    node.create_subscription(DiagnosticArray, "controller/status", lambda m: status.__setitem__(0, m), 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()
    spin = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                            daemon=True)
    spin.start()
    try:
        from std_srvs.srv import SetBool

        client = node.create_client(SetBool, "pause")
        if not client.wait_for_service(timeout_sec=60.0):
            raise RuntimeError("sim_node did not come up")
        deadline = time.monotonic() + 60.0
        def tuned():  # the controller has the twin's configuration (its setpoint Omega is known)
            return status[0] is not None and any(v.key == "omega_setpoint_rad_s" and v.value != "n/a"
                                                 for v in status[0].status[0].values)

        while not tuned():
            if time.monotonic() > deadline:
                raise RuntimeError("the controller did not see the twin")
            time.sleep(0.1)
        time.sleep(1.0)  # its joint_states subscription matched
        fut = client.call_async(SetBool.Request(data=False))
        while not fut.done():
            time.sleep(0.01)
        t_start = time.monotonic()
        drilling = procedure_end_s(load_config().sim)  # switch the controller on when drilling begins
        while True:
            with lock:
                span = samples[-1][0] - samples[0][0] if samples else 0.0
            if span >= drilling - 0.01:
                break
            time.sleep(0.01)
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        pc = node.create_client(SetParameters, "stickslip_controller/set_parameters")
        pc.wait_for_service(timeout_sec=10.0)
        fut = pc.call_async(SetParameters.Request(parameters=[Parameter("enabled", value=True).to_parameter_msg()]))
        while not fut.done():
            time.sleep(0.01)
        while True:
            with lock:
                span = samples[-1][0] - samples[0][0] if samples else 0.0
            if span >= duration - 0.01 or time.monotonic() - t_start > 3 * duration:
                break
            time.sleep(0.2)
        wall = time.monotonic() - t_start
        time.sleep(0.2)
        with lock:
            a = np.array(samples)
            lat = np.array(latency)
        t = a[:, 0] - a[0, 0]
        k = t >= t[-1] - WINDOW_S
        kv = {v.key: v.value for v in vib[0].status[0].values}
        st = {v.key: v.value for v in status[0].status[0].values}
        v = {"severity": float(kv["stick_slip_severity"]), "stuck_fraction": float(kv["stick_time_fraction"]),
             "regime": kv["regime"]}
        m = window_metrics(t[k], a[k, 2], a[k, 1], a[k, 3], None, rpm * math.pi / 30.0, v)
        lat_ms = lat[len(lat) // 10:] * 1e3 if lat.size else np.zeros(1)  # after the first 10 %: steady
        m.update(drive=f"{kv['drive']}+{method} node", where="ROS node 100 Hz", wall_s=wall,
                 samples=int(a.shape[0]), commands=len(cmds), latency_p50_ms=float(np.percentile(lat_ms, 50)),
                 latency_p99_ms=float(np.percentile(lat_ms, 99)), latency_max_ms=float(lat_ms.max()),
                 processing_p99_ms=float(st.get("processing_p99_ms", "nan")))
        return m
    finally:
        for p in (ctrl, twin):
            p.send_signal(2)
        for p in (ctrl, twin):
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        stop.set()
        spin.join(2.0)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def row(rpm, wob, m) -> str:
    extra = ""
    if "latency_p50_ms" in m:
        extra = (f" | latency p50 {m['latency_p50_ms']:.2f} / p99 {m['latency_p99_ms']:.2f} / max "
                 f"{m['latency_max_ms']:.1f} ms, {m['commands']} commands / {m['samples']} samples")
    return (f"| {rpm:g} rpm, {wob / 1e3:g} kN | {m['drive']} ({m['where']}) | {m['severity']:.3f} | {m['stuck']:.3f} | "
            f"{m['regime']} | {m['bit_min']:.2f} .. {m['bit_max']:.2f} | {m['torque_amp_knm']:.2f} | "
            f"{m['rpm_error']:+.2f} | {m['torque_peak_knm']:.1f} | {m['motor_peak_knm']:.1f}{extra} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=70.0)
    ap.add_argument("--cases", default="40:20,40:60,60:20,60:60", help="rpm:kN,...")
    ap.add_argument("--ros", action="store_true", help="also run the controllers as ROS nodes (real time)")
    ap.add_argument("--ros-cases", default="40:20")
    ap.add_argument("--no-realtime", action="store_true", help="with --ros: only the emulated 100-Hz loop")
    ap.add_argument("--domain-id", type=int, default=93)
    ap.add_argument("--json", default="")
    ap.add_argument("--switch-on", type=float, nargs="+", metavar="S",
                    help="only this: 40 rpm / 20 kN with soft-speed switched on at each S s (the node's loop), its "
                         "severity every 30 s to --duration; and without a controller")
    args = ap.parse_args()
    if args.switch_on:
        for on in [*args.switch_on, math.inf]:
            m = emulated_node(40.0, 20e3, args.duration, "softspeed", on_s=on, every_s=30.0)
            label = f"soft-speed from {on:g} s" if math.isfinite(on) else "no controller"
            print(f"{label:24s} " + "  ".join(f"{t:.0f} s: {v:.2f}" for t, v in m["trace"]), flush=True)
        return 0
    cases = [tuple(float(v) for v in c.split(":")) for c in args.cases.split(",") if c]
    print("| case | drive | severity | stuck | regime | bit speed [rad/s] | T_surf amplitude [kN·m] | "
          "mean rpm error | T_surf peak [kN·m] | motor peak [kN·m] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    results = []
    for rpm, kn in cases:
        for extra in DRIVES:
            m = in_loop(rpm, kn * 1e3, args.duration, extra)
            results.append({"rpm": rpm, "kN": kn, **m})
            print(row(rpm, kn * 1e3, m), flush=True)
    if args.ros:
        for c in args.ros_cases.split(","):
            rpm, kn = (float(v) for v in c.split(":"))
            for method in ("softspeed", "ztorque"):
                m = emulated_node(rpm, kn * 1e3, args.duration, method)
                results.append({"rpm": rpm, "kN": kn, **m})
                print(row(rpm, kn * 1e3, m), flush=True)
                if args.no_realtime:
                    continue
                m = ros_run(rpm, kn * 1e3, args.duration, method, args.domain_id)
                results.append({"rpm": rpm, "kN": kn, **m})
                print(row(rpm, kn * 1e3, m), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
