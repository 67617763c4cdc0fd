"""Does the dashboard disturb the twin's timing? sim_node's pacing with and without an open dashboard, in one run.

Phases of --duration s each, the twin (shipped default configuration at 45 rpm from rest: a stick-slip run) always
in this process:
  1. no dashboard;
  2. the dashboard node in the twin's process (what `drill-twin run --dashboard` does), no page open;
  3. the same, with --tabs browser tabs open;
  4. the dashboard in a process of its own (`drill-twin dashboard`), --tabs tabs open;
  5. no dashboard again (the machine's noise floor may drift during the run).
For each: ticks, overruns, skipped slots, p99 and max |period - nominal|, p99 wake-up lateness, the CPU of this
process, of the browser (all its processes) and of the dashboard process, and the frame rate each tab actually
received. The tabs are headless Debian chromium (playwright, software rendering), on the same 2-core machine as
the twin, so the browser's own drawing competes for the CPU too.

--screenshot PATH also saves the page (first tab) at the end of phase 2, for docs/.

Usage: python benchmarks/bench_dashboard.py [--duration 30] [--tabs 3] [--domain-id 231] [--screenshot PNG]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test" / "ros"))  # dashboard_helpers: chromium through playwright


def pct(values, q: float) -> float:
    import numpy as np

    return float(np.percentile(values, q)) if len(values) else float("nan")


class Tabs:
    """``n`` headless chromium tabs on a URL, and the frames each received."""

    def __init__(self, browser, url: str, n: int) -> None:
        self.pages = [browser.new_page(viewport={"width": 1400, "height": 900}) for _ in range(n)]
        for p in self.pages:
            p.goto(url)
        for p in self.pages:
            p.wait_for_function("dashboard.rowsReceived > 50", timeout=30_000)

    def frames(self) -> list[int]:
        return [p.evaluate("dashboard.frames") for p in self.pages]

    def close(self) -> None:
        for p in self.pages:
            p.close()


def process_tree(pid: int) -> list[int]:
    """``pid`` and every process below it (Linux /proc)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                todo += [int(k) for k in open(f"/proc/{p}/task/{task}/children").read().split()]
        except OSError:
            pass
    return out


def cpu_s(pids: list[int]) -> dict[int, float]:
    """User + system CPU seconds of each of ``pids`` so far (those still alive)."""
    out = {}
    for p in pids:
        try:
            fields = open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()
            out[p] = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except OSError:
            pass
    return out


def cpu_delta(before: dict[int, float], after: dict[int, float]) -> float:
    """CPU seconds used in between by the processes alive at both times."""
    return sum(after[p] - before[p] for p in after if p in before)


def measure(twin, seconds: float, tabs: Tabs | None, browser_pids: list[int], dash_pid: int | None = None) -> dict:
    """The twin's loop statistics over ``seconds`` (and the tabs' frame rates), while the browser keeps running."""
    import numpy as np

    st = twin.loop.stats
    st.keep_history()
    o0, s0 = st.overruns, st.skipped_slots
    f0 = tabs.frames() if tabs else []
    dash_pids = process_tree(dash_pid) if dash_pid else []
    b0, d0 = cpu_s(browser_pids), cpu_s(dash_pids)
    cpu0, w0 = time.process_time(), time.monotonic()
    time.sleep(seconds)
    wall, cpu = time.monotonic() - w0, time.process_time() - cpu0
    browser_pct = 100 * cpu_delta(b0, cpu_s(browser_pids)) / wall
    dash_pct = 100 * cpu_delta(d0, cpu_s(dash_pids)) / wall
    hist = np.array(st.history)
    st.history = None
    f1 = tabs.frames() if tabs else []
    err = np.abs(hist[:, 0] - twin.loop.period_s())
    return {"ticks": len(hist), "overruns": st.overruns - o0, "skipped_slots": st.skipped_slots - s0,
            "p99_err_ms": pct(err, 99) * 1e3, "max_err_ms": float(err.max()) * 1e3,
            "late_p99_ms": pct(hist[:, 1], 99) * 1e3, "cpu_pct": 100.0 * cpu / wall,
            "browser_cpu_pct": browser_pct, "dash_cpu_pct": dash_pct,
            "tab_fps": [(b - a) / wall for a, b in zip(f0, f1)]}


def start_dashboard_process(domain_id: int) -> tuple[subprocess.Popen, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    proc = subprocess.Popen([sys.executable, "-m", "drill_twin.cli", "dashboard", "--port", "0"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    end = time.monotonic() + 60
    while time.monotonic() < end:
        m = re.search(r"dashboard: (http://\S+/)", proc.stdout.readline())
        if m:
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()  # drain
            return proc, m.group(1)
    proc.kill()
    raise RuntimeError("drill-twin dashboard printed no URL")


def row(label: str, r: dict) -> str:
    fps = ", ".join(f"{f:.1f}" for f in r["tab_fps"]) or "-"
    return (f"{label:<44} {r['ticks']:6d} {r['overruns']:5d} {r['skipped_slots']:5d} {r['p99_err_ms']:8.2f} "
            f"{r['max_err_ms']:8.2f} {r['late_p99_ms']:8.2f} {r['cpu_pct']:6.1f} {r['browser_cpu_pct']:6.1f} "
            f"{r['dash_cpu_pct']:6.1f}  {fps}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=30.0, help="length of each phase [s] (default 30)")
    ap.add_argument("--tabs", type=int, default=3, help="browser tabs open on the dashboard (default 3)")
    ap.add_argument("--domain-id", type=int, default=231,
                    help="ROS domain (default 231: clear of the ranges of the test modules)")
    ap.add_argument("--screenshot", metavar="PNG", help="save the page at the end of phase 2")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright
    from rclpy.parameter import Parameter

    from dashboard_helpers import launch_browser
    from ros_helpers import RosHarness  # an executor thread that nodes can be removed from while it spins
    from drill_twin.config_io import load_config
    from drill_twin.ros.dashboard_node import DashboardNode
    from drill_twin.ros.sim_node import SimNode

    ros = RosHarness(args.domain_id)
    ctx = ros.context
    # 45 rpm from rest: the distributed string sticks and slips there (at 150 rpm it does not: docs/RESULTS.md).
    # Not the off_bottom start (the shipped default): in the live twin it did not reach the setpoint on
    # 2026-12-15 (the top drive stayed at ~0.15 rpm).
    twin = SimNode(load_config(None, {"sim.initial_state": "rest", "drive.rotary_speed_rpm": 45.0}), context=ctx)
    ros.add(twin)
    pw = sync_playwright().start()
    browser = launch_browser(pw)
    results, proc = [], None
    try:
        time.sleep(3.0)  # JIT warm-up, first vibration window
        me = os.getpid()

        def browser_pids() -> list[int]:  # playwright's driver and chromium: every child but the dashboard's
            return [p for p in process_tree(me) if p != me and (proc is None or p not in process_tree(proc.pid))]

        results.append(("1 no dashboard", measure(twin, args.duration, None, browser_pids())))
        dash = DashboardNode(context=ctx, parameter_overrides=[Parameter("port", value=0)])
        ros.add(dash)
        time.sleep(1.0)
        results.append(("2 dashboard in the twin's process, no tab", measure(twin, args.duration, None,
                                                                           browser_pids())))
        tabs = Tabs(browser, dash.server.url, args.tabs)
        results.append((f"3 dashboard in the twin's process, {args.tabs} tabs",
                        measure(twin, args.duration, tabs, browser_pids())))
        if args.screenshot:
            tabs.pages[0].screenshot(path=args.screenshot)
            print(f"screenshot: {args.screenshot}")
        tabs.close()
        ros.remove(dash)
        proc, url = start_dashboard_process(args.domain_id)
        tabs = Tabs(browser, url, args.tabs)
        results.append((f"4 dashboard in its own process, {args.tabs} tabs",
                        measure(twin, args.duration, tabs, browser_pids(), proc.pid)))
        tabs.close()
        proc.terminate()
        proc.wait(10)
        proc = None
        results.append(("5 no dashboard (again)", measure(twin, args.duration, None, browser_pids())))
    finally:
        if proc is not None:
            proc.kill()
        browser.close()
        pw.stop()
        ros.remove(twin)
        ros.shutdown()
    print(f"== sim_node at 100 Hz (1 kHz physics), {args.duration:g} s per phase, cpu_count {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'phase':<44} {'ticks':>6} {'over':>5} {'skip':>5} {'p99 err':>8} {'max err':>8} {'late p99':>8} "
          f"{'cpu %':>6} {'browser':>6} {'dash':>6}  frames/s per tab")
    for label, r in results:
        print(row(label, r))
    print("(err = |period - 10 ms| of the twin's loop [ms]; late = wake-up after the deadline [ms]; cpu % of one core: "
          "this process (the twin, and in phases 2-3 the dashboard), the browser, the dashboard process)")


if __name__ == "__main__":
    main()
