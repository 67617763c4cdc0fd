"""Coupling of the torque-drag model to the rotor: T_z for the configured well, mu_p and WOB (MODEL.md 3.6, 4).

``well.survey`` selects the path:
- a CSV path or a shipped well name (``build_hold_65``): that survey, down to the bit depth ``pipe.length_m``;
- ``auto``: a build-and-hold well generated to the bit depth with hold inclination ``well.inclination_deg``
  (the same kick-off and build rate as the shipped wells), so that sweeps over depth or inclination stay consistent;
- ``""``: no well path; T_z = 0 unless ``pipe.torque_loss_n_m`` fixes it.
With a survey, its inclination at the bit must agree with ``well.inclination_deg`` (the rotor's alpha) within
INCLINATION_TOLERANCE_DEG, so that the torque-drag and the BHA see the same hole.
"""
from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np

from .errors import ParameterError
from .params import Config

INCLINATION_TOLERANCE_DEG = 1.0
AUTO = "auto"
#: The plan of the shipped build-and-hold wells (scripts/make_wells.py, docs/MODEL.md section 4), reused by
#: ``auto``: vertical to the kick-off point [m MD], then a constant build [deg/30 m] to the hold inclination.
KICKOFF_MD_M = 2800.0
BUILD_RATE_DEG_PER_30M = 6.0


@lru_cache(maxsize=64)
def _load_survey(name: str, inclination_deg: float, td_m: float):
    from . import trajectory as tj

    if name == AUTO:
        build_m = inclination_deg / BUILD_RATE_DEG_PER_30M * 30.0
        if build_m > td_m:
            raise ParameterError("pipe.length_m", td_m, f">= {build_m:.0f} m, the build section to "
                                 f"{inclination_deg:g} deg at {BUILD_RATE_DEG_PER_30M:g} deg/30 m (well.survey=auto)")
        kickoff = min(KICKOFF_MD_M, td_m - build_m)  # shallower wells kick off earlier and keep the hold angle
        if inclination_deg == 0.0:
            return tj.Survey.from_arrays([0.0, td_m], [0.0, 0.0], [0.0, 0.0], name="auto")
        return tj.Survey.build_and_hold(kickoff, BUILD_RATE_DEG_PER_30M, inclination_deg, td_m, name="auto")
    try:
        return tj.Survey.from_csv(tj.resolve_well(name))
    except OSError as exc:
        raise ParameterError("well.survey", name, "a readable survey CSV or a shipped well name",
                             exc.strerror or str(exc)) from None


@lru_cache(maxsize=64)
def _truncated(survey, md_m: float):
    """The survey cut at bit depth ``md_m`` (interpolated on the minimum-curvature path)."""
    from .trajectory import Survey

    if md_m >= survey.td_md_m - 1e-9:
        return survey
    keep = survey.md_m < md_m
    end = survey.interpolate(md_m)
    md = np.append(survey.md_m[keep], md_m)
    inc = np.degrees(np.append(survey.inc_rad[keep], float(end.inc_rad)))
    azi = np.degrees(np.append(survey.azi_rad[keep], float(end.azi_rad)))
    return Survey.from_arrays(md, inc, azi, name=getattr(survey, "name", ""))


@lru_cache(maxsize=64)
def _held(survey, md_m: float):
    """The survey continued straight from its last station to ``md_m`` (the hole held at its last inclination and
    azimuth: the hole the bit drills beyond the plan, MODEL.md 9.8)."""
    from .trajectory import Survey

    md = np.append(survey.md_m, md_m)
    inc = np.degrees(np.append(survey.inc_rad, survey.inc_rad[-1]))
    azi = np.degrees(np.append(survey.azi_rad, survey.azi_rad[-1]))
    return Survey.from_arrays(md, inc, azi, name=getattr(survey, "name", ""))


def lengthened(cfg: Config, drilled_m: float) -> Config:
    """``cfg`` with the string ``drilled_m`` [m] longer than ``pipe.length_m``: the axial string as it has drilled
    (MODEL.md 9.8); ``cfg`` itself when nothing was added."""
    if drilled_m == 0.0:
        return cfg
    return dataclasses.replace(cfg, pipe=dataclasses.replace(cfg.pipe, length_m=cfg.pipe.length_m + drilled_m))


def survey_for(cfg: Config, drilled_m: float = 0.0):
    """The survey of ``cfg`` (cached), checked against the bit depth and the BHA inclination; None without one.

    ``drilled_m`` [m]: the axial string has drilled this much of ``pipe.length_m`` (the kernel's lengthened
    string, MODEL.md 9.8): the survey is held straight beyond its last station for up to that much, and the BHA's
    inclination is checked at the configured depth only."""
    w = cfg.well
    if w.survey == "":
        return None
    survey = _load_survey(w.survey, w.inclination_deg if w.survey == AUTO else 0.0,
                          cfg.pipe.length_m if w.survey == AUTO else 0.0)
    td = float(survey.md_m[-1])
    if cfg.pipe.length_m > td + 1e-6:
        if cfg.pipe.length_m > td + drilled_m + 1e-6:
            raise ParameterError("pipe.length_m", cfg.pipe.length_m, f"<= the survey's last MD {td:g} m",
                                 f"well.survey = {w.survey!r}")
        survey = _held(survey, float(cfg.pipe.length_m))
    if drilled_m == 0.0:  # (a string that has drilled is checked at the configured depth, where it started)
        inc = math.degrees(float(survey.inclination_at(cfg.pipe.length_m)))
        if abs(inc - w.inclination_deg) > INCLINATION_TOLERANCE_DEG:
            raise ParameterError("well.inclination_deg", w.inclination_deg,
                                 f"{inc:.2f} +/- {INCLINATION_TOLERANCE_DEG:g} deg, the inclination of well.survey "
                                 f"= {w.survey!r} at the bit", "set well.survey=auto to generate a matching well")
    return _truncated(survey, cfg.pipe.length_m)


@lru_cache(maxsize=4096)
def _wall_forces(well, pipe, youngs_modulus_pa: float, wob_n: float, drilled_m: float = 0.0):
    """(depth [m] (n,), friction torque [N m] (n,)) of every pipe wall force of the torque-drag, or None."""
    from .params import BhaParams

    cfg = Config(well=well, pipe=pipe, bha=BhaParams(youngs_modulus_pa=youngs_modulus_pa))
    survey = survey_for(cfg, drilled_m)
    if survey is None:
        return None
    from .torque_drag import torque_drag

    p = cfg.pipe
    res = torque_drag(survey, wob_n=wob_n, bit_torque_n_m=0.0, mu=p.friction_open_hole, model=p.torque_drag_model,
                      mu_cased=p.friction_cased, casing_shoe_md_m=cfg.well.casing_shoe_md_m,
                      pipe_od_m=p.od_m, pipe_id_m=p.id_m, tool_joint_od_m=p.tool_joint_od_m,
                      joint_length_m=p.joint_length_m, steel_density_kg_m3=p.density_kg_m3,
                      mud_density_kg_m3=cfg.well.mud_density_kg_m3, youngs_modulus_pa=cfg.bha.youngs_modulus_pa)
    depth, torque = res.force_md_m.copy(), res.friction_torque_n_m.copy()
    depth.flags.writeable = False
    torque.flags.writeable = False
    return depth, torque, float(res.torque_loss_n_m)


def torque_loss_from_well(cfg: Config, wob_n: float) -> float:
    """T_z [N m] for ``cfg`` at ``wob_n`` [N]; cached on the settings it depends on (sweeps share it)."""
    forces = _wall_forces(cfg.well, cfg.pipe, cfg.bha.youngs_modulus_pa, float(wob_n))
    return 0.0 if forces is None else forces[2]


@lru_cache(maxsize=4096)
def _element_friction(well, pipe, youngs_modulus_pa: float, wob_n: float, n: int,
                      drilled_m: float = 0.0) -> np.ndarray:
    forces = _wall_forces(well, pipe, youngs_modulus_pa, wob_n, drilled_m)
    dl = pipe.length_m / n
    if pipe.torque_loss_n_m >= 0.0:  # a fixed T_z: spread as the well's wall forces are, or evenly without a well
        if forces is None or forces[2] <= 0.0:
            out = np.full(n, pipe.torque_loss_n_m / n)
        else:
            out = _bin(forces[0], forces[1], dl, n) * (pipe.torque_loss_n_m / forces[1].sum())
    elif forces is None:
        out = np.zeros(n)
    else:
        out = _bin(forces[0], forces[1], dl, n)
    out.flags.writeable = False
    return out


def _bin(depth: np.ndarray, torque: np.ndarray, dl: float, n: int) -> np.ndarray:
    idx = np.clip(np.floor(depth / dl).astype(np.int64), 0, n - 1)
    return np.bincount(idx, weights=torque, minlength=n).astype(float)


def element_friction(cfg: Config, wob_n: float, drilled_m: float = 0.0) -> np.ndarray:
    """Dynamic friction torque T_i [N m] of each of the ``string.elements`` pipe elements at ``wob_n`` [N]
    (read-only, cached): the friction factor of the interval (cased above well.casing_shoe_md_m, open hole below)
    times r_tj times the wall forces of the torque-drag (``pipe.torque_drag_model``) whose
    points fall in element i (MODEL.md 7.2). Sums to T_z. ``drilled_m``: as survey_for's."""
    return _element_friction(cfg.well, cfg.pipe, cfg.bha.youngs_modulus_pa, float(wob_n), int(cfg.string.elements),
                             float(drilled_m))
