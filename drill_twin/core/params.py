"""Every setting of the twin, defined once, in SI units, with its range and source.

Defaults are Table 1 of Tao et al. where the paper gives a value; the values it leaves out are chosen and justified in
docs/MODEL.md (section numbers in the ``doc`` strings refer to it). The nested dataclass :class:`Config` is the
single source for the YAML file, the CLI's ``--set key=value`` and the ROS parameters of the node.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .settings import setting

if TYPE_CHECKING:
    from .vibration import VibrationParams

G_ACC = 9.80665  # standard gravity [m/s^2]


@dataclass(frozen=True)
class BhaParams:
    """The drill-collar section between two stabilisers (the seed's rotor)."""

    length_m: float = setting(20.0, "m", 1.0, 200.0, "L: collar length between stabilisers (Table 1)")
    collar_od_m: float = setting(0.1778, "m", 0.0, 1.0, "D_co: collar outer diameter (Table 1)", lo_open=True)
    collar_id_m: float = setting(0.085, "m", 0.0, 1.0, "D_ci: collar inner diameter (Table 1)", lo_open=True)
    density_kg_m3: float = setting(7860.0, "kg/m^3", 0.0, 25000.0, "rho: steel density (Table 1)", lo_open=True)
    youngs_modulus_pa: float = setting(210e9, "Pa", 0.0, 1e12, "E: Young's modulus of steel (MODEL.md 3.1)",
                                       lo_open=True)
    eccentricity_m: float = setting(0.00127, "m", 0.0, 0.05, "e: mass-centre offset from the axis (Table 1)")
    added_mass_coeff: float = setting(1.7, "-", 0.0, 10.0, "C_A: fluid added-mass coefficient (Table 1)")
    drag_coeff: float = setting(1.0, "-", 0.0, 10.0, "C_d: lateral fluid drag coefficient (Table 1)")
    inertia_kg_m2: float = setting(0.0, "kg*m^2", 0.0, 1e6,
                                   "J override; 0 = from the geometry: J_BHA (distributed) or J_pipe/3 + J_BHA "
                                   "(lumped) (MODEL.md 3.2)")
    lateral_load: str = setting("buoyed_modal", "",
                                doc="gravity across the hole: buoyed_modal = (2/pi) q_b L sin(alpha), paper = "
                                    "m g sin(alpha) of Eq. 3 (MODEL.md 3.3)", choices=("buoyed_modal", "paper"))


@dataclass(frozen=True)
class PipeParams:
    """The drill pipe between the top drive and the BHA: torsional spring, inertia and friction."""

    length_m: float = setting(5000.0, "m", 1.0, 20000.0, "L_p: drill-pipe length = bit depth (MODEL.md 3.1)")
    od_m: float = setting(0.127, "m", 0.0, 1.0, "d_co: drill-pipe outer diameter (Table 1)", lo_open=True)
    id_m: float = setting(0.085, "m", 0.0, 1.0, "d_ci: drill-pipe inner diameter (Table 1)", lo_open=True)
    density_kg_m3: float = setting(7860.0, "kg/m^3", 0.0, 25000.0, "drill-pipe steel density", lo_open=True)
    shear_modulus_pa: float = setting(79.3e9, "Pa", 0.0, 1e12, "G: shear modulus of steel (MODEL.md 3.1)",
                                      lo_open=True)
    tool_joint_od_m: float = setting(0.1651, "m", 0.0, 1.0, "tool-joint outer diameter (6.5 in on 5-in pipe)",
                                     lo_open=True)
    joint_length_m: float = setting(9.14, "m", 0.5, 50.0, "pipe joint length (range 2, 30 ft)")
    friction_cased: float = setting(0.25, "-", 0.0, 2.0, "pipe-casing (dynamic) friction factor above "
                                    "well.casing_shoe_md_m (MODEL.md 3.6)")
    friction_open_hole: float = setting(0.30, "-", 0.0, 2.0, "pipe-open-hole (dynamic) friction factor below "
                                        "well.casing_shoe_md_m (Table 1 mu_p; MODEL.md 3.6)")
    static_friction_ratio: float = setting(0.35 / 0.3, "-", 1.0, 3.0,
                                           "static/dynamic ratio of the pipe friction torque (MODEL.md 3.6)")
    weakening_speed_m_s: float = setting(0.02, "m/s", 0.0, 10.0, "velocity-weakening scale of the pipe-wall "
                                         "friction at the tool-joint surface (MODEL.md 3.6)", lo_open=True)
    torque_loss_n_m: float = setting(-1.0, "N*m", -1.0, 1e6,
                                     "T_z fixed value; -1 = computed by torque-drag along the well (MODEL.md 3.6)")
    torque_drag_model: str = setting("soft", "", doc="torque-drag model of the pipe's wall forces: soft | stiff "
                                     "(MODEL.md 4)", choices=("soft", "stiff"))


@dataclass(frozen=True)
class StringParams:
    """How the drill pipe's torsion is modelled (MODEL.md 7)."""

    model: str = setting("distributed", "", doc="distributed = N torsional elements carrying the pipe friction "
                         "where the torque-drag puts it; lumped = the seed's 3-DOF model (MODEL.md 7)",
                         choices=("distributed", "lumped"), live=False)
    elements: int = setting(200, "-", 1, 500, "N: torsional pipe elements (friction nodes) of the distributed string "
                            "(MODEL.md 7.4)",
                            live=False)
    scheme: str = setting("characteristics", "", doc="how the distributed string's torsion is integrated: chain = RK4 on "
                          "the lumped elements; characteristics = the torsional waves carried exactly between the "
                          "friction nodes (method of characteristics at Courant number 1, MODEL.md 7.7)",
                          choices=("chain", "characteristics"), live=False)
    output_rate_hz: float = setting(10.0, "Hz", 0.0, 1000.0, "rate of string/joint_states", lo_open=True)


@dataclass(frozen=True)
class WellParams:
    """The hole: its diameter, the mud, the inclination at the BHA and the survey for torque-drag."""

    name: str = setting("build_hold_65", "", doc="well name (hardware_id of the diagnostics)")
    survey: str = setting("build_hold_65", "",
                          doc="survey CSV path, shipped well name, 'auto' (build-and-hold to the bit depth) "
                              "or '' (none)")
    inclination_deg: float = setting(65.0, "deg", 0.0, 90.0,
                                     "alpha at the BHA; with a survey it must match the survey at bit depth")
    hole_diameter_m: float = setting(0.2413, "m", 0.0, 2.0, "D_z: bit/hole diameter (Table 1)", lo_open=True)
    mud_density_kg_m3: float = setting(1296.0, "kg/m^3", 0.0, 3000.0, "rho_f: drilling-fluid density (Table 1)")
    mud_viscosity_pa_s: float = setting(0.2, "Pa*s", 0.0, 10.0, "mu_f1: drilling-fluid viscosity (Table 1); "
                                        "the newtonian rheology's")
    casing_shoe_md_m: float = setting(2500.0, "m", 0.0, 20000.0, "measured depth of the last casing shoe: "
                                      "cased hole above, open hole below (MODEL.md 3.6)")


@dataclass(frozen=True)
class FluidParams:
    """The mud's rheology in the annulus (MODEL.md 7.3); the mud weight is well.mud_density_kg_m3."""

    rheology: str = setting("newtonian", "", doc="newtonian (well.mud_viscosity_pa_s) | bingham (PV, YP) | "
                            "herschel_bulkley (K, n, yield stress)",
                            choices=("newtonian", "bingham", "herschel_bulkley"))
    plastic_viscosity_pa_s: float = setting(0.025, "Pa*s", 0.0, 10.0, "PV: Bingham plastic viscosity "
                                            "(accepts cP)", lo_open=True)
    yield_point_pa: float = setting(7.2, "Pa", 0.0, 200.0, "YP: Bingham yield point, or the Herschel-Bulkley "
                                    "yield stress tau_y (accepts lbf/100ft2)")
    hb_k_pa_sn: float = setting(0.3, "Pa*s^n", 0.0, 100.0, "Herschel-Bulkley consistency K", lo_open=True)
    hb_n: float = setting(0.7, "-", 0.1, 1.5, "Herschel-Bulkley flow index n")


@dataclass(frozen=True)
class ContactParams:
    """BHA-wall contact, Eq. 10-12 and the friction law of Fig. 2(b)."""

    stiffness_n_m: float = setting(4e6, "N/m", 0.0, 1e10, "k_p: wall contact stiffness (Fig. 10)", lo_open=True)
    damping_n_s_m: float = setting(1.8e4, "N*s/m", 0.0, 1e8, "c: wall contact damping, zeta~0.1 (MODEL.md 3.4)")
    mu_static: float = setting(0.35, "-", 0.0, 2.0, "static BHA-wall friction (Table 1 'M')")
    mu_dynamic: float = setting(0.30, "-", 0.0, 2.0, "dynamic BHA-wall friction (Table 1 mu_0)")
    critical_velocity_m_s: float = setting(0.02, "m/s", 0.0, 10.0, "v_st of Fig. 2(b) (Table 1): the BHA-wall "
                                           "ramp (regularised) or weakening speed (karnopp)", lo_open=True)
    friction_model: str = setting("karnopp", "", doc="karnopp = true stick (stick band, MODEL.md 3.5) | regularised "
                                  "= the seed's ramp, which creeps; for the wall and every pipe element",
                                  choices=("karnopp", "regularised"))
    stick_band_m_s: float = setting(0.01, "m/s", 0.0, 1.0, "karnopp: slip speed below which a contact holds "
                                    "(up to its static limit)", lo_open=True)
    stick_time_s: float = setting(0.005, "s", 0.0, 1.0, "karnopp: time constant with which a held contact's "
                                  "slip speed relaxes to zero", lo_open=True)


@dataclass(frozen=True)
class BitParams:
    """Bit-rock interaction: the seed's Eq. 14 (T = WOB*b0*(tanh(b1*w) + b2*w/(1 + b3*w^2))) or the drag-bit
    model of Detournay & Defourny 1992 / Richard, Germay & Detournay 2007 with the depth of cut (MODEL.md 9.3)."""

    model: str = setting("rgd", "", doc="seed = Eq. 14 with the WOB imposed | rgd = cutting + wear-flat contact "
                         "of a PDC bit with the depth of cut (MODEL.md 9.3)", choices=("seed", "rgd"), live=False)
    wob_n: float = setting(60000.0, "N", 0.0, 1e6, "weight on bit (Table 1: 20 kN, below the rgd bit's wear-flat "
                           "threshold of 36 kN); must stay below buckling")
    b0_m: float = setting(0.014, "m", 0.0, 1.0, "b0: bit-rock torque scale ('rock strength')")
    b1_s_rad: float = setting(1.51, "s/rad", 0.0, 1000.0, "b1 (Table 1)", lo_open=True)
    b2_s_rad: float = setting(8.5, "s/rad", 0.0, 1000.0, "b2 (Table 1)")
    b3_s2_rad2: float = setting(5.47, "s^2/rad^2", 0.0, 1000.0, "b3 (Table 1)")
    rock_strength_pa: float = setting(100e6, "Pa", 0.0, 1e10, "rgd: intrinsic specific energy epsilon of the "
                                      "rock (NORCE Detournay.cs; Richard et al. 2007: 10-300 MPa)", lo_open=True)
    cutting_ratio: float = setting(0.8, "-", 0.0, 5.0, "rgd: zeta, ratio of the axial to the tangential cutting "
                                   "force (NORCE; Detournay & Defourny 1992: 0.5-0.8)", lo_open=True)
    contact_stress_pa: float = setting(60e6, "Pa", 0.0, 1e10, "rgd: sigma, contact stress under the wear flats "
                                       "(NORCE)")
    wear_flat_length_m: float = setting(5e-3, "m", 0.0, 0.1, "rgd: l, total wear-flat length per blade (NORCE)")
    blades: int = setting(5, "-", 1, 20, "rgd: number of blades n of the PDC bit (NORCE)")
    bit_rock_friction: float = setting(0.9, "-", 0.0, 5.0, "rgd: mu_b, friction under the wear flats (NORCE)")
    geometry_factor: float = setting(1.0, "-", 0.0, 5.0, "rgd: gamma, the bit's friction geometry (1 for a flat "
                                     "face; NORCE)")
    surface_cells: int = setting(128, "-", 8, 4096, "rgd: cells of the rock-surface profile over one blade "
                                 "sector (the depth-of-cut history; MODEL.md 9.3)", live=False)


@dataclass(frozen=True)
class DriveParams:
    """The top drive: kinematic (speed), torque-driven, or PI speed-controlled as a rig's drive (MODEL.md 3.8)."""

    mode: str = setting("pi", "", doc="pi = the rig's speed-controlled drive (inertia, stiff digital PI, torque and "
                        "torque-rate limits; MODEL.md 3.8) | speed = ideal kinematic drive (the seed's: perfect "
                        "reflection at the top) | torque = torque setpoint", choices=("pi", "speed", "torque"))
    controller: str = setting("none", "", doc="stick-slip controller on the speed setpoint: none | softspeed "
                              "(impedance-matched) | ztorque (torque feedback); docs/CONTROL.md",
                              choices=("none", "softspeed", "ztorque"))
    rotary_speed_rpm: float = setting(150.0, "rpm", 0.0, 400.0, "rotary-speed setpoint (Table 1)")
    torque_n_m: float = setting(0.0, "N*m", -2e5, 2e5, "top-drive torque setpoint (torque mode)")
    inertia_kg_m2: float = setting(1500.0, "kg*m^2", 0.0, 1e5, "J_td: motors + gearbox + quill referred to the "
                                   "quill (torque/pi modes; MODEL.md 3.8)", lo_open=True)
    pi_kp_n_m_s_rad: float = setting(25500.0, "N*m*s/rad", 0.0, 1e7, "PI proportional gain (stiff: 50 Z, as "
                                     "Simulator4nDOF's stiff PI; K_p/J_td = 17 rad/s bandwidth, MODEL.md 3.8)")
    pi_ki_n_m_rad: float = setting(7500.0, "N*m/rad", 0.0, 1e7, "PI integral gain (5 J_td, as Simulator4nDOF's "
                                   "stiff PI: zero at K_i/K_p = 0.29 rad/s, MODEL.md 3.8)")
    torque_limit_n_m: float = setting(60000.0, "N*m", 0.0, 1e6, "motor torque limit at the quill (pi mode)",
                                      lo_open=True)
    torque_rate_limit_n_m_s: float = setting(100000.0, "N*m/s", 0.0, 1e8, "motor torque slew limit (pi mode); "
                                             "0 = none")
    max_rotary_speed_rpm: float = setting(300.0, "rpm", 0.0, 1000.0, "largest accepted speed setpoint",
                                          lo_open=True)
    speed_slew_rpm_s: float = setting(0.0, "rpm/s", 0.0, 1e4, "speed setpoint slew limit; 0 = none")
    wob_slew_n_s: float = setting(0.0, "N/s", 0.0, 1e7, "WOB setpoint slew limit; 0 = none")
    command_timeout_s: float = setting(0.0, "s", 0.0, 3600.0,
                                       "stale-setpoint timeout; 0 = hold the last setpoint forever")


@dataclass(frozen=True)
class ControllerParams:
    """Gains of the stick-slip controllers (``drive.controller`` in-loop, and the ``stickslip_controller`` node);
    docs/CONTROL.md."""

    impedance_n_m_s_rad: float = setting(0.0, "N*m*s/rad", 0.0, 1e6, "Z the controller matches; 0 = the pipe's "
                                         "J_p sqrt(G rho) (510 for 5-in pipe)")
    period_s: float = setting(0.0, "s", 0.0, 100.0, "stick-slip period the controller is tuned to; 0 = 2 pi/w_1 "
                              "of the string with the top fixed (the node: estimated from the surface torque)")
    inertia_kg_m2: float = setting(0.0, "kg*m^2", 0.0, 1e5, "softspeed: J_v of the virtual rotor; 0 = Z/w_s "
                                   "(quality factor 1: the widest match around w_s)")
    filter_periods: float = setting(1.0, "-", 0.05, 100.0, "ztorque: time constant of the torque's low-pass, in "
                                    "stick-slip periods")


@dataclass(frozen=True)
class HoistParams:
    """The top of the string: hook, block and drawworks, and the twin's autodriller (MODEL.md 9.2)."""

    mode: str = setting("autodriller", "", doc="wob = the WOB imposed at the bit, no axial string (the seed's) | "
                        "autodriller = axial string, the twin's autodriller moves the block to hold cmd/wob | "
                        "block_velocity = axial string, the block follows cmd/block_velocity (MODEL.md 9.2)",
                        choices=("wob", "autodriller", "block_velocity"), live=False)
    lines: int = setting(10, "-", 2, 24, "lines strung between crown and travelling block")
    line_diameter_m: float = setting(0.0349, "m", 0.005, 0.1, "drilling-line diameter (1-3/8 in)")
    line_fill_factor: float = setting(0.40, "-", 0.1, 0.785, "metallic area / d^2 of the line (6x19 IWRC: 0.40)")
    line_modulus_pa: float = setting(1.0e11, "Pa", 1e9, 3e11, "effective Young's modulus of the wire rope "
                                     "(6x19 IWRC: about 100 GPa)")
    line_length_m: float = setting(30.0, "m", 1.0, 100.0, "crown-to-block length of each line")
    max_block_speed_m_s: float = setting(1.0, "m/s", 0.0, 5.0, "drawworks speed limit (both directions)",
                                         lo_open=True)
    max_block_accel_m_s2: float = setting(0.5, "m/s^2", 0.0, 20.0, "drawworks acceleration limit", lo_open=True)
    off_bottom_clearance_m: float = setting(0.3, "m", 0.0, 100.0, "sim.initial_state = off_bottom: the bit's "
                                            "height above the hole bottom (picked up before spinning up)")
    autodriller_kp_m_s_n: float = setting(1e-6, "m/(s*N)", 0.0, 1e-2, "autodriller WOB loop: block speed per N "
                                          "of WOB error (time constant 1/(kp k_string): 7 s on 5000 m of 5-in "
                                          "pipe)")
    rop_window_s: float = setting(10.0, "s", 0.1, 3600.0, "rate of penetration = the hole drilled over this "
                                  "window / the window (a rig's ROP display averages likewise)")
    autodriller_ki_m_s2_n: float = setting(5e-8, "m/(s^2*N)", 0.0, 1e-2, "autodriller integral gain (the ROP "
                                           "it settles at; zero at ki/kp = 0.05 1/s)")
    lengthen_every_m: float = setting(1.0, "m", 0.0, 1000.0, "the string lengthens by the hole drilled each time "
                                      "the hole is this much deeper than the string is long (pipe added at the "
                                      "top, MODEL.md 9.8; 0 = the string keeps pipe.length_m)")


@dataclass(frozen=True)
class SimParams:
    """Integration and output."""

    dt_s: float = setting(1e-3, "s", 1e-6, 1e-2, "fixed RK4 step", live=False)
    duration_s: float = setting(60.0, "s", 0.0, 1e6, "offline run length", lo_open=True)
    output_rate_hz: float = setting(100.0, "Hz", 0.0, 10000.0, "state output rate", lo_open=True)
    initial_state: str = setting("off_bottom", "", doc="off_bottom (the rig's start) | rest (the seed's) | steady "
                                 "(MODEL.md 3.9)", choices=("off_bottom", "rest", "steady"))
    spinup_s: float = setting(10.0, "s", 0.0, 600.0, "off_bottom: ramp of the rotary speed from 0 to the setpoint "
                              "with WOB 0")
    off_bottom_s: float = setting(5.0, "s", 0.0, 600.0, "off_bottom: rotation at the setpoint off bottom before "
                                  "the WOB is applied")
    wob_ramp_s: float = setting(10.0, "s", 0.0, 600.0, "off_bottom: ramp of the WOB from 0 to the setpoint")


def _vibration_default():
    from .vibration import VibrationParams  # local import: vibration depends on settings only

    return VibrationParams()


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration."""

    bha: BhaParams = field(default_factory=BhaParams)
    pipe: PipeParams = field(default_factory=PipeParams)
    string: StringParams = field(default_factory=StringParams)
    well: WellParams = field(default_factory=WellParams)
    fluid: FluidParams = field(default_factory=FluidParams)
    contact: ContactParams = field(default_factory=ContactParams)
    bit: BitParams = field(default_factory=BitParams)
    drive: DriveParams = field(default_factory=DriveParams)
    hoist: HoistParams = field(default_factory=HoistParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    sim: SimParams = field(default_factory=SimParams)
    vibration: "VibrationParams" = field(default_factory=_vibration_default)


#: The seed's 3-DOF model as it is (corrected): the lumped string, the paper's gravity load and its ideal speed
#: drive. Logs written before these settings existed were made by it, so re-simulation fills their missing keys
#: from here (MODEL.md 6).
#: The twin before it drilled by default (issue 18): the WOB imposed at the bit, Eq. 14, no axial string. The
#: torsional results of RESULTS.md (at Table 1's bit.wob_n = 20 kN) and the rig follower's members (FOLLOW.md) use it.
TORSIONAL_MODEL = {"hoist.mode": "wob", "bit.model": "seed"}
#: Table 1's weight on bit [N] (the default before issue 18; below the rgd bit's wear-flat threshold).
TABLE1_WOB_N = 20000.0
SEED_MODEL = {"string.model": "lumped", "string.scheme": "chain", "bha.lateral_load": "paper", "drive.mode": "speed",
              "contact.friction_model": "regularised",
              "well.casing_shoe_md_m": 0.0, "vibration.stick_speed_rad_s": 0.5, **TORSIONAL_MODEL}

#: Settings that were renamed: a log or file holding the old key gives its value to each new key it lacks.
RENAMED = {"pipe.friction_coeff": ("pipe.friction_open_hole", "pipe.friction_cased")}
#: Before the pipe had its own weakening speed it used the BHA's: a log without it takes the recorded one.
COPIED = {"pipe.weakening_speed_m_s": "contact.critical_velocity_m_s"}


def legacy_keys(recorded: dict) -> dict:
    """The keys an older log lacks, filled as the model that wrote it had them (renames, copies, SEED_MODEL)."""
    out = {k: v for k, v in SEED_MODEL.items() if k not in recorded}
    for old, new_keys in RENAMED.items():
        if old in recorded:
            out.update({k: recorded[old] for k in new_keys if k not in recorded})
    for new, source in COPIED.items():
        if new not in recorded and source in recorded:
            out[new] = recorded[source]
    return out


def rpm_to_rad_s(rpm: float) -> float:
    return rpm * math.pi / 30.0


def rad_s_to_rpm(rad_s: float) -> float:
    return rad_s * 30.0 / math.pi
