"""Distributed-string kernel speed against the compiled reference ../shared/perf/chain.c, same N, same run.

Runs the C reference, then drill_twin's single-scenario kernel (Simulator.step, vibration estimators included,
the shipped 65-deg well), then the reference again, and prints steps/s and ours / mean(C).
Usage: python benchmarks/bench_chain.py [--elements N ...] [--steps S]
"""
from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
import time
from pathlib import Path

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "perf" / "chain.c"


def c_steps_per_s(binary: Path, n: int, steps: int) -> float:
    out = subprocess.run([str(binary), str(n), str(steps)], capture_output=True, text=True, check=True).stdout
    return float(re.search(r"steps/s\s+([0-9.eE+]+)", out).group(1))


def ours_steps_per_s(n: int, steps: int) -> float:
    from drill_twin.config_io import load_config
    from drill_twin.core.params import TABLE1_WOB_N, TORSIONAL_MODEL
    from drill_twin.core.simulator import Simulator

    sim = Simulator(load_config(overrides={**TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N,  # the torsional string
                                           "string.elements": n}))
    sim.step(100)  # compile / load the cache
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        assert sim.step(steps).ok
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--elements", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "chain"
        subprocess.run(["gcc", "-O2", "-o", str(binary), str(args.reference), "-lm"], check=True)
        print(f"{'N':>5} {'C before':>12} {'drill_twin':>12} {'C after':>12} {'ratio':>7}")
        for n in args.elements:
            before = c_steps_per_s(binary, n, args.steps)
            ours = ours_steps_per_s(n, args.steps)
            after = c_steps_per_s(binary, n, args.steps)
            print(f"{n:>5} {before:>12.4g} {ours:>12.4g} {after:>12.4g} {ours / (0.5 * (before + after)):>7.2f}")


if __name__ == "__main__":
    main()
