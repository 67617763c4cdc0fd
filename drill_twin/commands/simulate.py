"""``drill-twin simulate``: an offline run of the twin, faster than real time, to MCAP / CSV / plots."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


def add_config_args(p: argparse.ArgumentParser) -> None:
    """--config and --set, shared by the verbs that take a configuration."""
    p.add_argument("--config", type=Path, default=None, help="YAML config / ROS params file (default: shipped)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting, e.g. --set bit.wob_n=90000 (repeatable)")


def register(sub) -> None:
    p = sub.add_parser("simulate", help="offline simulation, faster than real time",
                       description="Run the twin offline and print a summary; optionally write MCAP, CSV, plots.")
    add_config_args(p)
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: sim.duration_s)")
    p.add_argument("--out", type=Path, default=None, help="write the topic contract to this MCAP file")
    p.add_argument("--csv", type=Path, default=None, help="write the sampled state and outputs as CSV")
    p.add_argument("--plots", type=Path, default=None, help="write PNG figures to this directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def load(args):
    from ..config_io import load_config, parse_set

    return load_config(args.config, parse_set(args.set))


def run(args) -> int:
    from tqdm import tqdm

    from ..offline import run_offline

    cfg = load(args)
    duration = cfg.sim.duration_s if args.duration is None else args.duration
    total = int(round(duration * cfg.sim.output_rate_hz))
    writer = _mcap_sink(args.out, cfg) if args.out else None
    bar = tqdm(total=total, unit="sample", disable=args.no_progress or not sys.stderr.isatty(),
               desc="simulate", file=sys.stderr)
    try:
        result = run_offline(cfg, duration, sink=writer, progress=bar.update)
    finally:
        bar.close()
        if writer is not None:
            writer.close()
    _print_summary(result, args.out)
    if args.csv:
        _write_csv(result, args.csv)
    if args.plots:
        from ..plots import simulation_figures

        for path in simulation_figures(result, args.plots):
            print(f"figure: {path}")
    return 1 if result.fault else 0


def _mcap_sink(path: Path, cfg):
    from ..ros.offline_log import ContractLogWriter

    return ContractLogWriter(path, cfg)


def _num(v: float) -> str:
    """A summary number: 3 decimals, or 'n/a' when it was not evaluated (never 'nan')."""
    return f"{v:.3f}" if math.isfinite(v) else "n/a"


def _pct(v: float) -> str:
    """A fraction as a percentage, or 'n/a' when it was not evaluated."""
    return f"{100 * v:.1f} %" if math.isfinite(v) else "n/a"


def _print_summary(result, out) -> None:
    s = result.summary()
    print(f"well {result.config.well.name}: {len(result.t)} samples over {result.t[-1] if len(result.t) else 0:.2f} s")
    print(f"regime: {s['regime']} ({'settled' if s['settled'] else 'not settled'}: previous window "
          f"{s['previous_regime']}; stick-slip severity "
          f"{_num(s['stick_slip_severity'] if s['window_evaluated_s'] > 0 else math.nan)}, "
          f"stuck {_pct(s['stick_time_fraction'])} of the window, whirl {s['whirl']})")
    print(f"wall impacts per minute: low side {s['low_side_impacts_per_min']:.1f}, "
          f"high side {s['high_side_impacts_per_min']:.1f}")
    print(f"bit speed [rad/s]: mean {_num(s['bit_speed_mean_rad_s'])}, range "
          f"{_num(s['bit_speed_min_rad_s'])} .. {_num(s['bit_speed_max_rad_s'])} (whole run); last window mean "
          f"{_num(s['window_bit_speed_mean_rad_s'])}, range {_num(s['window_bit_speed_min_rad_s'])} .. "
          f"{_num(s['window_bit_speed_max_rad_s'])}")
    if result.fault:
        print(f"NUMERICAL FAULT: {result.fault}")
    if out:
        print(f"wrote {out}")


def _write_csv(result, path: Path) -> None:
    import numpy as np

    from ..core import rotor as R

    header = ",".join(("t_s",) + R.STATE_NAMES + R.OUTPUT_NAMES)
    data = np.column_stack([result.t, result.states, result.outputs])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")
    print(f"wrote {path}")
