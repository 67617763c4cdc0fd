"""The characteristics scheme of the distributed string (string.scheme = characteristics; docs/MODEL.md 7.7): waves
carried exactly between massless friction nodes, true stick at exactly zero speed, one kernel for the Simulator and
the batch engine."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.batch import run_batch
from drill_twin.core.drive_control import pipe_impedance
from drill_twin.core.errors import ParameterError
from drill_twin.core.simulator import Simulator

from core_helpers import conservative, load_torsional

WAVES = {"string.model": "distributed", "bha.lateral_load": "buoyed_modal", "string.scheme": "characteristics",
         "contact.friction_model": "karnopp"}


def _grid_ratio(w: np.ndarray) -> float:
    """rms second difference / rms first difference of one element-speed profile (issue 17 item 4's measure)."""
    return float(np.sqrt((np.diff(w, 2) ** 2).mean()) / np.sqrt((np.diff(w) ** 2).mean()))


def test_a_torque_step_reaches_the_bha_after_exactly_the_travel_time():
    cfg = conservative(**WAVES, **{"well.inclination_deg": 0.0, "bha.eccentricity_m": 0.0, "drive.mode": "torque",
                                   "drive.inertia_kg_m2": 1.0})
    sim = Simulator(cfg)
    sim.set_commands(top_drive_torque_n_m=1000.0)
    p = cfg.pipe
    c = math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
    travel = int(round(p.length_m / (c * cfg.sim.dt_s)))  # steps
    moved = None
    for k in range(travel + 50):
        sim.step(1)
        if moved is None and sim.snapshot()["w_rad_s"] != 0.0:
            moved = k + 1
    # nothing reaches the BHA before the wave (no numerical dispersion runs ahead of it), and it arrives on time
    assert moved is not None and abs(moved - travel) <= 2
    assert abs(moved * cfg.sim.dt_s - p.length_m / c) <= 2.5 * cfg.sim.dt_s


def test_a_node_holds_at_exactly_zero_below_its_static_limit_and_breaks_away_in_the_step_it_is_exceeded():
    cfg = load_torsional(overrides=WAVES)
    p = Simulator(cfg).kernel_arrays()[2]
    z = pipe_impedance(cfg)
    tf, c = 400.0, 0.5
    cap = p[R.P_TZR] * tf + abs(D.element_fluid(p[R.P_DV] / p[R.P_RTJ], c, p))
    free = np.linspace(0.0, 1.5 * cap / (2.0 * z), 301)  # a slowly rising load 2 Z w_free
    out = [D.wave_node(wf, 0.0, tf, c, p, z) for wf in free]
    held = [w for (w, _), wf in zip(out, free) if 2.0 * z * wf <= cap]
    assert held and all(w == 0.0 for w in held)  # exactly zero, not a creep
    first = next(i for i, wf in enumerate(free) if 2.0 * z * wf > cap)
    assert out[first][0] > 0.0 and all(w > 0.0 for w, _ in out[first:])
    for (w, f), wf in zip(out[first:], free[first:]):  # sliding: the node's torque balance, exactly
        assert 2.0 * z * (wf - w) == pytest.approx(c * w + f, rel=1e-10, abs=1e-9)
    w, f = D.wave_node(-free[-1], 0.0, tf, c, p, z)  # odd in the load
    assert (w, f) == (-out[-1][0], -out[-1][1])


def test_stick_slip_holds_pipe_nodes_at_exactly_zero():
    cfg = load_torsional(overrides={**WAVES, "well.survey": "build_hold_65", "well.inclination_deg": 65.0,
                                    "drive.rotary_speed_rpm": 40.0, "sim.initial_state": "rest"})
    sim = Simulator(cfg)
    zero = 0
    for _ in range(300):  # 30 s in 0.1-s samples
        assert sim.step(100).ok
        w = sim.snapshot().element_speeds_rad_s
        zero += int(np.count_nonzero(w == 0.0))
        assert np.isfinite(w).all()
    assert zero > 0
    assert sim.vibration()["regime"] == "stick_slip"


def test_steady_start_stays_steady_with_the_chains_torque_balance():
    over = {"well.survey": "build_hold_65", "bha.eccentricity_m": 0.0, "sim.initial_state": "steady"}
    waves = Simulator(load_torsional(overrides={**over, "string.scheme": "characteristics"}))
    chain = Simulator(load_torsional(overrides=over))
    assert waves.step(5000).ok and chain.step(5000).ok
    a, b = waves.snapshot(), chain.snapshot()
    omega = a.targets[R.U_SPEED]
    np.testing.assert_allclose(a.element_speeds_rad_s, omega, rtol=1e-6)
    assert a["surface_torque_n_m"] == pytest.approx(b["surface_torque_n_m"], rel=1e-6)
    np.testing.assert_allclose(a.element_friction_n_m, b.element_friction_n_m, rtol=1e-6, atol=1e-6)


def test_a_smooth_drive_leaves_a_smooth_profile():
    """No spurious 2-dl mode of the scheme itself (issue 17 item 4): a friction-free string driven by a constant
    torque through a heavy top drive (its speed rises smoothly) keeps rms second difference <= 0.5 x rms first
    difference of its node speeds. (Sharp fronts, from a speed step or from sticking, stay sharp: that is the wave
    equation's, MODEL.md 7.7.)"""
    over = {"well.inclination_deg": 0.0, "bha.eccentricity_m": 0.0, "drive.mode": "torque",
            "drive.inertia_kg_m2": 500.0, **WAVES}
    sim = Simulator(conservative(**over))
    sim.set_commands(top_drive_torque_n_m=2000.0)
    ratios = []
    for _ in range(20):
        assert sim.step(1000).ok
        ratios.append(_grid_ratio(sim.snapshot().element_speeds_rad_s))
    assert float(np.mean(ratios[5:])) <= 0.5, ratios


def test_stick_slip_without_the_pipes_weakening_leaves_a_smooth_profile():
    """Issue 17 item 4's grid measure in stick-slip (MODEL.md 7.4): 65 deg, 40 rpm from rest, with the pipe's
    sliding friction constant (pipe.static_friction_ratio = 1; the bit law's weakening still drives the
    stick-slip): the default scheme's node speeds keep rms second difference <= 0.5 x rms first difference once
    the start has passed. The roughness of the shipped case (1.3-1.9) comes with the pipe's velocity weakening,
    a negative damping at every wavelength, not from a mode of the scheme."""
    cfg = load_torsional(overrides={"drive.rotary_speed_rpm": 40.0, "sim.initial_state": "rest",
                                    "pipe.static_friction_ratio": 1.0})
    assert cfg.string.scheme == "characteristics"
    sim = Simulator(cfg)
    ratios = []
    for k in range(1800):  # 180 s in 0.1-s samples; the start's fronts have passed after 60 s
        assert sim.step(100).ok
        if k >= 600:
            ratios.append(_grid_ratio(sim.snapshot().element_speeds_rad_s))
    assert sim.vibration()["regime"] == "stick_slip"
    assert float(np.mean(ratios)) <= 0.5, float(np.mean(ratios))


def test_the_batch_engine_runs_the_same_kernel():
    cfgs = [load_torsional(overrides={**WAVES, "well.survey": "build_hold_65", "drive.rotary_speed_rpm": rpm,
                                      "sim.initial_state": "rest"}) for rpm in (40.0, 90.0)]
    _batch_as_simulators(cfgs, 3.0)


def _batch_as_simulators(cfgs, seconds: float):
    """Run ``cfgs`` ``seconds`` in one batch and each in its own Simulator; assert every row ends on its Simulator's
    whole kernel state, bit for bit. Returns (the batch result, the Simulators)."""
    res = run_batch(cfgs, seconds, steps_per_call=700)
    assert (res.status == 0).all()
    sims = []
    for i, cfg in enumerate(cfgs):
        sim = Simulator(cfg)
        sim.step(int(round(seconds / cfg.sim.dt_s)))
        ref = sim.kernel_arrays()[0]
        np.testing.assert_array_equal(res.states[i, :ref.shape[0]], ref)
        sims.append(sim)
    return res, sims


def test_the_batch_engine_runs_the_axial_string_on_the_lines_as_the_simulator():
    """The axial string on the characteristics scheme (MODEL.md 9.9) in the batch engine: each row, drilling with
    the autodriller at its own WOB, ends where its Simulator does, bit for bit (the axial block after the cells)."""
    cfgs = [load_torsional(overrides={**WAVES, "well.survey": "build_hold_65", "drive.rotary_speed_rpm": 120.0,
                                      "sim.initial_state": "steady", "hoist.mode": "autodriller", "bit.model": "rgd",
                                      "bit.wob_n": wob}) for wob in (40e3, 80e3)]
    _, sims = _batch_as_simulators(cfgs, 2.0)
    ends = [sim.snapshot().outputs[R.O_HOOK] for sim in sims]
    assert ends[0] > ends[1] + 20e3  # the autodriller set each row's own WOB off the hook


def test_the_batch_engine_pads_a_shorter_string_and_runs_it_as_the_simulator():
    """Scenarios of different pipe lengths in one batch (a Fig. 10(a) map): the shorter string's cells are fewer,
    its row is zero-padded, and each row ends where its own Simulator does, bit for bit."""
    cfgs = [load_torsional(overrides={**WAVES, "well.survey": "auto", "pipe.length_m": length,
                                      "drive.rotary_speed_rpm": 60.0, "sim.initial_state": "rest"})
            for length in (3000.0, 5000.0)]
    res, sims = _batch_as_simulators(cfgs, 2.0)
    sizes = [sim.kernel_arrays()[0].shape[0] for sim in sims]
    for i, size in enumerate(sizes):
        assert not res.states[i, size:].any()
    assert sizes[0] < sizes[1] == res.states.shape[1]


def test_set_state_rebuilds_the_lines_and_the_scheme_is_validated():
    cfg = load_torsional(overrides={**WAVES, "sim.initial_state": "steady", "bha.eccentricity_m": 0.0})
    sim = Simulator(cfg)
    steady = sim.snapshot().state
    sim.step(100)
    sim.set_state(steady)  # a string state (9 + 2N) as a log holds it: the lines are rebuilt from it
    sim.step(1000)
    n = cfg.string.elements
    np.testing.assert_allclose(sim.snapshot().element_speeds_rad_s, steady[R.N_STATE + n:], rtol=1e-6)
    # the whole kernel state (a live log's twin/checkpoint) restores the lines exactly: the same steps, bit for bit
    sim.set_commands(rotary_speed_rad_s=4.0)  # a speed step: waves in the lines that the string state cannot hold
    sim.step(700)
    snap = sim.snapshot()
    whole, control, t0 = snap.kernel_state, snap.control, sim.t_s
    sim.step(500)
    ref = sim.kernel_arrays()[0]
    sim.set_state(whole, t_s=t0, control=control)
    sim.step(500)
    np.testing.assert_array_equal(sim.kernel_arrays()[0], ref)
    with pytest.raises(ParameterError, match="contact.friction_model"):
        load_torsional(overrides={**WAVES, "contact.friction_model": "regularised"})
    with pytest.raises(ParameterError, match="string.elements"):
        load_torsional(overrides={**WAVES, "sim.dt_s": 0.01})
