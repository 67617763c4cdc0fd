"""The distributed drill string: N torsional pipe elements between the top drive and the BHA (docs/MODEL.md 7).

Element i (0 at the top, N-1 above the BHA) is the pipe between depths i*dl and (i+1)*dl, dl = L_p/N, with its
polar inertia J_i = rho J_p dl at its centre, its own Couette damping c_i and its share T_i of the pipe-wall
friction (the tool joints whose wall forces fall in it, coupling.element_friction). Springs join the centres:

    spring 0:   top drive - element 0       k = G J_p / (dl/2)
    spring i:   element i-1 - element i     k = G J_p / dl
    spring N:   element N-1 - BHA           k = G J_p / (dl/2)

so their compliances add up to L_p/(G J_p) (the whole pipe's, Eq. 7). Per element:

    J_i w_i' = k_i (theta_{i-1} - theta_i) - k_{i+1} (theta_i - theta_{i+1}) - c_i w_i
               - T_i mu^(w_i r_tj)   (element_resist: the Karnopp stick band or the regularised law,
                                      with the pipe's own rho_s and weakening speed, MODEL.md 3.5-3.6)

with theta_{-1} = theta_td and theta_N = phi. The BHA (rotor.bha_rhs) takes the torque of spring N; the top drive
(rotor.drive_rhs) the torque of spring 0, which is the surface torque.

State layout: the 9 entries of rotor.STATE_NAMES, then theta_0..theta_{N-1} [rad], then w_0..w_{N-1} [rad/s].
Parameter layout: the rotor.N_PARAM entries (P_NEL = N), then J (N), k (N+1), c (N), T (N) from P_EL.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import axial as AX
from . import rotor as R
from ._jit import kernel, njit
from .contact import stribeck
from .drive_control import pipe_impedance
from .friction import KARNOPP, SOLVE_TOL, WEAKENING_GONE, exp_step, hold, linear_root_from, newton_accepts, sliding
from .params import Config
from .rheology import NEWTONIAN, couette_per_length, fluid_torque, viscosity_of

P_EL = R.N_PARAM  # first element array in the packed parameter vector


def state_size(n_elements: int) -> int:
    """Length of the state vector with ``n_elements`` pipe elements (0 = lumped)."""
    return R.N_STATE + 2 * n_elements


def param_size(n_elements: int) -> int:
    """Length of the packed parameter vector with ``n_elements`` pipe elements (0 = lumped)."""
    return R.N_PARAM + (4 * n_elements + 1 if n_elements else 0)


def offsets(n: int) -> tuple[int, int, int, int]:
    """Start indices of J, k, c, T in the packed parameters for ``n`` elements."""
    return P_EL, P_EL + n, P_EL + 2 * n + 1, P_EL + 3 * n + 1


@dataclass(frozen=True, eq=False)
class StringElements:
    """The distributed string's constants (SI), element 0 at the top.

    Attributes:
        depth_m: (N,) measured depth of each element's centre [m]. length_m: dl [m].
        inertia_kg_m2: (N,) polar inertia of each element's steel [kg m^2].
        stiffness_n_m_rad: (N+1,) springs top drive-0, 0-1, ..., (N-1)-BHA [N m/rad].
        damping_n_m_s_rad: (N,) Couette damping of each element [N m s/rad].
    """

    depth_m: np.ndarray
    length_m: float
    inertia_kg_m2: np.ndarray
    stiffness_n_m_rad: np.ndarray
    damping_n_m_s_rad: np.ndarray

    @property
    def n(self) -> int:
        return int(self.depth_m.shape[0])


def string_elements(cfg: Config) -> StringElements:
    """The elements of ``cfg.string.elements`` along ``cfg.pipe`` (MODEL.md 7.1-7.3)."""
    p, n = cfg.pipe, int(cfg.string.elements)
    dl = p.length_m / n
    jp = math.pi / 32.0 * (p.od_m**4 - p.id_m**4)  # polar second moment of area [m^4]
    gj = p.shear_modulus_pa * jp
    k = np.full(n + 1, gj / dl)
    k[0] = k[-1] = 2.0 * gj / dl
    c = couette_per_length(viscosity_of(cfg), p.od_m / 2.0, cfg.well.hole_diameter_m / 2.0) * dl
    return StringElements(depth_m=(np.arange(n) + 0.5) * dl, length_m=dl,
                          inertia_kg_m2=np.full(n, p.density_kg_m3 * jp * dl), stiffness_n_m_rad=k,
                          damping_n_m_s_rad=np.full(n, c))


def pack(p_rotor: np.ndarray, el: StringElements, friction_n_m: np.ndarray) -> np.ndarray:
    """The rotor's packed parameters extended by the elements' arrays (``friction_n_m`` (N,): T_i [N m])."""
    n = el.n
    p = np.zeros(param_size(n))
    p[:R.N_PARAM] = p_rotor
    p[R.P_NEL] = n
    p[R.P_DL] = el.length_m
    oj, ok, oc, _ = offsets(n)
    p[oj:oj + n] = el.inertia_kg_m2
    p[ok:ok + n + 1] = el.stiffness_n_m_rad
    p[oc:oc + n] = el.damping_n_m_s_rad
    set_friction(p, friction_n_m)
    return p


def set_friction(p: np.ndarray, friction_n_m: np.ndarray) -> None:
    """Replace the elements' friction T_i [N m] in packed parameters ``p`` (and T_z = sum T_i) in place."""
    n = int(p[R.P_NEL])
    friction_n_m = np.asarray(friction_n_m, dtype=float)
    if friction_n_m.shape != (n,):
        raise ValueError(f"friction_n_m has shape {friction_n_m.shape}, expected ({n},)")
    ot = offsets(n)[3]
    p[ot:ot + n] = friction_n_m
    p[R.P_TZ] = float(friction_n_m.sum())


@njit(inline="always")
def element_fluid(w, c, p):
    """The mud's torque [N m] on a pipe element turning at ``w`` [rad/s]: c_i w (Newtonian) or the rheology's."""
    mode = int(p[R.P_FLUID])
    if mode == NEWTONIAN:
        return c * w
    a = p[R.P_RPIPE]
    return fluid_torque(w, a, p[R.P_RHOLE], p[R.P_DL], mode, p[R.P_MUPL], p[R.P_TAUY], p[R.P_HBN], p[R.P_DV] / a)


@njit(inline="always")
def karnopp_resist(w, m_ext, j, tf, fluid, edge, rtj, band, rho_s, vwp, tau):
    """(resisting torque, its friction part) [N m] of the Karnopp law on a pipe element turning at ``w`` [rad/s]
    under the spring torque ``m_ext`` [N m], with inertia ``j``, dynamic friction torque ``tf``, the mud's torque
    ``fluid`` at ``w`` and ``edge`` = |the mud's torque at the band's edge|: inside the stick band the element is
    held (its speed relaxes to 0 with ``tau``) up to the static capacity rho_s T_i plus ``edge`` (the yield torque);
    outside it slides."""
    v = w * rtj
    if abs(v) < band:
        r = hold(m_ext + j * w / tau, rho_s * tf + edge)
        return r, hold(r - fluid, rho_s * tf)  # the friction's share; the mud carries the rest
    f = tf * sliding(v, rho_s, 1.0, vwp)
    return fluid + f, f


@njit(inline="always")
def element_resist(w, m_ext, j, tf, c, p):
    """(resisting torque, its friction part) [N m] of a pipe element turning at ``w`` [rad/s] under the spring
    torque ``m_ext`` [N m], with inertia ``j``, dynamic friction torque ``tf`` and damping ``c`` (module docstring):
    the regularised law, or :func:`karnopp_resist`."""
    rtj = p[R.P_RTJ]
    if int(p[R.P_FMODEL]) != KARNOPP:
        fluid = element_fluid(w, c, p)
        f = tf * stribeck(w * rtj, p[R.P_TZR], 1.0, p[R.P_VWP])
        return fluid + f, f
    band = p[R.P_DV]
    return karnopp_resist(w, m_ext, j, tf, element_fluid(w, c, p), abs(element_fluid(band / rtj, c, p)), rtj, band,
                          p[R.P_TZR], p[R.P_VWP], p[R.P_TAU])


@kernel
def rhs_axial(s, u, p, ds, o, fr, want_fr):
    """d state/dt of the axial-torsional string (axial.py's docstring; MODEL.md 9): the torsional string's rows
    with each element's friction against its resultant sliding velocity, the axial rows, the BHA with the bit
    force of the depth of cut, the block; the held entries (block velocity, autodriller integral, the cut
    surface) have zero rate. With ``want_fr`` each element's friction torque [N m] goes to ``fr`` (N,)."""
    n = int(p[R.P_NEL])
    oj, ok, oc = P_EL, P_EL + n, P_EL + 2 * n + 1
    th0, w0 = R.N_STATE, R.N_STATE + n
    pa = int(p[R.P_AX])
    ncell = int(p[pa + AX.AP_NCELL])
    sa = R.N_STATE + 2 * n
    b = sa + 2 * n
    ss = b + AX.N_AX_SCALAR_STATE
    am = pa + AX.N_AX_SCALAR_PARAM
    ac = am + 3 * n + 1
    karnopp = int(p[R.P_FMODEL]) == KARNOPP
    band, tau, rho_s, vwp, rtj = p[R.P_DV], p[R.P_TAU], p[R.P_TZR], p[R.P_VWP], p[R.P_RTJ]
    band_w = band / rtj  # the stick band's edge as a speed of rotation [rad/s]
    wob, wc, doc = AX.bit_and_block_rows(s, p, sa, ss, pa, n, s[R.S_PHI], ds, band, tau, karnopp)
    R.bha_rhs(s, u, p, p[ok + n] * (s[th0 + n - 1] - s[R.S_PHI]), 0.0, ds, o, wob, wc)
    for k in range(2 * ncell + AX.N_AX_TAIL):
        ds[ss + k] = 0.0
    t_top = p[ok] * (s[R.S_TD] - s[th0])
    t_above = t_top
    hook = AX.hook_load(s, p, sa, pa, n)
    ta_above = hook
    friction = 0.0
    for i in range(n):
        below = s[th0 + i + 1] if i < n - 1 else s[R.S_PHI]
        t_below = p[ok + i + 1] * (s[th0 + i] - below)
        ta_below, f_ext, cap_f = AX.element_load(s, p, sa, am, n, i, ta_above)
        w, va, c = s[w0 + i], s[sa + n + i], p[oc + i]
        m_ext = t_above - t_below
        fl_edge = abs(element_fluid(band_w, c, p)) if karnopp else 0.0
        rt, ra, ft, _ = AX.resist2(w, va, m_ext, f_ext, p[oj + i], p[am + i], cap_f, element_fluid(w, c, p),
                                   fl_edge, p[ac + i], rtj, karnopp, band, tau, rho_s, vwp, vwp)
        ds[th0 + i] = w
        ds[w0 + i] = (m_ext - rt) / p[oj + i]
        ds[sa + i] = va
        ds[sa + n + i] = (f_ext - ra) / p[am + i]
        friction += ft
        if want_fr:
            fr[i] = ft
        t_above = t_below
        ta_above = ta_below
    R.drive_rhs(s, u, p, t_top, ds, o)
    o[R.O_TZ] = friction
    o[R.O_HOOK] = hook
    o[R.O_DOC] = doc


@njit
def rhs(s, u, p, ds, o):
    """d state/dt of either string model: lumped (P_NEL = 0, rotor.rhs) or distributed (module docstring), with
    the axial string when P_AX is set (:func:`rhs_axial`)."""
    n = int(p[R.P_NEL])
    if n == 0:
        R.rhs(s, u, p, ds, o)
        return
    if p[R.P_WAVE] != 0.0:
        if p[R.P_AX] != 0.0:  # (the elements' axial rows are the wave step's: their rates are not set here)
            cap = ds[ds.shape[0] - AXIAL_SCRATCH:]  # the step scratch in the tail of ds, whose rates (the axial
            # scalars') this branch does not set: no allocation, so rhs also compiles inside a kernel
            # (integrate.rk4_step calls it through _rhs; numba types a callee with the caller's _nrt=False when
            # the callee has not been compiled before in the process, and then refused np.empty)
            wave_axial_scratch(s, p, cap)
            rhs_wave_axial(s, u, p, ds, o, s, cap)
        else:
            rhs_wave(s, u, p, ds, o)
        return
    if p[R.P_AX] != 0.0:
        rhs_axial(s, u, p, ds, o, ds, False)
        return
    oj, ok, oc, ot = P_EL, P_EL + n, P_EL + 2 * n + 1, P_EL + 3 * n + 1
    th0, w0 = R.N_STATE, R.N_STATE + n
    karnopp = int(p[R.P_FMODEL]) == KARNOPP
    t_bottom = p[ok + n] * (s[th0 + n - 1] - s[R.S_PHI])
    wob = u[R.U_WOB]
    R.bha_rhs(s, u, p, t_bottom, 0.0, ds, o, wob, R.static_cut(wob, p))
    t_top = p[ok] * (s[R.S_TD] - s[th0])
    t_above = t_top
    friction = 0.0
    # the per-call constants read once (the stores to ds would make numba reload them from p every element)
    rtj, band, rho_s, vwp, tau = p[R.P_RTJ], p[R.P_DV], p[R.P_TZR], p[R.P_VWP], p[R.P_TAU]
    newtonian = int(p[R.P_FLUID]) == NEWTONIAN
    wband = band / rtj
    edge_rheology = 0.0 if newtonian else abs(element_fluid(wband, 0.0, p))  # (no c in a non-Newtonian torque)
    for i in range(n):
        below = s[th0 + i + 1] if i < n - 1 else s[R.S_PHI]
        t_below = p[ok + i + 1] * (s[th0 + i] - below)
        w = s[w0 + i]
        ds[th0 + i] = w
        c, tf, j = p[oc + i], p[ot + i], p[oj + i]
        if karnopp:
            if newtonian:
                r, f = karnopp_resist(w, t_above - t_below, j, tf, c * w, abs(c * wband), rtj, band, rho_s, vwp, tau)
            else:
                r, f = karnopp_resist(w, t_above - t_below, j, tf, element_fluid(w, c, p), edge_rheology, rtj, band,
                                      rho_s, vwp, tau)
            ds[w0 + i] = (t_above - t_below - r) / j
        else:  # the regularised law, term by term as it always was (older logs re-simulate bit for bit)
            f = tf * stribeck(w * rtj, rho_s, 1.0, vwp)
            ds[w0 + i] = (t_above - t_below - element_fluid(w, c, p) - f) / j
        friction += f
        t_above = t_below
    R.drive_rhs(s, u, p, t_top, ds, o)
    o[R.O_TZ] = friction


@njit
def element_friction(s, p, out):
    """Friction torque [N m] of each element at state ``s`` into ``out`` (N,) (the hold's share in the stick
    band, the sliding law's outside it)."""
    n = int(p[R.P_NEL])
    if p[R.P_WAVE] != 0.0:  # the characteristics scheme keeps each node's friction of its last step
        sw = R.N_STATE + 2 * n + WS_FR
        for i in range(n):
            out[i] = s[sw + i]
        return
    if p[R.P_AX] != 0.0:  # the axial string's law (its inputs do not enter the elements' friction)
        rhs_axial(s, np.zeros(R.N_INPUT), p, np.empty(s.shape[0]), np.empty(R.N_OUT), out, True)
        return
    ok, oc, ot, w0 = P_EL + n, P_EL + 2 * n + 1, P_EL + 3 * n + 1, R.N_STATE + n
    t_above = p[ok] * (s[R.S_TD] - s[R.N_STATE])
    for i in range(n):
        below = s[R.N_STATE + i + 1] if i < n - 1 else s[R.S_PHI]
        t_below = p[ok + i + 1] * (s[R.N_STATE + i] - below)
        out[i] = element_resist(s[w0 + i], t_above - t_below, p[P_EL + i], p[ot + i], p[oc + i], p)[1]
        t_above = t_below


def spring_torques(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Torque [N m] in each of the N+1 springs (top drive - element 0 first, element N-1 - BHA last)."""
    n = int(p[R.P_NEL])
    if p[R.P_WAVE] != 0.0:  # the characteristics scheme: the torque at the top of each segment, of its last step
        sw = R.N_STATE + 2 * n + WS_FR + n
        return s[sw:sw + n + 1].copy()
    ok = offsets(n)[1]
    angles = np.concatenate(([s[R.S_TD]], s[R.N_STATE:R.N_STATE + n], [s[R.S_PHI]]))
    return p[ok:ok + n + 1] * -np.diff(angles)


# --- the characteristics scheme (string.scheme = characteristics, MODEL.md 7.7) ----------------------------------
# Between the friction nodes (the element centres) the pipe is a lossless line: with the speed w = f + g and the
# torque T = Z (f - g) (Z = J_p sqrt(G rho), f travelling down and g up at c = sqrt(G/rho)), each wave keeps its value
# while it travels, so at Courant number 1 (a cell = c dt) a step moves every cell by one: a ring buffer per segment
# and direction. A node is massless (the inertia is in the lines): its incoming waves f_a (from above) and g_b (from
# below) give the torque balance 2 Z (f_a + g_b - w) = F(w) (friction + mud of its element), solved exactly
# (wave_node), and it sends w - f_a up and w - g_b down. The top drive and the BHA take the RK4 step with the line
# torques Z (w_td - 2 g) and Z (2 f - w_bha), their arriving wave held at the mean of its values at the step's ends.
# Parameter block at p[P_WAVE]: Z [N m s/rad], M (cells per direction), the N+1 segments' delays [steps] (top drive -
# node 0, node i-1 - node i, node N-1 - BHA), their buffer offsets. State block after the 9 + 2N entries:
WS_K, WS_AU0, WS_ADN, WS_TZ, WS_FR = range(5)  # steps taken; the up-wave held at the top drive and the down-wave at
# the BHA over the next step [rad/s]; the nodes' total friction [N m]; then the node frictions (N) [N m], the torque at
# the top of each segment (N+1) [N m], the down-going cells (M) and the up-going cells (M) [rad/s]
N_WAVE_HEAD = 4  # the entries the RK4 stages read (WS_K .. WS_TZ)


def wave_delays(cfg: Config) -> np.ndarray:
    """The N+1 segments' wave travel times in whole steps: each node's depth (element centre) as a whole number of
    steps of travel c dt from the top drive, the BHA at round(L / (c dt)) (MODEL.md 7.7)."""
    p, n = cfg.pipe, int(cfg.string.elements)
    cell = math.sqrt(p.shear_modulus_pa / p.density_kg_m3) * cfg.sim.dt_s
    depth = np.concatenate(([0.0], (np.arange(n) + 0.5) * p.length_m / n, [p.length_m]))
    return np.diff(np.rint(depth / cell).astype(np.int64))


def wave_state_size(n: int, cells: int) -> int:
    """Length of the characteristics scheme's state block for ``n`` nodes and ``cells`` cells per direction."""
    return WS_FR + 2 * n + 1 + 2 * cells


def pack_waves(p: np.ndarray, cfg: Config) -> np.ndarray:
    """The distributed string's packed parameters ``p`` with the characteristics scheme's block appended."""
    n = int(p[R.P_NEL])
    m = wave_delays(cfg)
    pw = p.shape[0]
    out = np.concatenate((p, np.zeros(2 + 2 * (n + 1) + n)))
    out[R.P_WAVE] = pw
    z = out[pw] = pipe_impedance(cfg)
    out[pw + 1] = float(m.sum())
    out[pw + 2:pw + 3 + n] = m
    out[pw + 3 + n:pw + 4 + 2 * n] = np.concatenate(([0], np.cumsum(m)[:-1]))
    oc = P_EL + 2 * n + 1
    out[pw + 4 + 2 * n:pw + 4 + 3 * n] = 1.0 / (2.0 * z + p[oc:oc + n])  # each node's 1/(2Z + c_i): node_solve
    return out


def chain_params(p: np.ndarray) -> np.ndarray:
    """The chain's packed parameters of a characteristics scheme's ``p`` (for the steady start's equilibrium)."""
    n = int(p[R.P_NEL])
    out = p[:param_size(n)].copy()
    out[R.P_WAVE] = 0.0
    out[R.P_AX] = 0.0  # (the axial block is not in the copy either)
    return out


def waves_from_chain(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The characteristics block for the string state ``s`` (9 + 2N: angles and speeds of the elements): in each
    segment the speed interpolated linearly between its end nodes and the torque of the chain's spring there
    (at rest: all zero; a steady rotation: exact). Used for the steady start and for set_state."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    z, cells = p[pw], int(p[pw + 1])
    m = p[pw + 2:pw + 3 + n].astype(np.int64)
    off = p[pw + 3 + n:pw + 4 + 2 * n].astype(np.int64)
    torque = spring_torques(s[:state_size(n)], chain_params(p))
    w = np.concatenate(([s[R.S_WTD]], s[R.N_STATE + n:R.N_STATE + 2 * n], [s[R.S_W]]))
    blk = np.zeros(wave_state_size(n, cells))
    d0 = WS_FR + 2 * n + 1
    for j in range(n + 1):
        r = np.arange(m[j])
        slots = off[j] + (-r) % m[j]  # the cell sent r steps ago is r cells from the segment's top (down-going)
        frac = r / m[j]
        blk[d0 + slots] = 0.5 * (w[j] + frac * (w[j + 1] - w[j]) + torque[j] / z)
        blk[d0 + cells + slots] = 0.5 * (w[j] + (1.0 - frac) * (w[j + 1] - w[j]) - torque[j] / z)
    blk[WS_AU0] = 0.5 * (w[0] - torque[0] / z)
    blk[WS_ADN] = 0.5 * (w[-1] + torque[-1] / z)
    oc = offsets(n)[2]
    fluid = np.array([element_fluid(float(w[1 + i]), float(p[oc + i]), p) for i in range(n)])
    blk[WS_FR:WS_FR + n] = torque[:-1] - torque[1:] - fluid
    blk[WS_TZ] = float(blk[WS_FR:WS_FR + n].sum())
    blk[WS_FR + n:WS_FR + 2 * n + 1] = torque
    return blk


def _cells(blk: np.ndarray, p: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(depth [m] along the pipe, down-going wave, up-going wave) [rad/s] of every cell of a characteristics block
    ``blk`` with packed parameters ``p`` (cell length ``cell_m`` = c dt), in order of depth per direction: a cell
    sent r steps ago is r cells below its segment's top (down) or above its bottom (up), and sits in slot
    (k - r) mod m of its segment's buffer, k the steps taken (WS_K)."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    cells = int(p[pw + 1])
    m = p[pw + 2:pw + 3 + n].astype(np.int64)
    off = p[pw + 3 + n:pw + 4 + 2 * n].astype(np.int64)
    top = np.concatenate(([0], np.cumsum(m)[:-1]))
    k = int(blk[WS_K])
    d0 = WS_FR + 2 * n + 1
    xd, fd, xu, gu = [], [], [], []
    for j in range(n + 1):
        r = np.arange(m[j])
        slots = off[j] + (k - r) % m[j]
        xd.append((top[j] + r) * cell_m)
        fd.append(blk[d0 + slots])
        xu.append((top[j] + m[j] - r) * cell_m)
        gu.append(blk[d0 + cells + slots])
    xd, fd, xu, gu = (np.concatenate(a) for a in (xd, fd, xu, gu))
    order = np.argsort(xu, kind="stable")
    return xd, fd, np.column_stack((xu[order], gu[order]))


def lengthened_waves(blk: np.ndarray, p_old: np.ndarray, p_new: np.ndarray, added_m: float, cell_m: float,
                     w_td: float) -> np.ndarray:
    """The characteristics block of the string ``added_m`` [m] longer (packed parameters ``p_new``, the same N
    nodes), the pipe added at the top (MODEL.md 9.9): every cell's waves carried over on the material coordinate
    (the new cell at depth x takes the old string's waves at x - added, linear between the old cells), and on the
    added pipe the waves of the top: f, g = (w_td +- T/Z)/2 with the top torque T, so that the top torque, the
    waves travelling in the string and the held boundary waves carry over; the node frictions and the segment
    torques follow their material positions. ``w_td``: the top drive's speed [rad/s]; ``cell_m`` = c dt."""
    n = int(p_old[R.P_NEL])
    z = p_old[int(p_old[R.P_WAVE])]
    torque_top = blk[WS_FR + n]
    xd, fd, up = _cells(blk, p_old, cell_m)
    f_top, g_top = 0.5 * (w_td + torque_top / z), 0.5 * (w_td - torque_top / z)
    pw = int(p_new[R.P_WAVE])
    cells = int(p_new[pw + 1])
    m = p_new[pw + 2:pw + 3 + n].astype(np.int64)
    off = p_new[pw + 3 + n:pw + 4 + 2 * n].astype(np.int64)
    top = np.concatenate(([0], np.cumsum(m)[:-1]))
    out = np.zeros(wave_state_size(n, cells))
    d0 = WS_FR + 2 * n + 1
    d = float(added_m)
    for j in range(n + 1):
        r = np.arange(m[j])
        slots = off[j] + (-r) % m[j]  # the new block starts its step count at 0
        sd = (top[j] + r) * cell_m - d
        su = (top[j] + m[j] - r) * cell_m - d
        out[d0 + slots] = np.where(sd < 0.0, f_top, np.interp(sd, xd, fd))
        out[d0 + cells + slots] = np.where(su < 0.0, g_top, np.interp(su, up[:, 0], up[:, 1]))
    for k in (WS_AU0, WS_ADN):
        out[k] = blk[k]
    old_nodes = (np.cumsum(p_old[int(p_old[R.P_WAVE]) + 2:int(p_old[R.P_WAVE]) + 2 + n]) * cell_m)
    new_nodes = np.cumsum(m[:n]) * cell_m - d
    out[WS_FR:WS_FR + n] = np.interp(new_nodes, old_nodes, blk[WS_FR:WS_FR + n], left=0.0)
    seg_old = np.concatenate(([0.0], old_nodes))
    seg_new = np.concatenate(([0.0], new_nodes))
    out[WS_FR + n:WS_FR + 2 * n + 1] = np.interp(seg_new, seg_old, blk[WS_FR + n:WS_FR + 2 * n + 1])
    out[WS_FR + n] = torque_top
    out[WS_TZ] = float(out[WS_FR:WS_FR + n].sum())
    return out


@kernel
def rhs_wave(s, u, p, ds, o):
    """The top drive's and the BHA's rows under the characteristics scheme (the nodes are solved by wave_step)."""
    n = int(p[R.P_NEL])
    z = p[int(p[R.P_WAVE])]
    sw = R.N_STATE + 2 * n
    wob = u[R.U_WOB]
    R.bha_rhs(s, u, p, z * (2.0 * s[sw + WS_ADN] - s[R.S_W]), 0.0, ds, o, wob, R.static_cut(wob, p))
    R.drive_rhs(s, u, p, z * (s[R.S_WTD] - 2.0 * s[sw + WS_AU0]), ds, o)
    o[R.O_TZ] = s[sw + WS_TZ]


@kernel
def wave_node(wf, w_prev, tf, c, p, z):
    """(speed [rad/s], friction torque [N m]) of a massless node whose arriving waves sum to ``wf`` [rad/s], with
    dynamic friction torque ``tf`` and damping ``c``: 2 Z (wf - w) = fluid(w) + friction(w) (module notes above).

    It holds at exactly 0 while the torque that holds it, 2 Z wf, stays within the static capacity rho_s tf (plus
    the mud's torque at the stick band's edge, as for the chain); else it slides at the root of the balance with the
    sliding law of friction.sliding, by Newton's method inside the bracket (0, |wf|)."""
    rtj = p[R.P_RTJ]
    newtonian = int(p[R.P_FLUID]) == NEWTONIAN
    edge = abs(element_fluid(p[R.P_DV] / rtj, c, p))
    return node_solve(wf, w_prev, 0.0, tf, c, 2.0 * z, 1.0 / (2.0 * z + c), p[R.P_TZR], rtj / p[R.P_VWP],
                      linear_root_from(p[R.P_TZR]), edge, newtonian, p)


@njit(inline="always")
def node_fluid_slope(x, fl, c, newtonian, p):
    """d|fluid|/dw [N m s/rad] of a node's element at ``x`` >= 0 [rad/s], where its mud torque is ``fl``: c for a
    Newtonian mud, else a forward difference of the rheology's."""
    if newtonian:
        return c
    eps = 1e-9 * (1.0 + x)
    return (abs(element_fluid(x + eps, c, p)) - fl) / eps


@njit(inline="always")
def bracketed_newton(x, h, dh, lo, hi):
    """(next x, lo, hi) for the root of a decreasing balance h inside the bracket (lo, hi): the bracket narrowed by
    the sign of h at ``x``, then Newton's step with the slope ``dh``, or bisection where that leaves the bracket."""
    if h > 0.0:
        lo = x
    else:
        hi = x
    xn = x - h / dh if dh < 0.0 else 0.5 * (lo + hi)
    if not (lo < xn < hi):
        xn = 0.5 * (lo + hi)
    return xn, lo, hi


@njit(inline="always")
def start_from_last_friction(x, a, sg, f_prev, tf, c, z2, g):
    """Newton's start for a node solve (Newtonian mud), from the last step's speed ``x`` = |w_prev| [rad/s] and
    friction torque ``f_prev`` [N m]: one Newton step of today's balance 2 Z (|wf| - x) - c x - F with that friction
    F and its slope F' = -g (F - tf) (from F = tf (1 + (rho_s - 1) e^(-g x)): no exponential; MODEL.md 7.7), kept
    if it lies in the bracket (0, ``a`` = |wf|), else ``x``. Not moved when the node held or turned the other way
    last step (``x`` = 0 or ``f_prev`` of the other sign)."""
    if x > 0.0 and f_prev * sg > 0.0:
        fp = abs(f_prev)
        d = z2 + c - g * (fp - tf)
        if d > 0.0:
            xp = x + (z2 * (a - x) - c * x - fp) / d
            if 0.0 < xp < a:
                return xp
    return x


@njit(inline="always")
def resultant_curvature(sl, dsl, vwp, dirn, cross, isp):
    """G" for G = sl(|V|) D, the friction's share along one component u of the resultant sliding velocity
    (D = u/|V|, D' = dD/du = ``cross``, ``isp`` = 1/|V|): sl" D^3 + 3 sl' D D' + sl D" with D" = -3 D D'/|V| and
    sl" = -sl'/v_w (``dsl`` = sl'). The second derivative of a node's or a kick's balance for
    friction.newton_accepts (node_solve_axial, axial_kick_newton)."""
    return -dsl / vwp * dirn * dirn * dirn + 3.0 * (dsl - sl * isp) * dirn * cross


@njit(inline="always")
def node_solve(wf, w_prev, f_prev, tf, c, z2, inv, rho_s, g, lin, edge, newtonian, p):
    """:func:`wave_node` with its per-string constants given (wave_step computes them once per step): ``z2`` = 2 Z,
    ``inv`` = 1/(2 Z + c) (pack_waves keeps it per node: the linear root's division, on the path of every solve,
    is a multiplication),
    ``rho_s`` the static/dynamic ratio, ``g`` = r_tj / v_w [s/rad], ``lin`` = friction.linear_root_from(rho_s) (the
    g x from which the linear root passes the convergence test), ``edge`` = |the mud's torque at the stick band's
    edge| [N m], ``newtonian`` whether the mud is Newtonian (its torque c w). ``w_prev`` and ``f_prev`` are the node's
    speed [rad/s] and friction torque [N m] of the last step (0, 0 for none): Newton's start, moved by the step
    that the last friction and its slope give (no exponential; MODEL.md 7.7)."""
    load = z2 * wf
    if abs(load) <= rho_s * tf + edge:
        return 0.0, hold(load, rho_s * tf)
    a = abs(wf)
    sg = 1.0 if wf > 0.0 else -1.0
    x_lin = (z2 * a - tf) * inv  # the root with the dynamic friction and a Newtonian mud
    if newtonian and (tf == 0.0 or lin <= x_lin * g) and x_lin < a:  # the weakening is within the test there (or
        # there is no friction, the vertical hole's nodes): it is the root
        return sg * x_lin, sg * tf
    lo, hi = 0.0, a
    x = abs(w_prev) if (w_prev * sg > 0.0 and abs(w_prev) < a) else max(0.0, x_lin)
    if newtonian:
        x = start_from_last_friction(x, a, sg, f_prev, tf, c, z2, g)
    tol = SOLVE_TOL * (z2 * a + rho_s * tf)  # the balance's residual [N m] taken as converged: 1e-12 of its scale
    xg = x * g
    e = math.exp(-xg) if xg < WEAKENING_GONE else 0.0
    for _ in range(60):
        fl = c * x if newtonian else abs(element_fluid(x, c, p))
        h = z2 * (a - x) - fl - tf * (1.0 + (rho_s - 1.0) * e)
        if abs(h) <= tol:  # the friction below is then the one at this x, with its exponential
            break
        dh = -z2 - node_fluid_slope(x, fl, c, newtonian, p) + tf * (rho_s - 1.0) * g * e
        xn, lo, hi = bracketed_newton(x, h, dh, lo, hi)
        if xn == x:  # the bracket has closed to rounding
            break
        st = -h / dh
        if newtonian and xn == x + st and newton_accepts(st, tf * (rho_s - 1.0) * g * g * e, tol, x):
            # (h" = -tf (rho_s - 1) g^2 e): the root, with the friction that balances there
            return sg * xn, sg * (z2 * (a - xn) - c * xn)
        xng = xn * g
        if xng >= WEAKENING_GONE:
            e = 0.0
        elif e == 0.0:
            e = math.exp(-xng)
        else:  # e^(-xn g) from e^(-x g): a series after Newton's first step (friction.exp_step)
            e = exp_step(e, xng - xg)
        x, xg = xn, xng
    return sg * x, sg * tf * (1.0 + (rho_s - 1.0) * e)


@njit(inline="always")
def node_solve_axial(wf, w_prev, f_prev, tf, cap_t, va, c, z2, inv, rho_s, rtj, vwp, lin, edge, newtonian, p):
    """:func:`node_solve` for a node of the axial string (MODEL.md 9.9): its friction, of magnitude ``tf`` =
    r_tj mu N [N m] times the sliding law of the resultant sliding speed |(w r_tj, ``va``)| [m/s], acts against
    that velocity, so its torque is tf sl(|V|) (w r_tj)/|V|. The node holds at 0 while 2 Z wf stays within
    ``cap_t`` [N m] (what the axial hold leaves of the static capacity, plus the mud's yield ``edge``; ``cap_t`` < 0:
    the node slides axially and cannot be held); else it turns at the root of the balance
    2 Z (wf - w) = fluid(w) + friction(w), by Newton's method inside the bracket (0, |wf|). ``lin`` =
    friction.linear_root_from(rho_s), as for node_solve (wave_step computes it once per step); ``w_prev``,
    ``f_prev`` the node's speed and friction torque of the last step, Newton's start moved as node_solve's (the
    axial speed's share of the slope left out: it only places the start). Returns (speed [rad/s], friction torque
    [N m])."""
    load = z2 * wf
    if cap_t >= 0.0 and abs(load) <= cap_t + edge:
        return 0.0, hold(load, cap_t)
    a = abs(wf)
    sg = 1.0 if wf > 0.0 else -1.0
    vv = va * va
    lo, hi = 0.0, a
    x_lin = (z2 * a - tf) * inv  # the root with the dynamic friction, a Newtonian mud and no axial sliding (inv =
    # 1/(z2 + c), as in node_solve)
    if newtonian and (tf == 0.0 or lin * vwp <= x_lin * rtj) and x_lin < a:  # (node_solve's bound: the
        # weakening at |V| >= x_lin r_tj is within the solve's test; or no friction)
        if vv == 0.0 or tf == 0.0:  # exactly that root (node_solve's fast path)
            return sg * x_lin, sg * tf
        y = x_lin * rtj
        eps = vv / (y * y)
        x = x_lin + 0.5 * eps * tf * inv
        if eps <= 1e-4:  # the axial speed turns a little of the friction away from the rotation: with eps = vv/y^2
            # the root is x_lin + tf (1 - dir(x_lin))/(z2 + c) to O(eps^2 tf/(z2 + c)) (one fixed-point step of the
            # balance; dir = y/|V| = 1 - eps/2 + 3 eps^2/8, and its change over the step is O(eps) of
            # tf/((z2 + c) x_lin) ~ 1e-2 smaller): the expansions leave < 4e-9 of tf, one division
            return sg * x, sg * tf * (1.0 - 0.5 * eps)
        if not x < a:  # Newton from there (from x_lin if that leaves the bracket)
            x = x_lin
    else:
        x = abs(w_prev) if (w_prev * sg > 0.0 and abs(w_prev) < a) else max(0.0, x_lin)
        if newtonian:
            x = start_from_last_friction(x, a, sg, f_prev, tf, c, z2, rtj / vwp)
    tol = SOLVE_TOL * (z2 * a + rho_s * tf)
    fr = 0.0
    e, sp_e = 0.0, -1.0  # the exponential e^(-sp_e / v_w) of the last iteration (none yet)
    gone = WEAKENING_GONE * vwp
    for _ in range(60):
        y = x * rtj
        sp = math.sqrt(y * y + vv)
        if sp == 0.0:  # not turning, not sliding axially: the friction's direction is the load's
            dirn, cross, sl, dsl, isp = 1.0, 0.0, rho_s, 0.0, 0.0
        else:
            if sp >= gone:
                e = 0.0
            elif e == 0.0 or sp_e < 0.0:
                e = math.exp(-sp / vwp)
            else:  # from the last iteration's: a series after Newton's first step (friction.exp_step, as node_solve)
                e = exp_step(e, (sp - sp_e) / vwp)
            sp_e = sp
            isp = 1.0 / sp
            dirn, cross = y * isp, vv * isp * isp * isp
            sl, dsl = 1.0 + (rho_s - 1.0) * e, -(rho_s - 1.0) * e / vwp
        fr = tf * sl * dirn
        fl = c * x if newtonian else abs(element_fluid(x, c, p))
        h = z2 * (a - x) - fl - fr
        if abs(h) <= tol:
            break
        dh = -z2 - node_fluid_slope(x, fl, c, newtonian, p) - tf * rtj * (dsl * dirn * dirn + sl * cross)
        xn, lo, hi = bracketed_newton(x, h, dh, lo, hi)
        if xn == x:
            break
        st = -h / dh
        # h" = -tf r_tj^2 G"(y) (resultant_curvature, D = y/|V|); in y = x r_tj: |h"| st^2 = tf |G"| (st r_tj)^2
        if newtonian and sp > 0.0 and xn == x + st and newton_accepts(
                st * rtj, tf * resultant_curvature(sl, dsl, vwp, dirn, cross, isp), tol, sp):
            # the friction that balances there
            return sg * xn, sg * (z2 * (a - xn) - c * xn)
        x = xn
    return sg * x, sg * fr


@njit(inline="always")
def axial_start(p):
    """Index of the axial string's block in the kernel state: after the 9 + 2N torsional entries, and after the
    characteristics scheme's block when there is one (MODEL.md 9.9)."""
    n = int(p[R.P_NEL])
    sa = R.N_STATE + 2 * n
    if p[R.P_WAVE] != 0.0:
        sa += WS_FR + 2 * n + 1 + 2 * int(p[int(p[R.P_WAVE]) + 1])
    return sa


#: The axial string's step scratch (wave_axial_scratch, integrate.advance), the bit at the step's start, held
#: over the step: its cutting force W_c [N] of the depth of cut, 1 if it is on bottom (else 0), the WOB W_c + W_f
#: [N] and the depth of cut per revolution [m].
AXIAL_SCRATCH = 4


@njit
def axial_kick_newton(aq, ka, y, cap_f, rho_s, vwp, gone, v):
    """node_axial_kick's root |v| [m/s] where its closed forms do not reach: Newton's method from ``v`` inside the
    bracket (0, |q|/ka) on h(v) = |q| - ka v - mu N sl(|V|) v/|V|, |V| = sqrt(y^2 + v^2), with ``aq`` = |q|, the
    exponential carried from one iteration to the next (friction.exp_step) and a step taken without a confirming
    evaluation where friction.newton_accepts. Not inlined: the wave step's loop stays small where the closed forms
    serve (MODEL.md 9.9)."""
    lo, hi = 0.0, aq / ka
    if not (lo < v < hi):
        v = 0.5 * (lo + hi)
    tol = SOLVE_TOL * (aq + rho_s * cap_f)
    yy = y * y
    e, sp_e = 0.0, -1.0  # the exponential e^(-sp_e / v_w) of the last iteration (none yet)
    for _ in range(60):
        sp = math.sqrt(yy + v * v)
        if sp >= gone:
            e = 0.0
        elif e == 0.0 or sp_e < 0.0:
            e = math.exp(-sp / vwp)
        else:
            e = exp_step(e, (sp - sp_e) / vwp)
        sp_e = sp
        sl, dsl = 1.0 + (rho_s - 1.0) * e, -(rho_s - 1.0) * e / vwp
        isp = 1.0 / sp
        dirn, cross = v * isp, yy * isp * isp * isp  # D = v/|V| and D' = y^2/|V|^3
        h = aq - ka * v - cap_f * sl * dirn
        if abs(h) <= tol:
            break
        dh = -ka - cap_f * (dsl * dirn * dirn + sl * cross)
        vn, lo, hi = bracketed_newton(v, h, dh, lo, hi)
        if vn == v:
            break
        st = -h / dh
        # h" = -mu N G"(v) (resultant_curvature, D = v/|V|)
        if vn == v + st and newton_accepts(st, cap_f * resultant_curvature(sl, dsl, vwp, dirn, cross, isp), tol, sp):
            return vn
        v = vn
    return v


@njit(inline="always")
def node_axial_kick(q, mdt, cax, w, cap_f, rtj, rho_s, vwp, gone):
    """The axial speed [m/s] at the step's end of the element of a node that is not held (MODEL.md 9.9;
    wave_step's joint stick test comes first): the implicit kick (m/dt + c_a) v = q - F_a(v) of the symplectic
    Euler step, with ``q`` = m v0/dt + the axial force of its springs and weight at the step's start [N],
    ``mdt`` = m/dt [N s/m], ``cax`` the mud's drag c_a [N s/m] and F_a the axial share of the wall friction
    against the resultant sliding velocity (w r_tj, v): mu N sl(|V|) v/|V| with ``cap_f`` = mu N [N] and the node's
    speed ``w`` [rad/s] of the last wave step (held over the step). With the node at rest there (w = 0) the element
    slides axially alone, or stays (v = 0) while |q| <= rho_s mu N: the node then turns this step, its friction's
    direction follows at the next. ``gone`` = friction.linear_root_from(rho_s) v_w, from which the weakening is
    within the solves' test."""
    ka = mdt + cax
    if cap_f == 0.0:  # no wall force (the vertical hole): the mud's drag only
        return q / ka
    y = abs(w * rtj)
    aq = abs(q)
    if y == 0.0 and aq <= rho_s * cap_f:
        return 0.0
    sg = 1.0 if q > 0.0 else -1.0
    v = max(0.0, (aq - cap_f) / ka)  # (sliding axially alone: the dynamic friction's root)
    if y > 0.0:  # F_a = mu N sl(|V|) v/|V|, viscous-like while |v| << |y|: the root for |v| << |y| is
        # |q| y/(ka y + mu N sl(y)); with eps = v^2/y^2 <= 1e-4 the balance's first-order correction
        # (|V| = y (1 + eps/2): sl(|V|)/|V| = (sl(y) - (sl(y) - y sl'(y)) eps/2)/y) leaves a residual O(eps^2) of the
        # friction (< 4e-9 of it; the second derivative's share is below 1e-2 eps^2), as node_solve_axial's
        # fixed-point step; one division, and one exponential below the weakening's cut. Up to eps = 1e-2 it is
        # Newton's start, else the leading term is.
        if y >= gone:
            sl, ysl = 1.0, 1.0
        else:
            e = math.exp(-y / vwp)
            sl = 1.0 + (rho_s - 1.0) * e
            ysl = sl + (rho_s - 1.0) * e * y / vwp  # sl(y) - y sl'(y)
        fs = cap_f * sl
        ik = 1.0 / (ka * y + fs)
        eps = aq * ik
        eps *= eps
        v = aq * y * ik
        if eps <= 1e-2:
            v *= 1.0 + 0.5 * cap_f * ysl * eps * ik
            if eps <= 1e-4:
                return sg * v
    return sg * axial_kick_newton(aq, ka, y, cap_f, rho_s, vwp, gone, v)


@kernel
def wave_axial_scratch(s, p, cap):
    """The axial string's step scratch at state ``s`` into ``cap`` (AXIAL_SCRATCH): the bit's cutting force W_c
    [N], whether it is on bottom, the WOB [N] and the depth of cut per revolution [m] (axial.bit_axial, with the
    spring above the BHA there and the wear flats of the BHA's last kick), at the step's start (integrate.advance
    calls it before the RK4 step, which moves the bit's angle). The step holds them (MODEL.md 9.9): the RK4 stages'
    torque on bit and the BHA's axial kick of the wave step take the same bit force."""
    n = int(p[R.P_NEL])
    pa = int(p[R.P_AX])
    sa = axial_start(p)
    ss = sa + 2 * n + AX.N_AX_SCALAR_STATE
    t_bha = p[pa + AX.N_AX_SCALAR_PARAM + 2 * n] * (s[sa + 2 * n + AX.AS_ZB] - s[sa + n - 1])
    # the wear flats as the BHA's kick left them: moving down sigma a l, lifting 0, held (v_b = 0 exactly) what holds
    # it (bit_axial with a stick band of 0: the kick's exact hold instead of the band)
    wc, wf, doc, on = AX.bit_axial(s, p, sa, ss, pa, n, t_bha, s[R.S_PHI], 0.0, p[R.P_TAU], True)
    cap[0] = wc
    cap[1] = on
    cap[2] = wc + wf
    cap[3] = doc


@kernel
def rhs_wave_axial(s, u, p, ds, o, sh, cap):
    """The rows the RK4 step takes under the characteristics scheme with the axial string (MODEL.md 9.9): the top
    drive's and the BHA's rotation and lateral motion at the stage state ``s``, the BHA with the bit's force of the
    step's start (``cap``, wave_axial_scratch). Everything else is held over the step and read from ``sh`` (the
    state at the step's start, which the stages leave alone: integrate.rk4_step): the boundary waves and the axial
    string, which the wave step integrates (wave_step: the symplectic Euler kick of each element with its node's
    solve, then the BHA's)."""
    n = int(p[R.P_NEL])
    z = p[int(p[R.P_WAVE])]
    sw = R.N_STATE + 2 * n
    pa = int(p[R.P_AX])
    sa = axial_start(p)
    R.bha_rhs(s, u, p, z * (2.0 * sh[sw + WS_ADN] - s[R.S_W]), 0.0, ds, o, cap[2], cap[0])
    R.drive_rhs(s, u, p, z * (s[R.S_WTD] - 2.0 * sh[sw + WS_AU0]), ds, o)
    o[R.O_TZ] = sh[sw + WS_TZ]
    o[R.O_HOOK] = AX.hook_load(sh, p, sa, pa, n)
    o[R.O_DOC] = cap[3]


@kernel
def wave_phases(s, p, phase):
    """Each segment's ring position for the next step into ``phase`` (N+1, int): (step count + 1) mod its delay in
    cells. :func:`wave_arrivals_at` reads it; integrate.advance keeps it from one step to the next by
    :func:`next_wave_phases` (an increment and a wrap instead of an integer division per segment per step)."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    k1 = int(s[R.N_STATE + 2 * n + WS_K]) + 1
    for j in range(n + 1):
        phase[j] = k1 % int(p[pw + 2 + j])


@njit(inline="always")
def next_wave_phases(p, phase):
    """``phase`` one step on: +1, wrapped at each segment's delay (the same as wave_phases after the step)."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    for j in range(n + 1):
        q = phase[j] + 1
        phase[j] = 0 if q == int(p[pw + 2 + j]) else q


@kernel
def wave_arrivals_at(s, p, ad, au, slot, phase):
    """The waves arriving at the next step at each segment's bottom (``ad``, down-going) and top (``au``, up-going)
    (N+1 each) [rad/s], read from the cells ``slot`` (N+1, offsets in each direction's buffer: the slots wave_step
    then fills) at the ring positions ``phase`` (:func:`wave_phases`); then the held boundary waves become the mean
    of their values at the step's ends."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    cells = int(p[pw + 1])
    sw = R.N_STATE + 2 * n
    d0 = sw + WS_FR + 2 * n + 1
    for j in range(n + 1):
        slot[j] = int(p[pw + 3 + n + j]) + phase[j]
        ad[j] = s[d0 + slot[j]]
        au[j] = s[d0 + cells + slot[j]]
    s[sw + WS_AU0] = 0.5 * (s[sw + WS_AU0] + au[0])
    s[sw + WS_ADN] = 0.5 * (s[sw + WS_ADN] + ad[n])


@njit
def wave_arrivals(s, p, ad, au, slot):
    """:func:`wave_arrivals_at` at the ring positions of the state's step count (one step, as a replica takes it)."""
    phase = np.empty(int(p[R.P_NEL]) + 1, dtype=np.int64)
    wave_phases(s, p, phase)
    wave_arrivals_at(s, p, ad, au, slot, phase)


@kernel
def wave_cells_restore(s, p, ad, au, slot):
    """After wave_step, undo its writes to the cells: put back the waves ``ad``, ``au`` that wave_arrivals read from
    the cells ``slot``, which wave_step then filled (the caller restores the state's head)."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    cells = int(p[pw + 1])
    d0 = R.N_STATE + 2 * n + WS_FR + 2 * n + 1
    for j in range(n + 1):
        s[d0 + slot[j]] = ad[j]
        s[d0 + cells + slot[j]] = au[j]


@kernel
def wave_step(s, p, dt, ad, au, slot, cap):
    """After the RK4 step of the top drive and the BHA (and of the axial string's BHA and block): send their waves,
    solve every node (node_solve; with the axial string first the element's axial kick, node_axial_kick, with its
    springs, weight and friction capacity mu N (from their mean tension) at the step's start and the node's speed of
    the last step, then node_solve_axial with the element's new axial speed, and after the nodes the BHA's axial
    kick with the bit's cutting force of the step's start, ``cap`` (wave_axial_scratch); without the axial string
    ``cap`` is not read) and send its waves into the cells ``slot`` that
    wave_arrivals read, integrate the node angles (trapezoid) and the elements' axial positions (symplectic Euler),
    keep the frictions and torques, count the step."""
    n = int(p[R.P_NEL])
    pw = int(p[R.P_WAVE])
    z, cells = p[pw], int(p[pw + 1])
    pi = pw + 4 + 2 * n  # each node's 1/(2Z + c_i) (pack_waves)
    sw = R.N_STATE + 2 * n
    d0 = sw + WS_FR + 2 * n + 1
    u0 = d0 + cells
    oc, ot = P_EL + 2 * n + 1, P_EL + 3 * n + 1
    th0, w0 = R.N_STATE, R.N_STATE + n
    z2, rho_s, rtj = 2.0 * z, p[R.P_TZR], p[R.P_RTJ]
    vwp, band = p[R.P_VWP], p[R.P_DV]
    g, band_w, lin = rtj / vwp, band / rtj, linear_root_from(rho_s)
    newtonian = int(p[R.P_FLUID]) == NEWTONIAN
    edge_rheology = 0.0 if newtonian else abs(element_fluid(band_w, 0.0, p))  # (no c in a non-Newtonian torque)
    pa = int(p[R.P_AX])
    sa = axial_start(p)
    am = pa + AX.N_AX_SCALAR_PARAM
    ac = am + 3 * n + 1
    ta_above = AX.hook_load(s, p, sa, pa, n) if pa != 0 else 0.0  # the hook's tension, then each spring's
    b = sa + 2 * n  # the axial scalars: the BHA's, the block's
    t_bha = p[am + 2 * n] * (s[b + AX.AS_ZB] - s[sa + n - 1]) if pa != 0 else 0.0  # the spring above the BHA
    inv_dt = 1.0 / dt
    gone = lin * vwp  # the sliding speed from which the weakening is within the solves' test (node_axial_kick)
    s[d0 + slot[0]] = s[R.S_WTD] - au[0]
    s[u0 + slot[n]] = s[R.S_W] - ad[n]
    s[sw + WS_FR + n] = z * (s[R.S_WTD] - 2.0 * au[0])
    total = 0.0
    for i in range(n):
        w_old = s[w0 + i]
        c = p[oc + i]
        edge = abs(c * band_w) if newtonian else edge_rheology  # element_fluid's, without its mode read per node
        if pa != 0:  # the axial string (MODEL.md 9.9): the element's axial kick, then its node's solve, each with
            # the friction against the resultant sliding velocity (the kick with the node's speed of the last step)
            ta_below, f_ext = AX.element_springs(s, p, sa, am, n, i, ta_above)  # (the springs at the step's start)
            cap_f = AX.element_capacity(p, am, n, i, ta_above, ta_below)  # mu N from the mean tension there
            ta_above = ta_below
            mdt = p[am + i] * inv_dt
            q = mdt * s[sa + n + i] + f_ext  # m v0/dt + springs + weight: the force that holds it over the step
            wf = ad[i] + au[i + 1]
            # held in both directions (exactly at rest) while the force vector that holds it, (2 Z wf / r_tj, q),
            # stays within the static capacity rho_s mu N (the mud's yield torque on top): the torsion may take what
            # the axial hold leaves (the massless node's test of 7.7 with the element's axial load)
            cap_t = -1.0
            rem = (rho_s * cap_f) ** 2 - q * q
            if rem >= 0.0:
                over = abs(z2 * wf) - edge  # (compared in squares: the square root only for a node that holds)
                if over <= 0.0 or over * over <= rtj * rtj * rem:
                    cap_t = rtj * math.sqrt(rem)
            va = 0.0 if cap_t >= 0.0 else node_axial_kick(q, mdt, p[ac + i], w_old, cap_f, rtj, rho_s, vwp, gone)
            s[sa + n + i] = va
            s[sa + i] += dt * va  # (symplectic Euler: the position with the new speed)
            w, f = node_solve_axial(wf, w_old, s[sw + WS_FR + i], rtj * cap_f, cap_t, va, c, z2, p[pi + i], rho_s,
                                    rtj, vwp, lin, edge, newtonian, p)
        else:
            w, f = node_solve(ad[i] + au[i + 1], w_old, s[sw + WS_FR + i], p[ot + i], c, z2, p[pi + i], rho_s, g, lin,
                              edge, newtonian, p)
        s[u0 + slot[i]] = w - ad[i]  # up into the segment above
        s[d0 + slot[i + 1]] = w - au[i + 1]  # down into the one below
        s[th0 + i] += 0.5 * dt * (w_old + w)
        s[w0 + i] = w
        s[sw + WS_FR + i] = f
        s[sw + WS_FR + n + 1 + i] = z * (w - 2.0 * au[i + 1])
        total += f
    if pa != 0:  # the BHA's axial kick: springs, weight and cutting force at the step's start, the mud's drag and
        # the wear flats' contact implicit (W_f = sigma a l moving down, 0 moving up, what holds it in between)
        mb, wf_max = p[pa + AX.AP_MB], p[pa + AX.AP_WF]
        kb = mb * inv_dt + p[pa + AX.AP_CB]
        q = mb * inv_dt * s[b + AX.AS_VB] - t_bha + p[pa + AX.AP_GB] - cap[0]
        if cap[1] == 0.0 or q < 0.0:  # off bottom, or lifting: the wear flats carry nothing
            vb = q / kb
        elif q > wf_max:
            vb = (q - wf_max) / kb
        else:
            vb = 0.0
        s[b + AX.AS_VB] = vb
        s[b + AX.AS_ZB] += dt * vb
        s[b + AX.AS_ZBLK] += dt * s[b + AX.AS_VBLK]  # the block at the drawworks' speed held over the step
    s[sw + WS_K] = float(s[sw + WS_K] + 1.0)
    s[sw + WS_AU0] = au[0]
    s[sw + WS_ADN] = ad[n]
    s[sw + WS_TZ] = total


__all__ = ["AXIAL_SCRATCH", "P_EL", "axial_start", "lengthened_waves", "node_axial_kick", "node_solve_axial", "rhs_wave_axial", "wave_axial_scratch", "StringElements", "element_fluid", "element_friction", "element_resist", "karnopp_resist", "offsets", "pack",
           "param_size", "rhs", "set_friction", "N_WAVE_HEAD", "WS_FR", "chain_params", "pack_waves",
           "next_wave_phases", "node_solve", "rhs_wave", "wave_arrivals", "wave_arrivals_at", "wave_phases", "wave_cells_restore", "wave_delays", "wave_node", "wave_state_size", "wave_step", "waves_from_chain",
           "spring_torques", "state_size", "string_elements"]
