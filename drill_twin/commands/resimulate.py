"""``drill-twin resimulate``: re-run a log's configuration and setpoints and compare with its recorded states."""
from __future__ import annotations

import math
import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("resimulate", help="re-run a log and report the deviation from its recorded states",
                       description="Logs as regression tests: exit 1 if the largest relative deviation exceeds "
                                   "the tolerance.")
    p.add_argument("file", type=Path, help="an MCAP log written by drill-twin simulate or the recorder (every CRC "
                   "is checked first: a damaged file is exit 2)")
    p.add_argument("--tolerance", type=float, default=None,
                   help="largest accepted deviation, relative to each quantity's recorded range (default: the "
                        "documented tolerance of the kind of log, offline or live: 1e-9 both; docs/MODEL.md 6)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..core.errors import ParameterError
    from ..resimulate import summary_lines

    if args.tolerance is not None and not (args.tolerance >= 0 and math.isfinite(args.tolerance)):
        raise ParameterError("--tolerance", args.tolerance, "a finite value >= 0")
    from ..mcap_io import open_log

    with open_log(args.file) as log:
        unverified = log.check_intact().unverified_note()  # every CRC, before a single message is trusted
        note = log.recovery_note()
    for text in (note, unverified):
        if text:
            print(f"drill-twin resimulate: note: {args.file}: {text}", file=sys.stderr)
    dev = _resimulate(args.file)
    for line in dev.warnings:
        print(f"drill-twin resimulate: warning: {line}", file=sys.stderr)
    for line in summary_lines(dev):
        print(line)
    tolerance = dev.tolerance if args.tolerance is None else args.tolerance
    which = f" ({dev.origin} log)" if args.tolerance is None else ""
    ok = dev.max_relative <= tolerance
    print(f"{'PASS' if ok else 'FAIL'}: {dev.max_relative:.3e} {'<=' if ok else '>'} tolerance {tolerance:g}{which}")
    return 0 if ok else 1


def _resimulate(path: Path):
    """:func:`drill_twin.resimulate.resimulate`, with a message that cannot be deserialized (a chunk without CRC
    whose bytes were damaged, or a foreign type of the same name) reported as a file error, not a traceback."""
    from rclpy._rclpy_pybind11 import RMWError

    from ..mcap_io import CorruptMcapError
    from ..resimulate import resimulate

    try:
        return resimulate(path)
    except RMWError as exc:
        raise CorruptMcapError(path, f"a message cannot be deserialized ({' '.join(str(exc).split())})") from None
