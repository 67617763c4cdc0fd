"""The envelope advisor: which cells of a sweep drill, the recommended window, and the sweep's CSV and summary.

A cell *drills* when its verdict is ``normal``, has settled (the last two windows agree), the run had no numerical
fault, and the bit turns: a finite mean bit speed of at least half the mean surface speed (MODEL.md 5.7). The
recommended window is the largest rectangle of such cells that spans at least two values of each swept axis
(one value only when the axis has one): never a line of single cells, e.g. one rpm at the edge of the grid. When no
such rectangle exists the advisor says so, and why. The verdicts hold for the start procedure they were run from
(``sim.initial_state``); the model is bistable, so a window found from one start says nothing about another.

No NaN leaves this module: a value that was not evaluated is an empty CSV field and ``n/a`` in text.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .core import vibration as V

UNFINISHED = -1  # regime code of a cell not computed (interrupted sweep)
NOT_AVAILABLE = "n/a"
MIN_BIT_TO_SURFACE = 0.5  # a drilling cell's mean bit speed is at least this fraction of the mean surface speed

#: CSV metric columns: (name, OUT_* index, the OUT_* time it needs: empty when that is 0, i.e. not evaluated; or None)
METRIC_COLUMNS = (("severity", V.OUT_SEVERITY, V.OUT_EVALUATED_S), ("stick_fraction", V.OUT_STUCK_FRACTION, None),
                  ("low_side_impacts_per_min", V.OUT_LOW_PER_MIN, None),
                  ("high_side_impacts_per_min", V.OUT_HIGH_PER_MIN, None),
                  ("mean_bit_speed_rad_s", V.OUT_BIT_MEAN, V.OUT_EVALUATED_S),
                  ("whirl_rate_rad_s", V.OUT_WHIRL_RATE, None),
                  ("mean_surface_speed_rad_s", V.OUT_SURFACE_MEAN, None), ("evaluated_s", V.OUT_EVALUATED_S, None),
                  ("turning_s", V.OUT_TURNING_S, None),
                  # the axial string's bit (empty where the WOB is imposed): bit bouncing's evidence
                  ("off_bottom_fraction", V.OUT_OFF_BOTTOM_FRACTION, V.OUT_DRILLING_S),
                  ("wob_fluctuation", V.OUT_WOB_FLUCT, V.OUT_DRILLING_S))


def label(code: int) -> str:
    """Regime label of a cell code (``unfinished`` for UNFINISHED)."""
    return "unfinished" if code == UNFINISHED else V.REGIMES[code]


def settled(result) -> np.ndarray:
    """(ny, nx) bool: the cell's last two windows gave the same regime (False for unfinished cells)."""
    m = np.nan_to_num(result.metrics[..., V.OUT_SETTLED], nan=0.0)
    return (m > 0.5) & (result.regime != UNFINISHED)


def drills(result) -> np.ndarray:
    """(ny, nx) bool: normal, settled, no numerical fault, finite mean bit speed >= half the mean surface speed."""
    mean = result.metrics[..., V.OUT_BIT_MEAN]
    surf = result.metrics[..., V.OUT_SURFACE_MEAN]
    with np.errstate(invalid="ignore"):
        turns = np.isfinite(mean) & np.isfinite(surf) & (surf > 0.0) & (mean >= MIN_BIT_TO_SURFACE * surf)
    return (result.regime == 0) & settled(result) & (result.status == 0) & turns


@dataclass(frozen=True)
class Window:
    """A recommended rectangle: axis value ranges (inclusive), cell index ranges and the grid edges it touches."""

    x: tuple[float, float]
    y: tuple[float, float]
    cols: tuple[int, int]
    rows: tuple[int, int]
    n_cells: int
    edges: tuple[str, ...]  # e.g. ("x max",): the envelope may go on beyond the grid there


def _maximal_rectangles(ok: np.ndarray):
    """Every maximal all-True rectangle (histogram/stack method): yields (i0, i1, j0, j1), inclusive."""
    ny, nx = ok.shape
    heights = np.zeros(nx, dtype=int)
    for j in range(ny):
        heights = np.where(ok[j], heights + 1, 0)
        stack: list[int] = []
        for i in range(nx + 1):
            h = heights[i] if i < nx else 0
            while stack and heights[stack[-1]] >= h:
                top = stack.pop()
                left = stack[-1] + 1 if stack else 0
                if heights[top] > 0:
                    yield left, i - 1, j - heights[top] + 1, j
            stack.append(i)


def recommended_window(result) -> Window | None:
    """The largest rectangle of drilling cells at least two values wide along each axis with two or more values."""
    ok = drills(result)
    ny, nx = ok.shape
    min_w, min_h = min(2, nx), min(2, ny)
    best, area = None, 0
    for i0, i1, j0, j1 in _maximal_rectangles(ok):
        w, h = i1 - i0 + 1, j1 - j0 + 1
        if w >= min_w and h >= min_h and w * h > area:
            best, area = (i0, i1, j0, j1), w * h
    if best is None:
        return None
    i0, i1, j0, j1 = best
    xs, ys = result.x.values, result.y.values
    edges = tuple(name for name, hit in (("x min", i0 == 0 and nx > 1), ("x max", i1 == nx - 1 and nx > 1),
                                         ("y min", j0 == 0 and ny > 1), ("y max", j1 == ny - 1 and ny > 1)) if hit)
    return Window((xs[i0], xs[i1]), (ys[j0], ys[j1]), (i0, i1), (j0, j1), area, edges)


def no_window_reason(result) -> str:
    """Why :func:`recommended_window` found nothing (call it when it returned None)."""
    normal = result.regime == 0
    if not normal.any():
        return "no normal cell"
    st = settled(result)
    if not (normal & st).any():
        return (f"{int(normal.sum())} normal cells, none settled (the last two windows disagree or fewer than two "
                "windows were run after the settle time: run longer or use --settle auto)")
    n = int(drills(result).sum())
    if n == 0:
        return "the normal settled cells have a stalled or faulted bit (mean bit speed below half the surface speed)"
    return (f"{n} normal settled cells, but no rectangle of them spans two values of each axis "
            "(a line or isolated cells, e.g. at the edge of the grid)")


def _fmt(v: float) -> str:
    return f"{v:.6g}" if math.isfinite(v) else ""


def write_csv(result, path) -> None:
    """One row per cell. Empty field = not evaluated (never ``nan``); settled is true/false."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    st = settled(result)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([result.x.key, result.y.key, "regime", "settled", "previous_regime", "initial_state",
                    "string_model", "drive", "simulated_s"] + [c for c, _, _ in METRIC_COLUMNS] + ["numerical_fault"])
        for j, yv in enumerate(result.y.values):
            for i, xv in enumerate(result.x.values):
                m, code = result.metrics[j, i], int(result.regime[j, i])
                prev = int(np.nan_to_num(m[V.OUT_PREV_REGIME], nan=UNFINISHED))
                values = [_fmt(m[k]) if (gate is None or m[gate] > 0.0) else "" for _, k, gate in METRIC_COLUMNS]
                w.writerow([f"{xv:g}", f"{yv:g}", label(code), "true" if st[j, i] else "false",
                            label(prev) if prev >= 0 else "", result.initial_state, result.string_model,
                            getattr(result, "drive", "speed"), _fmt(float(result.duration_s[j, i]))] + values + [int(result.status[j, i])])


def summary_lines(result) -> list[str]:
    """The sweep's text summary: counts per regime (settled in brackets), the start, and the window."""
    st = settled(result)
    counts: dict[str, list[int]] = {}
    for code, s in zip(result.regime.ravel().tolist(), st.ravel().tolist()):
        c = counts.setdefault(label(code), [0, 0])
        c[0] += 1
        c[1] += int(s)
    lines = [f"{result.n_cells} cells from sim.initial_state = {result.initial_state} "
             f"(string.model = {result.string_model}, drive = {getattr(result, 'drive', 'speed')}): "
             + ", ".join(f"{k} {n} ({s} settled)" for k, (n, s) in sorted(counts.items()))]
    d = result.duration_s[result.regime != UNFINISHED]
    if d.size and d.min() != d.max():
        lines.append(f"simulated {d.min():g} .. {d.max():g} s per cell (run until settled)")
    short = getattr(result, "min_settled_s", 0.0)
    if d.size and d.max() < short:
        lines.append(f"note: {d.max():g} s per cell cannot give a settled verdict: that needs two windows after the "
                     f"settle time and the start of drilling, {short:g} s here (--duration {short:g}, or --settle "
                     "auto)")
    win = recommended_window(result)
    xk, yk = result.x.key, result.y.key
    if win is None:
        lines.append(f"recommended window: none ({no_window_reason(result)})")
    else:
        (x0, x1), (y0, y1) = win.x, win.y
        lines.append(f"recommended window ({win.n_cells} normal settled cells, from {result.initial_state}): "
                     f"{xk} {x0:g} .. {x1:g}, {yk} {y0:g} .. {y1:g}")
        if win.edges:
            lines.append(f"  the window reaches the grid edge ({', '.join(win.edges)}): the envelope may go on "
                         "beyond the swept range")
    return lines


__all__ = ["UNFINISHED", "NOT_AVAILABLE", "Window", "drills", "settled", "recommended_window", "no_window_reason",
           "write_csv", "summary_lines", "label"]
