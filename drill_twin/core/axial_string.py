"""The axial string's constants, packed parameters and static states (docs/MODEL.md 9; the kernel is axial.py).

Everything here is SI and computed once per configuration: element masses, springs, the buoyed weight along the
hole at each element's depth (from the survey), the mud's axial drag, the hoisting system's stiffness, the BHA,
the RGD bit's constants, and the static hanging state from which a run starts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import axial as AX
from . import rotor as R
from .params import G_ACC, Config
from .rheology import viscosity_of
from .axial import bit_radius_m, rgd_constants

def axial_on(cfg: Config) -> bool:
    """Whether ``cfg`` has the axial string (hoist.mode autodriller or block_velocity; distributed only)."""
    return cfg.hoist.mode != "wob"


def line_stiffness_n_m(cfg: Config) -> float:
    """k_l = n E_l A_l / H [N/m] of the hoisting system (MODEL.md 9.2), A_l = fill factor x d^2."""
    h = cfg.hoist
    area = h.line_fill_factor * h.line_diameter_m**2
    return h.lines * h.line_modulus_pa * area / h.line_length_m


def steady_cut(cfg: Config, wob_n: float, speed_rad_s: float) -> dict:
    """The RGD bit's closed-form steady state at WOB [N] and bit speed [rad/s] > 0 (MODEL.md 9.3): the depth of
    cut per revolution d = (WOB - W_f)/(zeta eps a) [m] (0 below W_f), ROP = d w/(2 pi) [m/s] and
    TOB = a/(2 zeta) W_c + mu_b gamma a/2 min(WOB, W_f) [N m]."""
    k = rgd_constants(cfg)
    wc = max(wob_n - k["wf_n"], 0.0)
    d = wc / (k["kc_n_m"] / cfg.bit.blades)
    return {"depth_of_cut_m": d, "rop_m_s": d * speed_rad_s / (2.0 * math.pi),
            "tob_n_m": k["tcw_m"] * wc + k["tfw_m"] * min(wob_n, k["wf_n"])}


@dataclass(frozen=True, eq=False)
class AxialElements:
    """The axial string's constants (SI), element 0 at the top (the same elements as the torsional string).

    Attributes:
        mass_kg: (N,) steel + mud inside. stiffness_n_m: (N+1,) hook-0 (the line in series with the top half
        spring), 0-1, ..., (N-1)-BHA. gravity_n: (N,) buoyed weight along the hole. drag_n_s_m: (N,) axial mud drag.
        bha_mass_kg, bha_gravity_n, bha_drag_n_s_m: the same for the collars. inclination_rad: (N,) at the centres.
        tangent_change_sq, tangent_change_dot_load, load_sq: (N,) |d|^2, d.q [N], |q|^2 [N^2] of the soft-string
        wall force N = |T d + q| (axial.normal_force). friction: (N,) the interval's friction factor.
    """

    mass_kg: np.ndarray
    stiffness_n_m: np.ndarray
    gravity_n: np.ndarray
    drag_n_s_m: np.ndarray
    inclination_rad: np.ndarray
    bha_mass_kg: float
    bha_gravity_n: float
    bha_drag_n_s_m: float
    tangent_change_sq: np.ndarray
    tangent_change_dot_load: np.ndarray
    load_sq: np.ndarray
    friction: np.ndarray

    @property
    def off_bottom_hook_load_n(self) -> float:
        """The hook load with the bit off bottom and no axial friction (rotating): the string's weight along the
        hole [N], the autodriller's reference."""
        return float(self.gravity_n.sum() + self.bha_gravity_n)


def _tangents(cfg: Config, md_m: np.ndarray, drilled_m: float = 0.0) -> np.ndarray:
    """Unit tangents (n, 3) (north, east, down) of the hole at ``md_m``: the survey's, or without one a straight
    hole at the BHA's inclination (``drilled_m``: coupling.survey_for's)."""
    from .coupling import survey_for

    survey = survey_for(cfg, drilled_m)
    if survey is None:
        a = math.radians(cfg.well.inclination_deg)
        return np.tile([math.sin(a), 0.0, math.cos(a)], (md_m.shape[0], 1))
    return survey.points_at(np.minimum(md_m, survey.td_md_m))[1]


def axial_elements(cfg: Config, depth_m: np.ndarray, length_m: float, drilled_m: float = 0.0) -> AxialElements:
    """The axial constants of the elements centred at ``depth_m`` (N,) [m], each ``length_m`` long (MODEL.md 9.1);
    ``drilled_m``: of ``pipe.length_m``, the length the string has drilled (coupling.survey_for, MODEL.md 9.8)."""
    p, b, w = cfg.pipe, cfg.bha, cfg.well
    n = depth_m.shape[0]
    e = b.youngs_modulus_pa  # the pipe's steel: the torque-drag's E too
    area = math.pi / 4.0 * (p.od_m**2 - p.id_m**2)
    inner = math.pi / 4.0 * p.id_m**2
    rho_m = w.mud_density_kg_m3
    k = np.full(n + 1, e * area / length_m)
    k[-1] = 2.0 * e * area / length_m
    k[0] = 1.0 / (1.0 / line_stiffness_n_m(cfg) + length_m / (2.0 * e * area))
    t_c = _tangents(cfg, depth_m, drilled_m)
    inc = np.arccos(np.clip(t_c[:, 2], -1.0, 1.0))
    t_a = _tangents(cfg, depth_m - length_m / 2.0, drilled_m)
    t_b = _tangents(cfg, depth_m + length_m / 2.0, drilled_m)
    d = t_b - t_a  # the soft string's t2 - t1 over the element
    t_mid = t_a + t_b
    t_mid /= np.linalg.norm(t_mid, axis=1, keepdims=True)
    w_b = (p.density_kg_m3 - rho_m) * G_ACC * area
    q = w_b * length_m * (np.array([0.0, 0.0, 1.0]) - t_mid[:, 2:3] * t_mid)
    mu_el = np.where(depth_m <= w.casing_shoe_md_m, p.friction_cased, p.friction_open_hole)
    mu = viscosity_of(cfg)
    r_hole = w.hole_diameter_m / 2.0
    drag = 2.0 * math.pi * mu * length_m / math.log(r_hole / (p.od_m / 2.0))
    a_c = math.pi / 4.0 * (b.collar_od_m**2 - b.collar_id_m**2)
    a_ci = math.pi / 4.0 * b.collar_id_m**2
    inc_bit = math.radians(w.inclination_deg)
    return AxialElements(
        mass_kg=np.full(n, (p.density_kg_m3 * area + rho_m * inner) * length_m), stiffness_n_m=k,
        gravity_n=w_b * length_m * np.cos(inc), drag_n_s_m=np.full(n, drag),
        inclination_rad=inc, bha_mass_kg=(b.density_kg_m3 * a_c + rho_m * a_ci) * b.length_m,
        bha_gravity_n=(b.density_kg_m3 - rho_m) * G_ACC * a_c * b.length_m * math.cos(inc_bit),
        bha_drag_n_s_m=2.0 * math.pi * mu * b.length_m / math.log(r_hole / (b.collar_od_m / 2.0)),
        tangent_change_sq=np.einsum("ij,ij->i", d, d), tangent_change_dot_load=np.einsum("ij,ij->i", d, q),
        load_sq=np.einsum("ij,ij->i", q, q), friction=mu_el.astype(float))


def pack_axial(p_tors: np.ndarray, cfg: Config, ax: AxialElements) -> np.ndarray:
    """The distributed string's packed parameters ``p_tors`` extended by the axial block (P_AX points to it)."""
    n = int(p_tors[R.P_NEL])
    pa = p_tors.shape[0]
    p = np.zeros(pa + AX.param_size(n))
    p[:pa] = p_tors
    p[R.P_AX] = pa
    h, k = cfg.hoist, rgd_constants(cfg)
    q = p[pa:]
    q[AX.AP_MODE] = AX.HOIST_MODES[h.mode]
    q[AX.AP_KTOP] = ax.stiffness_n_m[0]
    q[AX.AP_MB], q[AX.AP_GB], q[AX.AP_CB] = ax.bha_mass_kg, ax.bha_gravity_n, ax.bha_drag_n_s_m
    q[AX.AP_KBHA] = ax.stiffness_n_m[-1]
    q[AX.AP_WF], q[AX.AP_KC], q[AX.AP_TCW], q[AX.AP_TFW] = k["wf_n"], k["kc_n_m"], k["tcw_m"], k["tfw_m"]
    q[AX.AP_SECTOR] = 2.0 * math.pi / cfg.bit.blades
    q[AX.AP_NCELL] = cfg.bit.surface_cells
    q[AX.AP_KP], q[AX.AP_KI] = h.autodriller_kp_m_s_n, h.autodriller_ki_m_s2_n
    q[AX.AP_VMAX], q[AX.AP_AMAX] = h.max_block_speed_m_s, h.max_block_accel_m_s2
    q[AX.AP_HOOKREF] = ax.off_bottom_hook_load_n
    q[AX.AP_BITM] = AX.BIT_MODELS[cfg.bit.model]
    q[AX.AP_RBIT] = bit_radius_m(cfg)
    m0 = AX.N_AX_SCALAR_PARAM
    q[m0:m0 + n] = ax.mass_kg
    q[m0 + n:m0 + 2 * n + 1] = ax.stiffness_n_m
    q[m0 + 2 * n + 1:m0 + 3 * n + 1] = ax.gravity_n
    q[m0 + 3 * n + 1:m0 + 4 * n + 1] = ax.drag_n_s_m
    for k, arr in enumerate((ax.tangent_change_sq, ax.tangent_change_dot_load, ax.load_sq, ax.friction)):
        q[m0 + (4 + k) * n + 1:m0 + (5 + k) * n + 1] = arr
    q[m0 + AX.AM_INV_MASS * n + 1:m0 + (AX.AM_INV_MASS + 1) * n + 1] = 1.0 / ax.mass_kg
    return p


def static_state(cfg: Config, ax: AxialElements, wob_n: float, phi_rad: float, off_bottom: bool) -> np.ndarray:
    """The axial state block of the string hanging still, rotating (no axial friction), block at 0: with the bit
    on bottom under ``wob_n`` [N] (the surface cut flat at the depth that gives it: the wear flats carry up to
    W_f, the cutting depth the rest), or off bottom (WOB 0, the hole bottom hoist.off_bottom_clearance_m below the bit)."""
    n, ncell = ax.mass_kg.shape[0], cfg.bit.surface_cells
    wob = 0.0 if off_bottom else float(wob_n)
    t_bha = ax.bha_gravity_n - wob  # tension of the spring above the BHA
    tension = t_bha + np.cumsum(ax.gravity_n[::-1])[::-1]  # (N,) tension of spring i (above element i)
    k = ax.stiffness_n_m
    u = np.cumsum(tension / k[:n])
    zb = u[-1] + t_bha / k[n]
    out = np.zeros(AX.state_size(n, ncell))
    out[:n] = u
    b = 2 * n
    out[b + AX.AS_ZB] = zb
    out[b + AX.AS_PHISW] = phi_rad
    out[b + AX.AS_ZSW] = zb
    if off_bottom:
        bottom = zb + cfg.hoist.off_bottom_clearance_m
    else:
        kc = rgd_constants(cfg)
        bottom = zb - max(wob - kc["wf_n"], 0.0) / kc["kc_n_m"]
    out[b + AX.AS_DEEP] = bottom
    out[b + AX.N_AX_SCALAR_STATE:AX.tail_start(n, ncell)] = bottom
    return out


def _extended(x_new: np.ndarray, x: np.ndarray, y: np.ndarray, above) -> np.ndarray:
    """y at ``x_new``: linear between the points (x, y) (x increasing from 0), ``above(x)`` where x < 0."""
    out = np.interp(x_new, x, y)
    up = x_new < 0.0
    out[up] = above(x_new[up])
    return out


def lengthened_state(s: np.ndarray, n: int, el_old, el_new, ax_old: AxialElements, ax_new: AxialElements,
                     added_m: float) -> np.ndarray:
    """The kernel state ``s`` (torsional 9 + 2N entries, then the axial block) of the string whose layout was
    ``el_old``/``ax_old``, carried over to the string ``added_m`` [m] longer (``el_new``/``ax_new``, the same N
    elements): the pipe is added at the top (MODEL.md 9.8).

    Every field is a function of the old string's material coordinate sigma (0 at its top, L at the bit); the new
    element j sits at sigma_j = (j + 1/2) dl' - added. Inside the old string the fields are linear between the
    top (the top drive, the material top of the axial string), the element centres and the BHA; on the added pipe
    (sigma < 0) the twist carries the top torque T (phi = phi_td - sigma T/GJ), the axial strain the hook tension
    plus the added pipe's weight (u = u(0) - (T_h |sigma| + g sigma^2/2)/EA), the speeds are the top's. The top
    drive turns to phi_td + added T/GJ (the top torque is unchanged), the block is placed where the line carries
    T_h plus the change of the string's weight along the hole (the hook takes it at once, so that the
    autodriller's WOB, the off-bottom hook load minus the hook load, carries on unchanged), and the axial
    coordinates shift by -added (the bit, the rock surface and the hole bottom stay where they are in the hole);
    the block's shift is summed in AT_BLOCK_SHIFT."""
    out = np.array(s, dtype=float)
    th0, w0, sa = R.N_STATE, R.N_STATE + n, R.N_STATE + 2 * n
    b = sa + 2 * n
    dl, d = el_old.length_m, float(added_m)
    x = np.concatenate(([0.0], (np.arange(n) + 0.5) * dl, [n * dl]))
    xn = (np.arange(n) + 0.5) * el_new.length_m - d
    # torsion
    k0 = el_old.stiffness_n_m_rad[0]
    gj = k0 * dl / 2.0
    td, torque = s[R.S_TD], k0 * (s[R.S_TD] - s[th0])
    phi = np.concatenate(([td], s[th0:th0 + n], [s[R.S_PHI]]))
    omega = np.concatenate(([s[R.S_WTD]], s[w0:w0 + n], [s[R.S_W]]))
    out[th0:th0 + n] = _extended(xn, x, phi, lambda z: td - z * torque / gj)
    out[w0:w0 + n] = _extended(xn, x, omega, lambda z: np.full(z.shape, s[R.S_WTD]))
    out[R.S_TD] = td + d * torque / gj
    # axial
    ea = ax_old.stiffness_n_m[-1] * dl / 2.0
    u0, zblk = s[sa], s[b + AX.AS_ZBLK]
    hook = ax_old.stiffness_n_m[0] * (u0 - zblk)
    g = ax_old.gravity_n[0] / dl  # the buoyed weight per metre along the hole at the top
    top = u0 - 0.5 * dl * hook / ea  # the material top
    u = np.concatenate(([top], s[sa:sa + n], [s[b + AX.AS_ZB]]))
    v = np.concatenate(([s[sa + n]], s[sa + n:sa + 2 * n], [s[b + AX.AS_VB]]))
    out[sa:sa + n] = _extended(xn, x, u, lambda z: top - (hook * -z + 0.5 * g * z * z) / ea) - d
    out[sa + n:sa + 2 * n] = _extended(xn, x, v, lambda z: np.full(z.shape, s[sa + n]))
    hook_new = hook + ax_new.off_bottom_hook_load_n - ax_old.off_bottom_hook_load_n  # the string's new weight
    zblk_new = out[sa] - hook_new / ax_new.stiffness_n_m[0]
    out[b + AX.AS_ZBLK] = zblk_new
    for k in (AX.AS_ZB, AX.AS_ZSW, AX.AS_DEEP):
        out[b + k] -= d
    tail = s.shape[0] - AX.N_AX_TAIL  # (the tail ends the state)
    out[b + AX.N_AX_SCALAR_STATE:tail] -= d  # the rock surface
    out[tail + AX.AT_ADDED] += d
    out[tail + AX.AT_BLOCK_SHIFT] += zblk - zblk_new
    return out


def added_pipe_m(axial: np.ndarray) -> float:
    """The pipe added to ``pipe.length_m`` as the string drilled (MODEL.md 9.8), from an axial block."""
    return float(axial[axial.shape[0] - AX.N_AX_TAIL + AX.AT_ADDED])


#: What the rig's depth and hook measurements read from the axial block (Snapshot.drilling, MODEL.md 9.6), SI:
#: bit depth and hole depth (the deepest the bit has cut) as measured depths [m], the block's position [m, positive
#: = lowered from the start] and velocity [m/s], the bit's axial speed [m/s, positive = downhole], the rate of
#: penetration [m/s] over hoist.rop_window_s, and on_bottom (1 while the bit touches the rock, else 0).
DRILLING_NAMES = ("bit_depth_m", "hole_depth_m", "block_position_m", "block_velocity_m_s", "bit_axial_speed_m_s",
                  "rop_m_s", "on_bottom")


def hole_bottom_z(axial: np.ndarray, n: int) -> float:
    """The hole bottom's axial coordinate in an axial block of ``n`` elements: the deepest cut, or the bit when it
    is deeper (the sweep records a cut after the step that made it: the bit may be a hair deeper)."""
    b = 2 * n
    return float(max(axial[b + AX.AS_DEEP], axial[b + AX.AS_ZB]))


def drilling_values(axial: np.ndarray, n: int, bottom0_md_m: float, bottom0_z_m: float, rop_m_s: float,
                    wob_n: float) -> np.ndarray:
    """DRILLING_NAMES from an axial block ``axial`` (Snapshot.axial) of ``n`` elements. The hole bottom at the
    start (axial coordinate ``bottom0_z_m``) is at measured depth ``bottom0_md_m`` (pipe.length_m: the string's
    length is the bit depth on bottom); depths move with the axial coordinates from there, and with the pipe
    added as the string drilled (lengthened_state)."""
    b, t = 2 * n, axial.shape[0] - AX.N_AX_TAIL
    zb, deep = axial[b + AX.AS_ZB], hole_bottom_z(axial, n)
    md0 = bottom0_md_m + axial[t + AX.AT_ADDED] - bottom0_z_m  # the frame moved by the pipe added (9.8)
    return np.array([md0 + zb, md0 + deep, axial[b + AX.AS_ZBLK] + axial[t + AX.AT_BLOCK_SHIFT],
                     axial[b + AX.AS_VBLK], axial[b + AX.AS_VB], rop_m_s, 1.0 if wob_n > 0.0 else 0.0])


def element_tensions_n(axial: np.ndarray, ax: AxialElements) -> np.ndarray:
    """(N,) the tension [N] of the spring above each element (positive = tension; element 0's is the hook's line
    in series with its top half): k_i (u_i - u_{i-1}), u_{-1} = the block's position."""
    n = ax.mass_kg.shape[0]
    u = axial[:n]
    above = np.concatenate(([axial[2 * n + AX.AS_ZBLK]], u[:-1]))
    return ax.stiffness_n_m[:n] * (u - above)


__all__ = ["AxialElements", "DRILLING_NAMES", "added_pipe_m", "lengthened_state", "drilling_values", "element_tensions_n", "hole_bottom_z", "axial_elements", "axial_on", "bit_radius_m",
           "line_stiffness_n_m", "pack_axial", "rgd_constants", "static_state", "steady_cut"]
