"""The seed's claims (sections 3.2-3.4, Figs 5-9), checked on the faithful model; divergences named, not forced.

Each run starts from rest on the shipped well of its inclination, Table 1 values, 120 s; the classifier reads the
last 20 s. Where the model disagrees with the seed, the test asserts what the model does and says why
(docs/RESULTS.md has the evidence).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from drill_twin.config_io import load_config
from drill_twin.core.params import SEED_MODEL
from drill_twin.offline import run_offline

WELLS = {0: "vertical_5000", 25: "build_hold_25", 45: "build_hold_45", 65: "build_hold_65"}
DELTA = (0.2413 - 0.1778) / 2


@functools.lru_cache(maxsize=None)
def run(inc: int, rpm: float = 150.0, wob: float = 20e3):
    cfg = load_config(overrides={"well.survey": WELLS[inc], "well.inclination_deg": float(inc),
                                 "drive.rotary_speed_rpm": rpm, "bit.wob_n": wob, "sim.initial_state": "rest",
                                 **SEED_MODEL})
    res = run_offline(cfg, 120.0)
    assert not res.fault
    return res


def stick_slip(res) -> bool:
    return res.vibration["regime"] in ("stick_slip", "stick_slip_bouncing")


def test_vertical_bha_stays_inside_the_clearance():
    res = run(0)
    r = np.hypot(res.column("x_m"), res.column("y_m"))
    assert r.max() < DELTA and res.column("in_contact").max() == 0


def test_at_65_deg_x_near_centre_and_y_on_the_low_side():
    res = run(65)
    x, y = res.column("x_m"), res.column("y_m")
    assert y.mean() < -DELTA  # resting on (pressed into) the low-side wall
    assert abs(x.mean()) < 0.35 * DELTA and abs(x.mean()) < 0.3 * abs(y.mean())


def test_stick_slip_against_inclination():
    # Seed: none at 0 and 25 deg, apparent at 45, more pronounced at 65.
    assert not stick_slip(run(0))
    assert stick_slip(run(45)) and stick_slip(run(65))
    stuck = [run(i).vibration["stuck_fraction"] for i in (25, 45, 65)]
    assert stuck[0] < stuck[1] < stuck[2]  # grows with inclination, as the seed says
    # DIVERGENCE: at 25 deg the model sticks too. T_z = 18.7 kN*m on the 25-deg well; its static/dynamic drop
    # (MODEL.md 3.6) releases ~3.1 kN*m, an overshoot of ~10 rad/s against a 15.7 rad/s drive: the start-up stick
    # becomes a self-sustained cycle. RESULTS.md, "Inclination".
    assert stick_slip(run(25))


def test_more_low_side_than_high_side_impacts():
    for inc in (25, 45):
        v = run(inc).vibration
        assert v["low_impacts_per_min"] > v["high_impacts_per_min"]
    # DIVERGENCE at 65 deg: the sag m g sin(a)/k_r = 0.35 m >> delta keeps the BHA pressed on the low side
    # (permanent contact), so there are no impacts on either side rather than more on the low side.
    v = run(65).vibration
    assert v["low_impacts_per_min"] == v["high_impacts_per_min"] == 0.0
    assert v["contact_fraction"] == 1.0


def test_rotary_speed_sticking_at_5_23_rad_s():
    for inc in (25, 65):
        slow = run(inc, rpm=5.23 * 30 / math.pi)
        fast = run(inc, rpm=15.7 * 30 / math.pi)
        assert slow.vibration["stuck_fraction"] > 0.3
        assert slow.vibration["stuck_fraction"] > fast.vibration["stuck_fraction"]
    # DIVERGENCE: the seed finds no stick-slip at 15.7 rad/s; on the deviated wells the model still sticks
    # (same reason as at 25 deg). On the vertical well it does not:
    assert not stick_slip(run(0, rpm=15.7 * 30 / math.pi))
    assert stick_slip(run(65, rpm=15.7 * 30 / math.pi))


def test_stick_slip_at_160_kN_stronger_than_at_20_kN():
    for inc in (0, 65):
        lo, hi = run(inc, rpm=100.0, wob=20e3).vibration, run(inc, rpm=100.0, wob=160e3).vibration
        assert hi["stuck_fraction"] > lo["stuck_fraction"]
        assert hi["severity"] > lo["severity"]
