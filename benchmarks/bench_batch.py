"""Batch-engine throughput (scenario-steps/s) against the single-scenario core, measured in the same run.

Also times a 40 x 40 map of 60-s scenarios of the shipped default (distributed string: target <= 240 s wall on
2 cores; lumped: <= 60 s) unless
--no-map, and prints the peak memory of a 100 x 100 grid's bookkeeping (--grid100).
Usage: python benchmarks/bench_batch.py [--scenarios N] [--seconds S] [--no-map] [--set KEY=VALUE ...]
"""
from __future__ import annotations

import argparse
import resource
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenarios", type=int, default=1024)
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per scenario")
    ap.add_argument("--no-map", action="store_true")
    ap.add_argument("--grid100", action="store_true", help="also run a 100 x 100 grid (10-s cells) for peak memory")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                    help="override a setting of the shipped default, e.g. --set hoist.mode=autodriller (repeatable)")
    args = ap.parse_args()
    import numba

    from drill_twin.config_io import load_config
    from drill_twin.core.batch import run_batch
    from drill_twin.core.simulator import Simulator

    from drill_twin.config_io import parse_set

    base = load_config(overrides=parse_set(args.set))  # the shipped default: build_hold_65, T_z from torque-drag
    rng = np.random.default_rng(0)
    from drill_twin.core.settings import replace_dotted

    cfgs = [replace_dotted(base, {"drive.rotary_speed_rpm": float(r)}) for r in rng.uniform(30, 200, args.scenarios)]
    from drill_twin.core.batch import setup

    run_batch(cfgs[:4], 0.01)  # compile / load cache
    dt = base.sim.dt_s
    steps = int(round(args.seconds / dt))
    t0 = time.perf_counter()
    setup(cfgs)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_batch(cfgs, args.seconds)
    wall = time.perf_counter() - t0
    batch_rate = args.scenarios * steps / (wall - t_setup)
    sim = Simulator(base)
    sim.step(10)
    t0 = time.perf_counter()
    sim.step(steps * 4)
    single_rate = steps * 4 / (time.perf_counter() - t0)
    print(f"threads: {numba.get_num_threads()}")
    print(f"batch: {args.scenarios} scenarios x {steps} steps in {wall:.2f} s, of which set-up "
          f"{t_setup:.2f} s ({1e3 * t_setup / args.scenarios:.2f} ms/scenario)")
    print(f"batch stepping throughput: {batch_rate / 1e6:.2f} M scenario-steps/s; with set-up "
          f"{args.scenarios * steps / wall / 1e6:.2f} M")
    print(f"single-scenario core: {single_rate / 1e6:.2f} M steps/s; ratio batch/single = {batch_rate / single_rate:.2f}")
    if not args.no_map:
        from drill_twin.sweep import Axis, run_sweep

        t0, c0 = time.perf_counter(), time.process_time()
        res = run_sweep(base, Axis.parse("drive.rotary_speed_rpm=20:200:4.6"), Axis.parse("bit.wob_n=5000:200000:5000"),
                        duration_s=60.0, settle_s=20.0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"40 x 40 map of 60-s scenarios ({res.n_cells} cells, {base.string.model}"
              f"{f', N = {base.string.elements}' if base.string.model == 'distributed' else ''}): {wall:.1f} s wall, "
              f"{cpu:.1f} s CPU on {numba.get_num_threads()} threads (CPU/wall {cpu / wall:.2f}: below the thread "
              "count when the machine is shared)")
    print(f"peak RSS so far: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    if args.grid100:
        from drill_twin.sweep import Axis, run_sweep

        t0 = time.perf_counter()
        res = run_sweep(base, Axis.parse("drive.rotary_speed_rpm=20:218:2"), Axis.parse("bit.wob_n=2000:200000:2000"),
                        duration_s=10.0, settle_s=2.0)
        print(f"100 x 100 grid ({res.n_cells} cells, 10-s cells): {time.perf_counter() - t0:.1f} s wall, "
              f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
