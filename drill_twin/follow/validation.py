"""The follower's validation cases (issue 20 item 4), shared by the tests and ``benchmarks/bench_follow.py``.

A case is a twin run with a friction factor and a mud that the follower is not told, turned into a rig stream
(noise 1 % torque and 0.5 rpm, a 5-s dropout, 200 ms latency) and followed; :func:`score` compares the estimates
with the truth after the off_bottom start. The follower's model is the twin's default configuration with the
case's operating point (well inclination, rpm, WOB), i.e. what a rig's engineer knows: well, string, bit, drilling
parameters, and a nominal mud.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.params import TORSIONAL_MODEL, Config
from ..core.settings import replace_dotted
from ..core.simulator import procedure_end_s
from .follower import Estimate, RigFollower
from .settings import FollowSettings
from .synthetic import RPM, Truth, rig_samples, twin_truth

#: Case.trajectory moves the hidden friction factor by this much per trajectory (a rounding-level change).
TRAJECTORY_STEP = 1e-10
HIDDEN_MUD = {"well.mud_density_kg_m3": 1380.0, "well.mud_viscosity_pa_s": 0.26}  # the model keeps 1296 / 0.2


@dataclass(frozen=True)
class Case:
    """One operating point and its hidden truth."""

    rpm: float
    wob_n: float = 20e3
    inclination_deg: float = 65.0
    friction: float = 0.26

    def operating(self) -> dict:
        survey = {} if self.inclination_deg == 65.0 else {"well.survey": "auto"}
        return {"drive.rotary_speed_rpm": self.rpm, "bit.wob_n": self.wob_n,
                "well.inclination_deg": self.inclination_deg, **survey}

    def truth_config(self, base: Config | None = None) -> Config:
        return _on(base, {**self.operating(), "pipe.friction_cased": self.friction,
                          "pipe.friction_open_hole": self.friction, **HIDDEN_MUD})

    def model_config(self, base: Config | None = None) -> Config:
        return _on(base, self.operating())

    def trajectory(self, k: int) -> Case:
        """The case with its hidden friction moved by k x TRAJECTORY_STEP: a stick-slip cycle is chaotic, and a
        change at the rounding level (as any change of the kernel's arithmetic) draws another trajectory of the
        same limit cycle (FOLLOW.md 1: the follower's figures are measured over several)."""
        return replace(self, friction=self.friction + TRAJECTORY_STEP * k)


def _on(base: Config | None, dotted: dict) -> Config:
    """``dotted`` applied to ``base``, or to the torsional twin with the WOB imposed (params.TORSIONAL_MODEL): the
    validation's rigs are (FOLLOW.md 6: the cases of issue 20 were set and measured on it; the follower's members
    are torsional whatever the twin's default, ensemble.model_config)."""
    if base is None:
        return replace_dotted(Config(), {**TORSIONAL_MODEL, **dotted})
    return replace_dotted(base, dotted)


@dataclass(frozen=True)
class Score:
    """A followed case against its truth (after the start; ``friction_*`` at the end)."""

    friction_true: float
    friction_est: float
    friction_std: float
    bit_rms_error_rad_s: float
    rotary_speed_rad_s: float
    band_coverage: float  # fraction of slots with the true bit speed inside the ±2σ band
    truth_stick_slip: bool
    est_stick_slip: bool

    @property
    def bit_rms_fraction(self) -> float:
        return self.bit_rms_error_rad_s / self.rotary_speed_rad_s

    @property
    def friction_covered(self) -> bool:
        return abs(self.friction_est - self.friction_true) <= 2.0 * self.friction_std


def follow_case(case: Case, drilling_s: float, rate_hz: float, settings: FollowSettings | None = None,
                seed: int = 0, truth: Truth | None = None) -> tuple[Truth, list[Estimate], RigFollower]:
    """Make the case's truth (``drilling_s`` after the start), sample it at ``rate_hz`` and follow it."""
    cfg = case.truth_config()
    start = procedure_end_s(cfg.sim)
    if truth is None:
        truth = twin_truth(cfg, start + drilling_s)
    samples = rig_samples(truth, rate_hz, dropout=(start + 0.5 * drilling_s, 5.0), latency_s=0.2, seed=seed)
    follower = RigFollower(case.model_config(), settings)
    return truth, follower.run(samples), follower


def score(truth: Truth, estimates: list[Estimate], after_s: float) -> Score:
    """Compare the estimates after ``after_s`` [s] with the truth."""
    t = np.array([e.t_s for e in estimates])
    keep = t >= after_s
    w = np.array([e.bit_speed_rad_s for e in estimates])[keep]
    sd = np.array([e.bit_speed_std_rad_s for e in estimates])[keep]
    w_true = np.interp(t[keep], truth.t_s, truth.bit_speed_rad_s)
    last = estimates[-1]
    speed = float(truth.cfg.drive.rotary_speed_rpm * RPM)
    # the open hole's factor (the last interval): the cased hole above the shoe of the validation's wells is
    # vertical, without wall force, and its factor is not observed (ensemble.friction_intervals)
    return Score(truth.cfg.pipe.friction_open_hole, float(last.friction[-1]), float(last.friction_std[-1]),
                 float(np.sqrt(np.mean((w - w_true) ** 2))), speed, float(np.mean(np.abs(w - w_true) <= 2 * sd)),
                 truth.stick_slip, last.stick_slip)


def hidden_mix(n: int, seed: int) -> list[Case]:
    """``n`` cases of random inclination (30-70 deg), rpm (40-160) and WOB (10-40 kN), friction 0.2-0.35."""
    rng = np.random.default_rng(seed)
    return [Case(rpm=float(rng.uniform(40, 160)), wob_n=float(rng.uniform(10e3, 40e3)),
                 inclination_deg=float(rng.uniform(30, 70)), friction=float(rng.uniform(0.2, 0.35)))
            for _ in range(n)]


__all__ = ["Case", "HIDDEN_MUD", "TRAJECTORY_STEP", "Score", "follow_case", "hidden_mix", "score"]
