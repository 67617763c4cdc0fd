"""Regenerate the analogues of the seed's Figs 5-9 and the regime table for docs/RESULTS.md.

    python scripts/reproduce_seed.py [--out docs/figures] [--duration 120] [--model distributed|lumped]
                                     [--start rest|off_bottom|steady] [--set KEY=VALUE ...]

Every run starts from rest (``sim.initial_state=rest``, as the seed's do, unless --start says otherwise) on the
shipped build-and-hold well of its inclination, with Table 1's values; the classifier's window is the last 20 s.
``--model lumped`` runs the seed's own 3-DOF model (``params.SEED_MODEL``); the default is the twin's distributed
string. Figures get the model and start in their names (the lumped/rest ones keep their historic names).
Prints markdown tables.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from drill_twin.config_io import load_config
from drill_twin.core.params import SEED_MODEL, TABLE1_WOB_N, TORSIONAL_MODEL
from drill_twin.offline import run_offline
from drill_twin.plots import bit_speed_comparison, simulation_figures

WELLS = {0: "vertical_5000", 25: "build_hold_25", 45: "build_hold_45", 65: "build_hold_65"}


#: The tables and figures of docs/RESULTS.md were made with the ideal speed drive (the default until the rig's PI
#: drive, MODEL.md 3.8; SEED_MODEL has it too) and, as the seed's figures, the WOB imposed at the bit with Eq. 14
#: (params.TORSIONAL_MODEL: the default until the twin drilled, issue 18).
MODEL: dict = {"drive.mode": "speed", **TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N}


def run(inc: int, duration: float, **overrides):
    ov = {"well.survey": WELLS[inc], "well.name": WELLS[inc], "well.inclination_deg": float(inc), **MODEL}
    ov.update(overrides)
    cfg = load_config(overrides=ov)
    return run_offline(cfg, duration)


def row(label, res, delta):
    s = res.summary()
    x, y = res.column("x_m"), res.column("y_m")
    return (f"| {label} | {s['regime']} | {s['stick_slip_severity']:.2f} | {100 * s['stick_time_fraction']:.0f} % | "
            f"{s['window_bit_speed_min_rad_s']:.2f} .. {s['window_bit_speed_max_rad_s']:.2f} | "
            f"{s['low_side_impacts_per_min']:.0f} / {s['high_side_impacts_per_min']:.0f} | "
            f"{1e3 * x.mean():.1f} | {1e3 * y.mean():.1f} | {1e3 * max(abs(x).max(), abs(y).max()) / (1e3 * delta):.2f} |")


HEADER = ("| case | regime | severity | stuck | bit speed range [rad/s] | impacts/min low / high | mean x [mm] | "
          "mean y [mm] | max excursion / δ |\n|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--model", choices=("distributed", "lumped"), default="distributed")
    ap.add_argument("--start", choices=("rest", "off_bottom", "steady"), default="rest")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting for every run (e.g. string.scheme=chain to compare with another default)")
    args = ap.parse_args()
    MODEL.update(SEED_MODEL if args.model == "lumped" else {})
    MODEL.update(dict(item.split("=", 1) for item in args.set))
    MODEL["sim.initial_state"] = args.start
    suffix = "" if (args.model, args.start) == ("lumped", "rest") else f"_{args.model}_{args.start}"
    delta = (0.2413 - 0.1778) / 2
    print("### Inclination (Figs 5-7), 150 rpm, 20 kN\n")
    print(HEADER)
    for inc in WELLS:
        res = run(inc, args.duration)
        simulation_figures(res, args.out, tag=f"fig5-7_inc{inc}{suffix}")
        print(row(f"{inc}°", res, delta))
    for inc in (25, 65):
        print(f"\n### Rotary speed (Fig. 8), {inc}°, 20 kN\n")
        print(HEADER)
        runs = {}
        for w in (5.23, 10.47, 15.7):
            runs[f"{w} rad/s"] = res = run(inc, args.duration, **{"drive.rotary_speed_rpm": w * 30 / 3.141592653589793})
            print(row(f"{w} rad/s", res, delta))
        bit_speed_comparison(runs, args.out / f"fig8_inc{inc}{suffix}.png", f"bit speed, {inc} deg, 20 kN WOB")
    for inc in (0, 65):
        print(f"\n### WOB (Fig. 9), {inc}°, 10.47 rad/s\n")
        print(HEADER)
        runs = {}
        for wob in (20e3, 90e3, 160e3):
            runs[f"{wob / 1e3:.0f} kN"] = res = run(inc, args.duration, **{"drive.rotary_speed_rpm": 100.0,
                                                                              "bit.wob_n": wob})
            print(row(f"{wob / 1e3:.0f} kN", res, delta))
        bit_speed_comparison(runs, args.out / f"fig9_inc{inc}{suffix}.png", f"bit speed, {inc} deg, 10.47 rad/s")


if __name__ == "__main__":
    main()
