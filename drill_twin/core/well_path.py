"""The well and the string in 3D: positions in the frame ``well`` for the markers of the ROS layer (no ROS here).

Frame ``well`` (REP-103): x east, y north, z up [m], origin at the rig floor (the survey's first station, MD 0).
The path is the survey's minimum-curvature path (:mod:`.trajectory`) from MD 0 to the bit depth ``pipe.length_m``;
without a survey (``well.survey = ''``) a straight hole at ``well.inclination_deg`` toward north. Frame
``borehole`` (the lateral topics, ``conversions.FRAME_ID``) sits at the bit: z along the hole (downhole), y toward
the high side (the part of "up" across the hole; north in a vertical hole, where there is no high side), x = y × z.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Config

#: Spacing of the drawn path between survey stations [m MD] (the stations themselves are always drawn).
PATH_STEP_M = 10.0


@dataclass(frozen=True)
class WellPath:
    """Everything static that the 3D view draws, in frame ``well`` [m].

    ``path_m`` (n, 3): the hole from the rig floor to the bit, at the measured depths ``path_md_m`` (n,);
    ``element_ends_m`` (N + 1, 3): the ends of the
    string's N pipe elements along it (top first; N = 1 for the lumped model); ``bit_m`` (3,): the bit;
    ``bit_axes`` (3, 3): the columns are the borehole frame's x, y, z axes in frame ``well``; ``shoe_m`` (3,) or
    None: the casing shoe (``well.casing_shoe_md_m`` > 0).
    """

    path_m: np.ndarray
    path_md_m: np.ndarray
    element_ends_m: np.ndarray
    bit_m: np.ndarray
    bit_axes: np.ndarray
    shoe_m: np.ndarray | None
    bit_depth_m: float
    shoe_md_m: float


def _enu(north_east_tvd: np.ndarray) -> np.ndarray:
    """(..., 3) north, east, TVD (down) -> (..., 3) east, north, up."""
    p = np.asarray(north_east_tvd, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def _points(cfg: Config, md: np.ndarray, drilled_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions and unit tangents (downhole) in frame ``well`` at measured depths ``md`` [m], shape md.shape + (3,)
    (``drilled_m``: coupling.survey_for's)."""
    from .coupling import survey_for

    survey = survey_for(cfg, drilled_m)
    if survey is None:
        a = math.radians(cfg.well.inclination_deg)
        t = np.array([0.0, math.sin(a), -math.cos(a)])
        return md[..., None] * t, np.broadcast_to(t, md.shape + (3,)).copy()
    p, t = survey.points_at(md)
    return _enu(p), _enu(t)


def borehole_axes(tangent: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose columns are the borehole frame's x (lateral), y (high side), z (downhole ``tangent``)
    in frame ``well``."""
    z = np.asarray(tangent, dtype=float) / np.linalg.norm(tangent)
    up = np.array([0.0, 0.0, 1.0])
    y = up - float(up @ z) * z
    if np.linalg.norm(y) < 1e-9:  # vertical hole: no high side, y toward north
        y = np.array([0.0, 1.0, 0.0]) - float(z[1]) * z
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])


def well_path(cfg: Config, n_elements: int, drilled_m: float = 0.0) -> WellPath:
    """The 3D geometry of ``cfg``'s well and string (``n_elements`` >= 1 pipe elements of equal length), with the
    string ``drilled_m`` [m] longer than ``pipe.length_m`` when the axial string has drilled that much (MODEL.md
    9.8: the hole beyond the survey held straight)."""
    from .coupling import lengthened, survey_for

    cfg = lengthened(cfg, float(drilled_m))
    depth = float(cfg.pipe.length_m)
    survey = survey_for(cfg, drilled_m)
    stations = survey.md_m[survey.md_m < depth] if survey is not None else np.zeros(0)
    md = np.union1d(np.union1d(stations, np.arange(0.0, depth, PATH_STEP_M)), [depth])
    path, _ = _points(cfg, md, drilled_m)
    ends, _ = _points(cfg, np.linspace(0.0, depth, int(n_elements) + 1), drilled_m)
    bit, tangent = _points(cfg, np.array([depth]), drilled_m)
    shoe_md = float(cfg.well.casing_shoe_md_m)
    shoe = _points(cfg, np.array([shoe_md]), drilled_m)[0][0] if shoe_md > 0.0 else None
    return WellPath(path, md, ends, bit[0], borehole_axes(tangent[0]), shoe, depth, shoe_md)


def quaternion(axes: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix (3, 3) -> unit quaternion (x, y, z, w) (Shepperd's method, w >= 0)."""
    m = np.asarray(axes, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (v[0], v[1], v[2], (m[k, j] - m[j, k]) / s)
    n = math.sqrt(sum(c * c for c in q))
    q = tuple(float(c) / n for c in q)
    return q if q[3] >= 0.0 else tuple(-c for c in q)


def speed_ratio(speed_rad_s: np.ndarray, reference_rad_s: float) -> np.ndarray:
    """(N,) speeds / the rotary speed, clipped to [0, 2] (a non-finite speed counts as 0: drawn as stuck)."""
    ref = max(float(reference_rad_s), 1e-6)
    return np.clip(np.nan_to_num(np.asarray(speed_rad_s, dtype=float) / ref, nan=0.0), 0.0, 2.0)


def speed_colour(speed_rad_s: np.ndarray, reference_rad_s: float) -> np.ndarray:
    """(N,) element speeds -> (N, 3) RGB in [0, 1] against the rotary speed ``reference_rad_s``: blue at or below
    0 (stuck or backspin), green at the reference, red at twice it and above (overspeed), linear in between."""
    r = speed_ratio(speed_rad_s, reference_rad_s)
    lo = r <= 1.0
    rgb = np.empty(r.shape + (3,))
    rgb[..., 0] = np.where(lo, 0.0, r - 1.0)
    rgb[..., 1] = np.where(lo, r, 2.0 - r)
    rgb[..., 2] = np.where(lo, 1.0 - r, 0.0)
    return rgb


__all__ = ["PATH_STEP_M", "WellPath", "borehole_axes", "quaternion", "speed_colour", "speed_ratio", "well_path"]
