"""The distributed string (docs/MODEL.md 7): exact results, balances, wave travel, loads, start-up, convergence."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.bit_rock import bit_torque
from drill_twin.core.friction import sliding
from drill_twin.core.coupling import element_friction, survey_for
from drill_twin.core.rheology import couette_per_length
from drill_twin.core.params import G_ACC
from drill_twin.core.simulator import Simulator, off_bottom_commands, procedure_end_s
from drill_twin.core.torque_drag import torque_drag
from drill_twin.offline import run_offline

from core_helpers import conservative, energy_drift, load_torsional, make_config

DIST = {"string.model": "distributed", "bha.lateral_load": "buoyed_modal"}
WELLS = {25: "build_hold_25", 65: "build_hold_65"}


def energy(sim: Simulator) -> float:
    """T + V of the BHA (Eq. 3) and of every pipe element and spring, computed apart from the kernel."""
    eq, cfg = sim.equivalent, sim.config
    snap = sim.snapshot()
    s = snap.state
    x, y, phi, vx, vy, w = (s[R.S_X], s[R.S_Y], s[R.S_PHI], s[R.S_VX], s[R.S_VY], s[R.S_W])
    e = cfg.bha.eccentricity_m
    el = D.string_elements(cfg)
    kin = 0.5 * eq.J * w**2 + 0.5 * eq.m * ((vx - e * w * math.sin(phi))**2 + (vy + e * w * math.cos(phi))**2)
    kin += 0.5 * float(np.sum(el.inertia_kg_m2 * snap.element_speeds_rad_s**2))
    angles = np.concatenate(([s[R.S_TD]], snap.element_angles_rad, [phi]))
    pen = max(0.0, math.hypot(x, y) - eq.delta)
    pot = (0.5 * eq.kr(cfg.bit.wob_n) * (x * x + y * y) + eq.weight_lat * (y + e * math.sin(phi))
           + 0.5 * float(np.sum(el.stiffness_n_m_rad * np.diff(angles)**2))
           + 0.5 * cfg.contact.stiffness_n_m * pen**2)
    return kin + pot


def test_energy_of_string_and_bha_conserved_with_wall_impacts():
    cfg = conservative(**DIST, **{"well.inclination_deg": 25.0, "sim.dt_s": 1e-4, "bha.eccentricity_m": 0.01,
                                  "string.elements": 40})
    sim = Simulator(cfg)
    s = np.zeros(D.state_size(40))
    s[R.S_VX], s[R.S_VY], s[R.S_W] = 0.25, 0.15, 6.0
    s[R.N_STATE:R.N_STATE + 40] = np.linspace(2.0, 0.1, 40)  # a twisted string, released
    sim.set_state(s)
    impacts, worst = energy_drift(sim, energy, 2000, 50)  # 10 s, checked every 5 ms
    assert impacts >= 5, "the case must include wall impacts"
    assert worst <= 1e-6


def _torsion_jacobian(sim: Simulator) -> np.ndarray:
    """Jacobian of (theta_i, w_i, phi, w) with the top drive fixed, by central differences of the kernel."""
    n = int(sim.kernel_arrays()[2][R.P_NEL])
    idx = [R.S_PHI, R.S_W] + list(range(R.N_STATE, R.N_STATE + 2 * n))
    s0, u, p, _ = sim.kernel_arrays()
    jac = np.zeros((len(idx), len(idx)))
    h = 1e-6
    for col, j in enumerate(idx):
        out = []
        for sign in (1.0, -1.0):
            s = s0.copy()
            s[j] += sign * h
            ds, o = np.zeros_like(s), np.zeros(R.N_OUT)
            D.rhs(s, u, p, ds, o)
            out.append(ds[idx])
        jac[:, col] = (out[0] - out[1]) / (2 * h)
    return jac


def test_first_three_torsional_frequencies_match_the_continuous_shaft():
    cfg = conservative(**DIST, **{"well.inclination_deg": 0.0, "bha.eccentricity_m": 0.0})
    sim = Simulator(cfg)
    lam = np.linalg.eigvals(_torsion_jacobian(sim))
    discrete = np.sort(lam.imag[lam.imag > 1e-6])[:3]
    p = cfg.pipe
    jp = math.pi / 32 * (p.od_m**4 - p.id_m**4)
    c = math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
    jb, L = sim.equivalent.J, p.length_m
    # tan(w L / c) = G J_p / (c J_BHA w): one root in each branch ((k - 1/2) pi, (k + 1/2) pi) of w L / c
    f = lambda w: math.tan(w * L / c) - p.shear_modulus_pa * jp / (c * jb * w)  # noqa: E731
    exact = [brentq(f, (k * math.pi + 1e-9) * c / L, ((k + 0.5) * math.pi - 1e-9) * c / L) for k in range(3)]
    assert 2 * math.pi / exact[0] == pytest.approx(6.4, abs=0.1)  # the first period of PHYSICS_NOTES
    np.testing.assert_allclose(discrete, exact, rtol=0.01)


def test_torque_step_reaches_the_bha_after_the_wave_travel_time():
    cfg = conservative(**DIST, **{"well.inclination_deg": 0.0, "bha.eccentricity_m": 0.0, "drive.mode": "torque",
                                  "drive.inertia_kg_m2": 1.0, "string.elements": 100})  # the chain (SEED_MODEL);
    # the BHA's own rise time to half the incident speed (~15 ms) is within this N's dl/c (test_characteristics:
    # the exact arrival of the characteristics scheme)
    sim = Simulator(cfg)
    sim.set_commands(top_drive_torque_n_m=1000.0)
    p = cfg.pipe
    jp = math.pi / 32 * (p.od_m**4 - p.id_m**4)
    c = math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
    w_incident = 1000.0 / (p.density_kg_m3 * jp * c)  # speed behind a torque front: T / (rho J_p c)
    t, w = [], []
    for _ in range(2500):  # 2.5 s in 1-ms samples
        sim.step(1)
        t.append(sim.t_s)
        w.append(sim.snapshot()["w_rad_s"])
    w = np.array(w)
    arrival = t[int(np.argmax(w > 0.5 * w_incident))]  # half the incident speed: the middle of the front
    assert w.max() > w_incident  # the front arrived (and doubles at the nearly free end)
    assert abs(arrival - p.length_m / c) <= p.length_m / cfg.string.elements / c


def test_steady_rotation_torque_balance():
    cfg = load_torsional(overrides={"well.survey": "build_hold_65", "bha.eccentricity_m": 0.0,
                                    "sim.initial_state": "steady"})
    sim = Simulator(cfg)
    assert sim.step(5000).ok  # 5 s of steady rotation
    snap = sim.snapshot()
    omega = snap.targets[R.U_SPEED]
    np.testing.assert_allclose(snap.element_speeds_rad_s, omega, rtol=1e-6)
    assert snap["w_rad_s"] == pytest.approx(omega, rel=1e-6)
    fr = element_friction(cfg, cfg.bit.wob_n)
    assert cfg.contact.friction_model == "karnopp"  # sliding: the pipe's own weakening law
    mu = sliding(omega * cfg.pipe.tool_joint_od_m / 2, cfg.pipe.static_friction_ratio, 1.0,
                 cfg.pipe.weakening_speed_m_s)
    n = cfg.string.elements
    damping = couette_per_length(cfg.well.mud_viscosity_pa_s, cfg.pipe.od_m / 2, cfg.well.hole_diameter_m / 2)
    pipe = float(fr.sum()) * mu + damping * cfg.pipe.length_m * omega
    b = cfg.bit
    bit = bit_torque(omega, b.wob_n, b.b0_m, b.b1_s_rad, b.b2_s_rad, b.b3_s2_rad2)
    bha = sim.equivalent.ct * omega + snap["wall_torque_n_m"] + bit
    assert n == 200 and cfg.string.scheme == "characteristics"  # the shipped default (MODEL.md 7.4)
    assert snap["surface_torque_n_m"] == pytest.approx(pipe + bha, rel=1e-6)
    assert snap["pipe_torque_n_m"] == pytest.approx(float(fr.sum()) * mu, rel=1e-9)


@pytest.mark.parametrize("model", ["soft", "stiff"])
def test_element_friction_sums_to_the_torque_drag_loss(model):
    cfg = load_torsional(overrides={"pipe.torque_drag_model": model, "string.elements": 37})
    fr = element_friction(cfg, 20e3)
    p = cfg.pipe
    res = torque_drag(survey_for(cfg), wob_n=20e3, bit_torque_n_m=0.0, mu=p.friction_open_hole, model=model,
                      mu_cased=p.friction_cased, casing_shoe_md_m=cfg.well.casing_shoe_md_m,
                      pipe_od_m=p.od_m, pipe_id_m=p.id_m, tool_joint_od_m=p.tool_joint_od_m,
                      joint_length_m=p.joint_length_m, steel_density_kg_m3=p.density_kg_m3,
                      mud_density_kg_m3=cfg.well.mud_density_kg_m3, youngs_modulus_pa=cfg.bha.youngs_modulus_pa)
    assert fr.shape == (37,) and (fr >= 0).all()
    assert fr.sum() == pytest.approx(res.torque_loss_n_m, rel=1e-9)
    assert fr[:10].sum() < 0.02 * fr.sum()  # the vertical top (kick-off at 2800 m) carries almost none


def test_wob_change_recomputes_the_element_loads():
    sim = Simulator(load_torsional(overrides={"sim.initial_state": "rest"}))
    before = sim.snapshot().torque_loss_n_m
    sim.set_commands(wob_n=60e3)
    p = sim.kernel_arrays()[2]
    n = int(p[R.P_NEL])
    friction = p[D.offsets(n)[3]:D.offsets(n)[3] + n]
    assert friction.sum() == pytest.approx(element_friction(sim.config, 60e3).sum(), rel=1e-12)
    assert sim.snapshot().torque_loss_n_m != before


def test_buoyed_modal_gravity_load():
    cfg = make_config(**{"bha.lateral_load": "buoyed_modal", "well.inclination_deg": 90.0})
    b, w = cfg.bha, cfg.well
    area = math.pi / 4 * (b.collar_od_m**2 - b.collar_id_m**2)
    modal = 2 / math.pi * (b.density_kg_m3 - w.mud_density_kg_m3) * G_ACC * area * b.length_m
    assert Simulator(cfg).equivalent.weight_lat == pytest.approx(modal)
    assert modal == pytest.approx(15.70e3, rel=1e-3)
    paper = Simulator(make_config(**{"well.inclination_deg": 90.0})).equivalent.weight_lat
    assert paper == pytest.approx(20.85e3, rel=1e-3) and 1 - modal / paper == pytest.approx(0.247, abs=0.005)


def test_exact_couette_damping():
    # 5-in pipe in an 8.5-in hole, 0.2 Pa s: the exact laminar value is 2.5x the thin-gap one
    exact = couette_per_length(0.2, 0.127 / 2, 0.2413 / 2)
    thin = math.pi * 0.2 * 0.127**3 / (2 * (0.2413 - 0.127))
    assert exact == pytest.approx(0.0140, abs=5e-5) and thin == pytest.approx(0.0056, abs=5e-5)


def test_off_bottom_start_follows_the_rig_procedure():
    cfg = load_torsional(overrides={"sim.initial_state": "off_bottom", "sim.spinup_s": 4.0, "sim.off_bottom_s": 2.0,
                                    "sim.wob_ramp_s": 4.0, "sim.duration_s": 20.0})
    sim = Simulator(cfg)
    speed, wob = cfg.drive.rotary_speed_rpm * math.pi / 30, cfg.bit.wob_n
    seen = []
    for _ in range(1200):  # 12 s in 10-ms ticks
        assert sim.step(10).ok
        seen.append((sim.t_s, *sim.commands[:2]))
    t, u_speed, u_wob = np.array(seen).T
    assert np.all(np.diff(u_speed) >= 0) and np.all(np.diff(u_wob) >= 0)
    assert u_wob[t <= 6.0].max() == 0.0 and u_speed[t < 3.9].max() < speed
    assert u_speed[np.searchsorted(t, 4.0)] == pytest.approx(speed)
    assert u_wob[np.searchsorted(t, 8.0)] == pytest.approx(0.5 * wob, rel=0.01)
    assert u_wob[-1] == wob and procedure_end_s(cfg.sim) == 10.0
    assert np.array_equal(sim.commands[:2], sim.targets[:2])
    np.testing.assert_allclose(off_bottom_commands(np.array([0.0, 2.0, 7.0]), speed, wob, cfg.sim),
                               ([0.0, speed / 2, speed], [0.0, 0.0, wob / 4]))


def test_lumped_model_is_the_seed_model_unchanged():
    # the same Simulator under string.model = lumped packs no elements and steps the 9-entry state
    sim = Simulator(make_config())
    assert sim.snapshot().state.shape == (R.N_STATE,) and sim.kernel_arrays()[2][R.P_NEL] == 0
    assert sim.equivalent.J == pytest.approx(282.0, abs=1.0)


def _metrics(inc: int, rpm: float, n: int):
    cfg = load_torsional(overrides={"well.survey": WELLS[inc], "well.inclination_deg": float(inc),
                                    "drive.rotary_speed_rpm": rpm, "string.elements": n, "sim.initial_state": "rest"})
    res = run_offline(cfg, 60.0)
    assert not res.fault
    last = res.t > 40.0
    return res.vibration, float(res.column("surface_torque_n_m")[last].mean())


@pytest.mark.parametrize("inc,rpm", [(65, 100.0), (25, 150.0)])
def test_default_element_count_is_converged(inc, rpm):
    n = load_torsional().string.elements
    (v1, t1), (v2, t2) = _metrics(inc, rpm, n), _metrics(inc, rpm, 2 * n)
    assert abs(v1["stuck_fraction"] - v2["stuck_fraction"]) <= 0.05
    assert abs(v1["severity"] - v2["severity"]) <= 0.05
    assert t1 == pytest.approx(t2, rel=0.01)
    # and the distributed string drills these cases without sticking (the lumped model sticks 45 % / 25 %)
    assert v1["stuck_fraction"] == 0.0


def test_default_discretisation_is_converged_in_stick_slip():
    """Issue 17 item 4 in stick-slip (MODEL.md 7.4): 65 deg, 40 rpm from rest, 180 s, the classifier on the last
    60 s (nine stick-slip cycles; a 20-s window holds three and its severity moves with the phase it cuts): the
    default N and 2N give the same regime and stuck fractions and severities within 0.05, and the bit is held
    for a real share of the time (not a creep)."""
    out = []
    for n in (load_torsional().string.elements, 2 * load_torsional().string.elements):
        cfg = load_torsional(overrides={"drive.rotary_speed_rpm": 40.0, "string.elements": n,
                                        "sim.initial_state": "rest", "vibration.window_s": 60.0})
        res = run_offline(cfg, 180.0)
        assert not res.fault
        out.append(res.vibration)
    (a, b) = out
    assert a["regime"] == b["regime"] == "stick_slip"
    assert abs(a["stuck_fraction"] - b["stuck_fraction"]) <= 0.05 and a["stuck_fraction"] > 0.1
    assert abs(a["severity"] - b["severity"]) <= 0.05


@pytest.mark.parametrize("mode", ["pi", "torque"])
def test_drive_modes_act_on_the_top_element(mode):
    cfg = load_torsional(overrides={"drive.mode": mode, "sim.initial_state": "steady"})
    sim = Simulator(cfg)
    if mode == "torque":  # hold the steady surface torque: the string keeps turning at the set speed
        sim.set_commands(top_drive_torque_n_m=sim.snapshot()["surface_torque_n_m"])
    omega = sim.targets[R.U_SPEED]
    for _ in range(100):  # 10 s
        assert sim.step(100).ok
        snap = sim.snapshot()
        assert abs(snap["motor_torque_n_m"]) <= cfg.drive.torque_limit_n_m + 1e-6
    assert snap["w_td_rad_s"] == pytest.approx(omega, rel=0.01)
    assert snap.element_speeds_rad_s[0] == pytest.approx(omega, rel=0.01)
    spring0 = D.spring_torques(sim.kernel_arrays()[0], sim.kernel_arrays()[2])[0]
    assert snap["surface_torque_n_m"] == pytest.approx(spring0, rel=1e-12)  # the top spring loads the drive
