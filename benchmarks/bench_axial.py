"""Axial-torsional kernel speed against the torsional-only kernel at the same element count, in one run
(issue 18 item 8: the axial string at >= 0.4 x the torsional string's speed).

All are Simulator.step on the shipped 65-deg well with the vibration estimators, from the steady state at 60 kN,
on both schemes: the torsional string (params.TORSIONAL_MODEL: the WOB imposed at the bit) and the axial string
with the autodriller and the rgd bit (the default since issue 18; on the characteristics scheme the axial rows are
a chain beside the lines, MODEL.md 9.9). They run interleaved so that a shared, noisy machine slows them alike;
the best of each is printed with the axial string's ratio to the torsional string of the same scheme, and the
compiled torsional chain ../shared/perf/chain.c at the same N (run before and after, bench_chain.py's) with each
kernel's ratio to it.
Usage: python benchmarks/bench_axial.py [--elements N ...] [--steps S] [--rounds R] [--reference chain.c]
"""
from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

from bench_chain import REFERENCE, c_steps_per_s

SCHEMES = ("characteristics", "chain")


def simulator(n: int, axial: bool, scheme: str):
    from drill_twin.config_io import load_config
    from drill_twin.core.params import TORSIONAL_MODEL
    from drill_twin.core.simulator import Simulator

    over = {"string.elements": n, "sim.initial_state": "steady", "bit.wob_n": 60e3, "string.scheme": scheme}
    over.update({"hoist.mode": "autodriller", "bit.model": "rgd"} if axial else TORSIONAL_MODEL)
    sim = Simulator(load_config(overrides=over))
    assert sim.step(100).ok  # compile / load the cache
    return sim


def rate(sim, steps: int) -> float:
    t0 = time.perf_counter()
    assert sim.step(steps).ok
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--elements", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "chain"
        subprocess.run(["gcc", "-O2", "-o", str(binary), str(args.reference), "-lm"], check=True)
        print(f"{'N':>5} {'scheme':>16} {'torsional':>11} {'axial':>11} {'ratio':>6} {'C chain':>11} "
              f"{'tors./C':>7} {'axial/C':>7}   (steps/s, best of {args.rounds}; C: mean of before and after)")
        for n in args.elements:
            sims = [simulator(n, axial, scheme) for scheme in SCHEMES for axial in (False, True)]
            c_before = c_steps_per_s(binary, n, args.steps)
            best = [0.0] * len(sims)
            for _ in range(args.rounds):
                best = [max(b, rate(sim, args.steps)) for b, sim in zip(best, sims)]
            c_ref = 0.5 * (c_before + c_steps_per_s(binary, n, args.steps))
            for k, scheme in enumerate(SCHEMES):
                tors, ax = best[2 * k], best[2 * k + 1]
                print(f"{n:>5} {scheme:>16} {tors:>11.4g} {ax:>11.4g} {ax / tors:>6.2f} {c_ref:>11.4g} "
                      f"{tors / c_ref:>7.2f} {ax / c_ref:>7.2f}")


if __name__ == "__main__":
    main()
