"""Vibration estimators against synthetic signals whose answers are known exactly."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drill_twin.core import vibration as vib
from drill_twin.core.errors import ParameterError
from drill_twin.core.settings import check_fields
from drill_twin.core.vibration import REGIMES, VibrationMonitor, VibrationParams

OMEGA = 10.47          # rad/s, 100 rpm
DELTA = 0.03175        # m, radial clearance of the seed (Table 1)
R_COLLAR = 0.1778 / 2  # m
DT = 1e-3              # s
P = VibrationParams()  # 20-s window of 20 blocks of 1 s
ROOT = Path(__file__).resolve().parents[2]


def times(t_end: float, dt: float = DT) -> np.ndarray:
    """Sample end times dt, 2 dt, ..., t_end: the window starts at 0 and block edges fall on whole seconds."""
    return dt * np.arange(1, int(round(t_end / dt)) + 1)


def feed(t, bit, surf=OMEGA, x=0.0, y=0.0, vx=0.0, vy=0.0, spin=None, contact=False, params=P, dt=DT,
         arrays=False, wob=math.nan, drilling=math.nan):
    """Run a series through the njit path (vib_feed); return the metrics dict (or the (state, blocks) arrays).
    ``wob``, ``drilling``: the axial string's bit (NaN: the WOB imposed)."""
    n = t.shape[0]
    full = [np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
            for v in (bit, surf, x, y, vx, vy, bit if spin is None else spin)]
    c = np.broadcast_to(np.asarray(contact, dtype=bool), (n,)).copy()
    axial = [np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for v in (wob, drilling)]
    state, blocks = vib.new_vibration_state(params)
    pv = vib.pack_vibration(params)
    assert vib.vib_feed(state, blocks, t, np.full(n, dt), *full, c, *axial, pv) == 0
    if arrays:
        return state, blocks
    out = np.zeros(vib.N_OUT)
    vib.vib_metrics(state, blocks, out, pv)
    return vib.metrics_to_dict(out)


def square_stick_slip(t, period=5.0, stuck_s=1.5, slip_speed=14.0):
    """Bit at rest for the first stuck_s of every period, then at slip_speed."""
    return np.where(np.mod(t - 1e-9, period) < stuck_s, 0.0, slip_speed)


def pulses(t, period, width, phase):
    """True for width seconds from phase + k * period."""
    return np.mod(t - phase, period) < width


# ---- torsional: severity and sticking ---------------------------------------------------------------------------

def test_constant_speed_is_normal_with_zero_severity():
    m = feed(times(30.0), OMEGA)
    assert m["severity"] == 0.0 and m["stuck_fraction"] == 0.0
    assert m["bit_speed_min_rad_s"] == m["bit_speed_max_rad_s"] == pytest.approx(OMEGA, abs=1e-12)
    assert m["bit_speed_mean_rad_s"] == pytest.approx(OMEGA, rel=1e-12)
    assert m["regime"] == "normal" and m["whirl"] == "none" and m["impacts_per_min"] == 0.0
    assert m["window_covered_s"] == pytest.approx(20.0)


@pytest.mark.parametrize("a, regime", [(0.3, "normal"), (0.9, "stick_slip")])
@pytest.mark.parametrize("t_end, rel", [(40.0, 1e-4), (40.5, 0.04)])  # full window / mid-block end
def test_sinusoid_severity_equals_its_relative_amplitude(a, regime, t_end, rel):
    t = times(t_end)
    m = feed(t, OMEGA * (1.0 + a * np.sin(2 * np.pi * t / 2.0)))
    # at a mid-block end the window spans 19.5 s (not whole periods): the mean is off by <= a*T/(pi*19.5)
    assert m["severity"] == pytest.approx(a, rel=rel)
    assert m["bit_speed_max_rad_s"] == pytest.approx(OMEGA * (1 + a), rel=1e-5)
    assert m["bit_speed_min_rad_s"] == pytest.approx(OMEGA * (1 - a), rel=1e-4)
    assert m["stuck_fraction"] == 0.0 and m["regime"] == regime


def test_square_stick_slip_stuck_fraction_is_exact():
    t = times(40.0)  # window (20, 40] holds four whole 5-s periods
    m = feed(t, square_stick_slip(t))
    assert m["stuck_fraction"] == pytest.approx(0.3, abs=1e-9)
    assert m["bit_speed_mean_rad_s"] == pytest.approx(0.7 * 14.0, rel=1e-9)
    # (14 - 0) / (2 * 9.8) = 0.714 < 0.8: flagged by the stuck fraction alone
    assert m["severity"] == pytest.approx(14.0 / (2 * 9.8), rel=1e-9)
    assert m["regime"] == "stick_slip"


def test_half_sine_stick_slip_stuck_fraction_matches_arcsin_formula():
    amp, period = 20.0, 4.0
    t = times(40.0)
    m = feed(t, np.maximum(0.0, amp * np.sin(2 * np.pi * t / period)))
    expected = 0.5 + math.asin(P.stick_speed_rad_s / amp) / math.pi
    assert m["stuck_fraction"] == pytest.approx(expected, abs=2 * DT / period)
    assert m["severity"] == pytest.approx(amp / (2 * amp / math.pi), rel=1e-3)  # pi/2


def test_severity_is_finite_when_the_bit_is_stuck_or_backspins():
    t = times(25.0)
    stuck = feed(t, 0.0)
    assert stuck["severity"] == 0.0 and stuck["stuck_fraction"] == 1.0 and stuck["regime"] == "stick_slip"
    back = feed(t, np.where(np.mod(t, 2.0) < 1.0, -3.0, 0.5))  # mean -1.25 rad/s: the floor stick_speed decides
    assert math.isfinite(back["severity"])
    assert back["severity"] == pytest.approx(min(P.severity_cap, 3.5 / (2 * P.stick_speed_rad_s)))
    seed = VibrationParams(stick_speed_rad_s=0.5)  # the seed's threshold (params.SEED_MODEL): below the cap
    assert feed(t, np.where(np.mod(t, 2.0) < 1.0, -3.0, 0.5), params=seed)["severity"] == pytest.approx(3.5)
    wild = feed(t, np.where(np.mod(t, 2.0) < 1.0, -300.0, 1.0))
    assert wild["severity"] == P.severity_cap


def test_a_stopped_top_drive_gives_no_verdict():
    t = times(25.0)
    m = feed(t, 0.0, surf=0.0)  # a connection: nothing turns, so nothing torsional can be judged
    assert m["evaluated_s"] == 0.0 and m["turning_s"] == 0.0 and math.isnan(m["stuck_fraction"])  # not evaluated, not 0
    assert math.isnan(m["bit_speed_mean_rad_s"]) and m["regime"] == "not_evaluated"
    assert feed(t, 0.0, surf=0.9 * P.min_turning_speed_rad_s)["regime"] == "not_evaluated"
    # start-up: stopped for 10 s, then steady; only the steady part counts
    m = feed(t, np.where(t <= 10.0, 0.0, OMEGA), surf=np.where(t <= 10.0, 0.0, OMEGA))
    assert m["severity"] == 0.0 and m["regime"] == "normal"
    assert m["evaluated_s"] == pytest.approx(15.0) and m["turning_s"] == pytest.approx(15.0)


def test_a_bit_stuck_below_the_surface_gate_is_stick_slip():
    """Issue 13: 5 rpm (0.524 rad/s) is below min_surface_speed_rad_s, and the bit creeps at 0..0.068 rad/s (the
    seed's regularised law creeps, so this takes its classifier threshold, params.SEED_MODEL; a Karnopp-held bit
    is at 0, test_friction.py)."""
    t = times(25.0)
    surf = 5 * math.pi / 30
    bit = 0.034 + 0.034 * np.sin(2 * np.pi * t / 3.0)
    m = feed(t, bit, surf=surf, params=VibrationParams(stick_speed_rad_s=0.5))
    assert m["evaluated_s"] == 0.0 and m["turning_s"] == pytest.approx(20.0)
    assert m["stuck_fraction"] == 1.0 and m["regime"] == "stick_slip"
    # below the gate the stuck test is relative: slower than stall_fraction * surface = 0.262 rad/s
    half = feed(t, np.where(np.mod(t, 4.0) < 1.0, 0.2, 0.3), surf=surf,
                params=VibrationParams(stick_speed_rad_s=0.5))
    assert half["stuck_fraction"] == pytest.approx(0.25, abs=2e-3) and half["regime"] == "stick_slip"


def test_a_bit_turning_with_a_slow_surface_is_not_evaluated_not_normal():
    t = times(25.0)
    m = feed(t, 0.52, surf=0.524)  # follows the surface; the severity test needs the gate, so no "normal"
    assert m["stuck_fraction"] == 0.0 and m["regime"] == "not_evaluated"
    assert feed(t, 0.52, surf=0.524, params=VibrationParams(min_surface_speed_rad_s=0.5))["regime"] == "normal"


@pytest.mark.parametrize("a, regime", [(0.45, "normal"), (0.55, "torsional_oscillation"), (0.9, "stick_slip")])
def test_a_swing_larger_than_the_rotary_speed_is_never_normal(a, regime):
    # severity a < 0.8 passes the severity test, but max - min = 2 a OMEGA: above OMEGA it is not normal (issue 22)
    t = times(40.0)
    m = feed(t, OMEGA * (1.0 + a * np.sin(2 * np.pi * t / 2.0)))
    assert m["severity"] == pytest.approx(a, rel=1e-4) and m["regime"] == regime
    assert (m["bit_speed_max_rad_s"] - m["bit_speed_min_rad_s"] > OMEGA) == (a > 0.5)
    m = feed(t, OMEGA * (1.0 + 0.55 * np.sin(2 * np.pi * t / 2.0)), params=VibrationParams(max_swing_fraction=1.2))
    assert m["regime"] == "normal"  # the limit is the setting's: 1.1 OMEGA < 1.2 OMEGA


def test_a_stuck_or_bouncing_window_keeps_its_label_whatever_the_swing():
    t = times(40.0)
    assert feed(t, square_stick_slip(t))["regime"] == "stick_slip"  # swing 14 rad/s > OMEGA: still stick-slip
    m = feed(t, OMEGA * (1.0 + 0.55 * np.sin(2 * np.pi * t / 2.0)), contact=pulses(t, 2.0, 0.1, 0.05))
    assert m["regime"] == "bouncing"  # 30 impacts/min: bouncing, not an oscillation


def _feed_from(state, blocks, t, bit, pv):
    n = t.shape[0]
    z = np.zeros(n)
    assert vib.vib_feed(state, blocks, t, np.full(n, DT), bit, np.full(n, OMEGA), z, z, z, z, bit,
                        np.zeros(n, dtype=bool), np.full(n, np.nan), np.full(n, np.nan), pv) == 0
    out = np.zeros(vib.N_OUT)
    vib.vib_metrics(state, blocks, out, pv)
    return vib.metrics_to_dict(out)


def test_settling_for_one_window_after_the_start_and_after_each_change():
    pv = vib.pack_vibration(P)
    state, blocks = vib.new_vibration_state(P)
    out = np.zeros(vib.N_OUT)
    vib.vib_metrics(state, blocks, out, pv)
    m = vib.metrics_to_dict(out)
    assert m["settling"] and math.isnan(m["since_change_s"])  # no sample yet
    t = times(19.9)
    m = _feed_from(state, blocks, t, np.full(t.size, OMEGA), pv)
    assert m["settling"] and m["since_change_s"] == pytest.approx(19.9) and m["regime"] == "normal"
    t = times(30.0)[t.size:]
    m = _feed_from(state, blocks, t, np.full(t.size, OMEGA), pv)
    assert not m["settling"] and m["since_change_s"] == pytest.approx(30.0)  # a whole window since the start
    vib.vib_mark_change(state, 30.0)  # a setpoint change at t = 30 s
    t = times(49.9)[times(30.0).size:]
    m = _feed_from(state, blocks, t, np.full(t.size, OMEGA), pv)
    assert m["settling"] and m["since_change_s"] == pytest.approx(19.9)
    assert m["regime"] == "normal"  # the verdict is computed as always: settling is a separate flag
    t = times(50.0)[times(49.9).size:]
    m = _feed_from(state, blocks, t, np.full(t.size, OMEGA), pv)
    assert not m["settling"] and m["since_change_s"] == pytest.approx(20.0)
    vib.vib_init(state, blocks, pv)  # a reset: settling again from the next first sample
    m = _feed_from(state, blocks, 60.0 + times(1.0), np.full(1000, OMEGA), pv)
    assert m["settling"] and m["since_change_s"] == pytest.approx(1.0)


def test_settled_when_the_last_two_windows_agree():
    t = times(60.0)
    steady = feed(t, OMEGA)
    assert steady["settled"] and steady["previous_regime"] == "normal"
    # stick-slip until 30 s, normal after: at 60 s the windows (20, 40] and (40, 60] disagree
    bit = np.where(t <= 30.0, square_stick_slip(t), OMEGA)
    m = feed(t, bit)
    assert m["regime"] == "normal" and m["previous_regime"] == "stick_slip" and not m["settled"]
    assert feed(times(80.0), np.where(times(80.0) <= 30.0, square_stick_slip(times(80.0)), OMEGA))["settled"]


def test_settled_needs_two_full_windows():
    # the previous window is known from t = 2 window_s - block_s (its end, window_s earlier, closed a full window)
    mon = VibrationMonitor(P, DT)
    known = []
    for t in times(41.0):
        mon.update(t, OMEGA, OMEGA, 0.0, 0.0, 0.0, 0.0, OMEGA, False)
        if abs(t - round(t)) < DT / 2:
            m = mon.metrics()
            known.append((round(t), m["settled"], m["previous_regime"]))
    assert all(not s and p == "n/a" for tt, s, p in known if tt <= 39)
    assert all(s and p == "normal" for tt, s, p in known if tt >= 40)
    mon.update(200.0, OMEGA, OMEGA, 0.0, 0.0, 0.0, 0.0, OMEGA, False)  # a gap longer than the window
    assert not mon.metrics()["settled"] and mon.metrics()["previous_regime"] == "n/a"


# ---- lateral: whirl ---------------------------------------------------------------------------------------------

def circle(t, radius, rate):
    th = rate * t
    return dict(x=radius * np.cos(th), y=radius * np.sin(th),
                vx=-radius * rate * np.sin(th), vy=radius * rate * np.cos(th))


@pytest.mark.parametrize("spin_sign", [1.0, -1.0])
def test_forward_synchronous_whirl(spin_sign):
    t = times(25.0)
    spin = spin_sign * OMEGA
    m = feed(t, OMEGA, spin=spin, **circle(t, 0.01, spin))
    assert m["whirl_rate_rad_s"] == pytest.approx(spin, rel=1e-9)
    assert m["whirl"] == "forward" and m["bha_speed_mean_rad_s"] == pytest.approx(spin)


@pytest.mark.parametrize("spin_sign", [1.0, -1.0])
def test_backward_rolling_whirl(spin_sign):
    t = times(25.0)
    spin = spin_sign * OMEGA
    rate = -(R_COLLAR / DELTA) * spin  # pure rolling on the wall
    m = feed(t, OMEGA, spin=spin, contact=True, **circle(t, DELTA, rate))
    assert m["whirl_rate_rad_s"] == pytest.approx(rate, rel=1e-9)
    assert m["whirl"] == "backward"
    assert m["impacts_per_min"] == 0.0 and m["contact_fraction"] == 1.0  # rolling contact is permanent


def test_whirl_dead_band_and_tiny_orbit_give_none():
    t = times(25.0)
    drift = feed(t, OMEGA, **circle(t, 0.02, 0.5))  # 0.5 <= 0.1 * 10.47
    assert drift["whirl_rate_rad_s"] == pytest.approx(0.5) and drift["whirl"] == "none"
    tiny = feed(t, OMEGA, **circle(t, 1e-6, OMEGA))
    assert math.isnan(tiny["whirl_rate_rad_s"]) and tiny["whirl"] == "none"


# ---- lateral: wall impacts --------------------------------------------------------------------------------------

def impact_series(t, low_period=2.0, high_period=5.0, width=0.05):
    low = pulses(t, low_period, width, 0.3)
    high = pulses(t, high_period, width, 1.1)
    y = np.where(high, DELTA, -DELTA)
    return dict(contact=low | high, x=0.0, y=y)


def test_impact_rates_low_and_high_side():
    t = times(60.0)  # window (40, 60]: low onsets 40.3, ..., 58.3 (10), high 41.1, ..., 56.1 (4)
    m = feed(t, OMEGA, **impact_series(t))
    assert m["low_impacts_per_min"] == pytest.approx(30.0)
    assert m["high_impacts_per_min"] == pytest.approx(12.0)
    assert m["impacts_per_min"] == pytest.approx(42.0) and m["regime"] == "bouncing"
    in_window = impact_series(t)["contact"][t > 40.0]
    assert m["contact_fraction"] == pytest.approx(in_window.sum() * DT / 20.0, rel=1e-9)
    mid = feed(t[t <= 59.5], OMEGA, **{k: (v[t <= 59.5] if isinstance(v, np.ndarray) else v)
                                      for k, v in impact_series(t).items()})
    assert mid["low_impacts_per_min"] == pytest.approx(30.0, rel=0.1)  # 9 or 10 onsets in 19.5 s


def test_bit_bouncing_is_the_bit_off_bottom_while_drilling():
    """With the axial string the bit's WOB decides bouncing (MODEL.md 5.2): off bottom (WOB 0) for 10 % of the
    drilling time is bouncing, whatever the wall does; wall impacts alone (42/min, the seed's proxy without the
    axial string) are reported as impact rates only."""
    t = times(60.0)
    lifting = pulses(t, 2.0, 0.2, 0.5)  # 0.2 s off bottom every 2 s: 10 % of the window (40, 60]
    wob = np.where(lifting, 0.0, 50e3 * (1.0 + 0.5 * np.sin(2.0 * np.pi * t)))
    m = feed(t, OMEGA, wob=wob, drilling=60e3)
    assert m["regime"] == "bouncing" and m["bouncing_evidence"] == "bit_off_bottom"
    assert m["off_bottom_fraction"] == pytest.approx(0.1, abs=2 * DT / 2.0)
    w_in = wob[t > 40.0]
    assert m["wob_mean_n"] == pytest.approx(w_in.mean(), rel=1e-6) and m["drilling_s"] == pytest.approx(20.0)
    assert m["wob_fluctuation"] == pytest.approx(w_in.std() / w_in.mean(), rel=1e-6)
    steady = feed(t, OMEGA, wob=50e3, drilling=60e3)
    assert steady["regime"] == "normal" and steady["off_bottom_fraction"] == 0.0 and steady["wob_fluctuation"] < 1e-6
    # wall impacts with the bit on bottom throughout: no bouncing, the rates stay
    walls = feed(t, OMEGA, wob=50e3, drilling=60e3, **impact_series(t))
    assert walls["impacts_per_min"] == pytest.approx(42.0) and walls["regime"] == "normal"
    assert walls["bouncing_evidence"] == "bit_off_bottom"
    # the same impacts with the WOB imposed (no axial string): the seed's proxy says bouncing
    seed = feed(t, OMEGA, **impact_series(t))
    assert seed["regime"] == "bouncing" and seed["bouncing_evidence"] == "wall_impacts"
    assert math.isnan(seed["off_bottom_fraction"]) and seed["drilling_s"] == 0.0
    # below the threshold: 1 % off bottom is not bouncing; at a threshold of 0.5 % it is
    brief = np.where(pulses(t, 2.0, 0.02, 0.5), 0.0, 50e3)
    assert feed(t, OMEGA, wob=brief, drilling=60e3)["regime"] == "normal"
    assert feed(t, OMEGA, wob=brief, drilling=60e3, params=VibrationParams(bounce_fraction=0.005))["regime"] == \
        "bouncing"


def test_a_lift_off_the_rig_means_and_the_first_tag_are_no_bounce():
    """Off bottom while the rig means it (WOB setpoint 0: drilling <= 0), then lowered back until the bit tags
    bottom, is no bouncing: only after a tag does the time with WOB 0 count."""
    t = times(60.0)
    meant_off = (t > 42.0) & (t < 50.0)  # picked up: setpoint 0
    returning = (t >= 50.0) & (t < 52.0)  # setpoint back, the bit still travelling down to bottom
    wob = np.where(meant_off | returning, 0.0, 40e3)
    m = feed(t, OMEGA, wob=wob, drilling=np.where(meant_off, 0.0, 60e3))
    assert m["off_bottom_fraction"] == 0.0 and m["regime"] == "normal"
    assert m["drilling_s"] == pytest.approx(20.0 - 10.0, abs=2 * DT)
    # an off_bottom start: the bit lowered for 5 s before it first tags, then on bottom
    start = feed(t, OMEGA, wob=np.where(t < 45.0, 0.0, 40e3), drilling=60e3)
    assert start["off_bottom_fraction"] == 0.0 and start["regime"] == "normal"
    # the same WOB after a tag (the bit had been on bottom before t = 42): that is off-bottom time
    late = feed(t, OMEGA, wob=np.where((t > 42.0) & (t < 52.0), 0.0, 40e3), drilling=60e3)
    assert late["off_bottom_fraction"] == pytest.approx(0.5, abs=2 * DT / 20.0) and late["regime"] == "bouncing"


def test_permanent_contact_and_chatter_are_not_bouncing():
    t = times(30.0)
    rest = feed(t, OMEGA, contact=True, y=-DELTA)
    assert rest["impacts_per_min"] == 0.0 and rest["contact_fraction"] == 1.0 and rest["regime"] == "normal"
    # every 3 s: a 5-ms burst flickering every millisecond, then a 0.1-s contact: one impact per burst, i.e.
    # 6 in the window (10, 30] (onsets 12.2, ..., 27.2 s)
    chatter = pulses(t, 3.0, 0.005, 0.2) & (np.arange(t.size) % 2 == 0) | pulses(t, 3.0, 0.1, 0.205)
    m = feed(t, OMEGA, contact=chatter, y=-DELTA)
    assert m["low_impacts_per_min"] == pytest.approx(18.0) and m["high_impacts_per_min"] == 0.0
    raw = feed(t, OMEGA, contact=chatter, y=-DELTA, params=VibrationParams(impact_min_separation_s=0.0))
    assert raw["low_impacts_per_min"] >= 2 * 18.0  # without the filter every flicker is an onset


# ---- the sliding window -----------------------------------------------------------------------------------------

def test_window_forgets_events_older_than_the_window():
    mon = VibrationMonitor(P, DT)
    for t in times(60.0):
        early = t <= 20.0
        bit = square_stick_slip(np.array([t]))[0] if early else OMEGA
        hit = early and (t % 1.5) < 0.05
        mon.update(t, bit, OMEGA, 0.0, -DELTA, 0.0, 0.0, bit, hit)
        if t == pytest.approx(20.0):
            m = mon.metrics()
            assert m["regime"] == "stick_slip_bouncing"
    m = mon.metrics()
    assert m["severity"] == 0.0 and m["stuck_fraction"] == 0.0 and m["impacts_per_min"] == 0.0
    assert m["regime"] == "normal"


def test_event_lifetime_is_exact_at_block_granularity():
    """An impact in block (5, 6] s stays while t <= 25 s and is gone once t > 25 s."""
    mon = VibrationMonitor(P, DT)
    for t in times(26.0):
        mon.update(t, OMEGA, OMEGA, 0.0, -DELTA, 0.0, 0.0, OMEGA, 5.5 <= t < 5.6)
        if abs(t - 24.0) < DT / 2 or abs(t - 25.0) < DT / 2:
            assert mon.metrics()["low_impacts_per_min"] > 0.0, t
        if abs(t - 25.001) < DT / 2:
            assert mon.metrics()["low_impacts_per_min"] == 0.0
    assert mon.metrics()["window_covered_s"] == pytest.approx(20.0)


def test_time_gap_longer_than_the_window_clears_everything():
    mon = VibrationMonitor(P, DT)
    for t in times(10.0):
        mon.update(t, 0.0, OMEGA, 0.0, 0.0, 0.0, 0.0, 0.0, False)
    assert mon.regime == "stick_slip"
    assert mon.update(200.0, OMEGA, OMEGA, 0.0, 0.0, 0.0, 0.0, OMEGA, False) == vib.STATUS_NEW_BLOCK
    m = mon.metrics()
    assert m["window_covered_s"] == pytest.approx(DT) and m["stuck_fraction"] == 0.0


# ---- the regime label -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("stick, bounce, label", [(False, False, "normal"), (True, False, "stick_slip"),
                                                  (False, True, "bouncing"), (True, True, "stick_slip_bouncing")])
def test_the_four_bit_states_of_fig10(stick, bounce, label):
    t = times(45.0)
    bit = square_stick_slip(t) if stick else OMEGA
    extra = impact_series(t) if bounce else {}
    m = feed(t, bit, **extra)
    assert m["regime"] == label and REGIMES[m["regime_code"]] == label


def test_regime_thresholds_are_the_configured_ones():
    t = times(45.0)
    bit = OMEGA * (1.0 + 0.5 * np.sin(2 * np.pi * t / 2.0))
    hits = impact_series(t, 5.0, 1e9)  # low side only: onsets 25.3, 30.3, 35.3, 40.3 s in (25, 45]: 12/min
    m = feed(t, bit, **hits)
    assert m["severity"] == pytest.approx(0.5, rel=1e-4) and m["impacts_per_min"] == pytest.approx(12.0)
    assert m["regime"] == "bouncing"
    strict = VibrationParams(severity_threshold=0.4, impact_rate_per_min=13.0)
    assert feed(t, bit, params=strict, **hits)["regime"] == "stick_slip"


# ---- njit path, Python wrapper, pure-Python fallback, batch layout ---------------------------------------------

def mixed_series(t):
    return dict(bit=OMEGA * (1 + 0.9 * np.sin(t)), surf=np.full_like(t, OMEGA),
                **circle(t, DELTA, -2.0 * OMEGA), spin=OMEGA * (1 + 0.9 * np.sin(t)),
                contact=pulses(t, 0.7, 0.1, 0.05))


def test_njit_path_and_python_wrapper_agree():
    t = times(30.0)
    s = mixed_series(t)
    mon = VibrationMonitor(P, DT)
    for i in range(t.size):
        mon.update(t[i], s["bit"][i], s["surf"][i], s["x"][i], s["y"][i], s["vx"][i], s["vy"][i], s["spin"][i],
                   s["contact"][i])
    got = mon.metrics_array()
    state, blocks = vib.new_vibration_state(P)
    pv = vib.pack_vibration(P)
    vib.vib_feed(state, blocks, t, np.full(t.size, DT), s["bit"], s["surf"], s["x"], s["y"], s["vx"], s["vy"],
                 s["spin"], s["contact"], np.full(t.size, np.nan), np.full(t.size, np.nan), pv)
    ref = np.zeros(vib.N_OUT)
    assert vib.vib_metrics(state, blocks, ref, pv) == 3
    np.testing.assert_array_equal(got, ref)
    m_state, m_blocks, m_pv = mon.arrays  # the live arrays, as a kernel would feed them
    np.testing.assert_array_equal(m_blocks, blocks)
    np.testing.assert_array_equal(m_state, state)
    np.testing.assert_array_equal(m_pv, pv)
    mon.reconfigure(VibrationParams(severity_threshold=2.0, impact_rate_per_min=1e3))  # keeps the samples
    # the bit swings by 1.8 x the rotary speed: never normal (issue 22), unless the swing limit is raised too
    assert mon.metrics()["severity"] == pytest.approx(ref[vib.OUT_SEVERITY])
    assert mon.regime == "torsional_oscillation"
    mon.reconfigure(VibrationParams(severity_threshold=2.0, impact_rate_per_min=1e3, max_swing_fraction=2.0))
    assert mon.regime == "normal"
    with pytest.raises(ParameterError, match="window_s"):
        mon.reconfigure(VibrationParams(window_s=10.0))
    mon.reset()
    assert mon.metrics()["window_covered_s"] == 0.0 and mon.regime == "not_evaluated"


_FALLBACK = """
import json, sys
sys.modules['rclpy'] = None
import numpy as np
from drill_twin.core import _jit, vibration as vib
assert not _jit.HAVE_NUMBA
t = 0.01 * np.arange(1, 3001)
c = np.mod(t, 0.7) < 0.1
state, blocks = vib.new_vibration_state(vib.VibrationParams())
pv = vib.pack_vibration(vib.VibrationParams())
vib.vib_feed(state, blocks, t, np.full(t.size, 0.01), 10.47 * (1 + 0.9 * np.sin(t)), np.full(t.size, 10.47),
             0.03 * np.cos(t), 0.03 * np.sin(t), -0.03 * np.sin(t), 0.03 * np.cos(t), np.full(t.size, 10.47), c,
             np.full(t.size, np.nan), np.full(t.size, np.nan), pv)
out = np.zeros(vib.N_OUT)
vib.vib_metrics(state, blocks, out, pv)
print(json.dumps([v if np.isfinite(v) else None for v in out.tolist()]))
"""


def test_pure_python_fallback_matches_numba_and_needs_no_rclpy():
    env = dict(os.environ, DRILL_TWIN_NO_JIT="1", PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-c", _FALLBACK], env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    t = 0.01 * np.arange(1, 3001)
    m = feed(t, OMEGA * (1 + 0.9 * np.sin(t)), x=0.03 * np.cos(t), y=0.03 * np.sin(t), vx=-0.03 * np.sin(t),
             vy=0.03 * np.cos(t), spin=OMEGA, contact=np.mod(t, 0.7) < 0.1, dt=0.01, arrays=True)
    ref = np.zeros(vib.N_OUT)
    vib.vib_metrics(*m, ref, vib.pack_vibration(P))
    np.testing.assert_allclose(np.array(json.loads(res.stdout), dtype=float), ref, rtol=1e-12)


def test_batch_layout_rows_are_independent_scenarios():
    params = VibrationParams(window_s=10.0, n_blocks=5)
    state, blocks = vib.new_vibration_state(params, n_scenarios=3)
    assert state.shape == (3, vib.N_STATE) and blocks.shape == (3, 5, vib.N_BLOCK_FIELDS)
    pv = vib.pack_vibration(params)
    t = times(15.0)
    for i, speed in enumerate((OMEGA, 0.0, OMEGA)):
        vib.vib_feed(state[i], blocks[i], t, np.full(t.size, DT), np.full(t.size, speed), np.full(t.size, OMEGA),
                     *(np.zeros(t.size),) * 4, np.full(t.size, speed), np.zeros(t.size, dtype=bool),
                     *(np.full(t.size, np.nan),) * 2, pv)
    out = np.zeros(vib.N_OUT)
    assert [vib.vib_metrics(state[i], blocks[i], out, pv) for i in range(3)] == [0, 1, 0]


# ---- misuse, bad samples and parameters -------------------------------------------------------------------------

def test_bad_samples_are_ignored_and_time_must_not_go_back():
    mon = VibrationMonitor(P, DT)
    assert mon.update(0.001, OMEGA, OMEGA, 0, 0, 0, 0, OMEGA, False) == vib.STATUS_OK
    assert mon.update(0.002, math.nan, OMEGA, 0, 0, 0, 0, OMEGA, False) == vib.STATUS_BAD_INPUT
    assert mon.update(0.003, OMEGA, OMEGA, 0, math.inf, 0, 0, OMEGA, False) == vib.STATUS_BAD_INPUT
    assert mon.metrics()["bit_speed_mean_rad_s"] == pytest.approx(OMEGA)
    with pytest.raises(ParameterError, match="t_s"):
        mon.update(0.0005, OMEGA, OMEGA, 0, 0, 0, 0, OMEGA, False)
    state = np.zeros(vib.N_STATE)
    assert vib.vib_init(state, np.zeros((7, vib.N_BLOCK_FIELDS)), vib.pack_vibration(P)) == vib.STATUS_BAD_SHAPE


def test_params_are_declared_settings_and_validated():
    check_fields(P)
    P.validate()
    pv = vib.pack_vibration(P)
    assert pv.shape == (vib.N_PARAMS,) and pv[vib.P_BLOCK_S] == 1.0 and pv[vib.P_SEVERITY_THR] == 0.8
    bad = {"window_s": 0.0, "n_blocks": 1, "stick_speed_rad_s": -0.1, "severity_threshold": 0.0,
           "stuck_fraction_threshold": 1.5, "min_surface_speed_rad_s": math.nan, "impact_rate_per_min": -1.0,
           "whirl_min_radius_m": 2.0}
    for name, value in bad.items():
        with pytest.raises(ParameterError, match=name):
            check_fields(VibrationParams(**{name: value}))
        with pytest.raises(ParameterError, match=name):
            vib.pack_vibration(VibrationParams(**{name: value}))
    with pytest.raises(ParameterError, match="n_blocks"):
        VibrationParams(n_blocks=2.5).validate()
    with pytest.raises(ParameterError, match="severity_cap"):
        VibrationParams(severity_threshold=2.0, severity_cap=1.5).validate()
    with pytest.raises(ParameterError, match="dt_s"):
        VibrationMonitor(P, dt_s=2.0)  # longer than a 1-s block
    with pytest.raises(ParameterError, match="dt_s"):
        VibrationMonitor(P, dt_s=0.0)


def test_the_simulator_marks_a_change_of_setpoint_but_not_the_same_setpoint_again():
    from drill_twin.core.simulator import Simulator

    from core_helpers import make_config

    sim = Simulator(make_config(**{"vibration.window_s": 2.0, "vibration.n_blocks": 4}))
    assert sim.step(2500).ok
    assert not sim.vibration()["settling"]  # 2.5 s > one 2-s window since the start
    speed, wob = sim.targets[:2]
    sim.set_commands(rotary_speed_rad_s=speed, wob_n=wob)  # a rig controller resending its setpoints
    assert sim.step(10).ok and not sim.vibration()["settling"]
    sim.set_commands(rotary_speed_rad_s=speed * 0.8)
    assert sim.step(500).ok
    v = sim.vibration()
    assert v["settling"] and v["since_change_s"] == pytest.approx(0.5)
    assert sim.step(1500).ok and not sim.vibration()["settling"]
    sim.update(**{"bit.wob_n": wob * 0.8})  # a reconfiguration is a new operating point too
    assert sim.step(10).ok and sim.vibration()["settling"]


def test_a_controllers_small_modulation_is_no_new_operating_point_but_a_drift_away_is():
    """A stick-slip controller commanding cmd/rotary_speed at the sample rate used to keep vibration/state
    'settling' for ever: every command was a change. Only a move beyond vibration.change_fraction (default 10 %)
    of the setpoint at the last marked change restarts settling, and small moves that add up to one do."""
    from drill_twin.core.simulator import Simulator

    from core_helpers import make_config

    sim = Simulator(make_config(**{"vibration.window_s": 2.0, "vibration.n_blocks": 4}))
    assert sim.step(2500).ok and not sim.vibration()["settling"]
    speed = float(sim.targets[0])
    for k in range(200):  # +-5 % at 100 Hz for 2 s: the controller's modulation
        sim.set_commands(rotary_speed_rad_s=speed * (1.0 + 0.05 * math.sin(0.3 * k)))
        assert sim.step(10).ok
    assert not sim.vibration()["settling"]
    for k in range(1, 8):  # a drift of 1.5 % per command: the 7th is 10.5 % from the marked speed
        sim.set_commands(rotary_speed_rad_s=speed * (1.0 + 0.015 * k))
        assert sim.step(10).ok
        assert sim.vibration()["settling"] == (k == 7), k
    sim.set_commands(wob_n=0.0)
    sim.set_commands(wob_n=1.0)  # any move from zero is a change
    assert sim.step(2100).ok and not sim.vibration()["settling"]
    sim.set_commands(wob_n=1.05)  # 5 % of the marked 1 N
    assert sim.step(10).ok and not sim.vibration()["settling"]
    sim.set_commands(wob_n=2.0)  # 100 % of it
    assert sim.step(10).ok and sim.vibration()["settling"]
