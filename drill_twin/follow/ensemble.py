"""Ensemble Kalman filter whose members are the twin's own strings, stepped together by the batch kernel.

Each member is one row of :func:`drill_twin.core.integrate.advance_batch` (the kernel the simulator and the sweeps
use, unchanged): a distributed string driven by the *measured* rotary speed, with its own friction factor per
interval (:class:`FrictionInterval`). At each surface-torque sample the members' predicted surface torques meet the
measurement in a serial ensemble adjustment update (Anderson 2001, the EAKF of DART): the torsional state (element
angles and speeds, BHA angle and speed) and the friction factors move by their ensemble regression on the predicted
torque. Lateral states are left alone (their whirl is not observable from torque). Method, assumptions and limits:
docs/FOLLOW.md.

Why an EnKF over the batch kernel: the members carry the full stick-slip physics (friction where the torque-drag
puts it, the static/dynamic drop, the torsional waves), so no linearisation of the stick is needed, and the
friction factor is estimated against the very model that explains the torque, including its stick-slip mean.
"""
from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from ..core import distributed as D
from ..core import rotor as R
from ..core import vibration as V
from ..core.coupling import element_friction
from ..core.errors import ParameterError
from ..core.integrate import advance_batch
from ..core.params import TORSIONAL_MODEL, Config
from ..core.settings import replace_dotted
from ..core.simulator import Simulator
from ..core.steady import steady_state
from .settings import FollowSettings

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FrictionInterval:
    """A measured-depth interval [m] of the hole with one friction factor of its own."""

    name: str
    md_top_m: float
    md_bottom_m: float


def friction_intervals(cfg: Config) -> tuple[FrictionInterval, ...]:
    """The intervals whose friction factors are estimated, those the twin's torque-drag splits at
    ``well.casing_shoe_md_m``: ``cased`` above the shoe and ``open_hole`` below it (one of them if the shoe is at or
    beyond an end of the pipe)."""
    shoe, length = cfg.well.casing_shoe_md_m, cfg.pipe.length_m
    if shoe <= 0.0:
        return (FrictionInterval("open_hole", 0.0, length),)
    if shoe >= length:
        return (FrictionInterval("cased", 0.0, length),)
    return FrictionInterval("cased", 0.0, shoe), FrictionInterval("open_hole", shoe, length)


def prior_friction(cfg: Config, intervals: tuple[FrictionInterval, ...]) -> np.ndarray:
    """Prior mean of each interval's friction factor (K,): the model's configured value (``pipe.friction_cased``,
    ``pipe.friction_open_hole``)."""
    return np.array([cfg.pipe.friction_cased if iv.name == "cased" else cfg.pipe.friction_open_hole
                     for iv in intervals])


#: An interval whose friction torque per unit factor is below this fraction of the whole string's is not observed by
#: the surface torque (a vertical cased hole: no wall force while rotating): its factor stays at its prior.
OBSERVED_FRACTION = 0.01


def unit_profiles(cfg: Config, intervals: tuple[FrictionInterval, ...], wob_n: float | None = None) -> np.ndarray:
    """Friction torque [N m] of each pipe element per unit friction factor of each interval, (K, N), at ``wob_n``
    [N] (default the model's ``bit.wob_n``; the bit's reaction sets the string's tension from below).

    The soft-string wall forces do not depend on the friction factor, so an element's torque is exactly
    mu_k x this profile (the stiff string's only to first order, docs/FOLLOW.md)."""
    unit_cfg = dataclasses.replace(cfg, pipe=dataclasses.replace(cfg.pipe, friction_cased=1.0, friction_open_hole=1.0))
    base = np.array(element_friction(unit_cfg, cfg.bit.wob_n if wob_n is None else wob_n))
    n = base.shape[0]
    depth = (np.arange(n) + 0.5) * cfg.pipe.length_m / n
    out = np.zeros((len(intervals), n))
    for k, iv in enumerate(intervals):
        last = k == len(intervals) - 1
        inside = (depth >= iv.md_top_m) & ((depth <= iv.md_bottom_m) if last else (depth < iv.md_bottom_m))
        out[k, inside] = base[inside]
    return out


#: A measured WOB this far [N] from the one the members' friction profiles were made at rebuilds them (the
#: torque-drag's friction moves by about 0.1 % of itself per kN on the shipped well, FOLLOW.md 1).
WOB_PROFILE_TOL_N = 1000.0

SHRINK = 2.0  # multiple of the sampling variance of a correlation (1/members) below which a regression is dropped


def twist_per_friction(unit: np.ndarray, stiffness_n_m_rad: np.ndarray) -> np.ndarray:
    """Change of the element angles and the BHA angle [rad] per unit change of each friction factor, (K, N + 1),
    in steady rotation with the top drive's angle held: spring m carries the friction of the elements below it
    (sum of ``unit[k, m:]``), and the angles are the top drive's minus the accumulated spring twists
    (distributed.py: spring 0 top drive - element 0, ..., spring N element N-1 - BHA, which carries none of it)."""
    below = np.cumsum(unit[:, ::-1], axis=1)[:, ::-1]  # (K, N): friction under spring m = 0..N-1
    below = np.concatenate([below, np.zeros((unit.shape[0], 1))], axis=1)  # spring N: the bit torque only
    return -np.cumsum(below / stiffness_n_m_rad, axis=1)


def shrinkage(r2: np.ndarray, members: int) -> np.ndarray:
    """Factor in [0, 1] on each regression coefficient from its squared sample correlation ``r2`` with the
    predicted torque: 0 where r² <= 2/members (what pure sampling noise gives, var(r) ~ 1/members), rising to 1 at
    r² = 1. Without it the noise in the regressions of the pipe speeds kicks a steadily turning ensemble into
    torsional oscillation (docs/FOLLOW.md 1)."""
    c = SHRINK / members
    return np.clip((r2 - c) / (np.maximum(r2, 1e-300) * (1.0 - c)), 0.0, 1.0)


def _stable(cfg: Config, mu: float) -> bool:
    try:
        Simulator(replace_dotted(cfg, {"pipe.friction_cased": mu, "pipe.friction_open_hole": mu}))
        return True
    except ParameterError:
        return False


def stable_friction_max(cfg: Config, lo: float, hi: float) -> float:
    """The largest friction factor in [lo, hi] at which the members' RK4 step is stable (to 0.005; the pipe
    friction ramp's stiffness grows with the factor, MODEL.md 3.10); ParameterError if not even ``lo`` is."""
    if _stable(cfg, hi):
        return hi
    if not _stable(cfg, lo):
        raise ParameterError("follow.friction_min", lo, "a friction the members can step stably at sim.dt_s = "
                             f"{cfg.sim.dt_s:g} s with follow.model_elements = {cfg.string.elements}")
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(cfg, mid) else (lo, mid)
    log.info("friction factors capped at %.3f (RK4 stability of the members)", lo)
    return lo


def model_config(cfg: Config, s: FollowSettings) -> Config:
    """The members' configuration: ``cfg`` with the follower's element count, a kinematic (speed) drive, on the chain
    (string.scheme = chain: the members' friction-change twist and resampling act on the chain's 9 + 2N state,
    FOLLOW.md), torsional (params.TORSIONAL_MODEL: the WOB imposed at the bit, the measured one, FOLLOW.md 1)."""
    if cfg.string.model != "distributed":
        raise ParameterError("string.model", cfg.string.model, "'distributed' for the rig follower")
    if cfg.pipe.torque_loss_n_m >= 0.0 or cfg.well.survey == "":
        raise ParameterError("pipe.torque_loss_n_m / well.survey", (cfg.pipe.torque_loss_n_m, cfg.well.survey),
                             "-1 and a survey: the follower estimates the friction of the well's torque-drag")
    return replace_dotted(cfg, {"string.elements": s.model_elements, "string.scheme": "chain", "drive.mode": "speed",
                                "drive.max_rotary_speed_rpm": 1000.0, **TORSIONAL_MODEL})


@dataclass(frozen=True)
class Innovation:
    """One update: measured and predicted surface torque [N m], predicted spread and observation error [N m] (of a
    tripping hook load, update_friction: the same in N)."""

    t_s: float
    measured_n_m: float
    predicted_n_m: float
    spread_n_m: float
    obs_std_n_m: float

    @property
    def normalized(self) -> float:
        """Innovation over its expected standard deviation (≈ N(0, 1) for a consistent filter)."""
        return (self.measured_n_m - self.predicted_n_m) / math.hypot(self.spread_n_m, self.obs_std_n_m)


class Ensemble:
    """``members`` strings of ``model_config(cfg)``, started at ``t0_s`` turning steadily at ``speed_rad_s``
    (at rest if it is below 0.1 rad/s). Friction factors (members, K) drawn from the prior."""

    def __init__(self, cfg: Config, s: FollowSettings, t0_s: float, speed_rad_s: float) -> None:
        self.settings = s
        self.cfg = model_config(cfg, s)
        self.intervals = friction_intervals(self.cfg)
        self.friction_max = stable_friction_max(self.cfg, s.friction_min, s.friction_max)
        self.unit = unit_profiles(self.cfg, self.intervals)
        total = float(self.unit.sum())
        #: whether the surface torque sees each factor (OBSERVED_FRACTION of the friction torque per unit factor)
        self.observed = self.unit.sum(axis=1) > OBSERVED_FRACTION * max(total, 1e-300)
        self.profile_wob_n = self.cfg.bit.wob_n  # the WOB [N] the unit profiles are made at
        self.n_el = self.unit.shape[1]
        self._rng = np.random.default_rng(s.seed)
        prior = prior_friction(self.cfg, self.intervals)
        self.mu = np.clip(prior + s.friction_prior_std * self._rng.standard_normal((s.members, prior.size)),
                          s.friction_min, self.friction_max)
        self.mu[:, ~self.observed] = prior[~self.observed]  # not seen by the torque: held at the prior (friction())
        sim = Simulator(replace_dotted(self.cfg, {"sim.initial_state": "rest"}))
        speed = max(0.0, float(speed_rad_s))
        s0, u0, p0, c0 = sim.kernel_arrays()
        self.S = np.tile(s0, (s.members, 1))
        self.C = np.tile(c0, (s.members, 1))  # the drive control's row (speed drive, no controller: inert)
        self.U = np.tile(u0, (s.members, 1))
        self.P = np.tile(p0, (s.members, 1))
        self.U[:, R.U_SPEED] = speed
        self._apply_friction()
        if speed >= 0.1:
            for i in range(s.members):
                self.S[i] = steady_state(self.P[i], self.U[i], self.S[i])
        self.dt = self.cfg.sim.dt_s
        self.O = np.zeros((s.members, R.N_OUT))
        self._vs, self._vb = V.new_vibration_state(self.cfg.vibration, s.members)
        self._pv = V.pack_vibration(self.cfg.vibration)
        self._status = np.zeros(s.members, dtype=np.int64)
        self.t_s = float(t0_s)
        self._steps = 0
        self.misfit = np.zeros(s.members)  # summed squared normalized innovation of each member since resample()
        n = self.n_el
        self._speeds = np.r_[R.N_STATE + n:R.N_STATE + 2 * n, R.S_W]  # pipe speeds top first, then the bit
        self._springs = self.P[0, D.offsets(n)[1]:D.offsets(n)[1] + n + 1].copy()  # stiffness, top drive to BHA
        self._twist = twist_per_friction(self.unit, self._springs)
        lag = int(round(s.smoother_lag_s * s.output_rate_hz))
        self.history = np.tile(self.S[:, R.S_W:R.S_W + 1], (1, lag + 1))  # bit speed, `lag` slots ago .. now
        self._refresh_outputs()

    # -- prediction ------------------------------------------------------------------------------------------------
    def _apply_friction(self) -> None:
        n = self.unit.shape[1]
        ot = D.offsets(n)[3]
        friction = self.mu @ self.unit
        self.P[:, ot:ot + n] = friction
        self.P[:, R.P_TZ] = friction.sum(axis=1)

    def _refresh_outputs(self) -> None:
        advance_batch(self.S, self.U, self.P, self.C, self.dt, 0, self.O, self._steps, self._vs, self._vb, self._pv,
                      self._status)

    def _shift_twist(self, dmu: np.ndarray) -> None:
        """Move the pipe and BHA angles by the quasi-static twist of friction changes ``dmu`` (members, K), so that
        a member turning steadily stays in equilibrium instead of being kicked into a torsional oscillation."""
        n = self.n_el
        d = dmu @ self._twist  # (members, N + 1): elements, then the BHA
        self.S[:, R.N_STATE:R.N_STATE + n] += d[:, :n]
        self.S[:, R.S_PHI] += d[:, n]

    def _surface_torque(self) -> None:
        """The outputs' surface torque after the state changed: the top spring's torque (distributed.rhs)."""
        n = self.unit.shape[1]
        k0 = self.P[:, D.offsets(n)[1]]
        self.O[:, R.O_TSURF] = k0 * (self.S[:, R.S_TD] - self.S[:, R.N_STATE])

    def predict(self, t_s: float, speed_rad_s: float) -> int:
        """Step every member to ``t_s`` [s] at the measured speed (held); the friction factors random-walk.
        Returns the steps taken (0 if ``t_s`` is not later than the ensemble's time by a step)."""
        k = int(math.floor((t_s - self.t_s) / self.dt + 1e-9))
        if k <= 0:
            return 0
        self.U[:, R.U_SPEED] = max(0.0, float(speed_rad_s))
        advance_batch(self.S, self.U, self.P, self.C, self.dt, k, self.O, self._steps, self._vs, self._vb, self._pv,
                      self._status)
        bad = self._status != 0
        if bad.any():  # a member went non-finite: replace it by a copy of a healthy one (its state is held)
            good = np.flatnonzero(~bad)
            if good.size == 0:
                raise ArithmeticError("every ensemble member went non-finite")
            for i in np.flatnonzero(bad):
                j = int(self._rng.choice(good))
                self.S[i], self.C[i], self.mu[i] = self.S[j], self.C[j], self.mu[j]
            self._status[:] = 0
        self._steps += k
        self.t_s += k * self.dt
        walk = self.settings.friction_walk_per_sqrt_s * math.sqrt(k * self.dt)
        if walk > 0.0:
            step = walk * self._rng.standard_normal(self.mu.shape) * self.observed
            new = np.clip(self.mu + step, self.settings.friction_min, self.friction_max)
            self._shift_twist(new - self.mu)
            self.mu = new
        self._apply_friction()
        self._surface_torque()
        return k

    def set_wob(self, wob_n: float) -> None:
        """The measured WOB [N] (``rig/wob``) imposed at every member's bit from now on. The members' angles move by
        the quasi-static twist of the change, so that a member turning steadily stays in equilibrium (as for a
        friction change, :meth:`_shift_twist`): the change of its torque on bit carried by every spring, and beyond
        WOB_PROFILE_TOL_N from the profiles' WOB the friction profiles rebuilt at the measured WOB (the bit's load
        sets the string's tension from below) with the twist of their change."""
        n = self.n_el
        k = self._springs
        t_bit = self.O[:, R.O_TBIT].copy()
        self.U[:, R.U_WOB] = float(wob_n)
        self._refresh_outputs()
        d = -np.outer(self.O[:, R.O_TBIT] - t_bit, np.cumsum(1.0 / k))  # (members, N + 1)
        if abs(wob_n - self.profile_wob_n) > WOB_PROFILE_TOL_N:
            new = unit_profiles(self.cfg, self.intervals, float(wob_n))
            d += self.mu @ twist_per_friction(new - self.unit, k)
            self.unit, self.profile_wob_n = new, float(wob_n)
            self._twist = twist_per_friction(self.unit, k)
            self._apply_friction()
        self.S[:, R.N_STATE:R.N_STATE + n] += d[:, :n]
        self.S[:, R.S_PHI] += d[:, n]
        self._refresh_outputs()

    # -- update ----------------------------------------------------------------------------------------------------
    def obs_std(self, measured_n_m: float) -> float:
        """Observation error [N m] of a surface-torque reading: sensor noise and model error in quadrature."""
        s = self.settings
        return math.hypot(max(s.torque_noise_floor_n_m, s.torque_noise_fraction * abs(measured_n_m)),
                          s.model_error_fraction * abs(measured_n_m))

    @staticmethod
    def _eakf(h: np.ndarray, measured: float, r: float) -> tuple[np.ndarray | None, np.ndarray, float]:
        """The scalar EAKF's observation-space increments (members,) of predictions ``h`` toward ``measured`` with
        error ``r``, the predictions' deviations from their mean and their variance (increments None if the
        predictions do not spread)."""
        hm = float(h.mean())
        dh = h - hm
        var_h = float(dh @ dh) / (h.size - 1)
        if not var_h > 1e-12:
            return None, dh, var_h
        var_a = 1.0 / (1.0 / var_h + 1.0 / r**2)
        mean_a = var_a * (hm / var_h + measured / r**2)
        return mean_a + math.sqrt(var_a / var_h) * dh - h, dh, var_h

    def update(self, measured_n_m: float) -> Innovation:
        """Assimilate one surface-torque reading [N m] taken at the ensemble's time (EAKF, scalar observation).

        One joint update of the friction factors, the pipe and bit speeds (times ``follow.state_gain``) and the
        bit-speed history (the fixed-lag smoother): each moves by its ensemble regression on the predicted torque, shrunk toward zero where its
        correlation with the torque is no larger than sampling noise (:func:`shrinkage`). The angles move only by
        the quasi-static twist of the friction change: regressing them too (fitting the torque by twisting the
        top spring) drove a steadily turning ensemble unstable (docs/FOLLOW.md 1)."""
        s = self.settings
        h = self.O[:, R.O_TSURF].copy()
        r = self.obs_std(measured_n_m)
        self.misfit += ((h - measured_n_m) / r) ** 2
        x = np.concatenate([self.mu, self.S[:, self._speeds], self.history], axis=1)
        inc, dh, var_h = self._eakf(h, measured_n_m, r)
        innovation = Innovation(self.t_s, float(measured_n_m), float(h.mean()), math.sqrt(var_h), r)
        if inc is not None:
            dx = x - x.mean(axis=0)
            cov = (dx.T @ dh) / (h.size - 1)
            var_x = np.einsum("ij,ij->j", dx, dx) / (h.size - 1)
            gain = cov / var_h * shrinkage(cov**2 / np.maximum(var_x * var_h, 1e-300), h.size)
            gain[self.mu.shape[1]:-self.history.shape[1]] *= s.state_gain
            gain[:self.mu.shape[1]] *= self.observed  # (an unobserved factor's correlation is sampling noise)
            x = x + np.outer(inc, gain)
            k, n = self.mu.shape[1], self.n_el + 1
            new = np.clip(x[:, :k], s.friction_min, self.friction_max)
            self._shift_twist(new - self.mu)
            self.mu = new
            self.S[:, self._speeds] = x[:, k:k + n]
            self.history[:] = x[:, k + n:]
            self._apply_friction()
            self._surface_torque()
        return innovation

    def update_friction(self, h: np.ndarray, measured: float, r: float, column: int = -1) -> Innovation:
        """Assimilate one observation of the friction factor ``column`` alone: ``h`` (members,) each member's
        prediction of it, ``measured`` the reading, ``r`` its error (same unit; a tripping hook load,
        tripping.TrippingObserver). EAKF as :meth:`update`, on that factor only (the state is not touched: the
        observation says nothing about the speeds), the angles moved by the quasi-static twist of the change."""
        inc, dh, var_h = self._eakf(h, measured, r)
        innovation = Innovation(self.t_s, float(measured), float(h.mean()), math.sqrt(var_h), r)
        if inc is not None and self.observed[column]:
            x = self.mu[:, column]
            dx = x - x.mean()
            gain = float(dx @ dh) / (h.size - 1) / var_h
            new = self.mu.copy()
            new[:, column] = np.clip(x + gain * inc, self.settings.friction_min, self.friction_max)
            self._shift_twist(new - self.mu)
            self.mu = new
            self._apply_friction()
            self._surface_torque()
        return innovation

    def resample(self) -> int:
        """Replace the worst-fitting ``follow.resample_fraction`` of the members (largest summed squared normalized
        innovation since the last call) by copies of the best-fitting ones, their friction factors jittered.

        The update above is linear; the string is not: it is bistable (steady rotation and the stick-slip cycle
        coexist) and a stick-slip cycle has a phase. Members on the wrong branch or out of phase cannot be moved
        back by a regression, but they fit the torque worst, so selection removes them (the genetic step of an
        evolutionary ensemble filter). Returns the number replaced."""
        s = self.settings
        n = self.S.shape[0]
        k = int(round(s.resample_fraction * n))
        if k == 0 or not np.isfinite(self.misfit).all() or self.misfit.max() <= 0.0:
            self.misfit[:] = 0.0
            return 0
        order = np.argsort(self.misfit)
        best, worst = order[:k], order[n - k:]
        self.S[worst] = self.S[best]
        self.C[worst] = self.C[best]
        self.history[worst] = self.history[best]
        self._vs[worst] = self._vs[best]
        self._vb[worst] = self._vb[best]
        self.mu[worst] = self.mu[best]
        jitter = np.zeros_like(self.mu)
        jitter[worst] = 0.1 * s.friction_prior_std * self._rng.standard_normal(self.mu[worst].shape) * self.observed
        new = np.clip(self.mu + jitter, s.friction_min, self.friction_max)
        self._shift_twist(new - self.mu)
        self.mu = new
        self._apply_friction()
        self._surface_torque()
        self.misfit[:] = 0.0
        return k

    # -- estimates -------------------------------------------------------------------------------------------------
    def push_bit_speed(self) -> None:
        """Record the members' bit speed now in the smoother's history (once per output slot)."""
        self.history[:, :-1] = self.history[:, 1:]
        self.history[:, -1] = self.S[:, R.S_W]

    def bit_speed(self) -> tuple[float, float]:
        """Ensemble mean and standard deviation of the bit speed [rad/s] ``smoother_lag_s`` ago (now without a
        lag), updated by every torque reading since."""
        w = self.history[:, 0]
        return float(w.mean()), float(w.std(ddof=1))

    def friction(self) -> tuple[np.ndarray, np.ndarray]:
        """Ensemble mean and standard deviation (K,) of the friction factors; an interval the torque does not see
        (``observed`` false) keeps its prior mean and standard deviation."""
        return self.mu.mean(axis=0), np.where(self.observed, self.mu.std(axis=0, ddof=1),
                                              self.settings.friction_prior_std)

    def surface_torque(self) -> tuple[float, float]:
        """Ensemble mean and standard deviation of the predicted surface torque [N m]."""
        h = self.O[:, R.O_TSURF]
        return float(h.mean()), float(h.std(ddof=1))

    def member_regimes(self) -> np.ndarray:
        """Regime code of each member's own vibration estimators (vibration.REGIMES indices), (members,)."""
        out = np.zeros((self.S.shape[0], V.N_OUT))
        for i in range(self.S.shape[0]):
            V.vib_metrics(self._vs[i], self._vb[i], out[i], self._pv)
        return out[:, V.OUT_REGIME].astype(int)


__all__ = ["Ensemble", "FrictionInterval", "Innovation", "OBSERVED_FRACTION", "friction_intervals", "model_config", "prior_friction",
           "shrinkage", "unit_profiles"]
