"""Start-up of sim_node: wall time from starting the process to the first state message, cold and warm numba cache.

    python benchmarks/bench_startup.py [--runs 3] [--exe .venv/bin/sim_node] [--ros2-run INSTALL]

Cold = a fresh, empty NUMBA_CACHE_DIR (every kernel compiled); warm = the same folder again (kernels loaded from
it). The probe subscribes to bit/angular_velocity in this process, on its own domain, before the twin starts, so
the figure includes the twin's imports, its configuration (torque-drag), the kernels' load or compile, DDS
discovery and the first slot. A second table gives where the time goes inside one process (``--phases``): the
imports, building the Simulator (numba: the cache load or compile of the kernels it calls at construction), the
first step of each kind. Figures are printed, not asserted. ``--ros2-run INSTALL`` starts the twin as a user of a
colcon workspace does, ``bash -c 'source INSTALL/setup.bash && exec ros2 run drill_twin sim_node'`` (the ros2 CLI on
PATH), so the figure includes ros2cli's own start; the CPU time is that of every process of the twin's session.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASES = r"""
import time, sys
t0 = time.perf_counter()
import numpy, scipy  # noqa
t1 = time.perf_counter()
import numba  # noqa
t2 = time.perf_counter()
import rclpy  # noqa
from drill_twin.ros import sim_node  # noqa  (the node module: messages, core, params)
t3 = time.perf_counter()
from drill_twin.config_io import load_config
from drill_twin.core.simulator import Simulator
cfg = load_config()
t4 = time.perf_counter()
sim = Simulator(cfg)  # validate (torque-drag, stability) + reset: the first kernel calls
t5 = time.perf_counter()
sim.step(10)  # RK4 + vibration kernels
t6 = time.perf_counter()
sim.vibration(); sim.snapshot()
t7 = time.perf_counter()
from drill_twin.ros.markers import WellViews  # noqa
from drill_twin.core.well_path import well_path
well_path(cfg, cfg.string.elements)
t8 = time.perf_counter()
for name, a, b in (("numpy+scipy", t0, t1), ("numba", t1, t2), ("rclpy+drill_twin.ros.sim_node", t2, t3),
                   ("load_config", t3, t4), ("Simulator(cfg)", t4, t5), ("first 10 steps", t5, t6),
                   ("vibration()+snapshot()", t6, t7), ("well geometry", t7, t8)):
    print(f"  {name:32s} {1e3 * (b - a):8.0f} ms")
"""


def _cpu_s(sid: int) -> float:
    """user + system CPU seconds so far of every process in session ``sid`` and of their finished children (Linux
    /proc): the twin, and under ``ros2 run`` the CLI and the node it started."""
    total = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended meanwhile
            continue
        if int(fields[3]) == sid:
            total += sum(int(v) for v in fields[11:15])
    return total / os.sysconf("SC_CLK_TCK")


def first_message_s(exe: list[str], cache: str | None, domain: int, timeout: float = 300.0) -> tuple[float, float]:
    """(wall seconds from Popen to the first bit/angular_velocity received, CPU seconds the twin's process used by
    then) (inf, nan if none came). On a loaded machine the wall time grows with the load; the CPU time much less,
    and on an idle machine it is what the wall time would be, less discovery and waiting."""
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("startup_probe", context=ctx)
    got: list[float] = []
    node.create_subscription(Vector3Stamped, "bit/angular_velocity", lambda m: got.append(time.monotonic()), 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if cache is not None:  # else the installed package's own cache (__pycache__ beside the kernels)
        env["NUMBA_CACHE_DIR"] = cache
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # a user's Python writes and reuses .pyc files
    t0 = time.monotonic()
    proc = subprocess.Popen(exe, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # its own process group: `ros2 run` leaves its child otherwise
    try:
        while not got and time.monotonic() - t0 < timeout and proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        return (got[0] - t0, _cpu_s(proc.pid)) if got else (float("inf"), float("nan"))
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(20)
            time.sleep(0.2)
            os.killpg(proc.pid, signal.SIGKILL)  # a child that outlived the SIGTERM (none should)
        except ProcessLookupError:
            pass
        proc.wait(20)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--exe", default=str(ROOT / ".venv" / "bin" / "sim_node"))
    ap.add_argument("--ros2-run", metavar="INSTALL",
                    help="start `ros2 run drill_twin sim_node` from this colcon install folder instead of --exe")
    ap.add_argument("--phases", action="store_true", help="also time the phases inside one process")
    ap.add_argument("--warm-only", action="store_true",
                    help="only warm starts, with the installed package's own kernel cache (no cold compile)")
    a = ap.parse_args()
    domain = 150 + os.getpid() % 20
    exe = [a.exe]
    if a.ros2_run:
        setup = Path(a.ros2_run).resolve() / "setup.bash"
        exe = ["bash", "-c", f'source "{setup}" && exec ros2 run drill_twin sim_node']
    print(f"sim_node start-up to the first state message ({' '.join(exe)}; load average {os.getloadavg()[0]:.1f})")
    if a.warm_only:
        first_message_s(exe, None, domain)  # fills the cache if it is not yet
        for run in range(a.runs):
            wall, cpu = first_message_s(exe, None, domain)
            print(f"  warm start {run + 1}: {wall:6.2f} s wall ({cpu:5.2f} s CPU); load {os.getloadavg()[0]:.1f}")
        return
    for run in range(a.runs):
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            cold = first_message_s(exe, cache, domain)
            warm = first_message_s(exe, cache, domain)
            warm2 = first_message_s(exe, cache, domain)
        print(f"  run {run + 1}: cold cache {cold[0]:6.2f} s wall ({cold[1]:5.2f} s CPU), warm cache "
              f"{warm[0]:6.2f} s ({warm[1]:5.2f} s CPU), {warm2[0]:6.2f} s ({warm2[1]:5.2f} s CPU)")
    if a.phases:
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for label in ("cold", "warm"):
                print(f"phases, {label} cache:")
                subprocess.run([sys.executable, "-c", PHASES], env=env, check=True)


if __name__ == "__main__":
    main()
