"""Offline runs of the twin: step a Simulator faster than real time and sample it at the output rate.

Shared by ``drill-twin simulate``, the figure scripts and the tests. No ROS here; the MCAP sink (if any) is a
callable that receives each sample.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .core import rotor as R
from .core.errors import ParameterError
from .core.params import Config
from .core.simulator import Simulator, Snapshot

Sink = Callable[[Snapshot, dict], None]


@dataclass
class OfflineResult:
    """Samples at the output rate: t (n,) [s], states (n, 9), outputs (n, 13); final vibration metrics."""

    config: Config
    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    vibration: dict
    fault: str = ""

    def column(self, name: str) -> np.ndarray:
        if name in R.STATE_NAMES:
            return self.states[:, R.STATE_NAMES.index(name)]
        return self.outputs[:, R.OUTPUT_NAMES.index(name)]

    def summary(self) -> dict:
        w = self.column("w_rad_s")
        v = self.vibration
        return {
            "regime": v["regime"], "settled": v["settled"], "previous_regime": v["previous_regime"],
            "stick_slip_severity": v["severity"], "stick_time_fraction": v["stuck_fraction"],
            "whirl": v["whirl"], "low_side_impacts_per_min": v["low_impacts_per_min"],
            "high_side_impacts_per_min": v["high_impacts_per_min"],
            "bit_speed_mean_rad_s": float(w.mean()) if len(w) else float("nan"),
            "bit_speed_min_rad_s": float(w.min()) if len(w) else float("nan"),
            "bit_speed_max_rad_s": float(w.max()) if len(w) else float("nan"),
            "window_bit_speed_mean_rad_s": v["bit_speed_mean_rad_s"],
            "window_bit_speed_min_rad_s": v["bit_speed_min_rad_s"],
            "window_bit_speed_max_rad_s": v["bit_speed_max_rad_s"],
            "window_evaluated_s": v["evaluated_s"],
            "fault": self.fault,
        }


def steps_per_sample(cfg: Config) -> int:
    """Physics steps between output samples; the output period must be a whole number of steps."""
    ratio = 1.0 / (cfg.sim.output_rate_hz * cfg.sim.dt_s)
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ParameterError("sim.output_rate_hz", cfg.sim.output_rate_hz,
                             f"a rate whose period is a whole number of steps of sim.dt_s = {cfg.sim.dt_s:g} s")
    return n


def run_offline(cfg: Config, duration_s: float | None = None, sink: Sink | None = None,
                progress: Callable[[int], None] | None = None, sim: Simulator | None = None) -> OfflineResult:
    """Simulate ``duration_s`` (default cfg.sim.duration_s) and sample every output period.

    ``sink(snapshot, vibration_metrics)`` receives each sample (e.g. an MCAP writer); ``progress(n)`` is told how
    many samples were taken since its last call. A numerical fault ends the run early (``result.fault``).
    """
    sim = sim or Simulator(cfg)
    every = steps_per_sample(cfg)
    duration = cfg.sim.duration_s if duration_s is None else float(duration_s)
    if not np.isfinite(duration) or duration <= 0:
        raise ParameterError("--duration", duration_s, "a finite value > 0 s")
    n = int(round(duration * cfg.sim.output_rate_hz))
    t = np.empty(n)
    states = np.empty((n, R.N_STATE))
    outs = np.empty((n, R.N_OUT))
    done = 0
    for i in range(n):
        res = sim.step(every)
        if not res.ok:
            break
        snap = sim.snapshot()
        t[i], states[i], outs[i] = snap.t_s, snap.state[:R.N_STATE], snap.outputs  # BHA and drive only
        if sink is not None:
            sink(snap, sim.vibration())
        done = i + 1
        if progress is not None and (i % 100 == 99 or i == n - 1):
            progress(100 if i % 100 == 99 else (i % 100) + 1)
    return OfflineResult(cfg, t[:done], states[:done], outs[:done], sim.vibration(), sim.fault)
