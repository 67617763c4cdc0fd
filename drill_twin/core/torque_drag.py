"""Torque and drag of a drill string rotating on bottom (seed §2.3, Eq. 15–20).

The string runs from the surface (MD 0) to the bit (MD at TD). It is cut at tool joints counted from the bit up
(``joint_length_m`` apart; the top stub is 0.25–1.25 joints long). Profiles are given at these nodes, surface first.

Conventions (docs/MODEL.md section 4 has the derivations):
- tension is the *effective* tension [N], positive in tension; at the bit it is −WOB. Buoyancy uses the buoyed
  weight ``w_b = (ρ_s − ρ_m) g A_pipe`` [N/m] (same mud inside and out). The BHA is not modelled: the pipe reaches
  the bit and WOB acts on it. Rotating on bottom, all friction goes into torque, so ``dF/ds = w_b cos α`` and the
  hookload is ``w_b·TVD − WOB`` in both models.
- torque [N·m] is positive in the drilling sense; ``torque_n_m[k]`` is the torque just above node k, so
  ``torque_n_m[0]`` is the surface torque and ``torque_n_m[-1]`` the bit torque. ``T_z = Σ μ r_tj N_k``.
- ``"soft"``: Johancsik soft string, per pipe joint ``N = |F̄ (t₂ − t₁) + w_b ΔL ẑ⊥|`` (tension pulls the pipe to
  the inside of a bend, gravity to the low side: they partly cancel in a build), ``ΔM = μ N r_tj``.
  ``normal_force_n[k]`` is the wall force on the pipe between nodes k and k+1.
- ``"stiff"``: the seed's tool-joint model: the pipe is a continuous beam-column (tension and torque, Eq. 17) pinned
  on the hole axis at every tool joint (Eq. 16), slope and bending moment continuous; the contact force of a joint
  is the jump of the lateral shear (Eq. 18), the wall normal force ``N_f = |(N_n, N_b)|/√(1+μ²)`` and the torque
  jump ``μ r_tj N_f`` (Eq. 19). ``normal_force_n[k]`` is ``N_f`` at tool joint k (0 at the surface and bit nodes).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from .errors import ParameterError
from .settings import Spec, check_value
from .trajectory import Survey

_log = logging.getLogger(__name__)
G_M_S2 = 9.80665
MODELS = ("soft", "stiff")
_SPECS = {
    "wob_n": Spec("N", 0.0, 2e6), "bit_torque_n_m": Spec("N·m", 0.0, 5e5),
    "surface_torque_n_m": Spec("N·m", 0.0, 5e5), "mu": Spec("-", 0.0, 1.0), "mu_cased": Spec("-", 0.0, 1.0),
    "casing_shoe_md_m": Spec("m", 0.0, 20000.0),
    "pipe_od_m": Spec("m", 0.0, 0.6, lo_open=True), "pipe_id_m": Spec("m", 0.0, 0.6),
    "tool_joint_od_m": Spec("m", 0.0, 1.0, lo_open=True), "joint_length_m": Spec("m", 1.0, 30.0),
    "steel_density_kg_m3": Spec("kg/m^3", 1000.0, 25000.0), "mud_density_kg_m3": Spec("kg/m^3", 0.0, 3000.0),
    "youngs_modulus_pa": Spec("Pa", 1e9, 1e12),
}
_EZ = np.array([0.0, 0.0, 1.0])
_ALPHA_MAX = 1e5  # tension parameter beyond which e^κ overflows (κ ≈ 316); any real drill pipe stays far below
_TAYLOR_TERMS = 26  # series of the span functions, used where |m| + |κ| <= 2: remainder < 2e-19
_FACT = np.array([math.factorial(j) for j in range(_TAYLOR_TERMS + 4)], dtype=float)


@dataclass(frozen=True, eq=False)
class TorqueDragResult:
    """Torque-and-drag profiles (arrays of shape (n_nodes,), surface first) and totals.

    Attributes:
        model: ``"soft"`` or ``"stiff"``. mu: open-hole friction factor μ_p (below the shoe).
        mu_cased: cased-hole friction factor (above the shoe). casing_shoe_md_m: the shoe's MD [m].
        md_m, tvd_m: node depths [m] (surface, tool joints, bit).
        tension_n: effective tension [N] (positive = tension). torque_n_m: torque just above each node [N·m].
        normal_force_n: wall normal force per pipe joint (soft) or per tool joint (stiff) [N].
        torque_loss_n_m: T_z of Eq. 20 [N·m]. surface_torque_n_m, bit_torque_n_m [N·m]. hookload_n: [N].
        buoyed_weight_n_per_m: w_b [N/m].
    """

    model: str
    mu: float
    mu_cased: float
    casing_shoe_md_m: float
    md_m: np.ndarray
    tvd_m: np.ndarray
    tension_n: np.ndarray
    torque_n_m: np.ndarray
    normal_force_n: np.ndarray
    torque_loss_n_m: float
    surface_torque_n_m: float
    bit_torque_n_m: float
    hookload_n: float
    buoyed_weight_n_per_m: float
    friction_torque_n_m: np.ndarray  # (n_nodes,) friction torque of each node's wall force [N·m]
    force_md_m: np.ndarray  # (n_nodes,) depth at which that force acts [m]: joint middle (soft), tool joint (stiff)

    @property
    def torque_loss_cased_n_m(self) -> float:
        """The part of T_z lost above the casing shoe [N·m]."""
        return float(self.friction_torque_n_m[self.force_md_m <= self.casing_shoe_md_m].sum())

    @property
    def torque_loss_open_hole_n_m(self) -> float:
        """The part of T_z lost below the casing shoe [N·m]."""
        return float(self.friction_torque_n_m[self.force_md_m > self.casing_shoe_md_m].sum())


def torque_drag(survey: Survey, *, wob_n: float, bit_torque_n_m: float | None = None,
                surface_torque_n_m: float | None = None, mu: float = 0.3, model: str = "soft",
                mu_cased: float | None = None, casing_shoe_md_m: float = 0.0,
                pipe_od_m: float = 0.127, pipe_id_m: float = 0.085, tool_joint_od_m: float = 0.1651,
                joint_length_m: float = 9.14, steel_density_kg_m3: float = 7860.0,
                mud_density_kg_m3: float = 1296.0, youngs_modulus_pa: float = 210e9) -> TorqueDragResult:
    """Tension, torque and contact force along a string rotating on bottom at the bit depth ``survey.td_md_m``.

    Give exactly one of ``bit_torque_n_m`` (the surface torque follows) or ``surface_torque_n_m`` (the bit torque
    follows; it must cover the loss T_z). Units are SI: N, N·m, m, kg/m³, Pa. Defaults are the seed's Table 1
    (5-in drill pipe, 6.5-in tool joints, μ_p 0.3, mud 1296 kg/m³). The friction factor is ``mu_cased`` (default
    ``mu``) for the wall forces above ``casing_shoe_md_m`` and ``mu`` (open hole) below. Raises
    :class:`ParameterError`.
    """
    given = dict(wob_n=wob_n, mu=mu, mu_cased=mu if mu_cased is None else mu_cased,
                 casing_shoe_md_m=casing_shoe_md_m, pipe_od_m=pipe_od_m, pipe_id_m=pipe_id_m,
                 tool_joint_od_m=tool_joint_od_m,
                 joint_length_m=joint_length_m, steel_density_kg_m3=steel_density_kg_m3,
                 mud_density_kg_m3=mud_density_kg_m3, youngs_modulus_pa=youngs_modulus_pa,
                 bit_torque_n_m=bit_torque_n_m, surface_torque_n_m=surface_torque_n_m)
    v = _validated(survey, model, given)
    md = _node_depths(survey.td_md_m, v["joint_length_m"])
    pos, tan = survey.points_at(md)
    area = math.pi / 4.0 * (v["pipe_od_m"] ** 2 - v["pipe_id_m"] ** 2)
    w_b = (v["steel_density_kg_m3"] - v["mud_density_kg_m3"]) * G_M_S2 * area
    tension = -v["wob_n"] + w_b * (pos[-1, 2] - pos[:, 2])
    r_tj = 0.5 * v["tool_joint_od_m"]
    bit, surface = v["bit_torque_n_m"], v["surface_torque_n_m"]
    # Soft string: the force of the pipe joint between nodes k and k+1 acts at its middle; stiff: at tool joint k.
    at = np.append(0.5 * (md[:-1] + md[1:]), md[-1]) if model == "soft" else md.copy()
    mu_k = np.where(at <= v["casing_shoe_md_m"], v["mu_cased"], v["mu"])  # (n_nodes,) cased above the shoe
    if model == "soft":
        normal = _soft_string_normal(md, tan, tension, w_b)
        jump = mu_k * r_tj * normal
        torque = _torque_profile(jump, bit, surface)
    else:
        ei = v["youngs_modulus_pa"] * math.pi / 64.0 * (v["pipe_od_m"] ** 4 - v["pipe_id_m"] ** 4)
        spans = _Spans.build(pos, tan, tension, w_b, ei)
        soft = mu_k * r_tj / np.sqrt(1.0 + mu_k**2) * _soft_string_normal(md, tan, tension, w_b)
        guess = _torque_profile(soft, bit, surface)
        normal, torque = _stiff_string(spans, mu_k, r_tj, bit, surface, guess)
        jump = mu_k * r_tj * normal
    if surface is not None and torque[-1] < 0.0:
        raise ParameterError("surface_torque_n_m", surface,
                             f"at least the torque loss T_z = {surface - torque[-1]:.0f} N·m of this well",
                             "the string would stall: no torque is left for the bit")
    return TorqueDragResult(model, v["mu"], v["mu_cased"], v["casing_shoe_md_m"], md, pos[:, 2].copy(), tension,
                            torque, normal, float(torque[0] - torque[-1]), float(torque[0]), float(torque[-1]),
                            float(tension[0]), float(w_b), jump, at)


TRIPPING = {"pick_up": 1.0, "slack_off": -1.0, "rotating": 0.0}


def tripping_hook_load(survey: Survey, *, direction: str, bottom_tension_n: float = 0.0, mu: float = 0.3,
                       mu_cased: float | None = None, casing_shoe_md_m: float = 0.0, pipe_od_m: float = 0.127,
                       pipe_id_m: float = 0.085, joint_length_m: float = 9.14, steel_density_kg_m3: float = 7860.0,
                       mud_density_kg_m3: float = 1296.0) -> float:
    """Hook load [N] of the soft string (Johancsik) sliding along the hole without rotation, MODEL.md 4.3 and 9.1:
    ``pick_up`` (moving up, the wall friction adds to the weight), ``slack_off`` (moving down, it subtracts) or
    ``rotating`` (all friction goes into torque: the weight along the hole). Per pipe joint, from the bit up,
    F_top = F_bottom + w_b dL t.z + s mu |F_mean (t2 - t1) + w_b dL z_perp| (s = +1, -1, 0), solved for the joint's
    mean tension by fixed-point iteration; ``bottom_tension_n`` is the tension at the bit end (the BHA's buoyed
    weight along the hole minus the WOB)."""
    if direction not in TRIPPING:
        raise ParameterError("direction", direction, f"one of {', '.join(TRIPPING)}")
    sign = TRIPPING[direction]
    md = _node_depths(survey.td_md_m, joint_length_m)
    _, tan = survey.points_at(md)
    area = math.pi / 4.0 * (pipe_od_m**2 - pipe_id_m**2)
    w_b = (steel_density_kg_m3 - mud_density_kg_m3) * G_M_S2 * area
    t_mid = tan[:-1] + tan[1:]
    t_mid /= np.linalg.norm(t_mid, axis=1, keepdims=True)
    dl = np.diff(md)
    d = tan[1:] - tan[:-1]
    q = (w_b * dl)[:, None] * (_EZ - t_mid[:, 2:3] * t_mid)
    mid = 0.5 * (md[:-1] + md[1:])
    mu_k = np.where(mid <= casing_shoe_md_m, mu if mu_cased is None else mu_cased, mu)
    f = float(bottom_tension_n)
    for k in range(dl.shape[0] - 1, -1, -1):
        base = f + w_b * dl[k] * t_mid[k, 2]
        top = base
        for _ in range(100):
            mean = 0.5 * (top + f)
            new = base + sign * mu_k[k] * float(np.linalg.norm(mean * d[k] + q[k]))
            if abs(new - top) <= 1e-10 * max(abs(new), 1.0):
                top = new
                break
            top = new
        f = top
    return f


def _validated(survey: Survey, model: str, given: dict) -> dict:
    if not isinstance(survey, Survey):
        raise ParameterError("survey", type(survey).__name__, "a drill_twin.core.trajectory.Survey")
    if model not in MODELS:
        raise ParameterError("model", model, "one of 'soft', 'stiff'")
    if (given["bit_torque_n_m"] is None) == (given["surface_torque_n_m"] is None):
        raise ParameterError("bit_torque_n_m, surface_torque_n_m",
                             (given["bit_torque_n_m"], given["surface_torque_n_m"]), "exactly one of the two")
    out = {}
    for name, value in given.items():
        if value is None:
            out[name] = None
            continue
        if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
            raise ParameterError(name, value, _SPECS[name].range_text())
        check_value(name, float(value), _SPECS[name])
        out[name] = float(value)
    if out["pipe_id_m"] >= out["pipe_od_m"]:
        raise ParameterError("pipe_id_m", out["pipe_id_m"], f"less than pipe_od_m = {out['pipe_od_m']:g} m")
    if out["tool_joint_od_m"] < out["pipe_od_m"]:
        raise ParameterError("tool_joint_od_m", out["tool_joint_od_m"],
                             f"at least pipe_od_m = {out['pipe_od_m']:g} m")
    if out["mud_density_kg_m3"] >= out["steel_density_kg_m3"]:
        raise ParameterError("mud_density_kg_m3", out["mud_density_kg_m3"],
                             f"less than steel_density_kg_m3 = {out['steel_density_kg_m3']:g} kg/m^3",
                             "the pipe would float")
    return out


def _node_depths(td_m: float, joint_m: float) -> np.ndarray:
    """Surface, tool joints at ``td − k·joint`` (k >= 1, top stub 0.25–1.25 joints) and the bit [m]."""
    n_joints = max(0, math.ceil(td_m / joint_m - 1.25))
    joints = td_m - joint_m * np.arange(n_joints, 0, -1)
    return np.concatenate([[0.0], joints, [td_m]])


def _torque_profile(jump: np.ndarray, bit: float | None, surface: float | None) -> np.ndarray:
    """Torque just above each node from the per-node friction torques ``jump`` [N·m] (bit or surface given)."""
    below = np.cumsum(jump[::-1])[::-1]
    return bit + below if bit is not None else surface - below[0] + below


def _soft_string_normal(md: np.ndarray, tan: np.ndarray, tension: np.ndarray, w_b: float) -> np.ndarray:
    """Johancsik wall force per pipe joint [N]: ``|F̄ (t_{k+1} − t_k) + w_b ΔL ẑ⊥|``, 0 at the bit node."""
    t_mid = tan[:-1] + tan[1:]
    t_mid /= np.linalg.norm(t_mid, axis=1, keepdims=True)
    z_perp = _EZ - t_mid[:, 2:3] * t_mid
    f_mean = 0.5 * (tension[:-1] + tension[1:])
    load = f_mean[:, None] * (tan[1:] - tan[:-1]) + (w_b * np.diff(md))[:, None] * z_perp
    return np.append(np.linalg.norm(load, axis=1), 0.0)


# ---------------------------------------------------------------------------------------------------------------
# Stiff string / tool-joint model (Eq. 15–20)
# ---------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Spans:
    """The n pipe spans between the n + 1 nodes, with everything that depends on geometry alone precomputed.

    Each node k has a lateral basis ``E_k`` (3×2, orthonormal, ⊥ t_k); lateral vectors at node k are 2-vectors in
    it. A complex span factor ``a`` acts on a vector ``v`` lateral to the chord ``c`` as
    ``Re a · P_c v + Im a · c × v`` (i ↔ c×). For the start (node k) and end (node k+1) of span k, ``mats`` holds
    ``(Eᵀ P_c E_j, Eᵀ [c]× E_j)`` for j = k, k+1 and ``vecs`` the same for t_k, t_{k+1} and the load q h³/EI.
    """

    h: np.ndarray  # (n,) chord lengths [m]
    alpha: np.ndarray  # (n,) tension parameter F̄ h²/EI
    ei: float  # bending stiffness [N m²]
    mats: dict  # {"start"|"end": ((PP, XX) for θa, (PP, XX) for θb)}, each (n, 2, 2)
    vecs: dict  # {"start"|"end": ((P, X) for t_k, for t_{k+1}, for the load)}, each (n, 2)

    @classmethod
    def build(cls, pos: np.ndarray, tan: np.ndarray, tension: np.ndarray, w_b: float, ei: float) -> "_Spans":
        d = np.diff(pos, axis=0)
        h = np.linalg.norm(d, axis=1)
        c = d / h[:, None]
        alpha = 0.5 * (tension[:-1] + tension[1:]) * h**2 / ei
        if alpha.min() <= -np.pi**2:
            k = int(np.argmin(alpha))
            raise ParameterError("wob_n", float(-tension[-1]),
                                 f"a compression below the span Euler load π²EI/h² = {np.pi**2 * ei / h[k]**2:.0f} N",
                                 "the stiff-string model does not cover pipe buckling between tool joints")
        if alpha.max() > _ALPHA_MAX:
            raise ParameterError("joint_length_m", float(h.max()),
                                 f"a span with F h²/EI <= {_ALPHA_MAX:g} (here {alpha.max():.3g})",
                                 "in this much tension the span is a string: use the soft-string model")
        basis = _node_bases(tan)
        load = (w_b * h**3 / ei)[:, None] * (_EZ - c[:, 2:3] * c)
        cols = (basis[:-1], basis[1:])  # E_k, E_{k+1} (n, 3, 2)
        c_cross = tuple(np.stack([_cross(c, e[:, :, i]) for i in range(2)], axis=2) for e in cols)
        mats, vecs = {}, {}
        for side, rows in (("start", cols[0].transpose(0, 2, 1)), ("end", cols[1].transpose(0, 2, 1))):
            rc = np.einsum("kpi,ki->kp", rows, c)  # Eᵀc (n, 2)
            mats[side] = tuple((rows @ e - rc[:, :, None] * np.einsum("kip,ki->kp", e, c)[:, None, :], rows @ x)
                               for e, x in zip(cols, c_cross))
            vecs[side] = tuple((np.einsum("kpi,ki->kp", rows, v) - rc * np.einsum("ki,ki->k", v, c)[:, None],
                                np.einsum("kpi,ki->kp", rows, _cross(c, v))) for v in (tan[:-1], tan[1:], load))
        return cls(h, alpha, ei, mats, vecs)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (faster than np.cross for short rows)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _node_bases(tan: np.ndarray) -> np.ndarray:
    """Orthonormal lateral bases (n, 3, 2) ⊥ the tangents: ``e1 ∝ t × ẑ`` (``t × x̂`` near vertical), e2 = t × e1."""
    ref = np.where(np.abs(tan[:, 2:3]) > 0.9, np.array([1.0, 0.0, 0.0]), _EZ)
    e1 = _cross(tan, ref)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return np.stack([e1, _cross(tan, e1)], axis=2)


def _stiff_string(spans: _Spans, mu: np.ndarray, r_tj: float, bit: float | None, surface: float | None,
                  guess: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wall normal force per tool joint [N] and torque profile [N·m].

    The span torques enter Eq. 17, so the torque profile is iterated from ``guess`` (from the soft string) until
    it changes by less than 1e-6 of its maximum (two solves in practice: the coupling is weak, see the docs).
    """
    scale = mu * r_tj / np.sqrt(1.0 + mu * mu)  # mu (n_nodes,): the friction factor at each tool joint
    torque = guess
    for solves in range(1, 21):
        tau = torque[1:] * spans.h / spans.ei
        if np.abs(tau).max() > 1.0:
            name = "bit_torque_n_m" if bit is not None else "surface_torque_n_m"
            raise ParameterError(name, bit if bit is not None else surface,
                                 f"string torques below EI/h = {spans.ei / spans.h.max():.0f} N·m",
                                 "beyond the small-twist range of Eq. 17")
        lateral = _joint_loads(spans, tau)
        new = _torque_profile(scale * lateral, bit, surface)
        done = np.abs(new - torque).max() <= 1e-6 * (np.abs(new).max() + 1.0)
        torque = new
        if done:
            break
    else:
        _log.warning("stiff string: torque iteration not converged after %d solves", solves)
    _log.debug("stiff string: %d solves of the tool-joint system", solves)
    return lateral / np.sqrt(1.0 + mu * mu), torque


def _phi(x: np.ndarray) -> np.ndarray:
    """``φ_0..φ_3(x)`` (4, n) by ``φ_0 = eˣ, φ_{k+1} = (φ_k − 1/k!)/x``, stable for |x| >= 1."""
    out = np.empty((4, x.size), complex)
    out[0] = np.exp(x)
    for k in range(3):
        out[k + 1] = (out[k] - 1.0 / _FACT[k]) / x
    return out


def _span_functions(alpha: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """``C_k, S_k`` (4, n) with ``φ_k(K) = C_k I + S_k (K − m I)`` for the span matrix K, k = 0..3, and the
    combinations ``C2 S1 − S2 C1``, ``S2² − S1 S3``, ``C1 S3 − C2 S2`` (n,) free of the e^{2κ} cancellation.

    ``K = [[0, 1], [α, −iτ]]`` drives the curvature ``z = w''`` of ``w'''' + iτ w''' − α w'' = Q``; its
    eigenvalues are ``x± = m ± κ`` with ``m = −iτ/2``, ``κ² = α − τ²/4``; ``φ_k(x) = Σ_j x^j/(j+k)!``. All are
    entire in (m, κ²): a series where some |x±| < 1, the closed form in ``a = φ(x+)``, ``b = φ(x−)`` elsewhere.
    """
    m = -0.5j * tau
    kap2 = alpha - 0.25 * tau**2 + 0j
    kap = np.sqrt(kap2)
    small = (np.abs(m) + np.abs(kap) <= 1.0) | (np.minimum(np.abs(m + kap), np.abs(m - kap)) < 1.0)
    kap = np.where(small, 4.0, kap)  # the closed form is discarded there
    a, b = _phi(m + kap), _phi(m - kap)
    c, s = 0.5 * (a + b), 0.5 * (a - b) / kap
    g_p, g_m = _phi_gap(m + kap), _phi_gap(m - kap)  # φ2² − φ1 φ3
    det = 0.5 * (a[1] * b[2] - a[2] * b[1]) / kap
    g = (g_p + g_m - 2.0 * a[2] * b[2] + a[1] * b[3] + a[3] * b[1]) / (4.0 * kap**2)
    h = (g_m - g_p - a[1] * b[3] + b[1] * a[3]) / (4.0 * kap)
    if small.any():  # p_j = ((m+κ)^j + (m−κ)^j)/2, q_j = ((m+κ)^j − (m−κ)^j)/(2κ), by recurrence
        ms, ks = m[small], kap2[small]
        p = np.empty((_TAYLOR_TERMS, ms.size), complex)
        q = np.empty_like(p)
        p[0], q[0] = 1.0, 0.0
        for j in range(1, _TAYLOR_TERMS):
            p[j] = ms * p[j - 1] + ks * q[j - 1]
            q[j] = p[j - 1] + ms * q[j - 1]
        coef = 1.0 / _FACT[np.arange(_TAYLOR_TERMS)[None, :] + np.arange(4)[:, None]]
        cs, ss = coef @ p, coef @ q
        c[:, small], s[:, small] = cs, ss
        det[small] = cs[2] * ss[1] - ss[2] * cs[1]
        g[small], h[small] = ss[2] ** 2 - ss[1] * ss[3], cs[1] * ss[3] - cs[2] * ss[2]
    return c, s, det, g, h


def _phi_gap(x: np.ndarray) -> np.ndarray:
    """``φ2(x)² − φ1(x) φ3(x) = (eˣ (x²/2 − x) + x + x²/2) / x⁴``: the e^{2x} terms cancel exactly."""
    return (np.exp(x) * (0.5 * x * x - x) + x + 0.5 * x * x) / x**4


def _span_coefficients(alpha: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """End curvatures ``z0, z1`` and shears ``v0, v1`` of each span as coefficients (n, 3) of (θa, θb, Q).

    Dimensionless span ``x ∈ [0, 1]``: ``w(0) = w(1) = 0``, ``w'(0) = θa``, ``w'(1) = θb``; ``v = w''' + iτ w''``.
    With ``y = (z, z')``: ``w'(1) = θa + [φ1(K) y0]_0 + Q [φ2(K)]_01 = θb`` and
    ``w(1) = θa + [φ2(K) y0]_0 + Q [φ3(K)]_01 = 0`` give ``y0``. The end values follow from the start values of
    the reversed span (x -> 1 − x: θa, θb -> −θb, −θa and τ -> −τ, i.e. complex conjugate coefficients).
    """
    c, s, det, g, h = _span_functions(alpha, tau)
    j = 0.5j * tau  # φ_k(K) = [[C + jS, S], [αS, C − jS]]
    z0 = np.stack([s[2] - s[1], -s[2], g], axis=1) / det[:, None]
    zp0 = np.stack([(c[1] + j * s[1]) - (c[2] + j * s[2]), c[2] + j * s[2], h - j * g], axis=1) / det[:, None]
    z1 = np.stack([-z0[:, 1], -z0[:, 0], z0[:, 2]], axis=1).conj()
    zp1 = np.stack([zp0[:, 1], zp0[:, 0], -zp0[:, 2]], axis=1).conj()
    return z0, z1, zp0 + 2.0 * j[:, None] * z0, zp1 + 2.0 * j[:, None] * z1


def _mat(a: np.ndarray, pair: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Complex span factor ``a`` (n,) as a real map between lateral bases: ``Re a · PP + Im a · XX``."""
    return a.real[:, None, None] * pair[0] + a.imag[:, None, None] * pair[1]


def _side_value(coef: np.ndarray, spans: _Spans, side: str, psi: np.ndarray | None) -> np.ndarray:
    """A lateral quantity at the start or end of every span (n, 2) from its coefficients (n, 3) of (θa, θb, Q)."""
    out = sum(coef[:, i].real[:, None] * v[0] + coef[:, i].imag[:, None] * v[1]
              for i, v in enumerate(spans.vecs[side]))
    if psi is not None:
        for i, (pair, x) in enumerate(zip(spans.mats[side], (psi[:-1], psi[1:]))):
            m = _mat(coef[:, i], pair)
            out = out + m[:, :, 0] * x[:, 0:1] + m[:, :, 1] * x[:, 1:2]
    return out


def _joint_loads(spans: _Spans, tau: np.ndarray) -> np.ndarray:
    """Lateral contact load ``√(N_n² + N_b²)`` per node [N] (0 at surface and bit) for span torques ``tau``.

    Unknowns: the pipe slope ``φ_k = E_k ψ_k`` relative to the hole tangent at every node (0 at surface and bit,
    where the pipe is aligned with the hole). Equations: continuity of the bending moment ``EI z/h`` at every tool
    joint. The contact load is the jump of the lateral shear ``V = −(EI/h²)(z' + iτ z)`` (Eq. 17-18).
    """
    z0, z1, v0, v1 = _span_coefficients(spans.alpha, tau)
    n = spans.h.size
    inv_h = (1.0 / spans.h)[:, None, None]
    blocks = np.zeros((3, n + 1, 2, 2))
    blocks[1, [0, n]] = np.eye(2)
    (end_a, end_b), (start_a, start_b) = spans.mats["end"], spans.mats["start"]
    blocks[0, 1:n] = (_mat(z1[:, 0], end_a) * inv_h)[:-1]
    blocks[1, 1:n] = (_mat(z1[:, 1], end_b) * inv_h)[:-1] - (_mat(z0[:, 0], start_a) * inv_h)[1:]
    blocks[2, 1:n] = -(_mat(z0[:, 1], start_b) * inv_h)[1:]
    rhs = np.zeros((n + 1, 2))
    rhs[1:n] = (_side_value(z0, spans, "start", None) * inv_h[:, 0])[1:] \
        - (_side_value(z1, spans, "end", None) * inv_h[:, 0])[:-1]
    _, _, psi, info = lapack.dgbsv(3, 3, _banded(blocks), rhs.ravel(), overwrite_ab=1, overwrite_b=1)
    if info != 0:
        raise ArithmeticError(f"stiff-string system is singular (LAPACK dgbsv info {info})")
    psi = psi.reshape(n + 1, 2)
    scale = -(spans.ei / spans.h**2)[:, None]
    jump = (_side_value(v1, spans, "end", psi) * scale)[:-1] - (_side_value(v0, spans, "start", psi) * scale)[1:]
    return np.concatenate([[0.0], np.linalg.norm(jump, axis=1), [0.0]])


def _banded(blocks: np.ndarray) -> np.ndarray:
    """Block-tridiagonal ``blocks[d, i]`` (2×2 at block column i + d − 1) -> LAPACK gbsv storage (10, 2 n)."""
    n_nodes = blocks.shape[1]
    ab = np.zeros((10, 2 * n_nodes))
    for d in range(3):
        lo, hi = max(0, 1 - d), min(n_nodes, n_nodes + 1 - d)
        for a in range(2):
            for b in range(2):
                col0 = 2 * (lo + d - 1) + b
                ab[6 + a - b - 2 * (d - 1), col0:2 * (hi + d - 1):2] = blocks[d, lo:hi, a, b]
    return ab
