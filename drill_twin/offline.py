"""Offline runs of the twin: step a Simulator faster than real time and sample it at the output rate.

Shared by ``drill-twin simulate``, the figure scripts and the tests. No ROS here; the sinks (MCAP, CSV) are
callables that receive each sample as it is taken, so a long run streams to its files.

Memory is bounded by the work, not by the requested duration: the summary comes from running statistics, and the
sample arrays of :class:`OfflineResult` are kept only as far as asked (``keep``): every sample up to
:data:`KEEP_BYTES` of arrays, beyond that every k-th sample (``result.stride = k``), or none at all.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .core import rotor as R
from .core.drive_control import drive_label
from .core.derived import steps_per_sample  # one rule for the CLI and the node (re-exported)
from .core.errors import ParameterError
from .core.params import Config, SimParams
from .core.settings import check_value, spec_of
from .core.simulator import Simulator, Snapshot

Sink = Callable[[Snapshot, dict], None]

#: Largest size [bytes] of the kept sample arrays (t, states, outputs); longer runs keep every k-th sample.
KEEP_BYTES = 32 * 2**20


@dataclass
class RunningStats:
    """Count, mean, min and max of a stream of floats (the whole-run bit-speed statistics)."""

    n: int = 0
    total: float = 0.0
    lo: float = math.inf
    hi: float = -math.inf

    def add(self, value: float) -> None:
        self.n += 1
        self.total += value
        self.lo = min(self.lo, value)
        self.hi = max(self.hi, value)

    @property
    def mean(self) -> float:
        return self.total / self.n if self.n else float("nan")

    @property
    def low(self) -> float:
        return self.lo if self.n else float("nan")

    @property
    def high(self) -> float:
        return self.hi if self.n else float("nan")


@dataclass
class OfflineResult:
    """An offline run.

    Attributes:
        t (k,) [s], states (k, 9), outputs (k, 13): the kept samples (all of them, every ``stride``-th one, or
            none; see :func:`run_offline`'s ``keep``); states hold the BHA and drive entries (rotor.STATE_NAMES),
            not the string's (those reach the sinks with every sample).
        vibration: the final vibration metrics (last analysis window).
        fault: the numerical fault that ended the run early, or "".
        n_samples: samples taken (all of them, kept or not); t_end_s: time of the last one [s].
        bit_speed: running statistics of the bit speed over every sample [rad/s].
        drilling: with the axial string, the drilling progress over the run (:func:`drilling_summary`).
    """

    config: Config
    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    vibration: dict
    fault: str = ""
    n_samples: int = 0
    t_end_s: float = 0.0
    stride: int = 1
    bit_speed: RunningStats = field(default_factory=RunningStats)
    drilling: dict = field(default_factory=dict)  # with the axial string: drilling_summary's (else empty)

    def column(self, name: str) -> np.ndarray:
        """One kept column by name (rotor.STATE_NAMES or rotor.OUTPUT_NAMES)."""
        if name in R.STATE_NAMES:
            return self.states[:, R.STATE_NAMES.index(name)]
        return self.outputs[:, R.OUTPUT_NAMES.index(name)]

    def summary(self) -> dict:
        v, w = self.vibration, self.bit_speed
        return {
            "regime": v["regime"], "drive": drive_label(self.config), "settled": v["settled"],
            "previous_regime": v["previous_regime"],
            "stick_slip_severity": v["severity"], "stick_time_fraction": v["stuck_fraction"],
            "whirl": v["whirl"], "low_side_impacts_per_min": v["low_impacts_per_min"],
            "high_side_impacts_per_min": v["high_impacts_per_min"],
            "bouncing_evidence": v["bouncing_evidence"], "off_bottom_fraction": v["off_bottom_fraction"],
            "wob_fluctuation": v["wob_fluctuation"],
            "bit_speed_mean_rad_s": w.mean, "bit_speed_min_rad_s": w.low, "bit_speed_max_rad_s": w.high,
            "window_bit_speed_mean_rad_s": v["bit_speed_mean_rad_s"],
            "window_bit_speed_min_rad_s": v["bit_speed_min_rad_s"],
            "window_bit_speed_max_rad_s": v["bit_speed_max_rad_s"],
            "window_evaluated_s": v["evaluated_s"],
            **self.drilling,
            **annulus_flow(self.config),
            "fault": self.fault,
        }


def drilling_summary(first, last, duration_s: float) -> dict:
    """The drilling progress between two snapshots of the axial string (empty without it): the bit and hole depth
    at the end [m MD], the hole drilled over the run [m] and its mean rate [m/s], the ROP of the last
    hoist.rop_window_s [m/s], the pipe the string added as it drilled [m] (MODEL.md 9.8), and the hook load and
    WOB at the bit at the end [N]."""
    from .core import axial_string as AXS

    if not len(getattr(last, "drilling", ())):
        return {}
    d0, d1 = dict(zip(AXS.DRILLING_NAMES, first.drilling)), dict(zip(AXS.DRILLING_NAMES, last.drilling))
    drilled = float(d1["hole_depth_m"] - d0["hole_depth_m"])
    return {"bit_depth_m": float(d1["bit_depth_m"]), "hole_depth_m": float(d1["hole_depth_m"]), "drilled_m": drilled,
            "mean_rop_m_s": drilled / duration_s if duration_s > 0.0 else 0.0, "rop_m_s": float(d1["rop_m_s"]),
            "string_added_m": AXS.added_pipe_m(last.axial), "hook_load_n": float(last.outputs[R.O_HOOK]),
            "bit_wob_n": float(last.outputs[R.O_WOB])}


def annulus_flow(cfg: Config) -> dict:
    """The mud's flow regime at the rotary-speed setpoint (rheology.flow_regime): Taylor number, rotational
    Reynolds number and whether the laminar Couette torque the kernel uses is inside its range."""
    from .core.rheology import flow_regime

    r = flow_regime(cfg, cfg.drive.rotary_speed_rpm * math.pi / 30.0)
    return {"annulus_taylor_number": r["taylor_number"], "annulus_reynolds_number": r["rotational_reynolds"],
            "annulus_flow": "laminar" if r["laminar"] else "outside laminar range (Taylor vortices)"}


def sample_count(cfg: Config, duration_s: float | None, name: str = "--duration") -> int:
    """Output samples of a run of ``duration_s`` (default cfg.sim.duration_s), checked against the range of
    ``sim.duration_s`` and against one output period."""
    duration = cfg.sim.duration_s if duration_s is None else duration_s
    spec = spec_of(next(f for f in dataclasses.fields(SimParams) if f.name == "duration_s"))
    check_value(name, duration, spec)
    n = int(round(float(duration) * cfg.sim.output_rate_hz))
    if n < 1:
        period = 1.0 / cfg.sim.output_rate_hz
        raise ParameterError(name, duration, f"at least one output period, {period:g} s "
                             f"(sim.output_rate_hz = {cfg.sim.output_rate_hz:g})",
                             "the run is shorter than one output period")
    return n


def _stride(keep: bool | None, n: int, width: int) -> int:
    """Keep every stride-th sample (0: none)."""
    if keep is False:
        return 0
    rows = max(1, KEEP_BYTES // (8 * width))
    return 1 if keep is True or n <= rows else math.ceil(n / rows)


def run_offline(cfg: Config, duration_s: float | None = None, sink: Sink | None = None,
                progress: Callable[[int], None] | None = None, sim: Simulator | None = None,
                keep: bool | None = None) -> OfflineResult:
    """Simulate ``duration_s`` (default cfg.sim.duration_s) and sample every output period.

    ``sink(snapshot, vibration_metrics)`` receives each sample (e.g. an MCAP writer); ``progress(n)`` is told how
    many samples were taken since its last call. A numerical fault ends the run early (``result.fault``).
    ``keep``: None keeps every sample while the arrays stay under :data:`KEEP_BYTES` and every k-th sample beyond
    (``result.stride``); True keeps every sample whatever the size; False keeps none. The summary covers every
    sample either way.
    """
    sim = sim or Simulator(cfg)
    every = steps_per_sample(cfg)
    n = sample_count(cfg, duration_s)
    stride = _stride(keep, n, 1 + R.N_STATE + R.N_OUT)
    rows = 0 if stride == 0 else math.ceil(n / stride)
    t, states, outs = np.empty(rows), np.empty((rows, R.N_STATE)), np.empty((rows, R.N_OUT))
    w_index = R.STATE_NAMES.index("w_rad_s")
    stats, done, kept, t_end = RunningStats(), 0, 0, 0.0
    first = last = sim.snapshot()
    for i in range(n):
        if not sim.step(every).ok:
            break
        snap = sim.snapshot()
        stats.add(float(snap.state[w_index]))
        if stride and i % stride == 0 and kept < rows:  # BHA and drive only (the string goes to the sinks)
            t[kept], states[kept], outs[kept] = snap.t_s, snap.state[:R.N_STATE], snap.outputs
            kept += 1
        if sink is not None:
            sink(snap, sim.vibration())
        done, t_end, last = i + 1, snap.t_s, snap
        if progress is not None and (i % 100 == 99 or i == n - 1):
            progress(100 if i % 100 == 99 else (i % 100) + 1)
    return OfflineResult(cfg, t[:kept], states[:kept], outs[:kept], sim.vibration(), sim.fault, n_samples=done,
                         t_end_s=t_end, stride=max(stride, 1), bit_speed=stats,
                         drilling=drilling_summary(first, last, t_end - first.t_s))
