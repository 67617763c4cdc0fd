"""The bit speed from the surface waves (follow/waves.py, docs/FOLLOW.md 1): its running median keeps the fronts of
a stick-slip-like signal and takes out the sensor's white noise."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted
from drill_twin.follow.settings import FollowSettings
from drill_twin.follow.waves import WaveObserver

W0 = 3.0  # [rad/s] the top drive's speed
T0 = 25e3  # [N m] the mean surface torque
DURATION_S = 40.0


def _observer(rate_hz: float, noise: float, seed: int = 0, **settings) -> WaveObserver:
    """An observer fed with ``rate_hz`` samples of the top drive at W0 and a surface torque T0 + Z h(t), h a square
    wave of 4 rad/s and 6-s period: the formula then reads W0 + (h(t - tau) - h(t + tau)) / 2, a signal of plateaus
    and fronts like a stick-slip bit's. ``noise`` x T (Gaussian) on the torque, as a rig's sensor."""
    ob = WaveObserver(replace_dotted(Config(), TORSIONAL_MODEL), FollowSettings(**settings))
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, DURATION_S, 1.0 / rate_hz)
    torque = (T0 + ob.z * _h(t)) * (1.0 + noise * rng.standard_normal(t.size))
    for ti, ci in zip(t, torque):
        ob.add("rotary_speed", float(ti), W0)
        ob.add("surface_torque", float(ti), float(ci))
    return ob


def _h(t):
    return np.where(np.floor(t / 3.0) % 2 == 1, 4.0, 0.0)


def _times(ob: WaveObserver, rate_hz: float) -> np.ndarray:
    """Sample instants whose formula data (t +- tau and the median's reach) are all inside the samples held."""
    t = np.arange(0.0, DURATION_S, 1.0 / rate_hz)
    keep_from = DURATION_S - ob._keep_s + ob.tau_s + 0.5  # the observer holds its last _keep_s of samples
    return t[(t > keep_from) & (t < DURATION_S - ob.tau_s - 1.0)]


def _estimates(ob: WaveObserver, times: np.ndarray) -> np.ndarray:
    return np.array([ob.bit_speed(float(t))[0] for t in times])


def test_the_median_keeps_the_fronts_where_they_are():
    """Without noise a window holding one front is monotone, and its median is its centre: the median changes
    nothing, fronts included (a running mean would move every value next to a front)."""
    raw = _observer(10.0, 0.0, bit_speed_median_s=0.0)
    med = _observer(10.0, 0.0)
    assert med.median_half_width() == 2 and raw.median_half_width() == 0
    t = _times(med, 10.0)
    w_raw, w_med = _estimates(raw, t), _estimates(med, t)
    assert np.ptp(w_raw) > 3.9  # the signal has its fronts: plateaus W0 - 2 .. W0 + 2
    np.testing.assert_allclose(w_med, w_raw, rtol=0, atol=1e-12)


def test_the_median_takes_out_the_sensor_noise():
    """1 % torque noise (0.35 rad/s in the formula at 25 kN m at sample instants; 0.27 rad/s here, where t +- tau
    fall between samples and the interpolation averages two): the median of 5 leaves at most 0.75 of the formula's
    error (measured 0.64; sqrt(pi / 10) = 0.56 for independent samples, and the interpolation correlates
    neighbours), and its band is the centre's times sqrt(pi / 10)."""
    t = None
    err_raw, err_med = [], []
    for seed in range(3):
        exact = _observer(10.0, 0.0, bit_speed_median_s=0.0)
        raw = _observer(10.0, 0.01, seed, bit_speed_median_s=0.0)
        med = _observer(10.0, 0.01, seed)
        t = _times(med, 10.0)
        truth = _estimates(exact, t)
        err_raw.append(_estimates(raw, t) - truth)
        err_med.append(_estimates(med, t) - truth)
        sd_raw, sd_med = raw.bit_speed(float(t[0]))[1], med.bit_speed(float(t[0]))[1]
        assert sd_med == pytest.approx(sd_raw * math.sqrt(math.pi / 10.0), rel=1e-9)
    rms_raw = float(np.sqrt(np.mean(np.square(err_raw))))
    rms_med = float(np.sqrt(np.mean(np.square(err_med))))
    print(f"rms raw {rms_raw:.3f} rad/s, median {rms_med:.3f} rad/s ({rms_med / rms_raw:.2f})")
    assert 0.2 < rms_raw < 0.4  # the noise is what the docstring says
    assert rms_med <= 0.75 * rms_raw


def test_the_median_stays_within_the_lag_and_the_data_rate():
    """At 1 Hz half a 0.5-s window holds no sample: the formula alone. With a smoother lag of 1.7 s only
    1.7 - tau = 0.13 s is left beyond t + tau: one sample on each side at 10 Hz."""
    assert _observer(1.0, 0.0).median_half_width() == 0
    assert _observer(10.0, 0.0, smoother_lag_s=1.7).median_half_width() == 1
    assert _observer(10.0, 0.0, bit_speed_median_s=1.0, smoother_lag_s=5.0).median_half_width() == 5
