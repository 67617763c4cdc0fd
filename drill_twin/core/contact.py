"""Wall contact (Eq. 10-12) and the friction law of Fig. 2(b), as scalar kernel functions.

Conventions (docs/MODEL.md 3.4-3.5): x, y locate the collar's geometric centre in the hole frame (y toward the high
side); r = sqrt(x^2 + y^2), s = r - delta the wall penetration. The contact point moves with the tangential slip
velocity v_r of Eq. 11 (positive for the forward rotation of the collar surface); the wall's friction force on the
BHA is -F_t along the tangent t = (-y, x)/r, with F_t = mu(v_r) F_n, which is exactly Eq. 12.
"""
from __future__ import annotations

import math

from ._jit import kernel


@kernel
def stribeck(v: float, mu_s: float, mu_d: float, v_st: float) -> float:
    """Signed friction coefficient of Fig. 2(b) at slip velocity ``v`` [m/s] -> [-].

    Linear in the sticking band |v| < v_st (reaching mu_s at v_st), then an exponential decay from mu_s toward mu_d
    with the same velocity scale. Continuous and odd; the ramp regularises Coulomb's sign function for RK4.
    """
    a = abs(v)
    if a < v_st:
        return mu_s * v / v_st
    mu = mu_d + (mu_s - mu_d) * math.exp(-(a - v_st) / v_st)
    return mu if v > 0.0 else -mu


@kernel
def wall_contact(x: float, y: float, vx: float, vy: float, w: float, delta: float, R: float, kp: float,
                 cc: float, mu_s: float, mu_d: float, v_st: float):
    """Wall reaction on the BHA.

    Args: position [m], velocity [m/s], rotation rate w [rad/s], clearance delta [m], collar radius R [m],
    contact stiffness kp [N/m], damping cc [N s/m], friction law mu_s, mu_d [-], v_st [m/s].

    Returns:
        (Fn [N], Ft [N], F1 [N], F2 [N], vr [m/s], in_contact [0/1]). F1, F2 are the generalised forces of
        Eq. 12; the generalised torque on phi is -R*Ft (virtual work at the collar surface).
    """
    r = math.sqrt(x * x + y * y)
    if r <= delta or r == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = x / r
    ny = y / r
    vn = nx * vx + ny * vy
    vr = -vx * ny + vy * nx + R * w  # Eq. 11
    fn = kp * (r - delta) + cc * vn  # Eq. 10
    if fn < 0.0:
        fn = 0.0  # the wall pushes, never pulls
    ft = stribeck(vr, mu_s, mu_d, v_st) * fn
    f1 = -nx * fn + ny * ft  # Eq. 12
    f2 = -ny * fn - nx * ft
    return fn, ft, f1, f2, vr, 1.0
