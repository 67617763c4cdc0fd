"""Friction laws of the contacts, as scalar kernel functions (docs/MODEL.md 3.5).

Two laws, chosen by ``contact.friction_model``:

- ``regularised`` (the seed's, kept so that older logs re-simulate): :func:`drill_twin.core.contact.stribeck`, linear
  below the critical speed. A contact under a load below its static limit creeps at the speed where the ramp carries
  the load.
- ``karnopp`` (the default): a Karnopp (1985) stick band. Inside the band |v| < dv the contact carries whatever
  holds the body, up to its static limit: the resisting torque (or force) is the one that makes the body's
  acceleration -w/tau (so the speed relaxes to exactly zero with the time constant tau instead of creeping),
  capped at the static capacity. A load above the capacity breaks the contact free. Outside the band the sliding law
  :func:`sliding` applies: mu_d + (mu_s - mu_d) exp(-|v|/v_w) (the Dixit/ExxonMobil velocity-weakening form).

Everything is a pure function of the state, so fixed-step RK4 and the batch kernel stay deterministic.
"""
from __future__ import annotations

import math

from ._jit import njit

REGULARISED, KARNOPP = 0, 1
FRICTION_MODELS = {"regularised": REGULARISED, "karnopp": KARNOPP}
#: x = |v|/v_w (or g x in distributed.node_solve) beyond which the velocity weakening e^-x is taken as 0:
#: e^-40 = 4.3e-18, below a double's resolution of 1.
WEAKENING_GONE = 40.0
#: The node solves' convergence test (distributed.node_solve): a balance's residual within SOLVE_TOL of its scale.
SOLVE_TOL = 1e-12


@njit(inline="always")
def linear_root_from(rho_s: float) -> float:
    """g x beyond which distributed.node_solve takes its linear root (the dynamic friction, the weakening dropped)
    without iterating: there the root's residual |tf (rho_s - 1) e^(-g x)| is within SOLVE_TOL rho_s tf, inside the
    solve's own convergence test SOLVE_TOL (2 Z |wf| + rho_s tf), so Newton's method would accept it as it is.
    ln(|rho_s - 1| / (SOLVE_TOL rho_s)): 26.0 at rho_s = 1.25 (MODEL.md 7.7); 0 without weakening (rho_s = 1);
    never beyond WEAKENING_GONE."""
    if rho_s == 1.0:
        return 0.0
    return min(WEAKENING_GONE, math.log(abs(rho_s - 1.0) / (SOLVE_TOL * rho_s)))


@njit(inline="always")
def sliding(v: float, mu_s: float, mu_d: float, v_w: float) -> float:
    """Signed sliding friction coefficient at slip speed ``v`` [m/s]: sgn(v) (mu_d + (mu_s - mu_d) e^(-|v|/v_w))."""
    if v == 0.0:
        return 0.0
    x = abs(v) / v_w
    # beyond x = 40 the weakening e^-x < 4.3e-18 is below a double's resolution of mu_d (for mu_s < 50 mu_d): the
    # sum is mu_d exactly, and the exponential (the costliest operation of a sliding element) is skipped
    mu = mu_d + (mu_s - mu_d) * math.exp(-x) if x < WEAKENING_GONE else mu_d
    return mu if v > 0.0 else -mu


#: exp_step's series bound: |d| <= 1e-3, where the truncated term d^5 / 120 is below 1e-17 (a tenth of a double's
#: resolution)
EXP_STEP_SERIES = 1e-3


@njit(inline="always")
def exp_step(e, d):
    """e^(-(x + d)) from ``e`` = e^(-x): ``e`` times the Taylor series of e^(-d) to d^4 when |d| <= EXP_STEP_SERIES
    (truncation below 1e-17 relative), else ``e`` times e^(-d). A Newton iteration of a node's balance moves the
    speed by a small d after its first step: the exponential, the costliest operation of the solve, is then four
    multiply-adds (MODEL.md 7.7)."""
    if abs(d) <= EXP_STEP_SERIES:
        return e * (1.0 - d * (1.0 - d * (0.5 - d * (1.0 / 6.0 - d * (1.0 / 24.0)))))
    return e * math.exp(-d)


#: The node solves' a-priori acceptance of a Newton step (distributed.node_solve, node_solve_axial,
#: axial_kick_newton): a step d of at most NEWTON_ACCEPT of the sliding speed whose predicted residual, the Taylor
#: term |h"| d^2 / 2 of the balance h, is within half the convergence test is taken without evaluating the balance
#: again (the terms left, h"' d^3 / 6, are smaller by about d / the sliding speed); the friction is then the one
#: that balances there (MODEL.md 7.7). It saves the confirming evaluation's square root and exponential.
NEWTON_ACCEPT = 1e-4


@njit(inline="always")
def newton_accepts(step: float, h2: float, tol: float, speed: float) -> bool:
    """Whether a Newton ``step`` may be taken as the root (NEWTON_ACCEPT): |``h2``| step^2 <= ``tol`` with the
    balance's second derivative ``h2`` there, and |step| <= NEWTON_ACCEPT ``speed`` (both in the solved variable's
    unit)."""
    return abs(step) <= NEWTON_ACCEPT * speed and abs(h2) * step * step <= tol


@njit(inline="always")
def hold(required: float, capacity: float) -> float:
    """The stick band's resisting load: ``required`` (what keeps the body at rest) capped at +/- ``capacity``."""
    if required > capacity:
        return capacity
    if required < -capacity:
        return -capacity
    return required


__all__ = ["EXP_STEP_SERIES", "FRICTION_MODELS", "KARNOPP", "NEWTON_ACCEPT", "REGULARISED", "SOLVE_TOL",
           "WEAKENING_GONE", "exp_step", "hold", "linear_root_from", "newton_accepts", "sliding"]
