"""Exact-result tests of the 3-DOF rotor: energy, convergence, statics, natural frequencies, determinism."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh

from drill_twin.core import rotor as R
from drill_twin.core.params import G_ACC
from drill_twin.core.simulator import Simulator, static_lateral_position

from core_helpers import conservative, energy_drift, make_config


def energy(sim: Simulator) -> float:
    """T + V of Eq. 3 plus the wall's elastic energy, computed independently of the kernel."""
    eq, cfg = sim.equivalent, sim.config
    s = sim.snapshot().state
    x, y, phi, vx, vy, w, th = (s[R.S_X], s[R.S_Y], s[R.S_PHI], s[R.S_VX], s[R.S_VY], s[R.S_W], s[R.S_TD])
    e = cfg.bha.eccentricity_m
    kin = 0.5 * eq.J * w**2 + 0.5 * eq.m * ((vx - e * w * math.sin(phi))**2 + (vy + e * w * math.cos(phi))**2)
    kr = eq.kr(cfg.bit.wob_n)
    pen = max(0.0, math.hypot(x, y) - eq.delta)
    pot = (0.5 * kr * (x * x + y * y) + 0.5 * eq.kt * (th - phi)**2
           + eq.m * G_ACC * math.sin(math.radians(cfg.well.inclination_deg)) * (y + e * math.sin(phi))
           + 0.5 * cfg.contact.stiffness_n_m * pen**2)
    return kin + pot


def test_energy_conserved_with_wall_impacts():
    cfg = conservative(**{"well.inclination_deg": 25.0, "sim.dt_s": 1e-4, "bha.eccentricity_m": 0.01})
    sim = Simulator(cfg)
    sim.set_state([0.0, 0.0, 0.0, 0.25, 0.15, 6.0, 0.5, 0.0, 0.0])
    impacts, worst = energy_drift(sim, energy, 10000, 10)  # 10 s, checked every 1 ms
    assert impacts >= 5, "the case must include wall impacts"
    assert worst <= 1e-6


def _smooth_case(dt):
    cfg = make_config(**{"well.inclination_deg": 0.0, "sim.dt_s": dt, "bha.eccentricity_m": 0.005,
                         "drive.rotary_speed_rpm": 100.0})
    sim = Simulator(cfg)
    sim.set_state([0.002, -0.001, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    sim.step(round(5.0 / dt))
    snap = sim.snapshot()
    assert snap["in_contact"] == 0 and snap.t_s == pytest.approx(5.0)
    return snap.state


def test_rk4_fourth_order_convergence():
    ref = _smooth_case(3.125e-4)
    errs = [np.max(np.abs(_smooth_case(dt) - ref)) for dt in (1e-2, 5e-3, 2.5e-3)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    for r in ratios:
        assert 12.0 < r < 20.0, (errs, ratios)


def test_static_equilibrium_on_low_side():
    # e = 0: the mass-centre offset plays no part in the statics, and its gravity torque would start a slowly
    # decaying torsional swing that the wall friction turns into a lateral drift.
    cfg = make_config(**{"well.inclination_deg": 65.0, "drive.rotary_speed_rpm": 0.0, "bha.eccentricity_m": 0.0})
    sim = Simulator(cfg)
    sim.set_state(np.zeros(R.N_STATE))  # start centred: gravity must bring it to the wall
    sim.step(40000)
    eq = sim.equivalent
    w = eq.m * G_ACC * math.sin(math.radians(65.0))
    kr, kp, delta = eq.kr(cfg.bit.wob_n), cfg.contact.stiffness_n_m, eq.delta
    y_closed = -(w + kp * delta) / (kr + kp)
    assert w / kr > delta  # the sag is larger than the clearance, so the BHA rests on the wall
    snap = sim.snapshot()
    assert snap["y_m"] == pytest.approx(y_closed, rel=1e-6)
    assert abs(snap["x_m"]) < 1e-6
    assert static_lateral_position(eq, cfg.bit.wob_n, kp) == pytest.approx(y_closed, rel=1e-12)


def _dominant_frequency(signal, dt):
    sig = signal - signal.mean()
    n = len(sig) * 8
    spec = np.abs(np.fft.rfft(sig * np.hanning(len(sig)), n))
    freqs = np.fft.rfftfreq(n, dt)
    k = int(np.argmax(spec[1:])) + 1
    a, b, c = spec[k - 1], spec[k], spec[k + 1]  # parabolic peak interpolation
    return (freqs[k] + 0.5 * (a - c) / (a - 2 * b + c) * (freqs[1] - freqs[0])) * 2 * math.pi


def test_small_amplitude_natural_frequencies():
    e = 0.00127
    cfg = conservative(**{"well.inclination_deg": 0.0, "bha.eccentricity_m": e, "bit.wob_n": 50000.0,
                          "sim.dt_s": 1e-3})
    sim = Simulator(cfg)
    eq = sim.equivalent
    sim.set_state([0.001, 0.0, 0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    _, states, _ = sim.record(12000, every=10)
    dt = 10 * cfg.sim.dt_s
    xs, phis = states[:, R.S_X], states[:, R.S_PHI]
    kr = eq.kr(50000.0)
    # linearised about phi = 0: M = [[m,0,0],[0,m,me],[0,me,J+me^2]], K = diag(kr, kr, kt)
    M = np.array([[eq.m, 0, 0], [0, eq.m, eq.m * e], [0, eq.m * e, eq.J + eq.m * e * e]])
    K = np.diag([kr, kr, eq.kt])
    omegas = np.sqrt(eigh(K, M, eigvals_only=True))
    w_lat = _dominant_frequency(xs, dt)
    w_tor = _dominant_frequency(phis, dt)
    assert w_lat == pytest.approx(math.sqrt(kr / eq.m), rel=2e-3)
    assert w_tor == pytest.approx(math.sqrt(eq.kt / eq.J), rel=2e-3)
    assert w_tor == pytest.approx(omegas.min(), rel=2e-3)


def test_deterministic_bit_identical():
    def run():
        sim = Simulator(make_config(**{"pipe.torque_loss_n_m": 5000.0}))
        sim.step(5000)
        return sim.snapshot().state

    assert np.array_equal(run(), run())


def test_numerical_fault_is_reported_and_reset_recovers():
    sim = Simulator(make_config())
    sim.set_state([1e200, 0.0, 0.0, 1e200, 0.0, 0.0, 0.0, 0.0, 0.0])
    res = sim.step(10)
    assert not res.ok and "non-finite" in res.message
    assert np.isfinite(sim.snapshot().state).all()
    assert not sim.step(1).ok  # stays faulted until reset
    sim.reset()
    assert sim.step(10).ok and sim.fault == ""
