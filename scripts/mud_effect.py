"""What the mud does (docs/RESULTS.md): the shipped 65-degree well at 40 / 60 / 100 rpm with each fluid preset.

    nice python scripts/mud_effect.py [--duration 70] [--rpm 40 60 100]

One batch (core/batch.py) of every (preset, rpm) cell from the off_bottom start; the classifier's last window.
"""
from __future__ import annotations

import argparse

from drill_twin.config_io import load_config
from drill_twin.core.params import TABLE1_WOB_N, TORSIONAL_MODEL
from drill_twin.core import vibration as V
from drill_twin.core.batch import run_batch
from drill_twin.core.muds import MUD_PRESETS, mud_settings
from drill_twin.core.rheology import flow_regime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=70.0)
    ap.add_argument("--rpm", type=float, nargs="+", default=[40.0, 60.0, 100.0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    extra = dict(item.split("=", 1) for item in args.set)
    cells = [(mud, rpm) for mud in MUD_PRESETS for rpm in args.rpm]
    cfgs = [load_config(overrides={**TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N, **mud_settings(mud),
                                   "drive.rotary_speed_rpm": rpm, **extra})
            for mud, rpm in cells]
    res = run_batch(cfgs, args.duration)
    print("| mud | rpm | regime | severity | stuck fraction | bit speed min..max [rad/s] | Taylor number |")
    print("|---|---|---|---|---|---|---|")
    for (mud, rpm), cfg, m, st in zip(cells, cfgs, res.metrics, res.status):
        ta = flow_regime(cfg, rpm * 3.141592653589793 / 30.0)["taylor_number"]
        print(f"| {mud} | {rpm:g} | {V.REGIMES[int(m[V.OUT_REGIME])]} | {m[V.OUT_SEVERITY]:.3f} | "
              f"{m[V.OUT_STUCK_FRACTION]:.3f} | {m[V.OUT_BIT_MIN]:.3f} .. {m[V.OUT_BIT_MAX]:.3f} | {ta:.3g} |"
              + (" FAULT" if st else ""), flush=True)


if __name__ == "__main__":
    main()
