"""``drill-twin calibrate LOG``: the rig follower offline over a recorded log (MCAP, CSV or LAS 2.0).

It runs the very estimator of the ``rig_follower`` node (:class:`drill_twin.follow.follower.RigFollower`) over the
log in its recorded order, and writes the estimated friction factors over time, the bit speed with its band and
the vibration verdict (``--out`` CSV), and a figure of the estimate against the measured surface torque
(``--plot``). ``--config`` / ``--set`` give the model (well, string, mud, bit); ``--set follow.key=value`` the
follower's settings. Outputs follow docs/CLI.md's policy (refused if they exist without ``--force``, atomic).
"""
from __future__ import annotations

import math
from pathlib import Path

from ..outputs import Outputs
from .simulate import add_config_args, add_force_arg


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="estimate friction and bit speed from a rig log (MCAP, CSV, LAS)",
                       description="Follow a recorded rig log with the twin's ensemble estimator (docs/FOLLOW.md).")
    p.add_argument("log", type=Path, metavar="LOG", help="rig log: .mcap (rig/* or the twin's topics), .csv, .las")
    add_config_args(p)
    p.add_argument("--columns", type=Path, default=None, metavar="MAP.yaml",
                   help="column map of a CSV/LAS log (channel: {column: NAME, unit: UNIT}); default: SI names")
    p.add_argument("--out", type=Path, default=None, help="write the estimates over time to this CSV")
    p.add_argument("--plot", type=Path, default=None, help="write the estimate-vs-measurement figure (PNG)")
    add_force_arg(p)
    p.set_defaults(func=run)


def split_overrides(items: list[str]) -> tuple[list[str], dict[str, str]]:
    """``--set`` items -> (model items, {follow key: value})."""
    from ..config_io import parse_set
    from ..follow.settings import PREFIX

    model, follow = [], {}
    for item in items:
        if item.startswith(PREFIX):
            follow.update(parse_set([item]))
        else:
            model.append(item)
    return model, follow


def run(args) -> int:
    from ..config_io import load_config, parse_set
    from ..follow.follower import RigFollower
    from ..follow.logs import read_log
    from ..follow.report import plot, write_csv
    from ..follow.settings import settings_from
    from .simulate import config_inputs

    model_items, follow_items = split_overrides(args.set)
    cfg = load_config(args.config, parse_set(model_items))
    settings = settings_from(follow_items)
    with Outputs(args.force, config_inputs(args, cfg) + [args.log, args.columns]) as outputs:
        csv_tmp = outputs.file("--out", args.out) if args.out else None
        png_tmp = outputs.figure("--plot", args.plot) if args.plot else None
        samples = read_log(args.log, args.columns)
        follower = RigFollower(cfg, settings)
        estimates = follower.run(samples)
        if not estimates:
            from ..core.errors import ParameterError

            raise ParameterError("LOG", str(args.log), "rotary-speed and surface-torque samples spanning at least "
                                 f"one output slot ({follower.slot_s:g} s)", f"{len(samples)} samples read")
        names = [iv.name for iv in follower.ensemble.intervals]
        if csv_tmp is not None:
            write_csv(csv_tmp, estimates, names)
        if png_tmp is not None:
            plot(png_tmp, estimates, names, title=f"{args.log.name}: follower estimate")
    _summary(follower, estimates, names, len(samples))
    for path in (args.out, args.plot):
        if path is not None:
            print(f"wrote {path}")
    return 0


def _summary(follower, estimates, names, n_samples: int) -> None:
    from ..follow.report import BAND_SIGMAS

    last = estimates[-1]
    print(f"{n_samples} samples, {len(estimates)} estimates over {estimates[0].t_s:.1f} .. {last.t_s:.1f} s")
    for k, name in enumerate(names):
        mu, sd = last.friction[k], last.friction_std[k]
        seen = "" if follower.ensemble.observed[k] else (" (not observed: no wall force in this interval while "
                                                          "rotating; the prior)")
        print(f"friction factor {name}: {mu:.3f} (band {mu - BAND_SIGMAS * sd:.3f} .. {mu + BAND_SIGMAS * sd:.3f})"
              f"{seen}")
    print(f"bit speed at the end: {last.bit_speed_rad_s:.2f} +/- {BAND_SIGMAS * last.bit_speed_std_rad_s:.2f} rad/s "
          f"(rotary {last.rotary_speed_rad_s:.2f} rad/s)")
    v = last.vibration
    sev = v.get("severity", math.nan)
    print(f"vibration: {v.get('regime', 'n/a')} (severity {sev:.2f}, stuck {100 * v.get('stuck_fraction', 0.0):.0f} %"
          f" of the window; stick-slip in {100 * last.stick_slip_probability:.0f} % of the members)")
    st = follower.innovation_stats()
    if st.get("window"):
        print(f"innovations (last {st['window']} of {st['updates']}): mean {st['mean_n_m']:.0f} N*m, RMS "
              f"{st['rms_n_m']:.0f} N*m, normalized mean {st['mean_normalized']:.2f}, NIS {st['nis']:.2f}")
    for line in follower.input_problems():
        print(f"input: {line}")
