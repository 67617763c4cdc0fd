"""Equivalent (lumped) quantities of Eq. 5-9 and the packed parameter vector of the RK4 kernel.

Every formula here is listed in docs/MODEL.md section 3 with its derivation; the symbols follow the paper.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .axial import rgd_constants
from .params import G_ACC, Config
from .rheology import couette_per_length, viscosity_of

# Peak of tanh(b1 w) + b2 w / (1 + b3 w^2) over w >= 0 is found numerically (it depends on b1..b3 only).


@lru_cache(maxsize=256)
def bit_shape_peak(b1: float, b2: float, b3: float) -> float:
    """max over w >= 0 of tanh(b1 w) + b2 w/(1 + b3 w^2) [-]; 1 + b2/(2 sqrt b3) bounds it from above."""
    w = np.linspace(0.0, 20.0 / min(b1, 1.0) + 20.0, 20001)
    return float(np.max(np.tanh(b1 * w) + b2 * w / (1.0 + b3 * w * w)))


@dataclass(frozen=True)
class Equivalent:
    """The lumped model quantities (SI).

    Attributes:
        m: equivalent BHA mass, Eq. 5 [kg].
        J: equivalent rotational inertia about the mass centre [kg m^2].
        EI: collar bending stiffness [N m^2].
        kr0, kr_wob, kr_tq: k_r = kr0 - kr_wob*WOB - kr_tq*T_bit, Eq. 6 [N/m, 1/m, 1/m^2].
        kt: drill-pipe torsional stiffness, Eq. 7 [N m/rad].
        cb: lateral quadratic-drag coefficient, Eq. 8 [kg/m] (force = cb |v| v).
        ct: torsional viscous damping, Eq. 9 corrected [N m s/rad].
        delta: radial clearance (D_z - D_co)/2 [m].
        R: collar radius D_co/2 [m].
        r_tj: tool-joint radius [m].
        weight_lat: m g sin(alpha), the lateral gravity load [N].
    """

    m: float
    J: float
    EI: float
    kr0: float
    kr_wob: float
    kr_tq: float
    kt: float
    cb: float
    ct: float
    delta: float
    R: float
    r_tj: float
    weight_lat: float

    def kr(self, wob_n: float, bit_torque_n_m: float = 0.0) -> float:
        """Eq. 6 lateral stiffness at the given WOB [N] and bit torque [N m] -> [N/m]."""
        return self.kr0 - self.kr_wob * wob_n - self.kr_tq * bit_torque_n_m


def lateral_weight(cfg: Config, m: float) -> float:
    """Gravity load across the hole on the BHA [N] (MODEL.md 3.3): the buoyed, modally weighted (2/pi) q_b L
    sin(alpha) (``bha.lateral_load = buoyed_modal``) or the paper's m g sin(alpha) with Eq. 5's m (``paper``)."""
    b, w = cfg.bha, cfg.well
    sin_a = math.sin(math.radians(w.inclination_deg))
    if b.lateral_load == "paper":
        return m * G_ACC * sin_a
    q_b = (b.density_kg_m3 - w.mud_density_kg_m3) * G_ACC * math.pi / 4.0 * (b.collar_od_m**2 - b.collar_id_m**2)
    return 2.0 / math.pi * q_b * b.length_m * sin_a


def equivalent(cfg: Config) -> Equivalent:
    """Compute the lumped quantities of Eq. 5-9 from the configuration.

    With ``string.model = distributed`` the drill pipe is not lumped into the BHA: J is the collars' own inertia
    and c_t their exact Couette damping (the pipe's inertia and damping sit on its elements, MODEL.md 7).
    """
    b, p, w = cfg.bha, cfg.pipe, cfg.well
    L = b.length_m
    D, Di = b.collar_od_m, b.collar_id_m
    rho_f = w.mud_density_kg_m3
    lumped = cfg.string.model == "lumped"
    # Eq. 5: first-mode (sin) modal mass, steel + internal mud + added mass; the /8 is (pi/4)*(1/2).
    m = math.pi * b.density_kg_m3 * (D**2 - Di**2) * L / 8.0 + math.pi * rho_f * (Di**2 + b.added_mass_coeff * D**2) * L / 8.0
    # Inertia: the BHA's own, plus (lumped) a third of the pipe's polar inertia (Rayleigh, linear twist).
    j_pipe = p.density_kg_m3 * math.pi / 32.0 * (p.od_m**4 - p.id_m**4) * p.length_m
    j_bha = b.density_kg_m3 * math.pi / 32.0 * (D**4 - Di**4) * L
    J = b.inertia_kg_m2 if b.inertia_kg_m2 > 0.0 else (j_pipe / 3.0 + j_bha if lumped else j_bha)
    EI = b.youngs_modulus_pa * math.pi / 64.0 * (D**4 - Di**4)
    kr0 = EI * math.pi**4 / (2.0 * L**3)  # Eq. 6
    kr_wob = math.pi**2 / (2.0 * L)
    kr_tq = math.pi**3 / (2.0 * L**2)
    kt = p.shear_modulus_pa * math.pi * (p.od_m**4 - p.id_m**4) / (32.0 * p.length_m)  # Eq. 7
    cb = 2.0 / (3.0 * math.pi) * rho_f * b.drag_coeff * D * L  # Eq. 8, a quadratic-drag coefficient [kg/m]
    gap = w.hole_diameter_m - D
    if lumped:
        # Eq. 9 corrected (thin-gap Couette shear of the annulus): pi mu L D^3 / (2 (D_z - D)), for the BHA and
        # for the pipe weighted by its linear mode shape (L_p/3). Kept as it was for the seed's model.
        gap_p = w.hole_diameter_m - p.od_m
        ct = math.pi * w.mud_viscosity_pa_s / 2.0 * (L * D**3 / gap + p.length_m / 3.0 * p.od_m**3 / gap_p)
    else:
        ct = couette_per_length(viscosity_of(cfg), D / 2.0, w.hole_diameter_m / 2.0) * L
    weight_lat = lateral_weight(cfg, m)
    return Equivalent(m=m, J=J, EI=EI, kr0=kr0, kr_wob=kr_wob, kr_tq=kr_tq, kt=kt, cb=cb, ct=ct, delta=gap / 2.0,
                      R=D / 2.0, r_tj=p.tool_joint_od_m / 2.0, weight_lat=weight_lat)


def critical_wob_n(cfg: Config) -> float:
    """The WOB [N] at which k_r (Eq. 6) reaches 0 when the bit torque is at its peak for that WOB."""
    eq = equivalent(cfg)
    bt = cfg.bit
    if bt.model == "rgd":  # T = a/(2 zeta) W_c + mu_b gamma a/2 W_f <= the larger factor times WOB (MODEL.md 9.3)
        k = rgd_constants(cfg)
        peak_torque_per_n = max(k["tcw_m"], k["tfw_m"])
    else:
        peak_torque_per_n = bt.b0_m * bit_shape_peak(bt.b1_s_rad, bt.b2_s_rad, bt.b3_s2_rad2)
    return eq.kr0 / (eq.kr_wob + eq.kr_tq * peak_torque_per_n)
