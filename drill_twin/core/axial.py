"""The axial string, the hoist and the drag bit's depth of cut, as scalar kernel functions (docs/MODEL.md 9).

With ``hoist.mode`` = ``autodriller`` or ``block_velocity`` every pipe element of the distributed string and the BHA
get an axial displacement u [m] (positive down the hole, measured from the unstretched string hanging at the block's
zero) and velocity v [m/s]; the block has a position z_blk [m] (positive = lowered) and the velocity the drawworks
holds over a step. Per element (mass m_i = (rho_s A + rho_m A_i) dl: steel and the mud inside; E A/dl springs
between centres, half springs at both ends, so the compliances add up to L_p/(E A)):

    m_i v_i' = T_{i+1} - T_i + g_i - c_a,i v_i - F_a,i      T_i = k_i (u_i - u_{i-1}) the tension of spring i,
                                                             u_{-1} = z_blk (the hook), u_N = z_b (the BHA)

with g_i = w_b dl cos(inc_i) (the buoyed weight along the hole at the element's depth, from the survey),
c_a,i = 2 pi mu dl / ln(r_hole/r_pipe) (the mud's laminar axial Couette drag) and F_a,i the axial share of the wall
friction. The wall force of an element follows its own tension: N_i = |T_i d_i + q_i| (the soft-string law of the
torque-drag, with T_i the mean of the tensions of its two springs, d_i the change of the hole's unit tangent over
the element, q_i its buoyed weight across the hole), so the side forces, the drag and the torque follow the WOB
and the hook as they change (the torsional string takes them from the torque-drag at the WOB setpoint instead).
The wall friction acts against the **resultant** sliding velocity of its tool joints, (v_i, w_i r_tj): its
magnitude is F_i = mu_i N_i (the interval's friction factor) times the sliding law of |v|, split as F v_a/|v|
axially and F r_tj (w r_tj)/|v| in torque.
Inside the Karnopp stick band (|v| below contact.stick_band_m_s) the element is held in both directions: the
friction is the force vector that keeps it at rest, capped in magnitude at the static limit rho_s F_i (the cap
keeps the direction of the required force). With no axial motion and no axial load this is exactly the torsional
string's law; rotating, the axial drag falls as v_a/|v| (the rotating-while-tripping effect).

The hook hangs the string through the drilling line, n lines of E_l A_l over the crown-to-block length H, so the
hoisting system's stiffness is k_l = n E_l A_l / H; in series with the top half spring of the pipe. The hook load
is that spring's tension (the block and top-drive weight tared out, as a rig displays it).

The bit (``bit.model = rgd``, Detournay & Defourny 1992; Richard, Germay & Detournay 2007): with the bit radius a,
n blades and the depth of cut per blade d_n = z_b - s(psi) (s: the rock surface the previous blade left at the
blade's angle psi = phi mod 2 pi/n),

    WOB = W_c + W_f,  W_c = zeta eps a n max(d_n, 0)     TOB = a/(2 zeta) W_c [w > 0] + mu_b gamma a/2 W_f sgn(w)

where the wear flats carry W_f = sigma a l while the bit moves down (or is held on bottom: any value in [0, sigma a l]
that keeps it at rest, the axial stick band), and nothing when it moves up or is off bottom. The rock surface is
a profile of ``bit.surface_cells`` cells over one blade sector (held over a step; :func:`sweep` cuts it between
steps to the depth the blade had when it crossed each cell), so the state-dependent delay of the RGD model is a
deterministic function of the state vector, the same in the node, ``simulate`` and the batch engine.

Layout (offsets from :func:`layout`): the axial state follows the torsional string's 9 + 2N entries, the axial
parameters follow the torsional element arrays. Everything here is a no-op when the hoist mode is ``wob``.
"""
from __future__ import annotations

import math

from ._jit import kernel, njit
from .contact import stribeck
from .friction import hold, sliding

HOIST_WOB, HOIST_AUTODRILLER, HOIST_BLOCK = 0, 1, 2
HOIST_MODES = {"wob": HOIST_WOB, "autodriller": HOIST_AUTODRILLER, "block_velocity": HOIST_BLOCK}
BIT_SEED, BIT_RGD = 0, 1
BIT_MODELS = {"seed": BIT_SEED, "rgd": BIT_RGD}


def bit_radius_m(cfg) -> float:
    """a: the bit's radius = the hole's [m]."""
    return cfg.well.hole_diameter_m / 2.0


def rgd_constants(cfg) -> dict:
    """The RGD bit's constants (MODEL.md 9.3): W_f = sigma a l [N] (wear flats' largest contact force),
    k_c = zeta eps a n [N/m] (cutting force per metre of depth of cut per blade), torque per N of cutting WOB
    a/(2 zeta) [m], torque per N of contact force mu_b gamma a/2 [m]."""
    b, a = cfg.bit, bit_radius_m(cfg)
    return {"wf_n": b.contact_stress_pa * a * b.wear_flat_length_m,
            "kc_n_m": b.cutting_ratio * b.rock_strength_pa * a * b.blades,
            "tcw_m": a / (2.0 * b.cutting_ratio),
            "tfw_m": b.bit_rock_friction * b.geometry_factor * a / 2.0}


# --- axial state, after the torsional string's (offsets from the block start) -----------------------------------
# u_0..u_{N-1}, v_0..v_{N-1}, then:
AS_ZB, AS_VB, AS_ZBLK, AS_VBLK, AS_INT, AS_PHISW, AS_ZSW, AS_DEEP = range(8)
N_AX_SCALAR_STATE = 8
AX_SCALAR_STATE_NAMES = ("bit_z_m", "bit_axial_speed_m_s", "block_position_m", "block_velocity_m_s",
                         "autodriller_integral_n_s", "swept_angle_rad", "swept_bit_z_m", "hole_bottom_z_m")
# ... then the rock surface: the previous pass (M cells), the last cut (M cells), then the string's lengthening
# (MODEL.md 9.8; zero rate, changed between steps by Simulator): the pipe added to pipe.length_m [m] and the sum of
# the block's coordinate shifts [m] (the rig's block position = block_position_m + it).
AT_ADDED, AT_BLOCK_SHIFT = range(2)
N_AX_TAIL = 2
AX_TAIL_NAMES = ("added_pipe_m", "block_shift_m")

# --- axial parameters, after the torsional element arrays ------------------------------------------------------------
(AP_MODE, AP_KTOP, AP_MB, AP_GB, AP_CB, AP_KBHA, AP_WF, AP_KC, AP_TCW, AP_TFW, AP_SECTOR, AP_NCELL, AP_KP, AP_KI,
 AP_VMAX, AP_AMAX, AP_HOOKREF, AP_BITM, AP_RBIT) = range(19)
N_AX_SCALAR_PARAM = 19
# ... then per element: mass (N), spring stiffness (N+1: hook-0, 0-1, ..., (N-1)-BHA), gravity (N), drag (N), and
# the soft-string wall force's geometry (N each): |d|^2, d.q, |q|^2 and the friction factor mu (normal_force), and
# 1/mass (N; AM_INV_MASS: the characteristics scheme's RK4 rows multiply by it, a division per row costing about
# a sixth of the axial step, MODEL.md 9.9).
N_EL_ARRAYS = 8  # per-element arrays of length N (the springs' has N + 1)
AM_INV_MASS = 8  # the inverse masses' offset from the element arrays' start, in units of N (then + 1)


@njit(inline="always")
def layout(n, n_state_tors, n_param_tors, ncell):
    """(state block start, surface start, param block start) for ``n`` elements and ``ncell`` surface cells."""
    sa = n_state_tors
    return sa, sa + 2 * n + N_AX_SCALAR_STATE, n_param_tors


def state_size(n: int, ncell: int) -> int:
    """Entries of the axial state block."""
    return 2 * n + N_AX_SCALAR_STATE + 2 * ncell + N_AX_TAIL


def tail_start(n: int, ncell: int) -> int:
    """Offset of the lengthening entries (AT_*) in the axial state block."""
    return 2 * n + N_AX_SCALAR_STATE + 2 * ncell


def param_size(n: int) -> int:
    """Entries of the axial parameter block."""
    return N_AX_SCALAR_PARAM + N_EL_ARRAYS * n + n + 1


@njit(inline="always")
def normal_force(tension, dd, dq, qq):
    """The soft-string (Johancsik) wall force [N] of an element at mean effective tension ``tension`` [N]:
    |T d + q| with d the change of the unit tangent over the element and q the buoyed weight across the hole
    (torque_drag._soft_string_normal, the same vector form), from |d|^2, d.q and |q|^2."""
    return math.sqrt(max(tension * tension * dd + 2.0 * tension * dq + qq, 0.0))


@njit(inline="always")
def resist2(w, va, m_ext, f_ext, j, m, cap_f, fl, fl_edge, cax, rtj, karnopp, band, tau, rho_s, vwp, vst):
    """(resisting torque [N m], resisting axial force [N], friction torque [N m], friction axial force [N]) of a
    pipe element turning at ``w`` [rad/s] and sliding at ``va`` [m/s] under the spring torque ``m_ext`` and axial
    force ``f_ext`` (module docstring). ``cap_f``: its dynamic friction force mu_i N_i [N]; ``fl``: the mud's
    torque at ``w``, ``fl_edge`` its magnitude at the stick band's edge; ``cax``: axial mud drag [N s/m]."""
    vt = w * rtj
    speed = math.sqrt(vt * vt + va * va)
    fla = cax * va
    if karnopp and speed < band:
        req_t = m_ext + j * w / tau  # what holds the rotation
        held_fl = hold(req_t, fl_edge)  # the mud's yield carries what it can (torsional string: the same cap)
        ft_req = req_t - held_fl
        fa_req = f_ext - fla + m * va / tau
        cap = rho_s * cap_f
        mag = math.sqrt((ft_req / rtj) ** 2 + fa_req * fa_req)
        if mag <= cap:
            return req_t, fa_req + fla, ft_req, fa_req
        k = cap / mag
        return held_fl + ft_req * k, fa_req * k + fla, ft_req * k, fa_req * k
    if speed == 0.0:
        return fl, fla, 0.0, 0.0
    if karnopp:
        f = cap_f * sliding(speed, rho_s, 1.0, vwp)
    else:  # the regularised ramp of the resultant speed
        f = cap_f * stribeck(speed, rho_s, 1.0, vst)
    q = f / speed  # the force per unit of sliding speed, split along (v_t, v_a)
    ft = q * vt * rtj
    fa = q * va
    return fl + ft, fla + fa, ft, fa


@njit(inline="always")
def surface_at(s, ss, ncell, sector, phi, swept):
    """Depth z [m] of the rock surface the blade at angle ``phi`` [rad] cuts into (the previous blade's pass):
    linear between the two cell centres around it, each read from the last cut if the current pass has not yet
    crossed it (its centre beyond ``swept``, the angle up to which the surface was cut), else from the pass
    before (``ss``: start of the surface block: previous pass [0, M), last cut [M, 2M))."""
    wcell = sector / ncell
    x = phi / wcell - 0.5
    k0 = math.floor(x)
    frac = x - k0
    za = 0.0
    zb = 0.0
    for side in range(2):
        kk = k0 + side
        centre = (kk + 0.5) * wcell
        idx = int(kk % ncell)
        z = s[ss + ncell + idx] if centre > swept else s[ss + idx]
        if side == 0:
            za = z
        else:
            zb = z
    return za + frac * (zb - za)


@njit(inline="always")
def bit_axial(s, p, sa, ss, pa, n, tension_bha, phi, band, tau, karnopp):
    """(W_c [N], W_f [N], depth of cut per revolution [m], on-bottom flag) at the BHA's axial state: the cutting
    force of the depth of cut and the wear flats' contact (held inside the axial stick band, MODEL.md 9.3)."""
    ncell = int(p[pa + AP_NCELL])
    zb, vb = s[sa + 2 * n + AS_ZB], s[sa + 2 * n + AS_VB]
    surf = surface_at(s, ss, ncell, p[pa + AP_SECTOR], phi, s[sa + 2 * n + AS_PHISW])
    dn = zb - surf
    if dn < 0.0:
        return 0.0, 0.0, 0.0, 0.0
    wc = p[pa + AP_KC] * dn
    wf_max = p[pa + AP_WF]
    if vb > band or not karnopp and vb > 0.0:
        wf = wf_max
    elif vb < -band or not karnopp:
        wf = 0.0
    else:  # held on bottom: whatever keeps the bit at rest, between 0 and sigma a l
        req = -tension_bha + p[pa + AP_GB] - p[pa + AP_CB] * vb - wc + p[pa + AP_MB] * vb / tau
        wf = min(max(req, 0.0), wf_max)
    return wc, wf, dn * (2.0 * math.pi / p[pa + AP_SECTOR]), 1.0


@njit(inline="always")
def hook_load(s, p, sa, pa, n):
    """Tension [N] of the hook's spring (drilling line in series with the top half element)."""
    return p[pa + AP_KTOP] * (s[sa] - s[sa + 2 * n + AS_ZBLK])


@njit(inline="always")
def spring_below(s, p, sa, am, n, i):
    """Tension [N] of the spring below element ``i`` (to element i + 1, or to the BHA below the last);
    ``am`` = the element arrays' start in the parameters (module docstring)."""
    below = s[sa + i + 1] if i < n - 1 else s[sa + 2 * n + AS_ZB]
    return p[am + n + i + 1] * (below - s[sa + i])


@njit(inline="always")
def element_springs(s, p, sa, am, n, i, ta_above):
    """(tension [N] of the spring below element ``i``, the axial force [N] of its springs and its weight along the
    hole) with the tension of the spring above it ``ta_above`` [N] (spring_below)."""
    ta_below = spring_below(s, p, sa, am, n, i)
    return ta_below, ta_below - ta_above + p[am + 2 * n + 1 + i]


@njit(inline="always")
def element_capacity(p, am, n, i, ta_above, ta_below):
    """The dynamic wall friction mu_i N_i [N] of element ``i`` between the tensions ``ta_above`` and ``ta_below``
    [N] of its springs (normal_force at their mean)."""
    ac = am + 3 * n + 1
    return p[ac + 4 * n + i] * normal_force(0.5 * (ta_above + ta_below), p[ac + n + i], p[ac + 2 * n + i],
                                            p[ac + 3 * n + i])


@njit(inline="always")
def element_load(s, p, sa, am, n, i, ta_above):
    """(tension [N] of the spring below element ``i``, the axial force [N] of its springs and its weight along the
    hole, its dynamic wall friction mu_i N_i [N] from its mean tension, normal_force) with the tension of the spring
    above it ``ta_above`` [N]: element_springs and element_capacity."""
    ta_below, f_ext = element_springs(s, p, sa, am, n, i, ta_above)
    return ta_below, f_ext, element_capacity(p, am, n, i, ta_above, ta_below)


@njit(inline="always")
def bit_and_block_rows(s, p, sa, ss, pa, n, phi, ds, band, tau, karnopp):
    """The BHA's and the block's axial rows into ``ds``, the held scalars (block velocity, autodriller integral, the
    sweep) at zero rate, with the bit's force of the depth of cut at the bit's angle ``phi`` [rad] (bit_axial).
    Returns (WOB [N], its cutting part W_c [N], the depth of cut per revolution [m])."""
    b = sa + 2 * n
    zb, vb = s[b + AS_ZB], s[b + AS_VB]
    t_bha_ax = p[pa + N_AX_SCALAR_PARAM + 2 * n] * (zb - s[sa + n - 1])  # tension of the spring above the BHA
    wc, wf, doc, _ = bit_axial(s, p, sa, ss, pa, n, t_bha_ax, phi, band, tau, karnopp)
    wob = wc + wf
    ds[b + AS_ZB] = vb
    ds[b + AS_VB] = (-t_bha_ax + p[pa + AP_GB] - p[pa + AP_CB] * vb - wob) / p[pa + AP_MB]
    ds[b + AS_ZBLK] = s[b + AS_VBLK]
    for k in range(AS_VBLK, N_AX_SCALAR_STATE):
        ds[b + k] = 0.0
    return wob, wc, doc


@kernel
def hoist_control(s, u_wob, u_blockv, p, sa, pa, n, h):
    """The drawworks between steps: set the block velocity held over the next period ``h`` [s]. ``autodriller``:
    a PI on the WOB measured from the hook load against the off-bottom reference (anti-windup by conditional
    integration while limited); ``block_velocity``: the setpoint. Both within the speed and acceleration limits."""
    mode = int(p[pa + AP_MODE])
    b = sa + 2 * n
    vmax, amax = p[pa + AP_VMAX], p[pa + AP_AMAX]
    if mode == HOIST_AUTODRILLER:
        err = u_wob - (p[pa + AP_HOOKREF] - hook_load(s, p, sa, pa, n))
        raw = p[pa + AP_KP] * err + p[pa + AP_KI] * s[b + AS_INT]
    else:
        err = 0.0
        raw = u_blockv
    prev = s[b + AS_VBLK]
    v = min(max(raw, -vmax), vmax)
    v = min(max(v, prev - amax * h), prev + amax * h)
    if mode == HOIST_AUTODRILLER and not ((raw - v) * err > 0.0):
        s[b + AS_INT] += h * err
    s[b + AS_VBLK] = v


@kernel
def sweep(s, p, sa, ss, pa, n, phi_new):
    """Cut the rock surface where the blade passed during the last step: every cell centre between the swept
    angle and ``phi_new`` (forward rotation only) takes the deeper of its last cut and the bit's depth when the
    blade crossed it (linear in the angle over the step); its previous value becomes the previous pass."""
    b = sa + 2 * n
    ncell = int(p[pa + AP_NCELL])
    sector = p[pa + AP_SECTOR]
    wcell = sector / ncell
    phi0, z0, z1 = s[b + AS_PHISW], s[b + AS_ZSW], s[b + AS_ZB]
    if phi_new > phi0:
        start = max(phi0, phi_new - sector)
        k = math.floor(start / wcell - 0.5) + 1  # first centre above start
        while True:
            centre = (k + 0.5) * wcell
            if centre > phi_new:
                break
            if centre > start:
                z = z0 + (z1 - z0) * (centre - phi0) / (phi_new - phi0)
                idx = int(k % ncell)
                last = s[ss + ncell + idx]
                s[ss + idx] = last
                if z > last:
                    s[ss + ncell + idx] = z
                    if z > s[b + AS_DEEP]:
                        s[b + AS_DEEP] = z
            k += 1
        s[b + AS_PHISW] = phi_new
    s[b + AS_ZSW] = z1


__all__ = ["AP_BITM", "bit_radius_m", "rgd_constants", "AS_DEEP", "AS_VB", "AS_ZB", "AS_ZBLK", "BIT_MODELS", "BIT_RGD", "BIT_SEED", "HOIST_MODES",
           "HOIST_WOB", "bit_and_block_rows", "bit_axial", "element_capacity", "element_load", "element_springs", "hoist_control", "spring_below", "hook_load", "layout", "normal_force", "param_size", "resist2", "state_size",
           "surface_at", "sweep"]
