"""``drill-twin simulate``: an offline run of the twin, faster than real time, to MCAP / CSV / plots.

Outputs (``--out``, ``--csv``, ``--plots``) are checked before the run (see :mod:`drill_twin.outputs`): an existing
file is refused unless ``--force``, an input is never an output, and each file is written under a temporary name in
its directory and renamed when the run has succeeded, so a failed run leaves nothing. MCAP and CSV are streamed:
memory does not grow with ``--duration``.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..core.muds import MUD_PRESETS, mud_settings
from ..outputs import Outputs


def add_config_args(p: argparse.ArgumentParser) -> None:
    """--config and --set, shared by the verbs that take a configuration."""
    p.add_argument("--config", type=Path, default=None, help="YAML config / ROS params file (default: shipped)")
    p.add_argument("--mud", default=None, choices=sorted(MUD_PRESETS),
                   help="a named drilling fluid (core/muds.py), applied before --set")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting, e.g. --set bit.wob_n=90000 (repeatable)")


def add_force_arg(p: argparse.ArgumentParser) -> None:
    """--force, shared by the verbs that write files."""
    p.add_argument("--force", action="store_true", help="replace output files that exist (never an input)")


def register(sub) -> None:
    p = sub.add_parser("simulate", help="offline simulation, faster than real time",
                       description="Run the twin offline and print a summary; optionally write MCAP, CSV, plots.")
    add_config_args(p)
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: sim.duration_s)")
    p.add_argument("--out", type=Path, default=None, help="write the topic contract to this MCAP file")
    p.add_argument("--csv", type=Path, default=None, help="write the sampled state and outputs as CSV")
    p.add_argument("--plots", type=Path, default=None, help="write PNG figures to this directory")
    add_force_arg(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def load(args):
    from ..config_io import load_config, parse_set

    return load_config(args.config, {**mud_settings(args.mud), **parse_set(args.set)})


def config_inputs(args, cfg) -> list:
    """The files a run reads: --config and the survey file (outputs must not be any of them)."""
    from ..core.trajectory import resolve_well

    inputs = [args.config]
    try:
        inputs.append(resolve_well(cfg.well.survey))
    except Exception:  # noqa: BLE001 - 'auto' or a name: no file of the user's to protect
        pass
    return inputs


def run(args) -> int:
    from tqdm import tqdm

    from ..offline import run_offline, sample_count

    cfg = load(args)
    total = sample_count(cfg, args.duration)
    with Outputs(args.force, config_inputs(args, cfg)) as outputs:
        sinks = _sinks(args, cfg, outputs)
        figures = _figure_paths(args, cfg, outputs) if args.plots else []
        bar = tqdm(total=total, unit="sample", disable=args.no_progress or not sys.stderr.isatty(),
                   desc="simulate", file=sys.stderr)
        try:
            result = run_offline(cfg, args.duration, sink=_fan_out(sinks) if sinks else None,
                                 progress=bar.update, keep=None if figures else False)
        finally:
            bar.close()
            for sink in sinks:
                sink.close()
        if figures:
            from ..plots import simulation_figures

            simulation_figures(result, args.plots, paths=[tmp for _, tmp in figures])
    _print_summary(result)
    for path in [args.out, args.csv] + [dest for dest, _ in figures]:
        if path is not None:
            print(f"wrote {path}")
    return 1 if result.fault else 0


def _sinks(args, cfg, outputs: Outputs) -> list:
    sinks = []
    mcap_tmp = outputs.file("--out", args.out) if args.out else None
    csv_tmp = outputs.file("--csv", args.csv) if args.csv else None
    if mcap_tmp is not None:
        from ..ros.offline_log import ContractLogWriter

        sinks.append(ContractLogWriter(mcap_tmp, cfg))
    if csv_tmp is not None:
        sinks.append(CsvSink(csv_tmp))
    return sinks


def _figure_paths(args, cfg, outputs: Outputs) -> list[tuple[Path, Path]]:
    from ..plots import simulation_figure_names

    dests = [args.plots / name for name in simulation_figure_names(cfg)]
    return [(dest, outputs.file("--plots", dest)) for dest in dests]


def _fan_out(sinks):
    def sink(snap, metrics):
        for s in sinks:
            s(snap, metrics)
    return sink


class CsvSink:
    """Streams samples to a CSV file: ``t_s``, the BHA and drive state (rotor.STATE_NAMES), the rotor outputs; one
    row per sample (the distributed string's profile is in the MCAP, on string/joint_states)."""

    def __init__(self, path: Path) -> None:
        self._fh = open(path, "w", encoding="utf-8", newline="")
        self._header = False

    def __call__(self, snap, metrics: dict) -> None:
        from ..core import rotor as R

        if not self._header:
            self._fh.write(",".join(("t_s",) + R.STATE_NAMES + R.OUTPUT_NAMES) + "\n")
            self._header = True
        values = [snap.t_s, *snap.state[:R.N_STATE].tolist(), *snap.outputs.tolist()]
        self._fh.write(",".join(f"{v:.9g}" for v in values) + "\n")

    def close(self) -> None:
        self._fh.close()


def _num(v: float) -> str:
    """A summary number: 3 decimals, or 'n/a' when it was not evaluated (never 'nan'); a held bit's -1e-18 rad/s
    prints as 0.000, not -0.000."""
    return f"{round(v, 3) + 0.0:.3f}" if math.isfinite(v) else "n/a"


def _pct(v: float) -> str:
    """A fraction as a percentage, or 'n/a' when it was not evaluated."""
    return f"{100 * v:.1f} %" if math.isfinite(v) else "n/a"


def _print_summary(result) -> None:
    s = result.summary()
    print(f"well {result.config.well.name}: {result.n_samples} samples over {result.t_end_s:.2f} s")
    print(f"regime: {s['regime']} with drive {s['drive']} ({'settled' if s['settled'] else 'not settled'}: previous window "
          f"{s['previous_regime']}; stick-slip severity "
          f"{_num(s['stick_slip_severity'] if s['window_evaluated_s'] > 0 else math.nan)}, "
          f"stuck {_pct(s['stick_time_fraction'])} of the window, whirl {s['whirl']})")
    print(f"wall impacts per minute: low side {s['low_side_impacts_per_min']:.1f}, "
          f"high side {s['high_side_impacts_per_min']:.1f}"
          + ("" if s["bouncing_evidence"] == "bit_off_bottom" else " (with the WOB imposed, bouncing is this rate)"))
    if s["bouncing_evidence"] == "bit_off_bottom":
        print(f"bit off bottom {_pct(s['off_bottom_fraction'])} of the drilling time, WOB fluctuation (std/mean) "
              f"{_num(s['wob_fluctuation'])}: bouncing when off bottom for "
              f"{_pct(result.config.vibration.bounce_fraction)} or more")
    if "hole_depth_m" in s:  # the axial string drills
        print(f"drilling: bit {s['bit_depth_m']:.2f} m, hole {s['hole_depth_m']:.2f} m MD; {s['drilled_m']:.3f} m "
              f"drilled, {s['mean_rop_m_s'] * 3600:.1f} m/h on average (last {result.config.hoist.rop_window_s:g} s: "
              f"{s['rop_m_s'] * 3600:.1f} m/h); string lengthened by {s['string_added_m']:.3f} m; hook load "
              f"{s['hook_load_n'] / 1e3:.1f} kN, WOB at the bit {s['bit_wob_n'] / 1e3:.1f} kN")
    print(f"bit speed [rad/s]: mean {_num(s['bit_speed_mean_rad_s'])}, range "
          f"{_num(s['bit_speed_min_rad_s'])} .. {_num(s['bit_speed_max_rad_s'])} (whole run); last window mean "
          f"{_num(s['window_bit_speed_mean_rad_s'])}, range {_num(s['window_bit_speed_min_rad_s'])} .. "
          f"{_num(s['window_bit_speed_max_rad_s'])}")
    cfg = result.config
    print(f"mud: {cfg.fluid.rheology}, {cfg.well.mud_density_kg_m3:g} kg/m^3; annulus at the setpoint: Taylor number "
          f"{s['annulus_taylor_number']:.3g}, rotational Reynolds {s['annulus_reynolds_number']:.3g}: "
          f"{s['annulus_flow']}" + ("" if s["annulus_flow"] == "laminar" else
                                    " - the laminar Couette torque is a lower bound (MODEL.md 7.3)"))
    if result.fault:
        print(f"NUMERICAL FAULT: {result.fault}")
