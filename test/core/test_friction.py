"""True stick (Karnopp stick band, MODEL.md 3.5): a held contact stays at zero speed below its static limit, breaks
away when the load crosses it, and the energy books balance through stick and slip."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.bit_rock import bit_torque
from drill_twin.core.simulator import Simulator

from core_helpers import load_torsional

N_EL = 10
T_Z = 10_000.0  # N m, spread evenly over the elements without a survey


def _creep_case(model: str, omega: float) -> Simulator:
    """A 10-element string on no survey with a fixed T_z, at rest, the top drive turning slowly at ``omega``."""
    cfg = load_torsional(overrides={"well.survey": "", "pipe.torque_loss_n_m": T_Z, "string.elements": N_EL,
                                    "string.scheme": "chain",  # the chain's stick band (test_characteristics: nodes)
                                    "sim.initial_state": "rest", "contact.friction_model": model,
                                    "drive.rotary_speed_rpm": omega * 30.0 / math.pi,
                                    "drive.mode": "speed"})  # the top turns at exactly omega: k_0 omega t loads it
    return Simulator(cfg)


def _capacity(sim: Simulator) -> float:
    """Static capacity [N m] of the top element: rho_s T_0 + the mud's torque at the band's edge."""
    cfg = sim.config
    p = sim.kernel_arrays()[2]
    oc = D.offsets(N_EL)[2]
    band_w = cfg.contact.stick_band_m_s / (cfg.pipe.tool_joint_od_m / 2.0)
    return cfg.pipe.static_friction_ratio * T_Z / N_EL + p[oc] * band_w


def test_a_held_element_stays_at_zero_until_the_load_crosses_its_static_limit():
    omega = 0.09  # rad/s: the top spring's torque k_0 * omega * t rises slowly
    sim = _creep_case("karnopp", omega)
    k0 = float(D.string_elements(sim.config).stiffness_n_m_rad[0])
    t_cross = _capacity(sim) / (k0 * omega)  # the top element holds while k_0 theta_td < capacity
    dt = sim.config.sim.dt_s
    assert 1.0 < t_cross < 4.0
    w0 = R.N_STATE + N_EL
    speeds = []
    while sim.t_s < t_cross + 5 * dt:
        assert sim.step(1).ok
        speeds.append((sim.t_s, sim.snapshot().state[w0]))
    t, w = np.array(speeds).T
    held = t <= t_cross - dt
    assert np.abs(w[held]).max() <= 1e-6  # no creep: exactly held (0.0 here)
    assert held.sum() > 1000
    first_free = int(np.argmax(np.abs(w) > 1e-9))
    assert abs(t[first_free] - t_cross) <= dt  # breaks away within one step of crossing mu_s N
    assert (np.diff(w[first_free:]) > 0).all()  # and keeps accelerating (the static/dynamic drop)


def test_the_regularised_law_creeps_where_karnopp_holds():
    sim = _creep_case("regularised", 0.09)
    sim.step(1000)  # 1 s: the load is half the static limit
    w = sim.snapshot().element_speeds_rad_s
    assert w[0] > 1e-3  # the ramp below v_st carries the load only by moving


def test_a_stuck_bha_holds_on_the_bit_and_rolls_without_slip_on_the_wall():
    """The BHA at rest on the low side. Below the bit's holding torque (Eq. 14 at the band's edge) its rotation
    and slip stay at zero; above it the wall friction can only hold the slip, whose lateral component the BHA's
    lateral stiffness must carry: the BHA rolls on the wall without slipping (v_r' = 0) until it slips."""
    cfg = load_torsional(overrides={"well.survey": "", "pipe.torque_loss_n_m": 0.0, "string.elements": N_EL,
                                    "sim.initial_state": "rest", "bha.eccentricity_m": 0.0})
    s, u, p, _ = Simulator(cfg).kernel_arrays()
    ds, o = np.zeros_like(s), np.zeros(R.N_OUT)
    wob = u[R.U_WOB]
    R.bha_rhs(s, u, p, 0.0, 0.0, ds, o, wob, 0.0)
    assert o[R.O_CONTACT] == 1.0 and o[R.O_FN] > 0.0
    cap_bit = bit_torque(p[R.P_DV] / p[R.P_R], u[R.U_WOB], p[R.P_B0], p[R.P_B1], p[R.P_B2], p[R.P_B3])
    cap_wall = p[R.P_MUS] * o[R.O_FN] * p[R.P_R]
    assert cap_bit > 100.0 and cap_wall > 0.5 * cap_bit
    for torque in (0.2 * cap_bit, 0.99 * cap_bit):
        R.bha_rhs(s, u, p, torque, 0.0, ds, o, wob, 0.0)
        assert abs(ds[R.S_W]) <= 1e-12 * torque / p[R.P_J] and abs(ds[R.S_VX]) <= 1e-12
        assert o[R.O_TBIT] == pytest.approx(torque, rel=1e-12)  # the bit carries it all
    R.bha_rhs(s, u, p, 1.4 * cap_bit, 0.0, ds, o, wob, 0.0)
    slip_rate = -(-1.0) * ds[R.S_VX] + p[R.P_R] * ds[R.S_W]  # v_r' at x = 0 on the low side (n = (0, -1))
    assert ds[R.S_W] > 0.01 * cap_bit / p[R.P_J] and abs(slip_rate) <= 1e-9 * ds[R.S_W] * p[R.P_R]
    assert abs(o[R.O_FT]) <= cap_wall / p[R.P_R]
    R.bha_rhs(s, u, p, 3.0 * (cap_bit + cap_wall), 0.0, ds, o, wob, 0.0)
    assert o[R.O_FT] == pytest.approx(cap_wall / p[R.P_R], rel=1e-12)  # it slips at mu_s F_n


def _bha_terms(s, u, sim, o) -> tuple[float, float]:
    """(power of Eq. 6's bit-torque-dependent k_r, whose non-potential part acts as a generalised force; the BHA's
    dissipated power: mud, wall friction, contact damping, lateral drag, bit) [W] at state ``s`` with the kernel's
    outputs ``o`` there."""
    cfg, eq = sim.config, sim.equivalent
    x, y, vx, vy, w = s[R.S_X], s[R.S_Y], s[R.S_VX], s[R.S_VY], s[R.S_W]
    r = math.hypot(x, y)
    pen = r - eq.delta
    vn = (x * vx + y * vy) / r if r > 0 else 0.0
    contact = o[R.O_FN] * vn - (cfg.contact.stiffness_n_m * pen * vn if pen > 0 else 0.0)
    return ((eq.kr(u[R.U_WOB]) - o[R.O_KR]) * (x * vx + y * vy),
            eq.ct * w * w + o[R.O_FT] * o[R.O_VR] + contact + eq.cb * math.hypot(vx, vy) ** 3 + o[R.O_TBIT] * w)


def _powers(s, u, p, sim, ds, o):
    """(drive power, dissipated power) [W] at state ``s``: every non-conservative term of the kernel."""
    n = N_EL_E
    D.rhs(s, u, p, ds, o)
    springs = D.spring_torques(s, p)
    w_el = s[R.N_STATE + n:]
    j_el = p[D.P_EL:D.P_EL + n]
    resist = springs[:-1] - springs[1:] - j_el * ds[R.N_STATE + n:]  # each element's friction + mud torque
    generalised, bha = _bha_terms(s, u, sim, o)
    return springs[0] * s[R.S_WTD] + generalised, float(np.dot(resist, w_el)) + bha


N_EL_E = 20


def _energy(s, sim):
    """The chain's energy [J]: the BHA's (_bha_energy), the elements' 1/2 J w^2 and the springs' 1/2 k dtheta^2."""
    n = N_EL_E
    el = D.string_elements(sim.config)
    angles = np.concatenate(([s[R.S_TD]], s[R.N_STATE:R.N_STATE + n], [s[R.S_PHI]]))
    return (_bha_energy(s, sim) + 0.5 * float(np.sum(el.inertia_kg_m2 * s[R.N_STATE + n:] ** 2))
            + 0.5 * float(np.sum(el.stiffness_n_m_rad * np.diff(angles) ** 2)))


def test_energy_balance_through_stick_and_slip():
    """Drive work = friction + damping dissipation + change of energy over 10 s of stick-slip, to 1e-4 of the
    work. The powers are integrated with the RK4 weights of the very stages the kernel evaluates (a replica of
    integrate.rk4_step, checked against the simulator state by state)."""
    cfg = load_torsional(overrides={"string.elements": N_EL_E, "sim.initial_state": "rest", "string.scheme": "chain",
                                    "drive.rotary_speed_rpm": 30.0,
                                    "drive.mode": "speed"})  # the replica's drive work: the ideal drive's
    sim = Simulator(cfg)
    s, u, p, _ = sim.kernel_arrays()
    dt = cfg.sim.dt_s
    n_state = s.shape[0]
    ds, o = np.zeros(n_state), np.zeros(R.N_OUT)
    e0, work, diss = _energy(s, sim), 0.0, 0.0
    stuck_steps = slipping_steps = 0
    s[R.S_WTD] = u[R.U_SPEED]
    for step in range(10_000):
        k, pw = [], []
        for c in (0.0, 0.5, 0.5, 1.0):
            st = s + c * dt * k[-1] if k else s.copy()
            pw.append(_powers(st, u, p, sim, ds, o))
            k.append(ds.copy())
        s = s + dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        work += dt / 6.0 * (pw[0][0] + 2 * pw[1][0] + 2 * pw[2][0] + pw[3][0])
        diss += dt / 6.0 * (pw[0][1] + 2 * pw[1][1] + 2 * pw[2][1] + pw[3][1])
        w_el = s[R.N_STATE + N_EL_E:]
        stuck_steps += int((np.abs(w_el) <= 1e-6).sum())
        slipping_steps += int((np.abs(w_el) > 0.5).sum())
        if step % 2500 == 2499:  # the replica is the kernel: same states as the simulator
            sim.step(2500)
            np.testing.assert_allclose(s, sim.kernel_arrays()[0], rtol=1e-9, atol=1e-9)
    balance = work - diss - (_energy(s, sim) - e0)
    assert stuck_steps > 1000 and slipping_steps > 1000, "the run must hold and release elements"
    assert work > 1e4
    assert abs(balance) <= 1e-4 * work, (balance, work)


def _first_torsional_period_s(cfg, j_bha: float) -> float:
    """First period [s] of the continuous shaft, top fixed, BHA inertia at the bottom: tan(wL/c) = G J_p/(c J w)."""
    from scipy.optimize import brentq

    p = cfg.pipe
    jp = math.pi / 32 * (p.od_m**4 - p.id_m**4)
    c = math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
    f = lambda w: math.tan(w * p.length_m / c) - p.shear_modulus_pa * jp / (c * j_bha * w)  # noqa: E731
    return 2 * math.pi / brentq(f, 1e-9 * c / p.length_m, (0.5 * math.pi - 1e-9) * c / p.length_m)


def test_stick_slip_period_against_the_first_torsional_period():
    """The shipped 65-degree well at 40 rpm from rest: the bit sticks (speed <= 1e-6 rad/s) and slips. The period
    of the bit speed's oscillation (its spectral peak over 40-100 s) against the string's first torsional period is
    printed for the record (MODEL.md 7.5): field data put the stick-slip period above the natural one; this model's
    is close to it (short stick phases), and the test pins it between 0.8 and 3 natural periods."""
    cfg = load_torsional(overrides={"sim.initial_state": "rest", "drive.rotary_speed_rpm": 40.0})
    sim = Simulator(cfg)
    t, w = [], []
    for _ in range(10000):  # 100 s in 10-ms samples (the shipped PI drive's start holds the bit from ~60 s on)
        assert sim.step(10).ok
        t.append(sim.t_s)
        w.append(sim.snapshot()["w_rad_s"])
    t, w = np.array(t), np.array(w)
    assert (np.abs(w[t > 40.0]) <= 1e-6).any(), "the bit must stick"
    late = w[t > 40.0] - w[t > 40.0].mean()
    spectrum = np.abs(np.fft.rfft(late * np.hanning(late.size)))
    freq = np.fft.rfftfreq(late.size, 0.01)
    band = freq > 0.05  # above the drift of a 60-s record
    period = 1.0 / freq[band][np.argmax(spectrum[band])]
    natural = _first_torsional_period_s(cfg, sim.equivalent.J)
    print(f"stick-slip period {period:.2f} s, first torsional period {natural:.2f} s, ratio {period / natural:.2f}")
    assert 0.8 * natural < period < 3.0 * natural


def _bha_energy(s, sim) -> float:
    """The BHA's kinetic and potential energy [J] (Eq. 3; the wall's spring) at kernel state ``s``."""
    cfg, eq = sim.config, sim.equivalent
    x, y, phi, vx, vy, w = (s[R.S_X], s[R.S_Y], s[R.S_PHI], s[R.S_VX], s[R.S_VY], s[R.S_W])
    e = cfg.bha.eccentricity_m
    kin = 0.5 * eq.J * w**2 + 0.5 * eq.m * ((vx - e * w * math.sin(phi))**2 + (vy + e * w * math.cos(phi))**2)
    pen = max(0.0, math.hypot(x, y) - eq.delta)
    return kin + (0.5 * eq.kr(sim.commands[R.U_WOB]) * (x * x + y * y) + eq.weight_lat * (y + e * math.sin(phi))
                  + 0.5 * cfg.contact.stiffness_n_m * pen**2)


def _bha_powers(s, u, p, sim, ds, o, z: float, sw: int) -> tuple[float, float]:
    """(power the line delivers to the BHA, power the BHA dissipates) [W] at RK4 stage state ``s`` of the
    characteristics scheme: the line torque Z (2 f - w_BHA) with the held arriving wave f (rhs_wave's)."""
    D.rhs(s, u, p, ds, o)
    generalised, diss = _bha_terms(s, u, sim, o)
    return z * (2.0 * s[sw + D.WS_ADN] - s[R.S_W]) * s[R.S_W] + generalised, diss


def test_energy_balance_of_the_characteristics_scheme_through_stick_and_slip():
    """The default scheme (MODEL.md 7.7) over 10 s from rest at 100 rpm (the nodes held until the start's front
    releases them, then slipping; the bit held, then turning up to ~20 rad/s): the drive's work =
    the nodes' friction and mud dissipation + the BHA's dissipation + the change of the lines' energy
    Z dt sum(f^2 + g^2) and of the BHA's, to 1e-4 of the work. The top's work and the nodes' dissipation are the
    lines' own books; the BHA's powers are integrated with the RK4 weights of the kernel's stages (a replica of
    integrate.advance's step, checked against the simulator state by state)."""
    from drill_twin.core import drive_control as DC

    cfg = load_torsional(overrides={"string.elements": N_EL_E, "sim.initial_state": "rest",
                                    "drive.rotary_speed_rpm": 100.0, "drive.mode": "speed"})
    assert cfg.string.scheme == "characteristics"
    sim = Simulator(cfg)
    s, u, p, c = sim.kernel_arrays()
    dt, n = cfg.sim.dt_s, N_EL_E
    pw = int(p[R.P_WAVE])
    z, cells = p[pw], int(p[pw + 1])
    sw = R.N_STATE + 2 * n
    d0 = sw + D.WS_FR + 2 * n + 1
    oc = D.offsets(n)[2]
    ad, au, slot = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1, dtype=np.int64)
    ds, o, ue = np.zeros(s.shape[0]), np.zeros(R.N_OUT), np.zeros(R.N_INPUT)

    def lines(st):
        return z * dt * float(np.sum(st[d0:d0 + 2 * cells] ** 2))

    e0 = lines(s) + _bha_energy(s, sim)
    work = diss = coupling = bha_max = 0.0
    stuck_steps = slipping_steps = 0
    for step in range(10_000):
        DC.drive_inputs(s, u, p, c, dt, ue, True)
        D.wave_arrivals(s, p, ad, au, slot)
        s[R.S_WTD] = ue[R.U_SPEED]  # the kinematic drive
        k, pows = [], []
        for a in (0.0, 0.5, 0.5, 1.0):
            st = s.copy()
            if k:
                st[:R.N_STATE] = s[:R.N_STATE] + a * dt * k[-1][:R.N_STATE]
            pows.append(_bha_powers(st, ue, p, sim, ds, o, z, sw))
            k.append(ds.copy())
        s[:R.N_STATE] += dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])[:R.N_STATE]
        # the BHA's RK4-integrated powers: what it received from the line and what it dissipated
        received = dt / 6.0 * (pows[0][0] + 2 * pows[1][0] + 2 * pows[2][0] + pows[3][0])
        diss += dt / 6.0 * (pows[0][1] + 2 * pows[1][1] + 2 * pows[2][1] + pows[3][1])
        D.wave_step(s, p, dt, ad, au, slot, np.empty(0))  # (no axial string: no capacities)
        w_td, w_el = s[R.S_WTD], s[R.N_STATE + n:R.N_STATE + 2 * n]
        work += z * dt * w_td * (w_td - 2.0 * au[0])  # into the top line: (w_td - g)^2 - g^2 per cell
        diss += dt * float(np.dot(w_el, s[sw + D.WS_FR:sw + D.WS_FR + n] + p[oc:oc + n] * w_el))
        # what the bottom line gave up, against what the BHA's step received from it: the ends' coupling error
        coupling += z * dt * (ad[n] ** 2 - (s[R.S_W] - ad[n]) ** 2) - received
        c[DC.C_TMEAS] = o[R.O_TSURF]
        bha_max = max(bha_max, abs(s[R.S_W]))
        stuck_steps += int((w_el == 0.0).sum())
        slipping_steps += int((np.abs(w_el) > 0.5).sum())
        if step % 2500 == 2499:  # the replica is the kernel: same states as the simulator
            sim.step(2500)
            np.testing.assert_allclose(s, sim.kernel_arrays()[0], rtol=1e-9, atol=1e-9)
    balance = work - diss - (lines(s) + _bha_energy(s, sim) - e0)
    print(f"characteristics energy: work {work:.6e} J, balance {balance:.3e} J ({balance / work:.2e} of the work), "
          f"of which the BHA end's coupling {coupling:.3e} J; BHA up to {bha_max:.2f} rad/s")
    assert stuck_steps > 1000 and slipping_steps > 1000, "the run must hold and release nodes"
    assert bha_max > 1.0, "the BHA must turn: its end's coupling is part of the books"
    assert work > 1e4
    assert abs(balance) <= 1e-4 * work, (balance, work, coupling)


def test_exp_step_matches_the_exponential_to_a_few_ulps():
    """friction.exp_step (the node solve's exponential after Newton's first step) against math.exp: on both
    sides of its series bound, for steps up and down and for tiny and ordinary e. The reference e^-(x + d) carries
    the rounding of x + d times the condition number x + d, so the bound is relative to that."""
    from drill_twin.core.friction import EXP_STEP_SERIES, exp_step

    for x in (0.0, 0.3, 2.0, 17.0, 39.0):
        e = math.exp(-x)
        for d in (0.0, 1e-12, -1e-9, 3e-6, -2e-4, EXP_STEP_SERIES, -EXP_STEP_SERIES, 1.5e-3, -0.4, 2.0):
            exact = math.exp(-(x + d))
            err = abs(exp_step(e, d) - exact) / exact
            assert err <= 4e-16 * (2.0 + abs(x + d)), (x, d, err)


def test_the_linear_root_passes_the_solves_own_test():
    """distributed.node_solve takes the linear root (the dynamic friction, the weakening dropped) without iterating
    where g x >= friction.linear_root_from(rho_s): its residual tf (rho_s - 1) e^(-g x) is there within the solve's
    convergence test, and the iterated root (the bound moved to 40, as before session 14) is the same within that
    tolerance. Below the bound the residual of the linear root exceeds 1e-12 rho_s tf (the test's floor): the bound
    is not looser than it needs to be."""
    import numpy as np

    from drill_twin.core.distributed import node_solve
    from drill_twin.core.friction import SOLVE_TOL, WEAKENING_GONE, linear_root_from

    p = np.zeros(64)
    rng = np.random.default_rng(3)
    assert linear_root_from(1.0) == 0.0
    assert linear_root_from(7.0 / 6.0) == pytest.approx(25.68, abs=0.01)  # the shipped pipe's ratio
    for rho_s in (1.05, 7.0 / 6.0, 1.5, 2.0):
        lin = linear_root_from(rho_s)
        assert 20.0 < lin < WEAKENING_GONE
        for _ in range(200):
            z2, tf, c, g = 1020.0, rng.uniform(50.0, 2000.0), rng.uniform(0.0, 20.0), rng.uniform(2.0, 8.0)
            x_target = rng.uniform(0.9, 1.3) * lin / g  # the linear root on both sides of the bound
            wf = (x_target * (z2 + c) + tf) / z2
            inv = 1.0 / (z2 + c)
            x_lin = (z2 * wf - tf) * inv  # as node_solve forms it
            w, f = node_solve(wf, x_lin, 0.0, tf, c, z2, inv, rho_s, g, lin, 0.0, True, p)
            tol = SOLVE_TOL * (z2 * wf + rho_s * tf)
            residual = tf * (rho_s - 1.0) * math.exp(-g * x_lin)
            w_iter, _ = node_solve(wf, x_lin, 0.0, tf, c, z2, inv, rho_s, g, WEAKENING_GONE, 0.0, True, p)
            if g * x_lin >= lin:
                assert w == x_lin and f == tf
                assert residual <= tol
                assert abs(w_iter - w) * (z2 + c) <= 2.0 * tol
            else:
                assert residual > SOLVE_TOL * rho_s * tf
                assert abs(z2 * (wf - w) - c * w - f) <= tol  # the iterated root


def test_the_node_solves_roots_satisfy_their_balances():
    """The node solves (distributed.node_solve, node_solve_axial and the axial kick's Newton, axial_kick_newton)
    take a Newton step as the root without a confirming evaluation where friction.newton_accepts: the roots must
    still satisfy their balances, evaluated here independently with the friction law at the returned speed, to
    twice the solves' convergence test (SOLVE_TOL of the balance's scale; node_solve_axial's closed form for a slow
    axial speed to its own 4e-9 of the friction), and the friction returned must be that law's there to the same.
    Cases from near stick to beyond the weakening, the start near the root (the last step's speed and its friction,
    as in the kernel) and far from it, axial sliding from none to faster than the rotation."""
    import numpy as np

    from drill_twin.core.distributed import axial_kick_newton, node_solve, node_solve_axial
    from drill_twin.core.friction import SOLVE_TOL, linear_root_from

    p = np.zeros(64)
    rng = np.random.default_rng(5)
    rho_s, vwp, rtj = 7.0 / 6.0, 0.02, 0.08
    lin = linear_root_from(rho_s)
    g = rtj / vwp

    def sl(sp):
        return 1.0 + (rho_s - 1.0) * math.exp(-sp / vwp)

    worst = [0.0, 0.0, 0.0]
    for _ in range(3000):
        z2, tf, c = 1020.0, rng.uniform(50.0, 2000.0), rng.uniform(0.0, 20.0)
        inv = 1.0 / (z2 + c)
        x_root = rng.uniform(0.01, 1.2) * lin / g  # the sliding speed from near stick to beyond the weakening
        wf = (x_root * (z2 + c) + tf * sl(x_root * rtj)) / z2
        w_prev = x_root * (1.0 + rng.choice([1e-4, 1e-3, 1e-2, 0.3]) * rng.uniform(-1.0, 1.0))
        tol = SOLVE_TOL * (z2 * wf + rho_s * tf)
        w, f = node_solve(wf, w_prev, tf * sl(w_prev * rtj), tf, c, z2, inv, rho_s, g, lin, 0.0, True, p)
        if z2 * wf > rho_s * tf:  # (else it holds: the static friction takes the load)
            law = tf * sl(w * rtj)
            worst[0] = max(worst[0], abs(z2 * (wf - w) - c * w - law) / tol, abs(f - law) / tol)
        va = x_root * rtj * rng.choice([0.0, 1e-3, 0.03, 0.3, 2.0]) * rng.uniform(-1.0, 1.0)
        sp = math.hypot(w_prev * rtj, va)
        w, f = node_solve_axial(wf, w_prev, tf * sl(sp) * w_prev * rtj / sp, tf, -1.0, va, c, z2, inv, rho_s, rtj, vwp,
                                lin, 0.0, True, p)
        y = w * rtj
        sp = math.hypot(y, va)
        law = tf * sl(sp) * y / sp
        # (with va^2 <= 1e-4 y^2 the solve's closed form, whose expansion leaves < 4e-9 tf: MODEL.md 9.9)
        bound = tol + (4e-9 * tf if va * va <= 1.01e-4 * y * y else 0.0)
        worst[1] = max(worst[1], abs(z2 * (wf - w) - c * w - law) / bound, abs(f - law) / bound)
        cap, ka = tf / rtj, rng.uniform(2e5, 2e6)
        aq = rng.uniform(1.0, 3.0) * rho_s * cap
        y = x_root * rtj
        v = axial_kick_newton(aq, ka, y, cap, rho_s, vwp, lin * vwp, aq / ka * rng.uniform(0.0, 1.0))
        sp = math.hypot(y, v)
        tol_k = SOLVE_TOL * (aq + rho_s * cap)
        worst[2] = max(worst[2], abs(aq - ka * v - cap * sl(sp) * v / sp) / tol_k)
    print("worst residuals / test: node_solve %.2f, node_solve_axial %.2f, axial kick %.2f" % tuple(worst))
    assert max(worst) <= 2.0
