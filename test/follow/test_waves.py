"""The bit speed from the surface waves (follow/waves.py, docs/FOLLOW.md 1): the edge-preserving mean of each wave
keeps the fronts of a stick-slip-like signal and takes out the sensor's white noise."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted
from drill_twin.follow.settings import FollowSettings
from drill_twin.follow import waves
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
    """Sample instants whose formula data (t +- tau and the windows' reach) are all inside the samples held."""
    t = np.arange(0.0, DURATION_S, 1.0 / rate_hz)
    keep_from = DURATION_S - ob._keep_s + ob.tau_s + 1.0  # the observer holds its last _keep_s of samples
    return t[(t > keep_from) & (t < DURATION_S - ob.tau_s - 1.0)]


def _estimates(ob: WaveObserver, times: np.ndarray) -> np.ndarray:
    return np.array([ob.bit_speed(float(t))[0] for t in times])


def test_the_edge_preserving_mean_keeps_the_fronts_where_they_are(monkeypatch):
    """Without noise each wave's window across a front holds two plateaus 2 rad/s apart (the formula's are W0 - 2, W0,
    W0 + 2), far beyond the gate (3 x
    0.25 rad/s, the 1-% torque sensor's std at 25 kN m): only the centre's plateau is averaged, with at most a value
    the linear interpolation makes between the samples across the front. On the plateaus the filter changes nothing;
    a front stays at the sample where the formula has it, and near the fronts it is within 0.25 rad/s RMS of the
    formula on the samples (measured 0.19), a third of what a running mean of the same windows (the gate open) moves
    them (0.71)."""
    raw = _observer(10.0, 0.0, bit_speed_window_s=0.0)
    flt = _observer(10.0, 0.0)
    assert flt.half_widths() == (5, 4) and raw.half_widths() == (0, 0)
    t = _times(flt, 10.0)
    w_raw, w_flt = _estimates(raw, t), _estimates(flt, t)
    exact = W0 + 0.5 * (_h(t - flt.tau_s) - _h(t + flt.tau_s))
    assert np.ptp(exact) == 4.0  # the signal has its fronts: plateaus W0 - 2 .. W0 + 2
    x = np.linspace(-0.6, 0.6, 25)  # the windows' reach (0.5 s) and the interpolation's (a sample period)
    far = np.array([np.ptp(_h(ti - flt.tau_s + x)) == 0 and np.ptp(_h(ti + flt.tau_s + x)) == 0 for ti in t])
    assert far.sum() >= 5 and (~far).sum() >= 20
    np.testing.assert_allclose(w_flt[far], exact[far], rtol=0, atol=1e-12)
    for level in (W0 - 1.0, W0 + 1.0):  # the middles of the fronts between the plateaus W0 - 2, W0, W0 + 2
        crossings = lambda w: np.nonzero(np.diff(np.sign(w - level)))[0]  # noqa: E731,B023
        assert crossings(w_raw).size >= 1
        np.testing.assert_array_equal(crossings(w_flt), crossings(w_raw))
    monkeypatch.setattr(waves, "SIGMA_GATE", np.inf)
    w_mean = _estimates(_observer(10.0, 0.0), t)
    rms = lambda w: float(np.sqrt(np.mean((w - w_raw)[~far] ** 2)))  # noqa: E731
    print(f"near the fronts, from the formula: edge-preserving mean {rms(w_flt):.3f} rad/s, running mean "
          f"{rms(w_mean):.3f} rad/s")
    assert rms(w_flt) <= 0.25 and rms(w_mean) >= 3.0 * rms(w_flt)


def test_the_edge_preserving_mean_takes_out_the_sensor_noise():
    """1 % torque noise (0.35 rad/s in the formula at 25 kN m at sample instants; 0.27 rad/s here, where t +- tau
    fall between samples and the interpolation averages two): the means over 11 down-wave and 9 up-wave values leave
    at most 0.6 of the formula's error (measured 0.54: the interpolation correlates neighbours, and values beyond the
    gate or across a front are left out), and the band is each wave's centre std over the root of its count."""
    err_raw, err_flt = [], []
    for seed in range(3):
        exact = _observer(10.0, 0.0, bit_speed_window_s=0.0)
        raw = _observer(10.0, 0.01, seed, bit_speed_window_s=0.0)
        flt = _observer(10.0, 0.01, seed)
        t = _times(flt, 10.0)
        truth = _estimates(exact, t)
        err_raw.append(_estimates(raw, t) - truth)
        err_flt.append(_estimates(flt, t) - truth)
        sd_raw, sd_flt = raw.bit_speed(float(t[0]))[1], flt.bit_speed(float(t[0]))[1]
        assert sd_raw / math.sqrt(11.0) < sd_flt < sd_raw / math.sqrt(2.0)  # (the counts within the gate: 1-11, 1-9)
    rms_raw = float(np.sqrt(np.mean(np.square(np.concatenate(err_raw)))))
    rms_flt = float(np.sqrt(np.mean(np.square(np.concatenate(err_flt)))))
    print(f"rms raw {rms_raw:.3f} rad/s, edge-preserving mean {rms_flt:.3f} rad/s ({rms_flt / rms_raw:.2f})")
    assert 0.2 < rms_raw < 0.4  # the noise is what the docstring says
    assert rms_flt <= 0.6 * rms_raw


def test_the_windows_stay_within_the_lag_and_the_data_rate():
    """At 1 Hz half a 1-s window holds no sample: the formula alone. The up wave's window reaches beyond t + tau
    only what the smoother lag leaves after the travel: 2 - 1.57 = 0.43 s, four samples at 10 Hz; with a lag of
    1.7 s, 0.13 s, one sample."""
    assert _observer(1.0, 0.0).half_widths() == (0, 0)
    assert _observer(10.0, 0.0).half_widths() == (5, 4)
    assert _observer(10.0, 0.0, smoother_lag_s=1.7).half_widths() == (5, 1)
    assert _observer(10.0, 0.0, bit_speed_window_s=2.0, smoother_lag_s=5.0).half_widths() == (10, 10)
