"""The follower's estimates as a CSV table and a figure (``drill-twin calibrate``, docs/RESULTS.md)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .follower import Estimate

BAND_SIGMAS = 2.0  # the published bands are mean +/- 2 standard deviations (~95 % for a Gaussian)


def columns(intervals: Sequence[str]) -> list[str]:
    """The CSV header: time, measured and predicted torque, bit speed and band, friction per interval, vibration."""
    cols = ["t_s", "rotary_speed_rad_s", "surface_torque_meas_n_m", "surface_torque_pred_n_m", "bit_speed_rad_s",
            "bit_speed_lo_rad_s", "bit_speed_hi_rad_s"]
    for name in intervals:
        cols += [f"friction_{name}", f"friction_{name}_lo", f"friction_{name}_hi"]
    return cols + ["stick_slip_severity", "stuck_fraction", "regime", "stick_slip_probability"]


def row(e: Estimate) -> list:
    """One estimate as CSV cells (numbers, the regime label)."""
    k = BAND_SIGMAS
    out = [e.t_s, e.rotary_speed_rad_s, e.surface_torque_meas_n_m, e.surface_torque_pred_n_m, e.bit_speed_rad_s,
           e.bit_speed_rad_s - k * e.bit_speed_std_rad_s, e.bit_speed_rad_s + k * e.bit_speed_std_rad_s]
    for mu, sd in zip(e.friction, e.friction_std):
        out += [mu, mu - k * sd, mu + k * sd]
    v = e.vibration
    return out + [v.get("severity", math.nan), v.get("stuck_fraction", math.nan), v.get("regime", ""),
                  e.stick_slip_probability]


def write_csv(path: str | Path, estimates: Sequence[Estimate], intervals: Sequence[str]) -> None:
    """Write the estimates (one row each) to ``path``; non-finite numbers as empty cells."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(columns(intervals)) + "\n")
        for e in estimates:
            cells = [c if isinstance(c, str) else (f"{c:.6g}" if math.isfinite(c) else "") for c in row(e)]
            fh.write(",".join(cells) + "\n")


def plot(path: str | Path, estimates: Sequence[Estimate], intervals: Sequence[str], title: str = "",
         truth=None) -> None:
    """Three panels: measured against estimated surface torque; bit speed with its band (and the true one if
    ``truth`` (a :class:`.synthetic.Truth`) is given); the friction factors with their bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([e.t_s for e in estimates])
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(t, [e.surface_torque_meas_n_m / 1e3 for e in estimates], ".", ms=2, color="0.5", label="measured")
    ax[0].plot(t, [e.surface_torque_pred_n_m / 1e3 for e in estimates], lw=1, color="C0", label="estimated")
    ax[0].set_ylabel("surface torque [kN·m]")
    w = np.array([e.bit_speed_rad_s for e in estimates])
    sd = np.array([e.bit_speed_std_rad_s for e in estimates])
    ax[1].fill_between(t, w - BAND_SIGMAS * sd, w + BAND_SIGMAS * sd, color="C1", alpha=0.3, lw=0,
                       label=f"estimate ± {BAND_SIGMAS:g}σ")
    ax[1].plot(t, w, color="C1", lw=1, label="estimated bit speed")
    ax[1].plot(t, [e.rotary_speed_rad_s for e in estimates], color="0.6", lw=0.8, label="measured rotary speed")
    if truth is not None:
        ax[1].plot(truth.t_s, truth.bit_speed_rad_s, color="k", lw=0.7, label="true bit speed")
    ax[1].set_ylabel("speed [rad/s]")
    for k, name in enumerate(intervals):
        mu = np.array([e.friction[k] for e in estimates])
        s = np.array([e.friction_std[k] for e in estimates])
        ax[2].fill_between(t, mu - BAND_SIGMAS * s, mu + BAND_SIGMAS * s, color=f"C{2 + k}", alpha=0.3, lw=0)
        ax[2].plot(t, mu, color=f"C{2 + k}", label=f"friction factor, {name}")
    if truth is not None:
        ax[2].axhline(truth.cfg.pipe.friction_open_hole, color="k", lw=0.8, ls="--", label="true (open hole)")
    ax[2].set_ylabel("friction factor [-]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.legend(loc="upper right", fontsize=7)
        a.grid(alpha=0.3)
    if title:
        ax[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


__all__ = ["BAND_SIGMAS", "columns", "plot", "row", "write_csv"]
