"""Convergence of the distributed string's verdicts in the element count (issue 17 item 4; docs/MODEL.md 7.4).

    nice python scripts/convergence_study.py [--elements 50 100 200] [--duration 120]

For each case (inclination, rpm, start) and each N: the stuck fraction and severity of the classifier's last window,
the mean surface torque of the last 20 s, and the grid-mode measure of the element speeds (rms second difference /
rms first difference along the string, averaged over every 10th sample after 5 s) and the zigzag measure of the same
samples (``zigzag_ratio``: the alternation of neighbours itself, wave and stick fronts aside). The criterion of the issue: N -> 2N
changes severity and stuck fraction by <= 0.05 and never the regime; the grid measure <= 0.5. The cases run one after
the other through the offline Simulator (the kernel the node and the batch engine share). CPU-heavy: run it with nice.
"""
from __future__ import annotations

import argparse

import numpy as np

from drill_twin.config_io import load_config
from drill_twin.core.params import TABLE1_WOB_N, TORSIONAL_MODEL
from drill_twin.offline import run_offline

CASES = [(25, 40.0, "rest"), (65, 40.0, "rest"), (65, 50.0, "off_bottom"), (65, 100.0, "rest"),
         (25, 150.0, "rest")]
WELLS = {25: "build_hold_25", 65: "build_hold_65"}


def grid_ratio(speeds: np.ndarray) -> float:
    """Mean over samples of rms(second difference) / rms(first difference) of the element speeds (N,)."""
    d1 = np.diff(speeds, axis=1)
    d2 = np.diff(speeds, n=2, axis=1)
    num = np.sqrt((d2**2).mean(axis=1))
    den = np.sqrt((d1**2).mean(axis=1))
    ok = den > 0
    return float(np.mean(num[ok] / den[ok])) if ok.any() else float("nan")


def zigzag_ratio(speeds: np.ndarray, held_rad_s: float = 1e-6) -> float:
    """Mean over samples of rms(zigzag) / rms(first difference) of the element speeds (N,): the zigzag of an inner
    node is min(|d1_j|, |d1_j+1|) where the first difference d1 changes sign there (the node stands out of both
    neighbours the same way: "neighbouring elements alternate"), 0 elsewhere; nodes held at zero and their
    neighbours aside (stick fronts). 1 for a 2-dl checkerboard, 0 for a step (a wave front) and for a smooth
    profile (MODEL.md 7.4)."""
    d1 = np.diff(speeds, axis=1)
    zig = np.where(d1[:, :-1] * d1[:, 1:] < 0.0, np.minimum(abs(d1[:, :-1]), abs(d1[:, 1:])), 0.0)
    held = abs(speeds) <= held_rad_s
    zig[held[:, 1:-1] | held[:, :-2] | held[:, 2:]] = 0.0
    num = np.sqrt((zig**2).mean(axis=1))
    den = np.sqrt((d1**2).mean(axis=1))
    ok = den > 0
    return float(np.mean(num[ok] / den[ok])) if ok.any() else float("nan")


def run_case(inc: int, rpm: float, start: str, n: int, duration: float, extra: dict) -> dict:
    cfg = load_config(overrides={**TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N,  # (MODEL.md 7.4's study)
                                 "well.survey": WELLS[inc], "well.inclination_deg": float(inc),
                                 "drive.rotary_speed_rpm": rpm, "string.elements": n, "sim.initial_state": start,
                                 **extra})
    speeds = []  # the element speeds, every 10th sample after the start transient (5 s)

    def sink(snap, _metrics) -> None:
        if snap.t_s > 5.0 and round(snap.t_s * cfg.sim.output_rate_hz) % 10 == 0:
            speeds.append(snap.element_speeds_rad_s.copy())

    res = run_offline(cfg, duration, sink=sink, keep=True)  # (the kept states are the rotor's 9 only)
    last = res.t > duration - 20.0
    return {"stuck": res.vibration["stuck_fraction"], "severity": res.vibration["severity"],
            "regime": res.vibration["regime"], "torque": float(res.column("surface_torque_n_m")[last].mean()),
            "grid": grid_ratio(np.array(speeds)), "zigzag": zigzag_ratio(np.array(speeds)), "fault": res.fault}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    extra = dict(item.split("=", 1) for item in args.set)
    print("| case | N | regime | stuck | severity | mean T_surf [N m] | grid ratio | zigzag ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for inc, rpm, start in CASES:
        for n in args.elements:
            r = run_case(inc, rpm, start, n, args.duration, extra)
            print(f"| {inc} deg, {rpm:g} rpm, {start} | {n} | {r['regime']} | {r['stuck']:.3f} | "
                  f"{r['severity']:.3f} | {r['torque']:.0f} | {r['grid']:.2f} | {r['zigzag']:.2f} |" + (" FAULT" if r["fault"] else ""),
                  flush=True)


if __name__ == "__main__":
    main()
