"""Top-drive models (speed, torque, PI) and the `steady` initial state (MODEL.md 3.8-3.9)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core import rotor as R
from drill_twin.core.bit_rock import bit_torque
from drill_twin.core.simulator import Simulator

from core_helpers import make_config

OFF_BOTTOM = {"well.inclination_deg": 0.0, "bit.wob_n": 0.0, "pipe.torque_loss_n_m": 2000.0}


#: A soft PI (the defaults before the rig's stiff drive, MODEL.md 3.8): it damps the lumped string's ringing after
#: the start, so that the mean over the last 20 s is the setpoint. The stiff default reflects the torsional waves
#: (|r| = 0.986) and the lumped string (damping ratio 0.016) still rings at 150 s: its 20-s mean misses by 0.5 %.
SOFT_PI = {"drive.inertia_kg_m2": 500.0, "drive.pi_kp_n_m_s_rad": 2000.0, "drive.pi_ki_n_m_rad": 500.0}


def test_pi_tracks_the_setpoint_off_bottom_within_its_torque_limit():
    cfg = make_config(**OFF_BOTTOM, **SOFT_PI, **{"drive.mode": "pi", "drive.rotary_speed_rpm": 80.0,
                                                  "drive.torque_limit_n_m": 12000.0})
    sim = Simulator(cfg)
    _, states, outs = sim.record(150_000, every=1)  # 150 s, every step
    target = 80.0 * math.pi / 30.0
    last = states[-20_000:]
    assert np.mean(last[:, R.S_W]) == pytest.approx(target, rel=5e-3)
    assert np.mean(last[:, R.S_WTD]) == pytest.approx(target, rel=5e-3)
    assert np.abs(outs[:, R.O_TMOTOR]).max() <= 12000.0 * (1 + 1e-12)


def test_pi_torque_limit_is_never_exceeded_when_it_binds():
    cfg = make_config(**OFF_BOTTOM, **{"drive.mode": "pi", "drive.rotary_speed_rpm": 150.0,
                                       "drive.torque_limit_n_m": 2500.0})
    sim = Simulator(cfg)
    _, _, outs = sim.record(30_000, every=1)
    motor = outs[:, R.O_TMOTOR]
    assert np.abs(motor).max() <= 2500.0 * (1 + 1e-12)
    assert (np.abs(motor) >= 2500.0 * (1 - 1e-9)).mean() > 0.1  # the limit did bind during the start-up


def test_torque_mode_angular_momentum_balance():
    """J_td w_td + J w changes by the integral of the applied torques (no friction, no bit, no gravity)."""
    cfg = make_config(**{"well.inclination_deg": 0.0, "bit.wob_n": 0.0, "pipe.torque_loss_n_m": 0.0,
                         "bha.eccentricity_m": 0.0, "drive.mode": "torque", "drive.torque_n_m": 300.0,
                         "drive.rotary_speed_rpm": 0.0})
    sim = Simulator(cfg)
    eq, dt = sim.equivalent, cfg.sim.dt_s
    _, states, _ = sim.record(20_000, every=1)
    w = np.concatenate([[0.0], states[:, R.S_W]])
    momentum = cfg.drive.inertia_kg_m2 * states[-1, R.S_WTD] + eq.J * states[-1, R.S_W]
    impulse = 300.0 * 20.0 - eq.ct * np.trapezoid(w, dx=dt)
    assert momentum == pytest.approx(impulse, rel=1e-4)
    assert states[-1, R.S_WTD] > 0 and states[-1, R.S_W] > 0


def test_steady_initial_state_starts_without_a_transient():
    cfg = make_config(**{"well.inclination_deg": 0.0, "pipe.torque_loss_n_m": 5000.0,
                         "drive.rotary_speed_rpm": 100.0, "sim.initial_state": "steady"})
    sim = Simulator(cfg)
    omega = 100.0 * math.pi / 30.0
    snap = sim.snapshot()
    expected = 5000.0 + bit_torque(omega, cfg.bit.wob_n, 0.014, 1.51, 8.5, 5.47) + sim.equivalent.ct * omega
    assert snap["surface_torque_n_m"] == pytest.approx(expected, rel=1e-9)
    _, states, _ = sim.record(500, every=10)  # 5 s
    assert np.abs(states[:, R.S_W] - omega).max() < 0.01 * omega
    rest = Simulator(make_config(**{"well.inclination_deg": 0.0, "pipe.torque_loss_n_m": 5000.0,
                                    "drive.rotary_speed_rpm": 100.0}))
    _, rest_states, _ = rest.record(500, every=10)
    assert np.abs(rest_states[:, R.S_W] - omega).max() > 0.5 * omega  # from rest: the start-up swing


def test_steady_state_on_the_low_side_wall():
    cfg = make_config(**{"well.inclination_deg": 65.0, "pipe.torque_loss_n_m": 5000.0,
                         "drive.rotary_speed_rpm": 100.0, "sim.initial_state": "steady"})
    sim = Simulator(cfg)
    s = sim.snapshot()
    assert s["y_m"] < -sim.equivalent.delta and s["in_contact"] == 1.0
    assert s["x_m"] < 0.0  # the wall friction of the turning collar pushes it sideways


def test_set_state_with_its_start_clock_continues_the_off_bottom_start_exactly():
    """Simulator.set_state(state, t_s): a second simulator given the state and start clock of the first, 3 s into
    the off_bottom start, follows it bit for bit through the rest of the start (what resimulate does with a live
    log that begins mid-start); without the clock it would restart the ramps."""
    cfg = make_config(**{"sim.initial_state": "off_bottom", "sim.spinup_s": 4.0, "sim.off_bottom_s": 0.5,
                         "sim.wob_ramp_s": 1.0, "bit.wob_n": 2e4, "string.model": "distributed",
                         "string.elements": 10})
    first, second, restarted = Simulator(cfg), Simulator(cfg), Simulator(cfg)
    first.step(3000)
    s = first.snapshot().state
    second.set_state(s, t_s=first.t_s)
    restarted.set_state(s)
    for sim in (first, second, restarted):
        sim.step(3000)  # through the rest of the spin-up, off bottom and the WOB ramp
    assert np.array_equal(first.snapshot().state, second.snapshot().state)
    assert list(first.commands) == list(second.commands) == [cfg.drive.rotary_speed_rpm * math.pi / 30, 2e4, 0.0, 0.0]
    assert restarted.commands[R.U_WOB] == 0.0  # still spinning up: its clock started again at 0
    with pytest.raises(ValueError, match="t_s"):
        second.set_state(s, t_s=-1.0)
