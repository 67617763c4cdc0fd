"""The cross-field rules of the configuration, above the modules whose quantities they need (MODEL.md 3).

:func:`validate` checks every range (:func:`.settings.check_fields`) and every rule that ties settings together:
geometry, the buckling WOB (:mod:`.equivalent`), the output period (:mod:`.derived`) and RK4's stability
(:mod:`.stability`). :mod:`.params` defines the settings and imports none of these.
"""
from __future__ import annotations

import math

from .derived import steps_per_sample
from .equivalent import critical_wob_n
from .errors import ParameterError
from .params import Config
from .settings import check_fields
from .stability import check_step_stability


def _require(cond: bool, name: str, value: object, expected: str, detail: str = "") -> None:
    if not cond:
        raise ParameterError(name, value, expected, detail)


def validate(cfg: Config) -> Config:
    """Check every range and every cross-field rule; return ``cfg`` unchanged or raise :class:`ParameterError`."""
    check_fields(cfg)
    b, p, w = cfg.bha, cfg.pipe, cfg.well
    _require(b.collar_id_m < b.collar_od_m, "bha.collar_id_m", b.collar_id_m,
             f"< bha.collar_od_m = {b.collar_od_m:g} m")
    _require(p.id_m < p.od_m, "pipe.id_m", p.id_m, f"< pipe.od_m = {p.od_m:g} m")
    _require(p.tool_joint_od_m >= p.od_m, "pipe.tool_joint_od_m", p.tool_joint_od_m,
             f">= pipe.od_m = {p.od_m:g} m")
    _require(w.hole_diameter_m > b.collar_od_m, "well.hole_diameter_m", w.hole_diameter_m,
             f"> bha.collar_od_m = {b.collar_od_m:g} m (D_z <= D_co leaves no clearance)")
    _require(w.hole_diameter_m > p.tool_joint_od_m, "well.hole_diameter_m", w.hole_diameter_m,
             f"> pipe.tool_joint_od_m = {p.tool_joint_od_m:g} m")
    _require(w.casing_shoe_md_m <= p.length_m, "well.casing_shoe_md_m", w.casing_shoe_md_m,
             f"<= pipe.length_m = {p.length_m:g} m (the bit depth; 0 = no casing)")
    _require(p.torque_loss_n_m == -1.0 or p.torque_loss_n_m >= 0.0, "pipe.torque_loss_n_m", p.torque_loss_n_m,
             "-1 (computed from the well) or a fixed value >= 0 N*m")
    c = cfg.contact
    _require(c.mu_dynamic <= c.mu_static, "contact.mu_dynamic", c.mu_dynamic,
             f"<= contact.mu_static = {c.mu_static:g}")
    d = cfg.drive
    _require(d.rotary_speed_rpm <= d.max_rotary_speed_rpm, "drive.rotary_speed_rpm", d.rotary_speed_rpm,
             f"<= drive.max_rotary_speed_rpm = {d.max_rotary_speed_rpm:g} rpm")
    _require(d.controller == "none" or d.mode != "torque", "drive.controller", d.controller,
             "'none' with drive.mode = torque (the controllers act on the speed setpoint)")
    steps_per_sample(cfg)  # the output period in whole steps: CLI, params file and live alike
    ratio = cfg.sim.output_rate_hz / cfg.string.output_rate_hz
    _require(cfg.string.model == "lumped" or (ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-6 * ratio),
             "string.output_rate_hz",
             cfg.string.output_rate_hz, f"sim.output_rate_hz = {cfg.sim.output_rate_hz:g} Hz divided by a whole "
             "number (string/joint_states goes with every k-th state sample)")
    wob_crit = critical_wob_n(cfg)
    _require(cfg.bit.wob_n < wob_crit, "bit.wob_n", cfg.bit.wob_n,
             f"< the buckling WOB {wob_crit:.0f} N", "k_r of Eq. 6 would be <= 0 at the peak bit torque")
    _require(cfg.string.model == "distributed" or c.friction_model == "regularised", "contact.friction_model",
             c.friction_model, "'regularised' with string.model = lumped",
             "the seed's lumped model keeps its regularised law (the true stick acts on the distributed string)")
    _require(p.weakening_speed_m_s > 0.0, "pipe.weakening_speed_m_s", p.weakening_speed_m_s, "> 0 m/s")
    h = cfg.hoist
    _require(h.mode == "wob" or cfg.string.model == "distributed", "hoist.mode", h.mode,
             "'wob' with string.model = lumped", "the axial string is the distributed string's (MODEL.md 9)")
    _require(h.mode == "wob" or cfg.bit.model == "rgd", "bit.model", cfg.bit.model,
             f"'rgd' with hoist.mode = {h.mode}", "Eq. 14 has no depth of cut: the bit could not drill")
    _require(h.mode == "wob" or p.torque_loss_n_m < 0.0, "pipe.torque_loss_n_m", p.torque_loss_n_m,
             f"-1 (the wall friction of the well's torque-drag) with hoist.mode = {h.mode}",
             "the axial string's wall friction follows its own tension and the survey (MODEL.md 9.1); a fixed T_z "
             "is the torsional twin's (hoist.mode = wob)")
    if cfg.string.model == "distributed" and cfg.string.scheme == "characteristics":  # (the lumped model has no
        # torsional string: the setting does not apply to it)
        why = "the characteristics scheme carries the torsional waves between true-stick friction nodes (MODEL.md 7.7)"
        _require(c.friction_model == "karnopp", "contact.friction_model", c.friction_model,
                 "'karnopp' with string.scheme = characteristics", why)
        half = 0.5 * p.length_m / cfg.string.elements
        wave = math.sqrt(p.shear_modulus_pa / p.density_kg_m3) * cfg.sim.dt_s
        _require(half >= wave, "string.elements", cfg.string.elements,
                 f"<= {int(p.length_m / (2.0 * wave))} with string.scheme = characteristics at sim.dt_s = "
                 f"{cfg.sim.dt_s:g} s", "half an element must be at least one step of wave travel")
    check_step_stability(cfg)
    return cfg


__all__ = ["validate"]
