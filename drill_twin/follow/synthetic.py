"""Synthetic rig data made by the twin itself, for the follower's validation (tests, benchmark, docs).

:func:`twin_truth` runs the twin (the 100-element default string, any hidden friction and mud) and keeps what a
rig would measure at surface and what only the twin knows (the bit speed, its verdict); :func:`rig_samples` turns
that into a rig's stream: sampled at ``rate_hz``, with sensor noise, a dropout, latency, jitter and reordering.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import rotor as R
from ..core.params import Config
from ..core.simulator import Simulator

RPM = np.pi / 30.0


@dataclass(frozen=True)
class Truth:
    """A twin run sampled at ``1 / (t_s[1] - t_s[0])``: arrays (n,) in SI, and the twin's own vibration verdict
    over its last window."""

    t_s: np.ndarray
    rotary_speed_rad_s: np.ndarray
    surface_torque_n_m: np.ndarray
    bit_speed_rad_s: np.ndarray
    vibration: dict
    cfg: Config
    wob_n: np.ndarray | None = None  # the WOB acting at the bit [N] (the off_bottom start's ramp included)

    @property
    def stick_slip(self) -> bool:
        return self.vibration["regime"] in ("stick_slip", "stick_slip_bouncing")


def twin_truth(cfg: Config, duration_s: float, rate_hz: float = 100.0) -> Truth:
    """Run ``cfg`` for ``duration_s`` [s] (from its ``sim.initial_state``), sampled at ``rate_hz``."""
    sim = Simulator(cfg)
    every = max(1, int(round(1.0 / (rate_hz * cfg.sim.dt_s))))
    n = int(round(duration_s / (every * cfg.sim.dt_s)))
    t, states, outs = sim.record(n, every)
    if t.shape[0] < n:
        raise ArithmeticError(f"the twin faulted at t = {t[-1] if t.size else 0.0:.3f} s: {sim.fault}")
    return Truth(t, states[:, R.S_WTD].copy(), outs[:, R.O_TSURF].copy(), states[:, R.S_W].copy(),
                 sim.vibration(), cfg, outs[:, R.O_WOB].copy())


def rig_samples(truth: Truth, rate_hz: float, *, torque_noise: float = 0.01, speed_noise_rpm: float = 0.5,
                dropout: tuple[float, float] | None = None, latency_s: float = 0.2, jitter_s: float = 0.0,
                seed: int = 0, wob_noise: float | None = None) -> list[tuple[float, str, float, float]]:
    """The rig's stream of ``truth``: ``(arrival_s, channel, stamp_s, value)`` in arrival order.

    Samples every ``1/rate_hz`` s (nearest truth sample); noise: ``torque_noise`` x |torque| (Gaussian std) and
    ``speed_noise_rpm``; with ``wob_noise`` (a fraction of the reading) also a ``wob`` channel, the truth's WOB;
    ``dropout = (start_s, length_s)`` removes both channels; arrival = stamp + ``latency_s`` +
    |N(0, jitter_s)| (a jitter larger than the period reorders samples)."""
    rng = np.random.default_rng(seed)
    dt = truth.t_s[1] - truth.t_s[0]
    stamps = np.arange(truth.t_s[0], truth.t_s[-1] + 1e-9, 1.0 / rate_hz)
    idx = np.clip(np.rint((stamps - truth.t_s[0]) / dt).astype(int), 0, truth.t_s.size - 1)
    stamps = truth.t_s[idx]
    keep = np.ones(stamps.size, bool)
    if dropout is not None:
        keep &= ~((stamps >= dropout[0]) & (stamps < dropout[0] + dropout[1]))
    speed = truth.rotary_speed_rad_s[idx] + speed_noise_rpm * RPM * rng.standard_normal(stamps.size)
    torque = truth.surface_torque_n_m[idx] * (1.0 + torque_noise * rng.standard_normal(stamps.size))
    channels = [("rotary_speed", np.maximum(speed, 0.0)), ("surface_torque", torque)]
    if wob_noise is not None:  # (drawn after the others: the speed and torque noise stay those of the same seed)
        wob = truth.wob_n[idx] * (1.0 + wob_noise * rng.standard_normal(stamps.size))
        channels.append(("wob", np.maximum(wob, 0.0)))
    out = []
    for name, values in channels:
        arrival = stamps + latency_s + np.abs(jitter_s * rng.standard_normal(stamps.size))
        out += [(float(a), name, float(t), float(v)) for a, t, v, k in zip(arrival, stamps, values, keep) if k]
    out.sort(key=lambda r: (r[0], r[1]))
    return out


#: A trip of the axial twin: the block driven by cmd/block_velocity, the rotary stopped, the bit 10 m off bottom.
TRIP = {"hoist.mode": "block_velocity", "bit.model": "rgd", "bit.wob_n": 0.0, "sim.initial_state": "off_bottom",
        "hoist.off_bottom_clearance_m": 10.0, "drive.rotary_speed_rpm": 0.0}


def trip_samples(cfg: Config, phases: list[tuple[float, float]], rate_hz: float = 10.0, *, hook_noise: float = 0.01,
                 seed: int = 0) -> tuple[list[tuple[float, str, float, float]], dict[str, np.ndarray]]:
    """The axial twin ``cfg`` (with :data:`TRIP` applied by the caller) through ``phases`` of (block velocity
    [m/s], positive = lowering; duration [s]): the rig's stream of rotary speed, surface torque, hook load (with
    ``hook_noise`` x the reading) and bit depth at ``rate_hz``, in stamp order, and the truth's arrays (t, hook
    load, bit depth, block velocity)."""
    rng = np.random.default_rng(seed)
    sim = Simulator(cfg)
    every = max(1, int(round(1.0 / (rate_hz * cfg.sim.dt_s))))
    out, rows = [], []
    for velocity, duration in phases:
        sim.set_commands(block_velocity_m_s=velocity)
        for _ in range(int(round(duration * rate_hz))):
            if not sim.step(every).ok:
                raise ArithmeticError(f"the twin faulted at t = {sim.t_s:.3f} s: {sim.fault}")
            snap = sim.snapshot()
            t, o = sim.t_s, snap.outputs
            depth = float(snap.drilling[0])
            hook = float(o[R.O_HOOK])
            rows.append((t, hook, depth, velocity))
            out += [(t, "rotary_speed", t, float(snap.state[R.S_WTD])), (t, "surface_torque", t, float(o[R.O_TSURF])),
                    (t, "hook_load", t, hook * (1.0 + hook_noise * rng.standard_normal())),
                    (t, "bit_depth", t, depth)]
    a = np.array(rows)
    return out, {"t_s": a[:, 0], "hook_load_n": a[:, 1], "bit_depth_m": a[:, 2], "block_velocity_m_s": a[:, 3]}


__all__ = ["RPM", "TRIP", "Truth", "rig_samples", "trip_samples", "twin_truth"]
