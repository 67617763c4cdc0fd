"""The rig's top drive and the stick-slip controllers (drive_control.py; MODEL.md 3.8, docs/CONTROL.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core import drive_control as DC
from drill_twin.core import rotor as R
from drill_twin.core.errors import ParameterError
from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.core.simulator import Simulator

from core_helpers import load_torsional

#: A linear torsional string: vertical hole, centred BHA without unbalance, no wall friction, no bit (WOB 0).
LINEAR = {"well.survey": "", "well.inclination_deg": 0.0, "pipe.torque_loss_n_m": 0.0, "bit.wob_n": 0.0,
          "bha.eccentricity_m": 0.0, "sim.initial_state": "steady", "drive.rotary_speed_rpm": 60.0}


def test_pipe_impedance_and_first_frequency_of_the_default_string():
    cfg = Config()
    assert DC.pipe_impedance(cfg) == pytest.approx(509.68, rel=1e-4)  # J_p sqrt(G rho), 5-in pipe
    assert DC.first_torsional_frequency(cfg) == pytest.approx(0.9800, abs=1e-4)  # MODEL.md 7.4, "exact"


def wave_reflection(cfg: Config, seconds: float = 60.0) -> complex:
    """Measured r = D/U at w_s: the down- and up-going speed waves at the top, d = (w + T'/Z)/2 and u = (w - T'/Z)/2
    from the drive speed w and the surface torque T' (deviations from the mean), Fourier components at w_s."""
    sim = Simulator(cfg)
    s = sim.snapshot().state.copy()
    n = sim.snapshot().n_elements
    s[R.N_STATE + n + n // 2:] += 1.0  # the lower half of the pipe turns 1 rad/s faster: waves both ways
    s[R.S_W] += 1.0
    sim.set_state(s)
    t, states, outs = sim.record(int(seconds * 100), every=10)
    z, ws = DC.pipe_impedance(cfg), 2.0 * math.pi / DC.stick_slip_period(cfg)
    w = states[:, R.S_WTD] - states[:, R.S_WTD].mean()
    torque = outs[:, R.O_TSURF] - outs[:, R.O_TSURF].mean()
    d, u = 0.5 * (w + torque / z), 0.5 * (w - torque / z)
    phase = np.exp(-1j * ws * t)
    return complex(np.sum(d * phase) / np.sum(u * phase))


def test_softspeed_reflects_less_than_the_stiff_drive_at_the_stick_slip_frequency():
    stiff = load_torsional(overrides=LINEAR)
    soft = replace_dotted(stiff, {"drive.controller": "softspeed"})
    g = DC.controller_gains(soft)
    z, ws, d = g["impedance_n_m_s_rad"], g["omega_s_rad_s"], stiff.drive
    # computed: the stiff PI's own impedance, and the virtual rotor's (the stiff loop follows its speed)
    r_stiff = DC.reflection_coefficient(z, DC.drive_impedance(ws, d.pi_kp_n_m_s_rad, d.pi_ki_n_m_rad,
                                                               d.inertia_kg_m2))
    r_soft = DC.reflection_coefficient(z, DC.drive_impedance(ws, g["kp_n_m_s_rad"], g["ki_n_m_rad"],
                                                             g["inertia_kg_m2"]))
    assert abs(r_stiff) > 0.95 and abs(r_soft) < 1e-9  # matched exactly at w_s by construction
    # measured on the kernel's string (N = 100 elements, Couette damping, the digital drive at 1 kHz)
    m_stiff, m_soft = wave_reflection(stiff), wave_reflection(soft)
    m_ideal = wave_reflection(replace_dotted(stiff, {"drive.mode": "speed"}))
    assert abs(m_ideal + 1.0) < 0.05  # the ideal speed drive: r = -1
    assert abs(m_stiff - complex(r_stiff)) < 0.1
    assert abs(m_soft) < 0.2 and abs(m_soft) < 0.25 * abs(m_stiff)


def test_ztorque_absorbs_at_the_stick_slip_frequency():
    cfg = load_torsional(overrides={**LINEAR, "drive.controller": "ztorque"})
    assert abs(wave_reflection(cfg)) < 0.3


def test_digital_pi_respects_its_torque_rate_limit():
    cfg = load_torsional(overrides={"well.survey": "", "well.inclination_deg": 0.0, "pipe.torque_loss_n_m": 2000.0,
                                    "bit.wob_n": 0.0, "sim.initial_state": "rest", "drive.rotary_speed_rpm": 100.0,
                                    "drive.torque_rate_limit_n_m_s": 20000.0})
    sim = Simulator(cfg)
    _, _, outs = sim.record(5000, every=1)  # a step of the setpoint from rest: the P kick is slewed
    dtm = np.diff(outs[:, R.O_TMOTOR]) / cfg.sim.dt_s
    assert np.abs(dtm).max() <= 20000.0 * (1 + 1e-9)
    assert (np.abs(dtm) >= 20000.0 * (1 - 1e-6)).sum() > 100  # it did bind
    assert np.abs(outs[:, R.O_TMOTOR]).max() <= cfg.drive.torque_limit_n_m


def run_case(marks_s=(60.0,), **dotted) -> list[dict]:
    """The 65-degree well at 40 rpm / 20 kN from the off_bottom start: the classifier at each mark [s]."""
    cfg = load_torsional(overrides={"drive.rotary_speed_rpm": 40.0, "bit.wob_n": 20e3, **dotted})
    sim = Simulator(cfg)
    out = []
    for mark in marks_s:
        sim.step(int(round(mark / cfg.sim.dt_s)) - int(round(sim.t_s / cfg.sim.dt_s)))
        out.append(sim.vibration())
    return out


def test_in_loop_softspeed_halves_the_stick_slip_of_the_65_degree_well_at_40_rpm_and_keeps_it_down():
    """Issue 19 item 4, over a drilling-length run: on the shipped PI drive the soft-speed loop settles within
    2.5 min and holds. (On the former drive tuning, K_i = 30000, the 4th torsional mode grew back from 150 s on and
    the string was in stick-slip again at 240 s: RESULTS.md "Over a longer run".)"""
    marks = (150.0, 240.0)
    stiff = run_case(marks)
    soft = run_case(marks, **{"drive.controller": "softspeed"})
    # the true-stick law (issue 17) counts the bit held (<= 0.01 rad/s)
    for a, b in zip(stiff, soft):
        assert a["regime"] == "stick_slip" and a["stuck_fraction"] > 0.05
        assert b["stuck_fraction"] == 0.0 and b["regime"] == "normal", b
        assert b["severity"] < 0.5 * a["severity"]


def test_controller_settings_are_validated():
    with pytest.raises(ParameterError, match="drive.controller"):
        replace_dotted(Config(), {"drive.controller": "magic"})
    with pytest.raises(ParameterError, match="controller.period_s"):
        replace_dotted(Config(), {"controller.period_s": -1.0})
    with pytest.raises(ParameterError, match="controller.filter_periods"):
        replace_dotted(Config(), {"controller.filter_periods": float("nan")})
    with pytest.raises(ParameterError, match="drive.controller"):  # no speed setpoint to act on
        load_torsional(overrides={"drive.mode": "torque", "drive.controller": "softspeed"})


def test_controller_class_is_the_in_loop_law():
    """The node's Controller and the kernel's hook give the same setpoints for the same measurements."""
    cfg = load_torsional(overrides={"drive.controller": "softspeed"})
    ctrl = DC.Controller(cfg, "softspeed")
    c = DC.pack_control(cfg)
    DC.reset_state(c)
    rng = np.random.default_rng(3)
    for _ in range(200):
        w, torque = 4.0 + rng.normal(), 28e3 + 1e3 * rng.normal()
        a = ctrl.update(4.19, w, torque, 0.01)
        b = DC.controller_speed(c, 4.19, w, torque, 0.01, True)
        assert a == b and math.isfinite(a) and 0.0 <= a <= 2 * 4.19


def test_period_estimate_from_a_sawtooth_torque():
    t = np.arange(0, 40, 0.01)
    torque = 28e3 + 2e3 * ((t / 7.3) % 1.0) + 50 * np.sin(40 * t)
    assert DC.estimate_period(t, torque) == pytest.approx(7.3, rel=0.02)
    assert DC.estimate_period(t, np.full_like(t, 28e3)) == 0.0  # nothing oscillates: no estimate


def test_verdict_names_the_drive():
    assert DC.drive_label(Config()) == "pi"
    assert DC.drive_label(replace_dotted(Config(), {"drive.controller": "ztorque"})) == "pi+ztorque"
    assert DC.drive_label(replace_dotted(Config(), {"drive.mode": "speed"})) == "speed"


def test_a_controller_switched_on_live_acts_from_the_next_step():
    sim = Simulator(load_torsional(overrides={"sim.initial_state": "steady", "drive.rotary_speed_rpm": 40.0}))
    assert sim.step(500).ok
    sim.update(**{"drive.controller": "softspeed"})
    c = sim.kernel_arrays()[3]
    assert c[DC.C_KIND] == DC.KIND_SOFTSPEED and c[DC.C_ACTIVE] == 1.0 and c[DC.C_INIT] == 0.0
    assert sim.step(10).ok
    c = sim.kernel_arrays()[3]
    assert c[DC.C_INIT] == 1.0  # started bumplessly from the measured speed
    assert c[DC.C_WV] == pytest.approx(40.0 * math.pi / 30.0, rel=0.02)
