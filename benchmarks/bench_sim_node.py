"""The live twin's timing: pacing, overruns, setpoint latency, CPU, and the largest sustained real-time factor.

Phase 0: the same tick paced by rclpy's create_timer and by the deadline thread (no subscriber, 20 s each).
Phase 1, real time (100 Hz publishing, 1 kHz physics, every topic) for --duration s: overruns, skipped slots,
p99 |period - nominal| of the loop, setpoint-to-first-affected-state latency (cmd/rotary_speed toggled every
0.5 s, the latency is until the first drive/setpoints sample whose target rotary speed has moved: the command
taken in by the physics; the top drive's speed equals a setpoint only under the ideal speed drive, not the rig's
PI drive of the default, so it is not the test), CPU of the twin's process and of the listener.
Phase 2: real_time_factor raised step by step; at each step the twin must keep the factor (achieved >= 98 %),
skip no more than 0.5 % of publish slots, and an external listener process must receive >= 98 % of every state
topic's messages, in one of three 3-s probes (a host stall spoils one probe, a capacity limit all three). The
largest factor that passes is reported. The listener also reports the longest pause of its own 2-ms loop: a pause
seen by both processes at once is the machine, not the twin.

The twin runs in this process (its own Context and domain id); the listener is a child process with raw
subscriptions, so its deserialisation does not compete with the twin for the GIL.

Usage: python benchmarks/bench_sim_node.py [--duration 60] [--probe-s 3] [--domain-id 91] [--set KEY=VALUE ...]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

RTF_STEPS = (1, 2, 5, 10, 20, 30, 40, 50, 60, 70, 80, 100, 120, 150, 200, 300)


def listener(domain_id: int, namespace: str) -> None:
    """Child process: count the twin's messages per state topic; print cumulative counts as JSON every 0.25 s.

    No executor: a loop takes the raw messages every 2 ms (rclpy's Subscription.handle.take_message, what the
    executor itself calls), which costs a few us per message instead of an executor round per message, so the
    listener does not starve the twin of CPU on a small machine.
    """
    import rclpy
    from rclpy.qos import QoSProfile

    from drill_twin.ros.conversions import STATE_TOPICS, STRING_TOPIC

    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node("bench_listener")
    subs = {t: node.create_subscription(m, f"{namespace}/{t}", lambda _m: None, QoSProfile(depth=2000), raw=True)
            for t, m in STATE_TOPICS + (STRING_TOPIC,)}
    counts = {t: 0 for t in subs}
    next_report = prev = time.monotonic()
    gap = 0.0  # the longest pause of this 2-ms loop in the report interval: host stalls, seen from outside
    try:
        while rclpy.ok():
            for topic, sub in subs.items():
                with sub.handle:
                    while sub.handle.take_message(sub.msg_type, sub.raw) is not None:
                        counts[topic] += 1
            now = time.monotonic()
            gap, prev = max(gap, now - prev), now
            if now >= next_report:
                print(json.dumps({"counts": counts, "cpu_s": time.process_time(), "t": now,
                                  "gap_ms": gap * 1e3}), flush=True)
                next_report, gap = next_report + 0.25, 0.0
            time.sleep(0.002)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class Child:
    """The listener process and its latest report."""

    def __init__(self, domain_id: int) -> None:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        self.proc = subprocess.Popen([sys.executable, __file__, "--listener", "--domain-id", str(domain_id)],
                                     stdout=subprocess.PIPE, text=True, env=env)
        self.last: dict = {}
        self.reports: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                self.last = json.loads(line)
                self.reports.append(self.last)
            except json.JSONDecodeError:
                pass

    def max_gap_ms(self, t0: float, t1: float) -> float:
        """The listener's longest loop pause between its times t0 and t1 [ms] (its 2-ms loop should not pause)."""
        return max((r["gap_ms"] for r in self.reports if t0 <= r["t"] <= t1 + 0.25), default=float("nan"))

    def wait_flowing(self, timeout: float = 30.0) -> None:
        """Until the listener receives every state topic of the current twin (discovery done)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            a = self.report()
            time.sleep(0.5)
            b = self.report()
            need = {t: 3 if t == "string/joint_states" else 40 for t in b["counts"]}  # 10 Hz against 100 Hz
            if a and all(b["counts"][t] - a["counts"][t] >= need[t] for t in b["counts"]):
                return
        raise RuntimeError("the listener receives nothing from the twin")

    def report(self) -> dict:
        time.sleep(0.3)  # one report period, so that the counts are current
        return self.last

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(10)


def percentile(values, q):
    import numpy as np

    return float(np.percentile(values, q)) if len(values) else float("nan")


def phase_pacing(ctx, ex, cfg, seconds: float, kind: str) -> dict:
    """The node's tick paced by an rclpy steady-clock create_timer (kind 'timer') or by the deadline thread
    ('thread'), under the same conditions: namespace /pace, no subscriber, nothing else in the process."""
    import numpy as np
    from rclpy.clock import Clock, ClockType

    from drill_twin.ros.sim_node import SimNode

    twin = SimNode(cfg, context=ctx, namespace="/pace")
    timer = None
    if kind == "timer":
        twin.loop.stop()
        wakes: list[float] = []

        def cb():
            wakes.append(time.monotonic())
            twin._tick(1)

        timer = twin.create_timer(twin.engine.slot_s(), cb, clock=Clock(clock_type=ClockType.STEADY_TIME))
    else:
        time.sleep(0.5)
        twin.loop.stats.keep_history()
    ex.add_node(twin)
    cpu0, w0 = time.process_time(), time.monotonic()
    time.sleep(seconds)
    cpu = (time.process_time() - cpu0) / (time.monotonic() - w0)
    if timer is not None:
        twin.destroy_timer(timer)
        periods = np.diff(wakes[5:])
    else:
        periods = np.array([p for p, _ in twin.loop.stats.history])
    ex.remove_node(twin)
    twin.destroy_node()
    err = np.abs(periods - 0.01)
    return {"ticks": len(periods), "mean_period_ms": float(periods.mean()) * 1e3,
            "std_period_ms": float(periods.std()) * 1e3, "period_err_p99_ms": percentile(err, 99) * 1e3,
            "period_err_max_ms": float(err.max()) * 1e3, "cpu_pct": 100.0 * cpu}


def phase_real_time(twin, probe, duration: float, child: Child) -> dict:
    import numpy as np
    from std_msgs.msg import Float64

    from drill_twin.ros.conversions import SETPOINTS_TOPIC

    pending: dict = {}
    latencies: list[float] = []
    target = [float("nan")]

    def on_setpoints(msg):  # the setpoint the physics follows, published with every state sample (docs/ROS.md)
        kv = {v.key: v.value for v in msg.status[0].values}
        tgt = float(kv["target_rotary_speed_rad_s"])
        if pending and tgt != pending["before"]:  # the first sample the new command has moved (the slew limit
            # may ramp it there: the latency is the transport and the loop's, not the ramp's)
            latencies.append(time.monotonic() - pending.pop("t"))
            pending.clear()
        target[0] = tgt

    sub = probe.create_subscription(SETPOINTS_TOPIC[1], SETPOINTS_TOPIC[0], on_setpoints, 100)
    pub = probe.create_publisher(Float64, "cmd/rotary_speed", 10)
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    time.sleep(1.0)
    stats = twin.loop.stats
    stats.keep_history()
    o0, s0 = stats.overruns, stats.skipped_slots
    c0 = child.report()
    cpu0, w0 = time.process_time(), time.monotonic()
    k = 0
    while time.monotonic() - w0 < duration:
        value = (140.0 if k % 2 else 160.0) * 3.141592653589793 / 30.0
        pending.clear()
        pending.update(before=target[0], t=time.monotonic())
        pub.publish(Float64(data=value))
        k += 1
        time.sleep(0.5)
    wall, cpu = time.monotonic() - w0, time.process_time() - cpu0
    c1 = child.report()
    hist = np.array(stats.history)
    stats.history = None
    probe.destroy_subscription(sub)
    probe.destroy_publisher(pub)
    nominal = twin.loop.period_s()
    err = np.abs(hist[:, 0] - nominal)
    rates = {t: (c1["counts"][t] - c0["counts"][t]) / (c1["t"] - c0["t"]) for t in c1["counts"]}
    return {
        "duration_s": wall, "ticks": len(hist), "overruns": stats.overruns - o0,
        "skipped_slots": stats.skipped_slots - s0, "mean_period_ms": float(hist[:, 0].mean()) * 1e3,
        "std_period_ms": float(hist[:, 0].std()) * 1e3,
        "period_err_p99_ms": percentile(err, 99) * 1e3, "period_err_max_ms": float(err.max()) * 1e3,
        "late_p50_ms": percentile(hist[:, 1], 50) * 1e3, "late_p99_ms": percentile(hist[:, 1], 99) * 1e3,
        "latency_ms": {"n": len(latencies), "p50": percentile(latencies, 50) * 1e3,
                       "p99": percentile(latencies, 99) * 1e3, "max": max(latencies, default=float("nan")) * 1e3},
        "cpu_twin_process_pct": 100.0 * cpu / wall,
        "cpu_listener_pct": 100.0 * (c1["cpu_s"] - c0["cpu_s"]) / (c1["t"] - c0["t"]),
        "listener_longest_stall_ms": child.max_gap_ms(c0["t"], c1["t"]),
        "listener_rate_hz": rates,
    }


def probe_rtf(twin, rtf: float, seconds: float, child: Child) -> dict:
    from rclpy.parameter import Parameter

    res = twin.set_parameters([Parameter("real_time_factor", value=float(rtf))])[0]
    assert res.successful, res.reason
    time.sleep(0.5)
    st = twin.loop.stats
    c0 = child.report()
    s0, t0, sim0, cpu0, w0 = st.skipped_slots, st.ticks, twin.engine.t_s(), time.process_time(), time.monotonic()
    time.sleep(seconds)
    sim, wall, ticks = twin.engine.t_s() - sim0, time.monotonic() - w0, st.ticks - t0
    cpu = time.process_time() - cpu0
    c1 = child.report()
    achieved = sim / wall
    expected = (rtf or achieved) * (c1["t"] - c0["t"]) / twin.engine.slot_s()
    cfg = twin.engine.config
    share = {t: (cfg.string.output_rate_hz / cfg.sim.output_rate_hz if t == "string/joint_states" else 1.0)
             for t in c1["counts"]}  # string/joint_states goes with every k-th sample
    received = min((c1["counts"][t] - c0["counts"][t]) / (expected * share[t]) for t in c1["counts"])
    skipped_n = st.skipped_slots - s0
    skipped = skipped_n / max(ticks + skipped_n, 1)  # fraction of the publish slots that were merged
    ok = achieved >= 0.98 * (rtf or achieved) and skipped <= 0.005 and received >= 0.98
    return {"rtf": rtf, "achieved": achieved, "skipped_frac": skipped, "received_frac": received,
            "cpu_pct": 100.0 * cpu / wall, "ok": ok, "stall_ms": child.max_gap_ms(c0["t"], c1["t"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0, help="real-time phase length [s] (default 60)")
    ap.add_argument("--probe-s", type=float, default=3.0, help="length of each real-time-factor probe [s]")
    ap.add_argument("--domain-id", type=int, default=91)
    ap.add_argument("--thread-priority", type=int, default=None,
                    help="the node's thread_priority (default: the node's own default, SCHED_FIFO 50)")
    ap.add_argument("--no-sweep", action="store_true", help="skip the pacing phases and the real_time_factor sweep")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                    help="override a setting of the twin, e.g. --set hoist.mode=autodriller (repeatable)")
    ap.add_argument("--listener", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.listener:
        listener(args.domain_id, "")
        return
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from drill_twin.core.params import TORSIONAL_MODEL, Config
    from drill_twin.core.settings import replace_dotted
    from drill_twin.ros.sim_node import SimNode

    from drill_twin.config_io import parse_set

    # the bench's case: the torsional twin on a straight hole with an even 5 kN m of friction (the axial string: --set
    # hoist.mode=autodriller --set bit.model=rgd --set pipe.torque_loss_n_m=-1, and a survey for its wall forces)
    cfg = replace_dotted(Config(), {"well.survey": "", "pipe.torque_loss_n_m": 5000.0, **TORSIONAL_MODEL,
                                    **parse_set(args.set)})
    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    child = Child(args.domain_id)
    probe = rclpy.create_node("bench_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    twin = None
    try:
        for kind, label in () if args.no_sweep else (("timer", "rclpy create_timer (steady clock)"),
                                                     ("thread", "deadline thread")):
            tm = phase_pacing(ctx, ex, cfg, min(args.duration, 20.0), kind)
            print(f"== pacing by {label}, same tick, {tm['ticks']} ticks: "
                  + ", ".join(f"{k} {v:.4g}" for k, v in tm.items() if k != "ticks"))
        from rclpy.parameter import Parameter

        prio = [] if args.thread_priority is None else [Parameter("thread_priority", value=args.thread_priority)]
        twin = SimNode(cfg, context=ctx, parameter_overrides=prio)
        ex.add_node(twin)
        child.wait_flowing()
        rt = phase_real_time(twin, probe, args.duration, child)
        print(f"== real time, {rt['duration_s']:.0f} s: 100 Hz publish, 1 kHz physics, all topics, "
              f"cpu_count {os.cpu_count()}")
        for k, v in rt.items():
            print(f"  {k}: {json.dumps(v) if isinstance(v, dict) else (f'{v:.4g}' if isinstance(v, float) else v)}")
        print(f"  sched_fifo_priority: {twin.loop.priority if twin.loop.realtime else 0}")
        if args.no_sweep:
            return
        print("== real_time_factor sweep (ok = achieved >= 98 %, skipped slots <= 0.5 %, listener >= 98 %)")
        best, fails = 0.0, 0
        for rtf in RTF_STEPS:
            for attempt in range(3):  # a host stall can spoil one probe; a capacity limit spoils all three
                r = probe_rtf(twin, rtf, args.probe_s, child)
                print(f"  rtf {rtf:5g}: achieved {r['achieved']:7.2f}  skipped {100 * r['skipped_frac']:5.2f} %  "
                      f"received {100 * r['received_frac']:6.2f} %  cpu {r['cpu_pct']:5.1f} %  "
                      f"listener stall {r['stall_ms']:6.1f} ms  {'ok' if r['ok'] else 'FAIL'}")
                if r["ok"]:
                    break
            best, fails = (rtf, 0) if r["ok"] else (best, fails + 1)
            if fails >= 2:
                break
        print(f"largest sustained real_time_factor with all topics published: {best:g}")
        r = probe_rtf(twin, 0.0, args.probe_s, child)
        print(f"as fast as possible (rtf 0): achieved {r['achieved']:.1f}, listener received "
              f"{100 * r['received_frac']:.1f} % of the published messages")
    finally:
        ex.shutdown()
        spin.join(10)
        if twin is not None:
            twin.destroy_node()
        probe.destroy_node()
        rclpy.shutdown(context=ctx)
        child.stop()


if __name__ == "__main__":
    main()
