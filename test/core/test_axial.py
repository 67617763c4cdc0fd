"""The axial string, the hoist and the drag bit (docs/MODEL.md 9): wave travel, frequencies, hook loads, the RGD
bit's closed forms and lift-off. Each assertion compares the kernel with a result computed apart from it."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drill_twin.core import axial as AX
from drill_twin.core import axial_string as AXS
from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.coupling import survey_for
from drill_twin.core.errors import ParameterError
from drill_twin.core.integrate import advance
from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.core.simulator import Simulator
from drill_twin.core.torque_drag import tripping_hook_load

AXIAL = {"hoist.mode": "block_velocity", "bit.model": "rgd", "bit.wob_n": 0.0}
#: A vertical hole without friction, mud drag or bit: the bar alone.
BAR = {**AXIAL, "well.survey": "", "well.inclination_deg": 0.0,
       "pipe.friction_cased": 0.0, "pipe.friction_open_hole": 0.0, "well.mud_viscosity_pa_s": 0.0,
       "drive.rotary_speed_rpm": 0.0, "sim.initial_state": "off_bottom", "bha.eccentricity_m": 0.0}


SCHEMES = ("chain", "characteristics")  # the torsion's scheme: the axial rows are the same chain on both (MODEL.md 9.9)


def config(**dotted) -> Config:
    return replace_dotted(Config(), {"string.scheme": "chain", **dotted})


def axial_block(sim: Simulator) -> tuple[np.ndarray, int]:
    snap = sim.snapshot()
    return snap.axial, snap.n_elements


def bar_constants(cfg: Config) -> tuple[float, float, float]:
    """(E A [N], the wave speed c_a [m/s], the BHA's axial mass [kg]) with the mud inside moving with the steel."""
    p, b, rho_m = cfg.pipe, cfg.bha, cfg.well.mud_density_kg_m3
    area = math.pi / 4 * (p.od_m**2 - p.id_m**2)
    rho_eff = p.density_kg_m3 + rho_m * (math.pi / 4 * p.id_m**2) / area
    ea = b.youngs_modulus_pa * area
    a_c = math.pi / 4 * (b.collar_od_m**2 - b.collar_id_m**2)
    m_b = (b.density_kg_m3 * a_c + rho_m * math.pi / 4 * b.collar_id_m**2) * b.length_m
    return ea, math.sqrt(b.youngs_modulus_pa / rho_eff), m_b


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_axial_wave_reaches_the_bit_after_l_over_c(scheme):
    # a stiff line (the top half element's spring then sets the hook): the block is a velocity source
    cfg = config(**BAR, **{"string.scheme": scheme, "hoist.max_block_accel_m_s2": 20.0, "hoist.lines": 24, "hoist.line_length_m": 1.0,
                           "hoist.line_diameter_m": 0.1})
    sim = Simulator(cfg)
    ea, c, _ = bar_constants(cfg)
    sim.set_commands(block_velocity_m_s=-0.05)  # pick up
    t, vb = [], []
    ax, n = axial_block(sim)
    for _ in range(1500):
        assert sim.step(1).ok
        ax, _ = axial_block(sim)
        t.append(sim.t_s)
        vb.append(ax[2 * n + AX.AS_VB])
    vb = np.array(vb)
    arrival = t[int(np.argmax(vb < -0.05))]  # the BHA reaches the block's speed: half of the doubled front
    print(f"arrival {arrival:.4f} s, L/c_a {cfg.pipe.length_m / c:.4f} s")
    assert vb.min() < -0.08  # the front doubles at the free end
    dl = cfg.pipe.length_m / cfg.string.elements
    # the front of a lumped chain spreads over a few element travel times (measured 20 ms late at N = 100), and the
    # BHA mass adds ln 2 m_b/Z = 7 ms to its half point
    assert abs(arrival - cfg.pipe.length_m / c) <= 2 * dl / c + 0.01


def _axial_jacobian(sim: Simulator) -> np.ndarray:
    s0, u, p, _ = sim.kernel_arrays()
    n = int(p[R.P_NEL])
    sa = int(D.axial_start(p))
    idx = list(range(sa, sa + 2 * n)) + [sa + 2 * n + AX.AS_ZB, sa + 2 * n + AX.AS_VB]
    jac = np.zeros((len(idx), len(idx)))
    for col, j in enumerate(idx):
        out = []
        for sign in (1.0, -1.0):
            s = s0.copy()
            s[j] += sign * 1e-7
            ds, o = np.zeros_like(s), np.zeros(R.N_OUT)
            D.rhs(s, u, p, ds, o)
            out.append(ds[idx])
        jac[:, col] = (out[0] - out[1]) / 2e-7
    return jac


def _axial_step_frequencies(sim: Simulator) -> np.ndarray:
    """The axial string's angular frequencies [rad/s] of the kernel's own step (integrate.advance, one step): the
    eigenvalues mu of the step map over the elements' and the BHA's axial rows, by central differences, as
    |arg mu| / dt (the characteristics scheme's elements take a symplectic Euler step, MODEL.md 9.9)."""
    s0, u, p, c0 = sim.kernel_arrays()
    vstate, vblocks, pv = sim._monitor.arrays
    dt = sim.config.sim.dt_s
    n = int(p[R.P_NEL])
    sa = int(D.axial_start(p))
    idx = list(range(sa, sa + 2 * n)) + [sa + 2 * n + AX.AS_ZB, sa + 2 * n + AX.AS_VB]
    step = np.zeros((len(idx), len(idx)))
    o = np.zeros(R.N_OUT)
    for col, j in enumerate(idx):
        out = []
        for sign in (1.0, -1.0):
            s, c = s0.copy(), c0.copy()
            s[j] += sign * 1e-7
            status, _ = advance(s, u, p, c, dt, 1, o, 0, vstate.copy(), vblocks.copy(), pv, False)
            assert status == 0
            out.append(s[idx])
        step[:, col] = (out[0] - out[1]) / 2e-7
    mu = np.linalg.eigvals(step)
    return np.sort(np.abs(np.angle(mu[mu.imag > 1e-12])) / dt)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_first_three_axial_frequencies_match_the_continuous_bar(scheme):
    """The string's rates (the chain: the Jacobian of distributed.rhs) and, on the characteristics scheme, whose
    elements the wave step integrates, the kernel's step itself."""
    cfg = config(**BAR, **{"string.scheme": scheme})
    sim = Simulator(cfg)
    if scheme == "chain":
        lam = np.linalg.eigvals(_axial_jacobian(sim))
        discrete = np.sort(lam.imag[lam.imag > 1e-6])[:3]
    else:
        discrete = _axial_step_frequencies(sim)[:3]
    ea, c, m_b = bar_constants(cfg)
    k_l, L = AXS.line_stiffness_n_m(cfg), cfg.pipe.length_m

    def f(w):  # u = A cos(kx) + B sin(kx): EA u'(0) = k_l u(0) (the line), EA u'(L) = m_b w^2 u(L) (the BHA)
        k = w / c
        a, b = 1.0, k_l / (ea * k)
        u_l = a * math.cos(k * L) + b * math.sin(k * L)
        du_l = k * (-a * math.sin(k * L) + b * math.cos(k * L))
        return ea * du_l - m_b * w * w * u_l

    grid = np.linspace(0.05, 1.2 * discrete[2], 4000)
    vals = [f(w) for w in grid]
    exact = [brentq(f, grid[i], grid[i + 1]) for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0][:3]
    print("discrete", discrete, "exact", exact)
    np.testing.assert_allclose(discrete, exact, rtol=0.01)


def _hook_load(cfg: Config, block_velocity: float, settle_s: float, window_s: float) -> float:
    """Mean hook load [N] over ``window_s`` after ``settle_s`` with the block moving at ``block_velocity``."""
    sim = Simulator(cfg)
    sim.set_commands(block_velocity_m_s=block_velocity)
    assert sim.step(int(settle_s / cfg.sim.dt_s)).ok
    loads = []
    for _ in range(int(window_s / 0.01)):
        assert sim.step(10).ok
        loads.append(sim.snapshot().outputs[R.O_HOOK])
    return float(np.mean(loads))


#: Off bottom with room to slack off; Coulomb friction (static = dynamic, the soft-string model's one factor), else
#: the string sticks and slips axially around the sliding value (measured: +-2 % of the hook load at 0.1 m/s).
TRIP = {**AXIAL, "sim.initial_state": "off_bottom", "hoist.off_bottom_clearance_m": 10.0,
        "drive.rotary_speed_rpm": 0.0, "pipe.static_friction_ratio": 1.0}


@pytest.fixture(scope="module")
def trip_reference():
    cfg = config(**TRIP)
    ax = AXS.axial_elements(cfg, D.string_elements(cfg).depth_m, cfg.pipe.length_m / cfg.string.elements)
    p = cfg.pipe
    kw = dict(bottom_tension_n=ax.bha_gravity_n, mu=p.friction_open_hole, mu_cased=p.friction_cased,
              casing_shoe_md_m=cfg.well.casing_shoe_md_m, pipe_od_m=p.od_m, pipe_id_m=p.id_m,
              joint_length_m=p.joint_length_m, steel_density_kg_m3=p.density_kg_m3,
              mud_density_kg_m3=cfg.well.mud_density_kg_m3)
    survey = survey_for(cfg)
    return {d: tripping_hook_load(survey, direction=d, **kw) for d in ("pick_up", "slack_off", "rotating")}


@pytest.mark.parametrize("scheme", SCHEMES)
def test_hook_load_rotating_off_bottom_is_the_weight_along_the_hole(trip_reference, scheme):
    cfg = config(**{**TRIP, "drive.rotary_speed_rpm": 120.0, "string.scheme": scheme})
    got = _hook_load(cfg, 0.0, 14.0, 4.0)  # spun up (10 s) and turning off bottom
    print(f"rotating: twin {got:.0f} N, torque-drag {trip_reference['rotating']:.0f} N")
    assert got == pytest.approx(trip_reference["rotating"], rel=0.01)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("direction, speed", [("pick_up", -0.3), ("slack_off", 0.3)])
def test_tripping_hook_loads_match_the_soft_string(trip_reference, direction, speed, scheme):
    # the block must first stretch (or relax) 5000 m of pipe by the drag, ~1.5 m, before the bit moves
    got = _hook_load(config(**{**TRIP, "string.scheme": scheme}), speed, 12.0, 8.0)
    ref, rot = trip_reference[direction], trip_reference["rotating"]
    print(f"{direction}: twin {got:.0f} N, soft string {ref:.0f} N (rotating {rot:.0f} N)")
    assert abs(ref - rot) > 0.05 * rot  # the case has drag worth measuring
    assert got == pytest.approx(ref, rel=0.01)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_rotation_takes_the_drag_off_the_slack_off_hook_load(trip_reference, scheme):
    still = _hook_load(config(**{**TRIP, "string.scheme": scheme}), 0.1, 16.0, 8.0)
    turning = _hook_load(config(**{**TRIP, "drive.rotary_speed_rpm": 120.0, "sim.spinup_s": 1.0,
                                   "string.scheme": scheme}), 0.1, 16.0, 8.0)
    rot = trip_reference["rotating"]
    print(f"slack-off: still {still:.0f} N, rotating {turning:.0f} N, rotating weight {rot:.0f} N")
    assert abs(turning - rot) < 0.15 * abs(still - rot)  # v_a/|v| = 0.1/(12.6 r_tj) ~ 0.1 of the drag remains


def test_rgd_torque_in_wob_mode_is_the_closed_form():
    cfg = config(**{"hoist.mode": "wob", "bit.model": "rgd", "bit.wob_n": 60e3, "sim.initial_state": "steady",
                    "drive.mode": "speed"})
    sim = Simulator(cfg)
    assert sim.step(100).ok
    w = sim.snapshot()["w_rad_s"]
    ref = AXS.steady_cut(cfg, 60e3, w)["tob_n_m"]
    k = AXS.rgd_constants(cfg)
    assert k["wf_n"] < 60e3  # above the wear flats' threshold: the bit cuts
    assert sim.snapshot()["bit_torque_n_m"] == pytest.approx(ref, rel=1e-12)


def test_seed_bit_cannot_drill_with_the_axial_string():
    with pytest.raises(ParameterError, match="bit.model"):
        Simulator(config(**{"hoist.mode": "autodriller", "bit.model": "seed"}))
    with pytest.raises(ParameterError, match="hoist.mode"):
        Simulator(config(**{**AXIAL, "string.model": "lumped", "contact.friction_model": "regularised"}))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_lift_off_with_the_wob_setpoint_at_zero(scheme):
    cfg = config(**{"string.scheme": scheme, "hoist.mode": "autodriller", "bit.model": "rgd", "bit.wob_n": 60e3,
                    "sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0})
    sim = Simulator(cfg)
    assert sim.step(3000).ok
    assert sim.snapshot().outputs[R.O_WOB] > 30e3
    sim.set_commands(wob_n=0.0)
    assert sim.step(30000).ok
    snap = sim.snapshot()
    ax, n = snap.axial, snap.n_elements
    assert snap.outputs[R.O_WOB] == 0.0
    assert snap["bit_torque_n_m"] == 0.0
    assert ax[2 * n + AX.AS_ZB] < ax[2 * n + AX.AS_DEEP]  # the bit is above the hole bottom
    assert snap["on_bottom"] == 0.0 and snap["bit_depth_m"] < snap["hole_depth_m"]
    assert snap["rop_m_s"] == 0.0  # the last 10 s drilled nothing


@pytest.mark.parametrize("scheme", SCHEMES)
def test_rgd_steady_drilling_matches_the_closed_form(scheme):
    """Autodriller at 60 kN, 120 rpm (ideal speed drive) into a 20-MPa rock: the axial motion settles (the
    regenerative instability of the default 100-MPa rock is absent this soft; measured ROP +-3 m/h around 50) and
    the depth of cut, ROP and torque on bit are the RGD closed form's at the mean WOB and bit speed."""
    cfg = config(**{"string.scheme": scheme, "hoist.mode": "autodriller", "bit.model": "rgd", "bit.wob_n": 60e3,
                    "sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0, "drive.mode": "speed",
                    "bit.rock_strength_pa": 20e6,
                    "hoist.rop_window_s": 3.0})
    sim = Simulator(cfg)
    assert sim.step(20000).ok
    hole0 = sim.snapshot()["hole_depth_m"]
    rows = []
    for _ in range(3000):
        assert sim.step(1).ok
        snap = sim.snapshot()
        rows.append((snap.outputs[R.O_WOB], snap.axial[2 * snap.n_elements + AX.AS_VB], snap.outputs[R.O_DOC],
                     snap["w_rad_s"], snap["bit_torque_n_m"]))
    wob, rop, doc, w, tob = np.mean(rows, axis=0)
    ref = AXS.steady_cut(cfg, wob, w)
    print(f"WOB {wob:.0f} N, ROP {rop * 3600:.2f} m/h (closed form {ref['rop_m_s'] * 3600:.2f}), depth of cut "
          f"{doc * 1e3:.3f} mm ({ref['depth_of_cut_m'] * 1e3:.3f}), TOB {tob:.0f} N m ({ref['tob_n_m']:.0f})")
    assert wob > AXS.rgd_constants(cfg)["wf_n"] * 1.2  # cutting, well above the wear flats' threshold
    assert doc == pytest.approx(ref["depth_of_cut_m"], rel=0.01)
    assert rop == pytest.approx(ref["rop_m_s"], rel=0.01)
    assert tob == pytest.approx(ref["tob_n_m"], rel=0.01)
    # the rig's view of the same 3 s: ROP over hoist.rop_window_s from the hole depth, the hole deepened by it, the
    # bit on bottom (within one depth of cut of the deepest cut)
    assert snap["rop_m_s"] == pytest.approx(rop, rel=0.01)
    assert snap["hole_depth_m"] - hole0 == pytest.approx(rop * 3.0, rel=0.01)
    assert snap["on_bottom"] == 1.0 and 0.0 <= snap["hole_depth_m"] - snap["bit_depth_m"] < 2 * doc
    assert snap["hole_depth_m"] > cfg.pipe.length_m


N_EL_E = 20


def _axial_layout(p):
    """(axial parameter block start, element masses (N), axial spring stiffnesses (N+1: hook first, BHA last),
    element weights along the hole (N), axial state block start, its scalar block start) of the N_EL_E-element
    axial chain with packed parameters ``p`` (distributed.rhs_axial's offsets)."""
    n = N_EL_E
    pa = int(p[R.P_AX])
    am = pa + AX.N_AX_SCALAR_PARAM
    sa = int(D.axial_start(p))
    return pa, p[am:am + n], p[am + n:am + 2 * n + 1], p[am + 2 * n + 1:am + 3 * n + 1], sa, sa + 2 * n


def _axial_energy(s, p, sim) -> float:
    """Energy [J] of the axial-torsional chain at kernel state ``s``: the BHA's rotation and lateral motion
    (test_friction._bha_energy), the elements' 1/2 J w^2 and the torsional springs', the elements' and the BHA's
    axial 1/2 m v^2, the axial springs' 1/2 k du^2 (the hook's first, the BHA's last) and the buoyed weight's
    potential -g u (u and the weights positive down the hole)."""
    from test_friction import _bha_energy

    n = N_EL_E
    pa, mass, ka, grav, sa, b = _axial_layout(p)
    u, v = s[sa:sa + n], s[sa + n:sa + 2 * n]
    zb, vb, zblk = s[b + AX.AS_ZB], s[b + AX.AS_VB], s[b + AX.AS_ZBLK]
    el = D.string_elements(sim.config)
    angles = np.concatenate(([s[R.S_TD]], s[R.N_STATE:R.N_STATE + n], [s[R.S_PHI]]))
    torsion = (0.5 * float(np.sum(el.inertia_kg_m2 * s[R.N_STATE + n:R.N_STATE + 2 * n] ** 2))
               + 0.5 * float(np.sum(el.stiffness_n_m_rad * np.diff(angles) ** 2)))
    stretch = np.diff(np.concatenate(([zblk], u, [zb])))
    axial = (0.5 * float(np.sum(mass * v**2)) + 0.5 * p[pa + AX.AP_MB] * vb**2
             + 0.5 * float(np.sum(ka * stretch**2)) - float(np.dot(grav, u)) - p[pa + AX.AP_GB] * zb)
    return _bha_energy(s, sim) + torsion + axial


def _axial_powers(s, u, p, sim, ds, o) -> tuple[float, float]:
    """(power put in by the top drive and the drawworks, power dissipated) [W] at state ``s``: the drive's
    surface torque x its speed, the drawworks' -hook load x block velocity; every element's resisting torque x w
    and resisting axial force x v (wall friction and mud, what the springs, the weight and the inertia leave), the
    BHA's (test_friction._bha_terms: mud, wall, lateral drag, torque on bit) and its axial drag and bit force x v."""
    from test_friction import _bha_terms

    n = N_EL_E
    D.rhs(s, u, p, ds, o)
    pa, mass, ka, grav, sa, b = _axial_layout(p)
    springs = D.spring_torques(s[:R.N_STATE + 2 * n], p)
    w_el = s[R.N_STATE + n:R.N_STATE + 2 * n]
    j_el = p[D.P_EL:D.P_EL + n]
    resist_t = springs[:-1] - springs[1:] - j_el * ds[R.N_STATE + n:R.N_STATE + 2 * n]
    tension = ka * np.diff(np.concatenate(([s[b + AX.AS_ZBLK]], s[sa:sa + n], [s[b + AX.AS_ZB]])))
    resist_a = tension[1:] - tension[:-1] + grav - mass * ds[sa + n:sa + 2 * n]
    v_el = s[sa + n:sa + 2 * n]
    per_element = resist_t * w_el + resist_a * v_el
    sliding = np.hypot(w_el * p[R.P_RTJ], v_el) >= p[R.P_DV]
    assert (per_element[sliding] >= -1e-9 * max(1.0, float(np.abs(per_element).max()))).all(), \
        "outside the stick band the wall and the mud only take energy out"
    generalised, bha = _bha_terms(s, u, sim, o)
    vb = s[b + AX.AS_VB]
    drawworks = -o[R.O_HOOK] * s[b + AX.AS_VBLK]
    assert o[R.O_HOOK] == pytest.approx(tension[0], rel=1e-12, abs=1e-9)
    return (springs[0] * s[R.S_WTD] + generalised + drawworks,
            float(per_element.sum()) + bha
            + p[pa + AX.AP_CB] * vb * vb + o[R.O_WOB] * vb)


def test_energy_balance_of_the_axial_string_while_drilling():
    """The axial-torsional chain drilling with the autodriller (60 kN, 20 rpm, the default 100-MPa rock, from the
    steady start; elements held in the stick band and released, in both directions) over 10 s: the top drive's and the drawworks' work = the dissipation (wall friction against the
    resultant speed in both directions, mud, the bit's cutting and wear flats, the BHA's terms) + the change of the
    kinetic, elastic and gravitational energy, to 1e-4 of the work in. The powers are integrated with the RK4
    weights of the kernel's own stages (a replica of integrate.advance's step with the drawworks' control and the
    rock's cut between steps, checked against the simulator state by state)."""
    from drill_twin.core import drive_control as DC

    cfg = config(**{"string.elements": N_EL_E, "hoist.mode": "autodriller", "bit.model": "rgd", "bit.wob_n": 60e3,
                    "sim.initial_state": "steady", "drive.rotary_speed_rpm": 20.0, "drive.mode": "speed"})
    sim = Simulator(cfg)
    s, u, p, c = sim.kernel_arrays()
    dt, n = cfg.sim.dt_s, N_EL_E
    pa = int(p[R.P_AX])
    sa = R.N_STATE + 2 * n
    ss = sa + 2 * n + AX.N_AX_SCALAR_STATE
    b = sa + 2 * n
    ds, o, ue = np.zeros(s.shape[0]), np.zeros(R.N_OUT), np.zeros(R.N_INPUT)
    e0, work, diss = _axial_energy(s, p, sim), 0.0, 0.0
    block_moves = held = sliding_axially = 0
    wobs = []
    for step in range(10_000):
        DC.drive_inputs(s, u, p, c, dt, ue, True)
        AX.hoist_control(s, u[R.U_WOB], u[R.U_BLOCKV], p, sa, pa, n, dt)
        s[R.S_WTD] = ue[R.U_SPEED]  # the kinematic drive
        k, pw = [], []
        for a in (0.0, 0.5, 0.5, 1.0):
            st = s + a * dt * k[-1] if k else s.copy()
            pw.append(_axial_powers(st, ue, p, sim, ds, o))
            k.append(ds.copy())
            if a == 0.0:
                surface_torque = o[R.O_TSURF]  # the drive's measurement: the step's start (rk4_step's o)
                wobs.append(o[R.O_WOB])
        s = s + dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        work += dt / 6.0 * (pw[0][0] + 2 * pw[1][0] + 2 * pw[2][0] + pw[3][0])
        diss += dt / 6.0 * (pw[0][1] + 2 * pw[1][1] + 2 * pw[2][1] + pw[3][1])
        AX.sweep(s, p, sa, ss, pa, n, s[R.S_PHI])
        c[DC.C_TMEAS] = surface_torque
        block_moves += int(s[b + AX.AS_VBLK] != 0.0)
        w_el, v_el = s[R.N_STATE + n:R.N_STATE + 2 * n], s[sa + n:sa + 2 * n]
        held += int((np.hypot(w_el * p[R.P_RTJ], v_el) < p[R.P_DV]).sum())
        sliding_axially += int((np.abs(v_el) > 1e-3).sum())
        if step % 2500 == 2499:  # the replica is the kernel: same states as the simulator
            sim.step(2500)
            np.testing.assert_allclose(s, sim.kernel_arrays()[0], rtol=1e-9, atol=1e-9)
    balance = work - diss - (_axial_energy(s, p, sim) - e0)
    print(f"work in {work:.1f} J, dissipated {diss:.1f} J, balance {balance:.3g} J; WOB {min(wobs):.0f} to "
          f"{max(wobs):.0f} N; {held} held and {sliding_axially} axially sliding element-steps")
    assert block_moves > 5000 and max(wobs) - min(wobs) > 1e3, "the autodriller must move the block, the WOB vary"
    assert sliding_axially > 1000 and held > 1000, "the run must hold elements and slide them axially"
    assert work > 1e4
    assert abs(balance) <= 1e-4 * work, (balance, work)


def _axial_only_energy(s, p) -> float:
    """The axial string's energy [J] at kernel state ``s``: the elements' and the BHA's 1/2 m v^2, the axial
    springs' 1/2 k du^2 (the hook's first) and the buoyed weight's potential (as in _axial_energy)."""
    n = N_EL_E
    pa, mass, ka, grav, sa, b = _axial_layout(p)
    u, v = s[sa:sa + n], s[sa + n:sa + 2 * n]
    zb, vb, zblk = s[b + AX.AS_ZB], s[b + AX.AS_VB], s[b + AX.AS_ZBLK]
    stretch = np.diff(np.concatenate(([zblk], u, [zb])))
    return (0.5 * float(np.sum(mass * v**2)) + 0.5 * p[pa + AX.AP_MB] * vb**2 + 0.5 * float(np.sum(ka * stretch**2))
            - float(np.dot(grav, u)) - p[pa + AX.AP_GB] * zb)


def _wave_head_powers(s, u, p, sim, ds, o, z, sh, cap) -> tuple[float, float]:
    """(power in: the line's into the BHA and Eq. 6's generalised force; power dissipated: the BHA's rotation and
    lateral terms, test_friction._bha_terms) [W] at an RK4 stage state ``s`` of the characteristics scheme with the
    axial string (rhs_wave_axial's rows: the top drive's and the BHA's rotation and lateral motion, what the step
    holds read from ``sh`` and the bit's forces ``cap``; the axial rows are the wave step's)."""
    from test_friction import _bha_terms

    n = N_EL_E
    D.rhs_wave_axial(s, u, p, ds, o, sh, cap)
    sw = R.N_STATE + 2 * n
    generalised, bha = _bha_terms(s, u, sim, o)
    line = z * (2.0 * sh[sw + D.WS_ADN] - s[R.S_W]) * s[R.S_W]
    return line + generalised, bha


def test_energy_balance_of_the_axial_string_on_the_lines_while_drilling():
    """MODEL.md 9.9: the characteristics scheme with the axial string, drilling with the autodriller (60 kN, 20 rpm,
    100-MPa rock, from the steady start, N = 20) over 10 s: the top drive's work into the top line and the
    drawworks' = the nodes' friction and mud dissipation (the lines' own books, 7.7) + the BHA's rotation and lateral
    terms (RK4-integrated over the kernel's stages) + the axial kicks' (each element's and the BHA's resisting force
    (springs, weight and cutting force at the step's start less m dv/dt: the wall, the mud, the wear flats) x its new
    speed, over the step) + the change of the lines' Z dt sum(f^2 + g^2), the BHA's and the axial string's energy,
    to 1e-4 of the work (a replica of integrate.advance's step, checked against the simulator). The one-step lag of
    the coupling (the kick takes its node's speed of the step before, the node its element's new axial speed) costs
    nothing here: both shares of the friction dissipate by their own velocity."""
    from drill_twin.core import drive_control as DC
    from test_friction import _bha_energy

    cfg = config(**{"string.scheme": "characteristics", "string.elements": N_EL_E, "hoist.mode": "autodriller",
                    "bit.model": "rgd", "bit.wob_n": 60e3, "sim.initial_state": "steady",
                    "drive.rotary_speed_rpm": 20.0, "drive.mode": "speed"})
    sim = Simulator(cfg)
    s, u, p, c = sim.kernel_arrays()
    dt, n = cfg.sim.dt_s, N_EL_E
    pw = int(p[R.P_WAVE])
    z, cells = p[pw], int(p[pw + 1])
    pa, mass, ka, grav, sa, b = _axial_layout(p)
    sw = R.N_STATE + 2 * n
    d0 = sw + D.WS_FR + 2 * n + 1
    ss = sa + 2 * n + AX.N_AX_SCALAR_STATE
    oc = D.offsets(n)[2]
    m_b, g_b = p[pa + AX.AP_MB], p[pa + AX.AP_GB]
    ad, au, slot = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1, dtype=np.int64)
    ds, o, ue = np.zeros(s.shape[0]), np.zeros(R.N_OUT), np.zeros(R.N_INPUT)
    cap = np.empty(D.AXIAL_SCRATCH)  # the bit's forces at the step's start, held over it

    def forces(st):  # the springs' and the weight's axial force on each element and on the BHA [N]
        tension = ka * np.diff(np.concatenate(([st[b + AX.AS_ZBLK]], st[sa:sa + n], [st[b + AX.AS_ZB]])))
        return tension[1:] - tension[:-1] + grav, -tension[-1] + g_b, tension[0]

    def energy(st):
        return z * dt * float(np.sum(st[d0:d0 + 2 * cells] ** 2)) + _bha_energy(st, sim) + _axial_only_energy(st, p)

    def scheme_energy(st):  # what the symplectic Euler step conserves: E + dt/2 v . f(u) (quadratic potential)
        f_el, f_b, _ = forces(st)
        return energy(st) + 0.5 * dt * (float(np.dot(st[sa + n:sa + 2 * n], f_el)) + st[b + AX.AS_VB] * f_b)

    e0, h0, work, diss, diss_scheme = energy(s), scheme_energy(s), 0.0, 0.0, 0.0
    held = held_axially = sliding_axially = block_moves = 0
    wobs = []
    for step in range(10_000):
        DC.drive_inputs(s, u, p, c, dt, ue, True)
        AX.hoist_control(s, u[R.U_WOB], u[R.U_BLOCKV], p, sa, pa, n, dt)
        D.wave_arrivals(s, p, ad, au, slot)
        D.wave_axial_scratch(s, p, cap)
        s[R.S_WTD] = ue[R.U_SPEED]  # the kinematic drive
        f_el, f_bha, hook = forces(s)  # the springs' and the weight's at the step's start
        v0, vb0, v_blk = s[sa + n:sa + 2 * n].copy(), s[b + AX.AS_VB], s[b + AX.AS_VBLK]
        k, pows = [], []
        for a in (0.0, 0.5, 0.5, 1.0):
            st = s.copy()
            if k:
                st[:R.N_STATE] = s[:R.N_STATE] + a * dt * k[-1][:R.N_STATE]
            pows.append(_wave_head_powers(st, ue, p, sim, ds, o, z, s, cap))
            k.append(ds.copy())
            if a == 0.0:
                surface_torque = o[R.O_TSURF]
                wobs.append(o[R.O_WOB])
        s[:R.N_STATE] += dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])[:R.N_STATE]
        work += dt / 6.0 * (pows[0][0] + 2 * pows[1][0] + 2 * pows[2][0] + pows[3][0])
        diss += dt / 6.0 * (pows[0][1] + 2 * pows[1][1] + 2 * pows[2][1] + pows[3][1])
        D.wave_step(s, p, dt, ad, au, slot, cap)
        w_td, w_el = s[R.S_WTD], s[R.N_STATE + n:R.N_STATE + 2 * n]
        work += z * dt * w_td * (w_td - 2.0 * au[0])  # into the top line
        diss += dt * float(np.dot(w_el, s[sw + D.WS_FR:sw + D.WS_FR + n] + p[oc:oc + n] * w_el))
        work -= z * dt * (ad[n] ** 2 - (s[R.S_W] - ad[n]) ** 2)  # (the bottom line's loss is the BHA's gain, above)
        v1, vb1 = s[sa + n:sa + 2 * n], s[b + AX.AS_VB]
        resist = f_el - mass * (v1 - v0) / dt  # the wall's and the mud's axial force on each element
        sliding = v1 != 0.0
        assert (resist[sliding] * v1[sliding] >= -1e-9 * max(1.0, float(np.abs(resist * v1).max()))).all(), \
            "a sliding element's wall and mud only take energy out"
        resist_b = f_bha - m_b * (vb1 - vb0) / dt  # the BHA's: the bit's cutting force and wear flats, the mud
        diss_axial = dt * (float(np.dot(resist, v1)) + resist_b * vb1)  # by the new speeds: the physical one
        diss_scheme += dt * (float(np.dot(resist, 0.5 * (v0 + v1))) + resist_b * 0.5 * (vb0 + vb1)) - diss_axial
        diss += diss_axial
        work -= dt * hook * v_blk  # the drawworks' (the hook's tension at the step's start)
        AX.sweep(s, p, sa, ss, pa, n, s[R.S_PHI])
        c[DC.C_TMEAS] = surface_torque
        block_moves += int(v_blk != 0.0)
        held += int((w_el == 0.0).sum())
        held_axially += int((v1 == 0.0).sum())
        sliding_axially += int((np.abs(v1) > 1e-3).sum())
        if step % 2500 == 2499:  # the replica is the kernel: same states as the simulator
            sim.step(2500)
            np.testing.assert_allclose(s, sim.kernel_arrays()[0], rtol=1e-9, atol=1e-9)
    balance = work - diss - (energy(s) - e0)  # the continuous energy, dissipation by the new speeds
    scheme = work - diss - diss_scheme - (scheme_energy(s) - h0)  # the step's own books (by the mean speeds)
    print(f"lines + axial: work in {work:.1f} J, dissipated {diss:.1f} J, balance {balance:.3g} J "
          f"({balance / work:.2e}), the scheme's books {scheme:.3g} J ({scheme / work:.2e}); WOB {min(wobs):.0f} to "
          f"{max(wobs):.0f} N; {held} element-steps held in rotation, {held_axially} axially, {sliding_axially} "
          f"sliding axially")
    assert block_moves > 5000 and max(wobs) - min(wobs) > 1e3, "the autodriller must move the block, the WOB vary"
    assert sliding_axially > 1000 and held > 1000 and held_axially > 1000, \
        "the run must hold elements (in rotation and axially) and slide them axially"
    assert work > 1e4
    assert abs(balance) <= 1e-4 * work, (balance, work)  # issue 17 item 5's bound
    assert abs(scheme) <= 1e-6 * work, (scheme, work)  # the kernel is the scheme MODEL.md 9.9 says it is


@pytest.mark.parametrize("scheme", SCHEMES)
def test_bit_bouncing_is_the_bit_lifting_off_the_rock(scheme):
    """Issue 18 item 5 (MODEL.md 5.2): with the axial string the classifier's bouncing is the bit off bottom while
    drilling. The autodriller at 100 rpm into a 200-MPa rock, N = 100: at 60 kN the bit stays on bottom (no
    bouncing); at 150 kN the RGD bit's axial-torsional instability lifts it off for about half the drilling time
    (Richard, Germay & Detournay 2007: bit bouncing beside stick-slip) and the WOB fluctuates by more than its mean.
    Converged in the element count: off bottom 0.566 / 0.578 / 0.520 at N = 100 / 200 / 400, and 0 at 60 kN for
    each (MODEL.md 5.2; at N = 50 the chain's axial cut-off, 2 c_a/dl = 16 Hz, is near the blades' 8-Hz passing and
    the bit bounced at 100 kN where the finer strings do not)."""
    verdicts = {}
    for wob in (60e3, 150e3):
        cfg = config(**{"string.scheme": scheme, "string.elements": 100, "hoist.mode": "autodriller", "bit.model": "rgd", "bit.wob_n": wob,
                        "sim.initial_state": "steady", "drive.rotary_speed_rpm": 100.0, "bit.rock_strength_pa": 200e6})
        sim = Simulator(cfg)
        assert sim.step(30000).ok
        verdicts[wob] = v = sim.vibration()
        assert v["bouncing_evidence"] == "bit_off_bottom" and v["drilling_s"] > 15.0
    light, heavy = verdicts[60e3], verdicts[150e3]
    print({k: (v["regime"], round(v["off_bottom_fraction"], 3), round(v["wob_fluctuation"], 2))
           for k, v in verdicts.items()})
    assert "bouncing" not in light["regime"] and light["off_bottom_fraction"] == 0.0 and light["wob_fluctuation"] < 0.3
    assert "bouncing" in heavy["regime"] and heavy["off_bottom_fraction"] > 0.3 and heavy["wob_fluctuation"] > 1.0


def test_the_axial_kicks_closed_form_solves_its_balance():
    """MODEL.md 9.9: node_axial_kick's first-order closed form (|v| <= 1e-2 |y|, above and below the weakening's
    cut) leaves a residual of the kick's balance |q| - (m/dt + c_a) v - mu N sl(|V|) v/|V| within 1e-8 of the
    friction, and agrees with the bracketed Newton's root (axial_kick_newton) to that; a node at rest holds its
    element while |q| <= rho_s mu N and lets it slide beyond."""
    import math

    from drill_twin.core.friction import linear_root_from

    rho_s, vwp, rtj = 7.0 / 6.0, 0.02, 0.08
    gone = linear_root_from(rho_s) * vwp
    rng = np.random.default_rng(3)
    worst, checked = 0.0, 0
    for _ in range(4000):
        y = float(rng.uniform(0.002, 2.0))  # tool-joint speeds from near stick to 240 rpm [m/s]
        mdt, cax, cap = float(rng.uniform(2e5, 2e6)), float(rng.uniform(0.0, 500.0)), float(rng.uniform(10.0, 5e3))
        q = float(rng.uniform(-1.0, 1.0)) * (mdt + cap / y) * 0.01 * y  # |v| up to 1e-2 |y|
        v = D.node_axial_kick(q, mdt, cax, y / rtj, cap, rtj, rho_s, vwp, gone)
        sp = math.hypot(y, v)
        sl = 1.0 + (rho_s - 1.0) * math.exp(-sp / vwp) if sp < gone else 1.0
        residual = abs(q) - (mdt + cax) * abs(v) - cap * sl * abs(v) / sp
        friction = cap * sl * abs(v) / sp
        if (v / y) ** 2 <= 1e-4 and friction > 0.0:
            checked += 1
            worst = max(worst, abs(residual) / friction)
            newton = D.axial_kick_newton(abs(q), mdt + cax, y, cap, rho_s, vwp, gone, 0.0)
            assert abs(abs(v) - newton) <= 1e-8 * newton
    print(f"{checked} closed-form kicks, worst residual {worst:.2e} of the friction")
    assert checked > 1000 and worst <= 1e-8
    cap = 1000.0
    assert D.node_axial_kick(0.99 * rho_s * cap, 1e6, 0.0, 0.0, cap, rtj, rho_s, vwp, gone) == 0.0
    assert D.node_axial_kick(1.01 * rho_s * cap, 1e6, 0.0, 0.0, cap, rtj, rho_s, vwp, gone) > 0.0
