"""The bit speed from the surface's speed and torque through the string's characteristics (docs/FOLLOW.md 1).

On a torsional line of impedance Z = J_p sqrt(G rho) the speed and torque are two waves, w = f + g and
T = Z (f - g), f travelling down and g up at c = sqrt(G/rho), each keeping its value as it travels (the
characteristics scheme of the twin, MODEL.md 7.7). At the surface the rig measures w_td and the pipe's torque T_s,
so f_0 = (w_td + T_s/Z)/2 and g_0 = (w_td - T_s/Z)/2; the wave that reaches the bit at t left the surface at
t - tau, the one that leaves the bit at t arrives at t + tau (tau = L/c, 1.57 s on 5000 m of steel), and the bit,
rigid with the string's end, turns at their sum:

    w_bit(t) = f_0(t - tau) + g_0(t + tau)

A friction node along the string that slides takes its (Coulomb) torque out of both waves alike, so in the sum the
sliding friction cancels: the formula is exact for a string sliding everywhere with constant friction and no mud.
What it misses: the friction of nodes that stick or slide slowly (its holding torque is not the sliding value), the
velocity weakening and the mud's damping along the string. Measured on the follower's validation cases without
sensor noise: 0.3 % of the rotary speed in smooth rotation, 7.2 % in stick-slip (30 rpm). It needs the surface
data tau after the time it describes, which the follower's fixed-lag smoother (follow.smoother_lag_s >= tau)
gives it. This is the idea of the industry's surface-torque bit-speed estimators (SoftSpeed II's, and the wave
reasoning of the soft-torque controllers) written for the model's own line. No ROS here.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..core.drive_control import pipe_impedance
from ..core.params import Config
from .settings import FollowSettings

#: The measured samples around an instant are bracketed by at most this many of the channel's sample periods;
#: further apart (a dropout) the observer predicts from its own past estimates (:meth:`WaveObserver.predict`).
BRACKET_PERIODS = 2.5
#: The prediction through a dropout uses the estimates of the last HISTORY_S [s]; it needs MIN_HISTORY_S of them,
#: and a period between PERIOD_RANGE_S whose autocorrelation exceeds MIN_CORRELATION to repeat the cycle.
HISTORY_S = 30.0
MIN_HISTORY_S = 10.0
PERIOD_RANGE_S = (1.0, 12.0)
MIN_CORRELATION = 0.5
#: The edge-preserving mean of each wave keeps the values within this many of the centre sample's noise standard
#: deviations from the centre value (FOLLOW.md 1: 3 measured best of 2.5-5 on the stick-slip case's trajectories).
SIGMA_GATE = 3.0


def _recent_period(t: np.ndarray) -> float:
    """A channel's recent sample period [s]: the median of its last 50 intervals (stamps ``t``, ascending)."""
    return float(np.median(np.diff(t[-min(len(t), 50):])))


class WaveObserver:
    """Bit speed [rad/s] and its sensor-noise standard deviation from the rig's surface samples."""

    def __init__(self, cfg: Config, settings: FollowSettings) -> None:
        p = cfg.pipe
        self.z = pipe_impedance(cfg)
        self.tau_s = p.length_m / math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
        self.settings = settings
        self._keep_s = 2.0 * self.tau_s + settings.smoother_lag_s + 0.5 * settings.bit_speed_window_s + 5.0  # [s] held
        self._samples = {"rotary_speed": deque(), "surface_torque": deque()}
        self._history: deque[tuple[float, float]] = deque()  # (t, the waves' estimate), the last HISTORY_S

    def add(self, name: str, t_s: float, value: float) -> None:
        """A released sample of ``rotary_speed`` [rad/s] or ``surface_torque`` [N m] (stamp order)."""
        buf = self._samples.get(name)
        if buf is None:
            return
        buf.append((t_s, value))
        while buf and buf[0][0] < t_s - self._keep_s:
            buf.popleft()

    def _at(self, name: str, times: np.ndarray) -> np.ndarray | None:
        """The channel linearly interpolated at ``times`` (ascending), NaN where a time is outside its samples or in
        a gap (its neighbours more than BRACKET_PERIODS of the channel's recent sample period apart); None with
        fewer than 3 samples."""
        buf = self._samples[name]
        if len(buf) < 3:
            return None
        t = np.fromiter((s[0] for s in buf), float, len(buf))
        v = np.fromiter((s[1] for s in buf), float, len(buf))
        period = _recent_period(t)
        i = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
        out = np.interp(times, t, v)
        bad = (times < t[0]) | (times > t[-1]) | ((t[i] - t[i - 1] > BRACKET_PERIODS * period) & (times > t[0]))
        out[bad] = np.nan
        return out

    def sample_period_s(self) -> float | None:
        """The surface torque's recent sample period [s] (the median of its last 50 intervals)."""
        buf = self._samples["surface_torque"]
        if len(buf) < 3:
            return None
        return _recent_period(np.fromiter((s[0] for s in buf), float, len(buf)))

    def waves(self, t_down: np.ndarray, t_up: np.ndarray):
        """((f_0, its noise std) at the surface at ``t_down``, (g_0, its noise std) at ``t_up``) [rad/s]: the down
        wave (w_td + T_s/Z)/2 and the up wave (w_td - T_s/Z)/2 of the interpolated samples, NaN in a gap; each
        None before any data. The noise std: half the speed sensor's and the torque sensor's (over Z) in
        quadrature."""
        z, s = self.z, self.settings
        sw = s.speed_noise_rpm * math.pi / 30.0
        out = []
        for times, sign in ((t_down, 1.0), (t_up, -1.0)):
            w, torque = self._at("rotary_speed", times), self._at("surface_torque", times)
            if w is None or torque is None:
                out.append(None)
                continue
            st = np.maximum(s.torque_noise_fraction * np.abs(torque), s.torque_noise_floor_n_m) / z
            out.append((0.5 * (w + sign * torque / z), 0.5 * np.sqrt(sw * sw + st * st)))
        return out[0], out[1]

    def half_widths(self, period: float | None = None) -> tuple[int, int]:
        """Samples on each side of the centre in the down wave's window (around t - tau) and in the up wave's
        (around t + tau): follow.bit_speed_window_s / 2 in sample periods of the surface torque (``period`` [s],
        default sample_period_s()); the up wave's also within what follow.smoother_lag_s leaves after the wave
        travel (its window needs the data that far beyond t + tau)."""
        period = self.sample_period_s() if period is None else period
        if not period or period <= 0.0:
            return 0, 0
        half = 0.5 * self.settings.bit_speed_window_s
        reach = min(half, max(0.0, self.settings.smoother_lag_s - self.tau_s))
        return int(math.floor(half / period + 1e-9)), int(math.floor(reach / period + 1e-9))

    def bit_speed(self, t_s: float) -> tuple[float, float] | None:
        """(w_bit at ``t_s`` [rad/s], its standard deviation from the sensor noises [rad/s]), or None when the
        samples at t_s - tau and t_s + tau are not there (not yet, or a dropout).

        Each wave through the edge-preserving mean (Lee's sigma filter): the mean of the wave's values in its
        window (half_widths(), at the torque's sample period; those in a gap left out) that lie within SIGMA_GATE
        of the centre sample's noise std from the centre value. On a plateau that is the window's mean (the noise
        over the count); a front, or the ringing at a breakaway, leaves the values across it out, so a front stays
        where it is (FOLLOW.md 1). The down wave's window is centred (its data reach t + tau); the up wave's is held
        within the smoother's lag. Its standard deviation: each wave's centre std over the root of its count, in
        quadrature."""
        period = self.sample_period_s()
        kd, ku = self.half_widths(period)
        step = period if period else 0.0
        down, up = self.waves(t_s - self.tau_s + step * np.arange(-kd, kd + 1),
                              t_s + self.tau_s + step * np.arange(-ku, ku + 1))
        if down is None or up is None or not (np.isfinite(down[0][kd]) and np.isfinite(up[0][ku])):
            return None
        w, var = 0.0, 0.0
        for (x, sd), c in ((down, kd), (up, ku)):
            keep = np.isfinite(x) & (np.abs(x - x[c]) <= SIGMA_GATE * sd[c])
            n = int(keep.sum())
            w += float(x[keep].mean())
            var += float(sd[c]) ** 2 / n
        h = self._history
        h.append((t_s, w))
        while h and h[0][0] < t_s - HISTORY_S:
            h.popleft()
        return w, math.sqrt(var)

    def predict(self, t_s: float) -> tuple[float, float] | None:
        """Through a dropout: (w_bit at ``t_s``, its standard deviation) from the estimates before it, or None
        with less than MIN_HISTORY_S of them. A cycle (stick-slip, a torsional oscillation) repeats: the estimate
        one period (the autocorrelation's highest peak in PERIOD_RANGE_S, if above MIN_CORRELATION) back, as
        many periods as it takes to reach the estimates; else their mean. The standard deviation is the RMS
        error of the same prediction over the history itself (its backtest)."""
        h = self._history
        if len(h) < 3 or h[-1][0] - h[0][0] < MIN_HISTORY_S or t_s <= h[-1][0]:
            return None
        t = np.fromiter((x[0] for x in h), float, len(h))
        w = np.fromiter((x[1] for x in h), float, len(h))
        dt = float(np.median(np.diff(t)))
        grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        y = np.interp(grid, t, w)
        d = y - y.mean()
        var = float(d @ d)
        period = None
        if var > 0.0:
            lags = np.arange(max(1, int(PERIOD_RANGE_S[0] / dt)), min(len(y) // 2, int(PERIOD_RANGE_S[1] / dt)) + 1)
            if lags.size:
                r = np.array([float(d[:-k] @ d[k:]) / var * len(y) / (len(y) - k) for k in lags])
                best = int(np.argmax(r))
                if r[best] > MIN_CORRELATION:
                    period = lags[best]
        if period is None:
            return float(y.mean()), float(y.std())
        k = int(math.ceil((t_s - grid[-1]) / (period * dt)))  # periods back to reach the history
        back = t_s - k * period * dt
        err = y[period:] - y[:-period]  # the same prediction, one period, over the history
        return float(np.interp(back, grid, y)), float(np.sqrt(np.mean(err * err)) * math.sqrt(k))


__all__ = ["BRACKET_PERIODS", "HISTORY_S", "MIN_CORRELATION", "MIN_HISTORY_S", "PERIOD_RANGE_S", "SIGMA_GATE", "WaveObserver"]
