"""``drill-twin sweep``: an operating-envelope map (Fig. 10) over any two numeric settings."""
from __future__ import annotations

import sys
from pathlib import Path

from .simulate import add_config_args


def register(sub) -> None:
    p = sub.add_parser("sweep", help="operating-envelope map over two settings (Fig. 10)",
                       description="Classify the bit state on a grid of two settings and find the normal window.")
    add_config_args(p)
    p.add_argument("--x", required=True, metavar="KEY=START:STOP:STEP", help="x axis, e.g. rotary_speed_rpm=20:200:10")
    p.add_argument("--y", required=True, metavar="KEY=START:STOP:STEP", help="y axis, e.g. bit.wob_n=10000:160000:10000")
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per cell (default 60)")
    p.add_argument("--settle", type=_settle, default=20.0, metavar="SECONDS|auto",
                   help="seconds ignored by the classifier at the start of each cell (default 20); 'auto': as 20, "
                        "and a cell whose verdict has not settled is run again, longer, up to --max-duration")
    p.add_argument("--max-duration", type=float, default=300.0,
                   help="with --settle auto: longest run of a cell, s (default 300)")
    p.add_argument("--workers", type=int, default=0, help="local processes (default: numba threads in one process)")
    p.add_argument("--dask", default=None, metavar="SCHEDULER_ADDRESS", help="run on a dask.distributed cluster")
    p.add_argument("--out", type=Path, default=None, help="CSV, one row per cell")
    p.add_argument("--plot", type=Path, default=None, help="PNG heat map of the bit states")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


AUTO_SETTLE_S = 20.0  # seconds ignored at the start of each cell with --settle auto


def _settle(text: str):
    """``--settle``: seconds (a float) or ``auto``."""
    import argparse

    if text.strip().lower() == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected seconds (e.g. 20) or 'auto'") from None


def run(args) -> int:
    from tqdm import tqdm

    from ..advisor import summary_lines
    from ..sweep import Axis, plot_map, run_sweep, write_csv
    from .simulate import load

    base = load(args)
    x, y = Axis.parse(args.x, base), Axis.parse(args.y, base)
    steps = int(round(args.duration / base.sim.dt_s))
    total = len(x.values) * len(y.values) * steps
    bar = tqdm(total=total, unit="step", unit_scale=True, desc="sweep", file=sys.stderr,
               disable=args.no_progress or not sys.stderr.isatty())
    auto = args.settle == "auto"
    try:
        result = run_sweep(base, x, y, args.duration, AUTO_SETTLE_S if auto else args.settle, workers=args.workers,
                           dask_address=args.dask, progress=bar.update,
                           max_duration_s=args.max_duration if auto else None)
    finally:
        bar.close()
    unfinished = int((result.regime < 0).sum())
    for line in summary_lines(result):
        print(line)
    if args.out:
        write_csv(result, args.out)
        print(f"wrote {args.out}")
    if args.plot:
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        plot_map(result, args.plot)
        print(f"wrote {args.plot}")
    if unfinished:
        print(f"interrupted: {unfinished} cells unfinished (marked 'unfinished')")
        return 130
    return 0
