"""Mud rheology: the laminar Couette torque of a cylinder turning in a concentric hole (docs/MODEL.md 7.3).

``fluid.rheology`` chooses the constitutive law of the mud, tau = shear stress [Pa], g = shear rate [1/s]:

- ``newtonian``: tau = mu g. Exact Couette torque per length T' = 4 pi mu w a^2 b^2 / (b^2 - a^2).
- ``bingham``: tau = tau_y + mu_p g where tau > tau_y, rigid (plug) where tau <= tau_y. The Reiner-Riwlin
  relation, per length: w = T'/(4 pi mu_p) (1/a^2 - 1/b^2) - (tau_y/mu_p) ln(b/a) while the whole gap shears;
  when the stress at the hole wall T'/(2 pi b^2) falls below tau_y the sheared zone ends at
  r_p = sqrt(T'/(2 pi tau_y)), which gives w = tau_y/(2 mu_p) (t - 1 - ln t) with t = T'/(2 pi a^2 tau_y).
- ``herschel_bulkley``: tau = tau_y + K g^n; w(T') = 1/2 integral over tau from tau_e to tau_a of
  ((tau - tau_y)/K)^(1/n) dtau/tau (tau_a = T'/(2 pi a^2) at the pipe, tau_e = max(tau_y, T'/(2 pi b^2))),
  by 16-point Gauss-Legendre, inverted for T' by safeguarded Newton.

The torque opposes the rotation and tends to the yield torque 2 pi a^2 tau_y per length as w -> 0+: a yield stress
gives a torque that does not vanish at low speed. At w = 0 the fluid holds like a static friction: below the speed
``w_band`` the torque is the value at ``w_band`` scaled by w/w_band (the kernel's stick band takes it over).
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import kernel

NEWTONIAN, BINGHAM, HERSCHEL_BULKLEY = 0, 1, 2
RHEOLOGIES = {"newtonian": NEWTONIAN, "bingham": BINGHAM, "herschel_bulkley": HERSCHEL_BULKLEY}

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)  # global arrays: numba freezes them as constants


@kernel
def bingham_per_length(w, a, b, mu_p, tau_y):
    """Bingham Couette torque per length [N m/m] at w >= 0 [rad/s], radii a < b [m] (module docstring)."""
    inv = 1.0 / (a * a) - 1.0 / (b * b)
    if tau_y <= 0.0:
        return 4.0 * math.pi * mu_p * w / inv
    t_b = (b / a) ** 2
    w_b = tau_y / (2.0 * mu_p) * (t_b - 1.0 - math.log(t_b))  # the plug reaches the hole wall
    if w >= w_b:
        return 4.0 * math.pi * (mu_p * w + tau_y * math.log(b / a)) / inv
    s = 2.0 * mu_p * w / tau_y  # solve t - 1 - ln t = s, t in [1, t_b]; convex: Newton from the right
    t = 1.0 + math.sqrt(2.0 * s) + s
    for _ in range(100):
        f = t - 1.0 - math.log(t) - s
        step = f / (1.0 - 1.0 / t) if t > 1.0 else 0.0
        t -= step
        if abs(step) <= 1e-15 * t:
            break
    return 2.0 * math.pi * a * a * tau_y * max(t, 1.0)


@kernel
def _hb_speed(tq, a, b, k, tau_y, n):
    """(w [rad/s], dw/dT') of a Herschel-Bulkley annulus at torque per length ``tq`` [N m/m]."""
    tau_a = tq / (2.0 * math.pi * a * a)
    if tau_a <= tau_y:
        return 0.0, 0.0
    tau_b = tq / (2.0 * math.pi * b * b)
    tau_e = tau_b if tau_b > tau_y else tau_y
    half, mid = 0.5 * (tau_a - tau_e), 0.5 * (tau_a + tau_e)
    total = 0.0
    for j in range(16):
        tau = mid + half * _GL_X[j]
        total += _GL_W[j] * ((tau - tau_y) / k) ** (1.0 / n) / tau
    w = 0.5 * half * total
    g_a = ((tau_a - tau_y) / k) ** (1.0 / n)
    g_e = ((tau_b - tau_y) / k) ** (1.0 / n) if tau_b > tau_y else 0.0
    return w, (g_a - g_e) / (2.0 * tq)


@kernel
def hb_per_length(w, a, b, k, tau_y, n):
    """Herschel-Bulkley Couette torque per length [N m/m] at w >= 0 [rad/s] (module docstring)."""
    lo = 2.0 * math.pi * a * a * tau_y  # the yield torque: w = 0+
    if w <= 0.0:
        return lo
    hi = lo + 1e-6
    while _hb_speed(hi, a, b, k, tau_y, n)[0] < w:
        hi = 2.0 * hi + 1.0
    tq = 0.5 * (lo + hi)
    for _ in range(200):
        f, df = _hb_speed(tq, a, b, k, tau_y, n)
        f -= w
        if f > 0.0:
            hi = tq
        else:
            lo = tq
        nxt = tq - f / df if df > 0.0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - tq) <= 1e-13 * tq:
            return nxt
        tq = nxt
    return tq


@kernel
def per_length(w, a, b, mode, mu, tau_y, n):
    """Couette torque per length [N m/m] opposing rotation w >= 0 [rad/s] for rheology ``mode``."""
    if mode == HERSCHEL_BULKLEY:
        return hb_per_length(w, a, b, mu, tau_y, n)
    if mode == BINGHAM:
        return bingham_per_length(w, a, b, mu, tau_y)
    return 4.0 * math.pi * mu * w * a * a * b * b / (b * b - a * a)


@kernel
def fluid_torque(w, a, b, length, mode, mu, tau_y, n, w_band):
    """Signed Couette torque [N m] on a cylinder of radius ``a`` and ``length`` turning at ``w`` [rad/s] in a hole of
    radius ``b`` (it opposes w); below ``w_band`` [rad/s] scaled linearly to 0 at rest (module docstring)."""
    aw = abs(w)
    if aw < w_band:
        t = per_length(w_band, a, b, mode, mu, tau_y, n) * length * aw / w_band
    else:
        t = per_length(aw, a, b, mode, mu, tau_y, n) * length
    return t if w >= 0.0 else -t


def couette_per_length(viscosity_pa_s: float, r_inner_m: float, r_outer_m: float) -> float:
    """Viscous torque per length and per angular speed of a cylinder turning in a concentric hole [N m s/m].

    Exact laminar Couette flow: T = 4 pi mu L r1^2 r2^2 omega / (r2^2 - r1^2) (MODEL.md 7.3).
    """
    r1, r2 = r_inner_m**2, r_outer_m**2
    return 4.0 * math.pi * viscosity_pa_s * r1 * r2 / (r2 - r1)


#: Critical Taylor number of Couette flow with the inner cylinder turning, narrow gap (Taylor 1923; Chandrasekhar
#: 1961, Hydrodynamic and Hydromagnetic Stability, ch. VII): Ta = Omega^2 r1 d^3 / nu^2 > 1708 gives Taylor vortices.
TAYLOR_CRITICAL = 1708.0


def flow_regime(cfg, omega_rad_s: float) -> dict:
    """The annulus's flow regime around the pipe at ``omega_rad_s``: Taylor number Ta = Omega^2 r1 d^3 / nu^2 and
    rotational Reynolds number Re = Omega r1 d / nu with nu = mu_eff / rho (mu_eff = wall stress / wall shear rate
    at the pipe for the configured rheology), and whether the laminar Couette torque is inside its range (Ta <=
    TAYLOR_CRITICAL). Axial circulation is not modelled (no Reynolds number of the axial flow)."""
    a, b = cfg.pipe.od_m / 2.0, cfg.well.hole_diameter_m / 2.0
    f, w = cfg.fluid, abs(float(omega_rad_s))
    mode = RHEOLOGIES[f.rheology]
    mu = viscosity_of(cfg)
    tau_y = 0.0 if mode == NEWTONIAN else f.yield_point_pa
    n = f.hb_n if mode == HERSCHEL_BULKLEY else 1.0
    if mode == NEWTONIAN or w == 0.0:
        mu_eff = mu if mode == NEWTONIAN else math.inf
    else:
        tau_a = per_length(w, a, b, mode, mu, tau_y, n) / (2.0 * math.pi * a * a)
        rate = ((tau_a - tau_y) / mu) ** (1.0 / n)
        mu_eff = tau_a / rate if rate > 0.0 else math.inf
    nu = mu_eff / cfg.well.mud_density_kg_m3
    d = b - a
    ta = (w * w * a * d**3 / (nu * nu)) if math.isfinite(nu) and nu > 0.0 else 0.0
    re = (w * a * d / nu) if math.isfinite(nu) and nu > 0.0 else 0.0
    return {"taylor_number": ta, "rotational_reynolds": re, "effective_viscosity_pa_s": mu_eff,
            "laminar": ta <= TAYLOR_CRITICAL}


def viscosity_of(cfg) -> float:
    """The viscosity [Pa s] of the linear damping c_t, c_i: the Newtonian mud's (``well.mud_viscosity_pa_s``),
    else the plastic viscosity (Bingham) or K (Herschel-Bulkley); the kernel takes their exact torque, and only the
    stability check uses the linear damping then."""
    f = cfg.fluid
    return {"newtonian": cfg.well.mud_viscosity_pa_s, "bingham": f.plastic_viscosity_pa_s,
            "herschel_bulkley": f.hb_k_pa_sn}[f.rheology]


__all__ = ["BINGHAM", "HERSCHEL_BULKLEY", "NEWTONIAN", "RHEOLOGIES", "TAYLOR_CRITICAL", "bingham_per_length",
           "couette_per_length", "flow_regime", "fluid_torque", "hb_per_length", "per_length", "viscosity_of"]
