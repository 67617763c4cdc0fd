"""The rig follower: rig samples in, estimates out, the same object live (``rig_follower``) and offline
(``drill-twin calibrate``).

    f = RigFollower(cfg, FollowSettings())
    f.add("rotary_speed", 12.0, 6.28)            # channel, stamp [s], value [SI]
    f.add("surface_torque", 12.0, 24_500.0)
    for est in f.process():                      # estimates on the output grid, up to the released data
        print(est.t_s, est.bit_speed_rad_s, est.friction)

The ensemble (:class:`.ensemble.Ensemble`) is created at the first released rotary-speed sample and stepped in
slots of ``1 / follow.output_rate_hz`` at the held measured speed; each released surface-torque sample is
assimilated at its own stamp. Estimates are stamped with the data time they describe (they lag the wall clock by
the data latency plus ``follow.reorder_window_s``). No ROS here.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..core import vibration as V
from ..core.params import Config
from .ensemble import Ensemble, Innovation
from .settings import FollowSettings, validate_follow
from .signals import RATE_RANGE_HZ, RigInputs
from .tripping import TrippingObserver
from .waves import WaveObserver

INNOVATION_WINDOW = 100  # updates summarised on /diagnostics


@dataclass(frozen=True)
class Estimate:
    """The follower's estimate at data time ``t_s`` [s] (SI).

    ``friction`` / ``friction_std`` (K,): factor and standard deviation per interval (``intervals`` names them; the
    std includes ``follow.friction_systematic_std``). Bit speed: ensemble mean and std [rad/s]. Vibration: the
    classifier of the twin (vibration.py) applied to the estimated bit speed; ``stick_slip_probability`` is the
    fraction of members whose own classifier says stick-slip."""

    t_s: float
    rotary_speed_rad_s: float
    bit_speed_rad_s: float
    bit_speed_std_rad_s: float
    friction: np.ndarray
    friction_std: np.ndarray
    surface_torque_pred_n_m: float
    surface_torque_meas_n_m: float
    vibration: dict = field(default_factory=dict)
    stick_slip_probability: float = math.nan

    @property
    def stick_slip(self) -> bool:
        return self.vibration.get("regime") in ("stick_slip", "stick_slip_bouncing")


class RigFollower:
    """Follow a rig from its surface samples. ``cfg``: the model (well, string, mud, bit, vibration thresholds)."""

    def __init__(self, cfg: Config, settings: FollowSettings | None = None) -> None:
        self.settings = validate_follow(settings or FollowSettings())
        self.cfg = cfg
        self.inputs = RigInputs(self.settings.reorder_window_s, self.settings.gap_s)
        self.waves = WaveObserver(cfg, self.settings) if self.settings.bit_speed_method == "waves" else None
        self.wave_estimates = 0  # estimates from the waves (the rest predicted through dropouts, or the ensemble's)
        self.bit_speed_source = ""  # of the latest estimate: "waves", "predicted" (a dropout) or "ensemble"
        self.warnings: deque[str] = deque(maxlen=20)
        if self.waves is not None and self.waves.tau_s > self.settings.smoother_lag_s:
            self.warnings.append(f"the torsional wave takes {self.waves.tau_s:.2f} s to the bit, more than "
                                 f"follow.smoother_lag_s = {self.settings.smoother_lag_s:g} s: the bit speed is the "
                                 "ensemble's (raise the lag to use the surface waves)")
            self.waves = None
        self.ensemble: Ensemble | None = None
        self.slot_s = 1.0 / self.settings.output_rate_hz
        self.monitor = V.VibrationMonitor(cfg.vibration, self.slot_s)
        self._speed = math.nan
        self._torque = math.nan
        self._wob: float | None = None  # the latest measured WOB [N] (rig/wob), None before any
        self._depth: tuple[float, float] | None = None  # the latest (t, bit depth [m]), None before any
        self._mu_window: deque[tuple[float, np.ndarray, np.ndarray]] = deque()  # (t, posterior means, stds)
        self._next_out = math.nan
        self._t0 = math.nan  # stamp of the first rotary-speed sample: the start of the estimates
        self._speeds: deque[float] = deque(maxlen=int(round(self.settings.smoother_lag_s / self.slot_s)) + 1)
        self.innovations: deque[Innovation] = deque(maxlen=INNOVATION_WINDOW)
        self.hook_innovations: deque[Innovation] = deque(maxlen=INNOVATION_WINDOW)  # tripping hook loads [N]
        self.tripping: TrippingObserver | None = None  # made with the ensemble (its factors' range)
        self.updates = 0
        self.resampled = 0  # members replaced by resampling
        self._next_resample = math.inf
        self.torque_before_speed = 0  # torque samples released before any speed: nothing to drive the model
        self.still_torques = 0  # torque samples not assimilated: the rotary stood still (FOLLOW.md 1)
        self.last_values: dict[str, float] = {}
        self.latest: Estimate | None = None

    # -- input -------------------------------------------------------------------------------------------------------
    def add(self, name: str, stamp_s: object, value: object, arrival_s: float | None = None) -> str:
        """Take one sample (see :meth:`.signals.RigInputs.add`); returns "" or why it was dropped."""
        return self.inputs.add(name, stamp_s, value, arrival_s)

    def process(self, flush: bool = False) -> list[Estimate]:
        """Handle every released sample; return the estimates of the output slots they completed."""
        out: list[Estimate] = []
        for name, t, v in self.inputs.release(flush):
            self.last_values[name] = v
            if self.waves is not None:
                self.waves.add(name, t, v)
            if name == "rotary_speed":
                if self.ensemble is None:
                    self.ensemble = Ensemble(self.cfg, self.settings, t, v)
                    ens = self.ensemble
                    self.tripping = TrippingObserver(self.cfg, self.settings, self.settings.friction_min,
                                                     ens.friction_max, split=len(ens.intervals) > 1)
                    if self._depth is not None:
                        self.tripping.add_depth(*self._depth)
                    if self._wob is not None:
                        self.ensemble.set_wob(self._wob)
                    self._t0 = t
                    self._next_out = t + self.slot_s
                    self._next_resample = t + self.settings.resample_s
                else:
                    self._advance(t, out)
                self._speed = v
            elif name == "surface_torque":
                if self.ensemble is None:
                    self.torque_before_speed += 1
                    continue
                self._advance(t, out)
                self._torque = v
                if not abs(self._speed) > self.settings.trip_max_rotary_speed_rad_s:
                    self.still_torques += 1  # the rotary stands still: its torque holds the twist, no friction
                    continue
                self.innovations.append(self.ensemble.update(v))
                self.updates += 1
                rs = self.settings.resample_s
                if rs > 0.0 and t >= self._next_resample:
                    self.resampled += self.ensemble.resample()
                    self._next_resample = t + rs
            elif name == "wob":  # the members' bit takes the measured WOB (FOLLOW.md 1)
                self._wob = v
                if self.ensemble is not None:
                    self._advance(t, out)
                    self.ensemble.set_wob(v)
            elif name == "bit_depth":
                self._check_depth(v)
                self._depth = (t, v)
                if self.tripping is not None:
                    self.tripping.add_depth(t, v)
            elif name == "hook_load" and self.ensemble is not None:  # while tripping: the broomstick's observation
                pair = self.tripping.add_hook(t, v, self._speed)
                if pair is not None:
                    self._drag_update(t, pair, out)
        if flush and self.tripping is not None:
            pair = self.tripping.flush()
            if pair is not None:
                self._drag_update(self.ensemble.t_s, pair, out)
        return out

    def _drag_update(self, t_s: float, pair: tuple[float, float], out: list[Estimate]) -> None:
        """One pick-up / slack-off pair (tripping.TrippingObserver) assimilated into the open-hole factor."""
        self._advance(t_s, out)
        ens, measured = self.ensemble, pair[0]
        h = self.tripping.drag_difference(ens.mu[:, -1])
        self.hook_innovations.append(ens.update_friction(h, measured, self.tripping.obs_std(measured, pair[1])))

    def _advance(self, t_s: float, out: list[Estimate]) -> None:
        ens = self.ensemble
        while self._next_out <= t_s + 1e-9:
            ens.predict(self._next_out, self._speed)
            ens.push_bit_speed()
            self._speeds.append(self._speed)
            est = self._estimate()
            if est.t_s >= self._t0 - 1e-9:  # the smoother's lag reaches back before the data: nothing to say yet
                out.append(est)
            self._next_out += self.slot_s
        ens.predict(t_s, self._speed)

    def _check_depth(self, depth_m: float) -> None:
        model = self.cfg.pipe.length_m
        if abs(depth_m - model) > self.settings.bit_depth_tolerance_m:
            self.warnings.append(f"rig/bit_depth = {depth_m:.1f} m differs from the model's pipe.length_m = "
                                 f"{model:g} m by more than follow.bit_depth_tolerance_m = "
                                 f"{self.settings.bit_depth_tolerance_m:g} m")

    def _estimate(self) -> Estimate:
        ens = self.ensemble
        w, w_std = ens.bit_speed()
        w_std = math.hypot(w_std, self.settings.speed_noise_rpm * math.pi / 30.0)
        mu, band = self._friction(ens.t_s, *ens.friction())
        t_pred, _ = ens.surface_torque()
        regimes = ens.member_regimes()
        p_ss = float(np.isin(regimes, (1, 3)).mean())
        lag = ens.history.shape[1] - 1
        t = ens.t_s - lag * self.slot_s
        measured, self.bit_speed_source = True, "ensemble"  # (measured: else a prediction through a dropout)
        if self.waves is not None:
            wave = self.waves.bit_speed(t)
            if wave is not None:  # the band: the sensors' noise through the waves and the members' spread (the
                w, w_std = wave[0], math.hypot(wave[1], w_std)  # model's error, which the waves do not see)
                self.wave_estimates += 1
                self.bit_speed_source = "waves"
            else:
                measured = False
                guess = self.waves.predict(t)
                if guess is not None:  # the cycle the waves saw before the dropout, repeated
                    w, w_std = guess
                    self.bit_speed_source = "predicted"
        speed = self._speeds[0] if len(self._speeds) > lag else self._speed
        if measured:  # the verdict is the measured bit speed's: a dropout's predictions do not enter it
            self.monitor.update(t, w, speed, 0.0, 0.0, 0.0, 0.0, w, False)
        est = Estimate(t, speed, w, w_std, mu, band, t_pred, self._torque, self.monitor.metrics(), p_ss)
        self.latest = est
        return est

    def _friction(self, t_s: float, mu: np.ndarray, mu_std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The published friction factors and their standard deviations (K,): the ensemble's posterior means over
        the last ``follow.friction_window_s`` of data time, the band the posterior std, the means' spread over
        the window and ``follow.friction_systematic_std`` in quadrature (FOLLOW.md 1: in stick-slip the update
        on the instantaneous torque swings with the cycle, +-0.03, a parameter of the hole does not)."""
        win = self._mu_window
        win.append((t_s, mu.copy(), mu_std.copy()))
        while len(win) > 1 and win[0][0] <= t_s - self.settings.friction_window_s:
            win.popleft()
        values = np.array([w[1] for w in win])
        stds = np.array([w[2] for w in win])
        spread = values.std(axis=0) if len(win) > 1 else np.zeros_like(mu)
        band = np.sqrt(np.mean(stds**2, axis=0) + spread**2 + self.settings.friction_systematic_std**2)
        return values.mean(axis=0), band

    def run(self, samples) -> list[Estimate]:
        """Feed ``[(arrival_s, channel, stamp_s, value), ...]`` in order (a log, or synthetic data) and flush at
        the end; return every estimate."""
        out: list[Estimate] = []
        for arrival, name, stamp, value in samples:
            self.add(name, stamp, value, arrival)
            out += self.process()
        return out + self.process(flush=True)

    # -- reporting ---------------------------------------------------------------------------------------------------
    def innovation_stats(self) -> dict[str, float]:
        """Over the last INNOVATION_WINDOW updates: count, mean and RMS innovation [N m], mean normalized
        innovation and its mean square (NIS; ≈ 1 for a consistent filter)."""
        if not self.innovations:
            return {"updates": self.updates, "window": 0}
        d = np.array([i.measured_n_m - i.predicted_n_m for i in self.innovations])
        z = np.array([i.normalized for i in self.innovations])
        return {"updates": self.updates, "window": len(d), "mean_n_m": float(d.mean()),
                "rms_n_m": float(np.sqrt((d * d).mean())), "mean_normalized": float(z.mean()),
                "nis": float((z * z).mean())}

    def input_problems(self, now_s: float | None = None) -> list[str]:
        """One line per problem of the inputs: stale channels (with ``now_s``, wall clock), rates outside
        0.5-100 Hz, rejections, late or duplicate samples, gaps, bit-depth mismatches."""
        lines = []
        if now_s is not None:
            for name in self.inputs.stale(now_s, self.settings.stale_s):
                lines.append(f"rig/{name} stale: nothing for more than follow.stale_s = {self.settings.stale_s:g} s")
        for name, r in self.inputs.report().items():
            rate = r["rate_hz"]
            if r["released"] > 2 and not (RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]):
                lines.append(f"rig/{name} at {rate:.3g} Hz, outside {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} Hz")
            for key in ("rejected", "late", "duplicates", "gaps"):
                if r[key]:
                    lines.append(f"rig/{name}: {r[key]} {key}" + (f" (largest {r['max_gap_s']:.2f} s)"
                                                                  if key == "gaps" else ""))
        if self.torque_before_speed:
            lines.append(f"{self.torque_before_speed} surface-torque samples before any rotary speed: unused")
        return lines + list(self.warnings)[-1:]


__all__ = ["Estimate", "INNOVATION_WINDOW", "RigFollower"]
