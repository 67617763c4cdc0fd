"""The 3-DOF lateral-torsional rotor (x, y, phi) with its top drive: state -> derivatives.

The equations are derived from the Lagrangian of Eq. 3 (docs/MODEL.md section 2), not the misprinted Eq. 4:

    m x'' + a phi''           = F1 - cb|v| x' - k_r x + m e phi'^2 cos(phi)
    m y'' + b phi''           = F2 - cb|v| y' - k_r y - m g sin(alpha) + m e phi'^2 sin(phi)
    a x'' + b y'' + (J+me^2) phi'' = -c_t phi' - k_t (phi - theta_td) - m g e sin(alpha) cos(phi)
                                     - R F_t - T_bit(phi') - T_z(phi')

with a = -m e sin(phi), b = m e cos(phi). The mass matrix is solved exactly (its Schur complement is J).

Vectors are plain float64 arrays indexed by the constants below, so that numba compiles one scalar kernel that the
single-scenario simulator and the batch engine share.
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, njit
from .axial import BIT_MODELS, BIT_SEED, rgd_constants
from .bit_rock import bit_torque
from .contact import stribeck, wall_contact
from .friction import FRICTION_MODELS, KARNOPP, hold, sliding
from .rheology import NEWTONIAN, RHEOLOGIES, fluid_torque, viscosity_of

# --- state vector -------------------------------------------------------------------------------------------------
S_X, S_Y, S_PHI, S_VX, S_VY, S_W, S_TD, S_WTD, S_ZPI = range(9)
N_STATE = 9
STATE_NAMES = ("x_m", "y_m", "phi_rad", "vx_m_s", "vy_m_s", "w_rad_s", "theta_td_rad", "w_td_rad_s",
               "pi_integral_rad")

# --- input vector (held constant over a step) ------------------------------------------------------------------------
U_SPEED, U_WOB, U_TORQUE, U_BLOCKV = range(4)
N_INPUT = 4  # U_BLOCKV: the block-velocity setpoint [m/s], positive = lowering (hoist.mode = block_velocity)

# --- packed parameters ----------------------------------------------------------------------------------------------
(P_M, P_J, P_E, P_KR0, P_KRW, P_KRT, P_KT, P_CB, P_CT, P_DELTA, P_R, P_KP, P_CC, P_MUS, P_MUD, P_VST, P_WLAT,
 P_TZ, P_TZR, P_RTJ, P_B0, P_B1, P_B2, P_B3, P_MODE, P_JTD, P_KPI, P_KII, P_TLIM,
 P_FMODEL, P_DV, P_TAU, P_VWP, P_FLUID, P_MUPL, P_TAUY, P_HBN, P_HBK, P_RHOLE, P_LBHA, P_RPIPE, P_DL,
 P_NEL, P_AX, P_BITM, P_TCW, P_TFW, P_WF, P_WREG, P_WAVE) = range(50)
N_PARAM = 50  # P_NEL: pipe elements of the distributed string (0 = lumped); their arrays follow (distributed.py)
# P_AX: start of the axial parameter block (axial.py; 0 = no axial string); P_BITM: axial.BIT_SEED | BIT_RGD;
# P_TCW: a/(2 zeta) [m], torque per N of cutting WOB; P_TFW: mu_b gamma a/2 [m], torque per N of wear-flat
# contact; P_WF: sigma a l [N], the wear flats' largest contact force; P_WREG: the bit-speed scale [rad/s] of the
# regularised sign (v_st/R; 0 with the karnopp law: an exact sign, the stick band holds at 0); P_WAVE: start of the
# characteristics scheme's parameter block (distributed.py; 0 = the chain, string.scheme = chain)
# P_FMODEL: friction.REGULARISED | KARNOPP; P_DV: stick band [m/s]; P_TAU: hold time [s]; P_VWP: the pipe's
# weakening speed [m/s]; P_FLUID: rheology.NEWTONIAN | BINGHAM | HERSCHEL_BULKLEY with plastic viscosity (or K)
# [Pa s^n], yield stress [Pa], HB exponent n; P_RHOLE: hole radius [m]; P_LBHA: collar length [m]; P_RPIPE: pipe
# body radius [m]; P_DL: element length [m]
MODE_SPEED, MODE_TORQUE, MODE_PI = 0, 1, 2
MODES = {"speed": MODE_SPEED, "torque": MODE_TORQUE, "pi": MODE_PI}

# --- derived outputs ------------------------------------------------------------------------------------------------
(O_FN, O_FT, O_F1, O_F2, O_TL, O_TBIT, O_TZ, O_TSURF, O_VR, O_CONTACT, O_WHIRL, O_KR, O_TMOTOR, O_WOB, O_HOOK,
 O_DOC) = range(16)
N_OUT = 16
OUTPUT_NAMES = ("normal_force_n", "friction_force_n", "wall_force_x_n", "wall_force_y_n", "wall_torque_n_m",
                "bit_torque_n_m", "pipe_torque_n_m", "surface_torque_n_m", "slip_velocity_m_s", "in_contact",
                "whirl_angle_rad", "lateral_stiffness_n_m", "motor_torque_n_m", "bit_wob_n", "hook_load_n",
                "depth_of_cut_m")
# O_WOB: the weight on bit acting (the setpoint with hoist.mode = wob); O_HOOK: the hook load (axial string; 0
# without); O_DOC: the depth of cut per revolution [m] (axial string with the rgd bit; 0 otherwise)


@kernel
def bha_fluid(w, p):
    """The mud's torque [N m] on the collars turning at ``w`` [rad/s]: c_t w (Newtonian) or the rheology's."""
    mode = int(p[P_FLUID])
    if mode == NEWTONIAN:
        return p[P_CT] * w
    return fluid_torque(w, p[P_R], p[P_RHOLE], p[P_LBHA], mode, p[P_MUPL], p[P_TAUY], p[P_HBN],
                        p[P_DV] / p[P_R])


@kernel
def _acc(r1, r2, r3, a, b, m, j):
    """(x'', y'', phi'') of the BHA for generalised forces r1, r2, r3 (the mass matrix solved exactly)."""
    acc_phi = (r3 - (a * r1 + b * r2) / m) / j
    return (r1 - a * acc_phi) / m, (r2 - b * acc_phi) / m, acc_phi


@kernel
def _karnopp_bha(x, y, vx, vy, w, fn, vr, contact, r1, r2, r3, a, b, tbit, cap_t, p):
    """The Karnopp stick band of the BHA (MODEL.md 3.5): (F_t [N], T_bit [N m]).

    Two contacts can hold: the wall (slip speed v_r, capacity mu_s F_n) and the bit on the rock (rotation w,
    capacity ``cap_t`` = Eq. 14's torque at the band's edge dv/R, so the law is continuous there). Each held contact
    gives its speed the rate -v/tau: a 2x2 (or 1x1) linear solve of the accelerations' response to F_t and T_bit; a
    force beyond its capacity is capped and the other re-solved. Outside their bands the sliding laws apply.
    ``r1, r2, r3`` are the generalised forces without F_t and T_bit."""
    m, rr, tau, dv, j = p[P_M], p[P_R], p[P_TAU], p[P_DV], p[P_J]
    wall = contact != 0.0 and abs(vr) < dv
    bit = abs(w) * rr < dv
    ft = sliding(vr, p[P_MUS], p[P_MUD], p[P_VST]) * fn if contact != 0.0 and not wall else 0.0
    if not (wall or bit):
        return ft, tbit
    nx, ny, rot = 0.0, 0.0, 0.0
    if contact != 0.0:
        r = math.sqrt(x * x + y * y)
        nx, ny = x / r, y / r
        rot = (nx * vx + ny * vy) * (vx * ny - vy * nx) / r  # the slip's own rate from the turning normal
    tb = 0.0 if bit else tbit
    fixed_f = 0.0 if wall else ft
    ax, ay, ap = _acc(r1 + ny * fixed_f, r2 - nx * fixed_f, r3 - rr * fixed_f - tb, a, b, m, j)
    fx, fy, fp = _acc(ny, -nx, -rr, a, b, m, j)  # per newton of F_t
    tx, ty, tp = _acc(0.0, 0.0, -1.0, a, b, m, j)  # per N m of bit torque
    g0 = -ny * ax + nx * ay + rr * ap + rot + vr / tau  # v_r' + v_r/tau without the held forces
    g_f = -ny * fx + nx * fy + rr * fp
    g_t = -ny * tx + nx * ty + rr * tp
    h0 = ap + w / tau  # w' + w/tau without the held forces
    cap_f = p[P_MUS] * fn
    if wall and bit:
        det = g_f * tp - g_t * fp
        ft = (-g0 * tp + g_t * h0) / det
        tb = (-h0 * g_f + fp * g0) / det
        if abs(tb) > cap_t:
            tb = hold(tb, cap_t)
            ft = hold(-(g0 + g_t * tb) / g_f, cap_f)
        elif abs(ft) > cap_f:
            ft = hold(ft, cap_f)
            tb = hold(-(h0 + fp * ft) / tp, cap_t)
        return ft, tb
    if wall:
        return hold(-g0 / g_f, cap_f), tbit
    return ft, hold(-h0 / tp, cap_t)


@njit(inline="always")
def static_cut(wob, p):
    """The cutting part W_c [N] of an imposed WOB (``hoist.mode = wob``): the RGD bit's steady split, the wear
    flats take up to sigma a l first (MODEL.md 9.3); 0 for the seed's law, which does not split."""
    if int(p[P_BITM]) == BIT_SEED:
        return 0.0
    return max(wob - p[P_WF], 0.0)


@njit(inline="always")
def bit_law(w, wob, wcut, p):
    """Torque on bit [N m] at bit speed ``w`` [rad/s], WOB [N] of which ``wcut`` [N] is cutting: Eq. 14
    (``bit.model = seed``) or the RGD bit's a/(2 zeta) W_c [w > 0] + mu_b gamma a/2 (WOB - W_c) sgn(w)."""
    if int(p[P_BITM]) == BIT_SEED:
        return bit_torque(w, wob, p[P_B0], p[P_B1], p[P_B2], p[P_B3])
    wr = p[P_WREG]
    sg = w / math.sqrt(w * w + wr * wr) if wr > 0.0 else (1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0))
    return p[P_TCW] * wcut * max(sg, 0.0) + p[P_TFW] * (wob - wcut) * sg


@kernel
def bha_rhs(s, u, p, tpipe, tz, ds, o, wob, wcut):
    """Fill the BHA rows (x, y, phi) of ``ds`` and the BHA outputs of ``o``.

    ``tpipe`` [N m] is the drill pipe's torque on the BHA (its lowest spring), ``tz`` [N m] the pipe friction
    applied at the BHA (the lumped model's T_z; 0 for the distributed string, whose friction sits on its elements).
    ``wob`` [N] is the weight on bit (the setpoint, or the axial string's bit force), ``wcut`` [N] its cutting part
    (:func:`bit_law`).
    """
    x, y, phi, vx, vy, w = s[S_X], s[S_Y], s[S_PHI], s[S_VX], s[S_VY], s[S_W]
    m, e = p[P_M], p[P_E]
    fn, ft, f1, f2, vr, contact = wall_contact(x, y, vx, vy, w, p[P_DELTA], p[P_R], p[P_KP], p[P_CC],
                                               p[P_MUS], p[P_MUD], p[P_VST])
    tbit = bit_law(w, wob, wcut, p)
    kr = p[P_KR0] - p[P_KRW] * wob - p[P_KRT] * tbit  # Eq. 6 with the current WOB and bit torque
    sp, cp = math.sin(phi), math.cos(phi)
    speed = math.sqrt(vx * vx + vy * vy)
    a = -m * e * sp
    b = m * e * cp
    tfluid = bha_fluid(w, p)
    if int(p[P_FMODEL]) == KARNOPP:  # replace the regularised F_t (f1, f2 hold it) and T_bit near rest
        nx, ny = (x / math.sqrt(x * x + y * y), y / math.sqrt(x * x + y * y)) if contact != 0.0 else (0.0, 0.0)
        f1, f2 = -nx * fn, -ny * fn
        r1 = f1 - p[P_CB] * speed * vx - kr * x + m * e * w * w * cp
        r2 = f2 - p[P_CB] * speed * vy - kr * y - p[P_WLAT] + m * e * w * w * sp
        r3 = tpipe - tfluid - p[P_WLAT] * e * cp - tz
        cap_t = abs(bit_law(p[P_DV] / p[P_R], wob, wcut, p))
        ft, tbit = _karnopp_bha(x, y, vx, vy, w, fn, vr, contact, r1, r2, r3, a, b, tbit, cap_t, p)
        f1 += ny * ft
        f2 -= nx * ft
    tl = p[P_R] * ft  # wall friction torque (virtual work at the collar surface)
    r1 = f1 - p[P_CB] * speed * vx - kr * x + m * e * w * w * cp
    r2 = f2 - p[P_CB] * speed * vy - kr * y - p[P_WLAT] + m * e * w * w * sp
    r3 = tpipe - tfluid - p[P_WLAT] * e * cp - tl - tbit - tz
    acc_phi = (r3 - (a * r1 + b * r2) / m) / p[P_J]
    ds[S_X] = vx
    ds[S_Y] = vy
    ds[S_PHI] = w
    ds[S_VX] = (r1 - a * acc_phi) / m
    ds[S_VY] = (r2 - b * acc_phi) / m
    ds[S_W] = acc_phi
    o[O_FN] = fn
    o[O_FT] = ft
    o[O_F1] = f1
    o[O_F2] = f2
    o[O_TL] = tl
    o[O_TBIT] = tbit
    o[O_TZ] = tz
    o[O_VR] = vr
    o[O_CONTACT] = contact
    o[O_WHIRL] = 0.0  # filled by finish_outputs: atan2 is not needed inside the RK4 stages
    o[O_KR] = kr
    o[O_WOB] = wob


@kernel
def drive_rhs(s, u, p, ttop, ds, o):
    """Fill the top-drive rows (theta_td, w_td, PI integral) of ``ds``; ``ttop`` [N m] is the torque in the
    string's top spring (the surface torque), which loads the drive. The motor torque u[U_TORQUE] is held over the
    step (torque mode: the setpoint; PI mode: the drive's digital PI, between steps, drive_control.drive_inputs)."""
    mode = int(p[P_MODE])
    if mode == MODE_SPEED:
        tmotor = ttop
        ds[S_TD] = u[U_SPEED]
        ds[S_WTD] = 0.0
        ds[S_ZPI] = 0.0
    else:  # torque mode, or the PI drive, whose digital controller (drive_control.drive_pi) set u[U_TORQUE]
        tmotor = u[U_TORQUE]
        ds[S_ZPI] = 0.0
        ds[S_TD] = s[S_WTD]
        ds[S_WTD] = (tmotor - ttop) / p[P_JTD]
    o[O_TSURF] = ttop
    o[O_TMOTOR] = tmotor


@njit
def rhs(s, u, p, ds, o):
    """The lumped model (the seed's): fill ``ds`` (shape (9,)) and ``o`` (shape (13,)) for state ``s``."""
    tz = p[P_TZ] * stribeck(s[S_W] * p[P_RTJ], p[P_TZR], 1.0, p[P_VWP])  # pipe friction (MODEL.md 3.6)
    tspring = p[P_KT] * (s[S_TD] - s[S_PHI])  # the drill pipe's torque on the BHA = surface torque
    wob = u[U_WOB]
    bha_rhs(s, u, p, tspring, tz, ds, o, wob, static_cut(wob, p))
    drive_rhs(s, u, p, tspring, ds, o)


@kernel
def finish_outputs(s, o):
    """Complete the outputs that the stages skip (the whirl angle atan2(y, x) [rad])."""
    o[O_WHIRL] = math.atan2(s[S_Y], s[S_X])


def pack(eq, cfg, torque_loss_n_m: float) -> np.ndarray:
    """Pack the lumped quantities (:class:`~drill_twin.core.equivalent.Equivalent`) and settings into a vector."""
    p = np.zeros(N_PARAM)
    c, bt, d = cfg.contact, cfg.bit, cfg.drive
    p[P_M], p[P_J], p[P_E] = eq.m, eq.J, cfg.bha.eccentricity_m
    p[P_KR0], p[P_KRW], p[P_KRT] = eq.kr0, eq.kr_wob, eq.kr_tq
    p[P_KT], p[P_CB], p[P_CT] = eq.kt, eq.cb, eq.ct
    p[P_DELTA], p[P_R], p[P_RTJ] = eq.delta, eq.R, eq.r_tj
    p[P_KP], p[P_CC] = c.stiffness_n_m, c.damping_n_s_m
    p[P_MUS], p[P_MUD], p[P_VST] = c.mu_static, c.mu_dynamic, c.critical_velocity_m_s
    p[P_WLAT] = eq.weight_lat
    p[P_TZ], p[P_TZR] = torque_loss_n_m, cfg.pipe.static_friction_ratio
    p[P_B0], p[P_B1], p[P_B2], p[P_B3] = bt.b0_m, bt.b1_s_rad, bt.b2_s_rad, bt.b3_s2_rad2
    p[P_MODE] = MODES[d.mode]
    p[P_JTD], p[P_KPI], p[P_KII], p[P_TLIM] = d.inertia_kg_m2, d.pi_kp_n_m_s_rad, d.pi_ki_n_m_rad, d.torque_limit_n_m
    p[P_FMODEL], p[P_DV], p[P_TAU] = FRICTION_MODELS[c.friction_model], c.stick_band_m_s, c.stick_time_s
    p[P_VWP] = cfg.pipe.weakening_speed_m_s
    f = cfg.fluid
    p[P_FLUID] = RHEOLOGIES[f.rheology]
    p[P_MUPL] = viscosity_of(cfg)
    p[P_TAUY] = 0.0 if f.rheology == "newtonian" else f.yield_point_pa
    p[P_HBN] = f.hb_n if f.rheology == "herschel_bulkley" else 1.0
    p[P_RHOLE], p[P_LBHA], p[P_RPIPE] = cfg.well.hole_diameter_m / 2.0, cfg.bha.length_m, cfg.pipe.od_m / 2.0
    p[P_NEL] = 0.0
    p[P_BITM] = BIT_MODELS[bt.model]
    if bt.model == "rgd":
        k = rgd_constants(cfg)
        p[P_TCW], p[P_TFW], p[P_WF] = k["tcw_m"], k["tfw_m"], k["wf_n"]
    if c.friction_model == "regularised":  # the regularised sign of the rgd bit's friction: v_st at the collar
        p[P_WREG] = c.critical_velocity_m_s / eq.R
    return p
