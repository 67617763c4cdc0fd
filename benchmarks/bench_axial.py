"""Axial-torsional kernel speed against the torsional-only kernel at the same element count, in one run
(issue 18 item 8: the axial string at >= 0.4 x the torsional string's speed).

All are Simulator.step on the shipped 65-deg well with the vibration estimators, from the steady state: the
torsional default (the characteristics scheme), the torsional chain (the scheme the axial string runs on) and the
axial chain with the autodriller and the rgd bit at 60 kN. They run interleaved so that a shared, noisy machine
slows them alike; the best of each is printed with the axial string's ratios to both.
Usage: python benchmarks/bench_axial.py [--elements N ...] [--steps S] [--rounds R]
"""
from __future__ import annotations

import argparse
import time


def simulator(n: int, axial: bool, chain: bool = False):
    from drill_twin.config_io import load_config
    from drill_twin.core.simulator import Simulator

    over = {"string.elements": n, "sim.initial_state": "steady", "bit.wob_n": 60e3}
    if chain or axial:
        over["string.scheme"] = "chain"
    if axial:
        over.update({"hoist.mode": "autodriller", "bit.model": "rgd"})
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
    args = ap.parse_args()
    print(f"{'N':>5} {'torsional':>11} {'tors. chain':>11} {'axial':>11} {'ratio':>6} {'ratio chain':>11}"
          f"   (steps/s, best of {args.rounds})")
    for n in args.elements:
        sims = (simulator(n, False), simulator(n, False, chain=True), simulator(n, True))
        best = [0.0, 0.0, 0.0]
        for _ in range(args.rounds):
            best = [max(b, rate(sim, args.steps)) for b, sim in zip(best, sims)]
        tors, chain, ax = best
        print(f"{n:>5} {tors:>11.4g} {chain:>11.4g} {ax:>11.4g} {ax / tors:>6.2f} {ax / chain:>11.2f}")


if __name__ == "__main__":
    main()
