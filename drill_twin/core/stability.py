"""RK4's stability limits against the stiffest linearised terms of the configured model (docs/MODEL.md 3.10).

Above :mod:`.equivalent` and :mod:`.distributed` (it needs the lumped quantities and the pipe elements), below
:mod:`.validation`, so that :mod:`.params` imports neither.
"""
from __future__ import annotations

import math

import numpy as np

from .distributed import string_elements
from .drive_control import pipe_impedance
from .equivalent import Equivalent, equivalent
from .errors import ParameterError
from .params import Config

# RK4's stability limit on the negative real axis is |lambda dt| < 2.785 (2.83 on the imaginary axis). Oscillatory
# terms keep a wide margin; the friction ramps, whose linearisation is a purely dissipative real eigenvalue, a
# narrower one (MODEL.md 3.10).
RK4_LIMIT = 2.0
RK4_REAL_LIMIT = 2.5


def _reject(cfg: Config, rate: float, what: str, limit: float = RK4_LIMIT) -> None:
    """Raise if ``rate`` [1/s] (a bound on |lambda| of a linearised term) breaks RK4's ``limit`` at ``sim.dt_s``."""
    dt = cfg.sim.dt_s
    if rate * dt > limit:
        raise ParameterError("sim.dt_s", dt, f"<= {limit / rate:.3g} s", f"{what} makes RK4 unstable")


def check_step_stability(cfg: Config, torque_loss_n_m: float | None = None, eq: Equivalent | None = None,
                         elements=None, friction_n_m: np.ndarray | None = None) -> None:
    """Reject a step dt_s too large for the stiffest linearised terms (MODEL.md 3.10).

    Each term's eigenvalue bound |lambda| (spring sqrt(k/m) plus damping c/m, friction ramp slope over inertia)
    must satisfy |lambda| dt <= RK4_LIMIT (oscillatory terms) or RK4_REAL_LIMIT (the friction ramps, or the Karnopp
    hold's 1/tau). ``elements`` / ``friction_n_m`` (the distributed string's
    :class:`~drill_twin.core.distributed.StringElements` and T_i) add the pipe elements' terms.
    """
    eq = eq or equivalent(cfg)
    c, d = cfg.contact, cfg.drive
    _reject(cfg, math.sqrt(c.stiffness_n_m / eq.m) + c.damping_n_s_m / eq.m,
            f"the wall contact (k_p = {c.stiffness_n_m:g} N/m, c = {c.damping_n_s_m:g} N*s/m)")
    ramps = c.friction_model == "regularised"  # the karnopp hold relaxes at 1/tau instead of a ramp's slope
    if ramps:  # friction ramp of Fig. 2(b) under the largest plausible normal force (lateral weight + k_r*delta)
        fn = eq.weight_lat + eq.kr0 * eq.delta + 1.0
        _reject(cfg, c.mu_static * fn / c.critical_velocity_m_s / eq.m,
                "the wall-friction ramp below contact.critical_velocity_m_s", RK4_REAL_LIMIT)
    else:
        _reject(cfg, 1.0 / c.stick_time_s, f"the stick band's hold (contact.stick_time_s = {c.stick_time_s:g} s)",
                RK4_REAL_LIMIT)
    waves = cfg.string.model == "distributed" and cfg.string.scheme == "characteristics"
    if elements is None and cfg.string.model == "distributed":
        elements = string_elements(cfg)
    if waves:  # no element is integrated by RK4: the nodes are solved exactly (MODEL.md 7.7); the drive and the
        k_top = 0.0  # BHA see the pipe's impedance, a damping rate Z/J (below)
    elif elements is None:
        if torque_loss_n_m is not None and torque_loss_n_m > 0.0:
            slope = torque_loss_n_m * cfg.pipe.static_friction_ratio * eq.r_tj / cfg.pipe.weakening_speed_m_s
            _reject(cfg, slope / eq.J, f"the pipe-friction ramp of T_z = {torque_loss_n_m:.0f} N m", RK4_REAL_LIMIT)
        k_top = eq.kt
    else:
        _check_elements(cfg, eq, elements, friction_n_m)
        k_top = float(elements.stiffness_n_m_rad[0])
    if d.mode != "speed":  # the drive rotor on the top spring, and (pi) the controller's gains
        rate = math.sqrt(k_top / d.inertia_kg_m2) + (pipe_impedance(cfg) / d.inertia_kg_m2 if waves else 0.0)
        if d.mode == "pi":
            rate += d.pi_kp_n_m_s_rad / d.inertia_kg_m2 + math.sqrt(d.pi_ki_n_m_rad / d.inertia_kg_m2)
        _reject(cfg, rate, f"the top drive (drive.inertia_kg_m2 = {d.inertia_kg_m2:g} kg*m^2"
                + (f", PI gains {d.pi_kp_n_m_s_rad:g} / {d.pi_ki_n_m_rad:g})" if d.mode == "pi" else ")"))


def _check_elements(cfg: Config, eq: Equivalent, el, friction_n_m: np.ndarray | None) -> None:
    """The chain's highest mode (Gershgorin: sqrt(2 (k_i + k_i+1) / J_i)), its damping and friction ramps."""
    k, j = el.stiffness_n_m_rad, el.inertia_kg_m2
    rate = float(np.max(np.sqrt(2.0 * (k[:-1] + k[1:]) / j) + el.damping_n_m_s_rad / j))
    _reject(cfg, max(rate, math.sqrt(2.0 * k[-1] / eq.J) + eq.ct / eq.J),
            f"the pipe elements (string.elements = {el.n}, {el.length_m:.3g} m each)")
    if friction_n_m is not None and len(friction_n_m) and cfg.contact.friction_model == "regularised":
        slope = friction_n_m * cfg.pipe.static_friction_ratio * eq.r_tj / cfg.pipe.weakening_speed_m_s
        worst = int(np.argmax(slope / j))
        _reject(cfg, float(slope[worst] / j[worst]),
                f"the pipe-friction ramp of element {worst} ({friction_n_m[worst]:.0f} N m)", RK4_REAL_LIMIT)


__all__ = ["RK4_LIMIT", "RK4_REAL_LIMIT", "check_step_stability"]
