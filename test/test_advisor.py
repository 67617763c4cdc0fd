"""The envelope advisor on synthetic maps (known answers), random maps (properties) and the map's drawing."""
from __future__ import annotations

import csv
import itertools

import numpy as np
import pytest

from drill_twin import advisor
from drill_twin.core import vibration as V
from drill_twin.sweep import UNFINISHED, Axis, SweepResult, recommended_window, write_csv

OMEGA = 10.0  # rad/s, the synthetic cells' surface speed


def synthetic(codes, settled=True, mean=OMEGA, status=0, start="steady"):
    """A SweepResult with the given regime codes; settled / mean bit speed / status: scalars or (ny, nx)."""
    codes = np.array(codes)
    ny, nx = codes.shape
    m = np.zeros(codes.shape + (V.N_OUT,))
    m[..., V.OUT_REGIME] = codes
    m[..., V.OUT_SETTLED] = np.broadcast_to(settled, codes.shape)
    m[..., V.OUT_BIT_MEAN] = np.broadcast_to(mean, codes.shape)
    m[..., V.OUT_SURFACE_MEAN] = OMEGA
    m[..., V.OUT_EVALUATED_S] = 20.0
    m[..., V.OUT_TURNING_S] = 20.0
    return SweepResult(Axis("a", tuple(float(i) for i in range(nx))), Axis("b", tuple(10.0 * j for j in range(ny))),
                       codes, m, np.broadcast_to(status, codes.shape).astype(int), np.full(codes.shape, 60.0),
                       start, "lumped")


def test_the_window_is_the_largest_normal_settled_rectangle():
    res = synthetic([[1, 0, 0, 0, 1],
                     [1, 0, 0, 0, 0],
                     [0, 0, 0, 1, 0],
                     [2, 0, 0, 2, 2]])
    win = recommended_window(res)
    assert win.n_cells == 8 and win.x == (1, 2) and win.y == (0, 30) and win.edges == ("y min", "y max")
    assert recommended_window(synthetic([[1, 2], [3, 1]])) is None
    assert advisor.no_window_reason(synthetic([[1, 2], [3, 1]])) == "no normal cell"


def test_unsettled_stalled_and_faulted_cells_are_left_out():
    codes = np.zeros((3, 4), dtype=int)
    assert recommended_window(synthetic(codes)).n_cells == 12
    settled = np.ones((3, 4))
    settled[1, 1] = 0.0  # one unsettled cell in the middle: the best rectangle avoids it
    win = recommended_window(synthetic(codes, settled=settled))
    assert win.n_cells == 6 and win.cols == (2, 3) and win.rows == (0, 2)
    mean = np.full((3, 4), OMEGA)
    mean[:, 2:] = 0.49 * OMEGA  # "normal" but the bit turns at under half the surface speed: it does not drill
    assert recommended_window(synthetic(codes, mean=mean)).cols == (0, 1)
    mean[:, :2] = np.nan  # no evaluated bit speed: no evidence
    assert recommended_window(synthetic(codes, mean=mean)) is None
    status = np.zeros((3, 4), dtype=int)
    status[0, :] = 1  # numerical fault
    assert recommended_window(synthetic(codes, status=status)).rows == (1, 2)
    reason = advisor.no_window_reason(synthetic(codes, settled=0.0))
    assert "none settled" in reason and "--settle auto" in reason


def test_normal_cells_only_at_the_grid_edge_give_no_line_window():
    """Issue 13's map: the only normal cells are one rpm (one column) at the edge of the grid."""
    codes = np.ones((5, 6), dtype=int)
    codes[:, 0] = 0
    res = synthetic(codes)
    assert recommended_window(res) is None
    assert "no rectangle" in advisor.no_window_reason(res)
    assert any(line.startswith("recommended window: none") for line in advisor.summary_lines(res))
    codes[:, -2:] = 0  # two columns at the other edge: a real rectangle, which says that it touches the edge
    win = recommended_window(synthetic(codes))
    assert win.cols == (4, 5) and win.n_cells == 10 and "x max" in win.edges
    assert any("grid edge (x max" in line for line in advisor.summary_lines(synthetic(codes)))
    one_row = synthetic([[1, 0, 0, 0]])  # a one-value axis: the window only needs two values along the other
    assert recommended_window(one_row).cols == (1, 3)


def _valid_rectangles(ok):
    ny, nx = ok.shape
    for j0, j1 in itertools.combinations_with_replacement(range(ny), 2):
        for i0, i1 in itertools.combinations_with_replacement(range(nx), 2):
            if (j1 - j0 + 1 >= min(2, ny) and i1 - i0 + 1 >= min(2, nx)
                    and ok[j0:j1 + 1, i0:i1 + 1].all()):
                yield (j1 - j0 + 1) * (i1 - i0 + 1)


def test_property_random_maps_window_cells_all_drill_and_no_larger_window_exists():
    rng = np.random.default_rng(13)
    for _ in range(300):
        ny, nx = rng.integers(1, 7, size=2)
        codes = rng.choice([0, 0, 0, 1, 2, 3, 4], size=(ny, nx))
        settled = rng.random((ny, nx)) < 0.85
        mean = np.where(rng.random((ny, nx)) < 0.1, rng.choice([np.nan, 0.2 * OMEGA]), OMEGA)
        res = synthetic(codes, settled=settled, mean=mean)
        win = recommended_window(res)
        best = max(_valid_rectangles(advisor.drills(res)), default=0)
        if win is None:
            assert best == 0
            continue
        (i0, i1), (j0, j1) = win.cols, win.rows
        cells = np.s_[j0:j1 + 1, i0:i1 + 1]
        assert (codes[cells] == 0).all() and settled[cells].all()
        assert np.isfinite(mean[cells]).all() and (mean[cells] >= 0.5 * OMEGA).all()
        assert win.n_cells == (i1 - i0 + 1) * (j1 - j0 + 1) == best
        assert (i1 - i0 + 1) >= min(2, nx) and (j1 - j0 + 1) >= min(2, ny)


def test_csv_and_summary_hold_no_nan(tmp_path):
    codes = np.array([[0, 0, 4], [0, 0, 1]])
    res = synthetic(codes, mean=np.array([[OMEGA, OMEGA, np.nan], [OMEGA, OMEGA, 0.1]]))
    res.metrics[0, 2, V.OUT_EVALUATED_S] = 0.0
    res.metrics[0, 2, V.OUT_WHIRL_RATE] = np.nan
    res.metrics[..., V.OUT_PREV_REGIME] = 0
    res.regime[1, 1] = UNFINISHED
    res.metrics[1, 1] = np.nan
    path = tmp_path / "m.csv"
    write_csv(res, path)
    text = path.read_text()
    assert "nan" not in text.lower()
    rows = list(csv.DictReader(text.splitlines()))
    assert rows[2]["regime"] == "not_evaluated" and rows[2]["severity"] == "" and rows[2]["mean_bit_speed_rad_s"] == ""
    assert rows[2]["whirl_rate_rad_s"] == "" and rows[0]["settled"] == "true" and rows[0]["initial_state"] == "steady"
    assert rows[4]["regime"] == "unfinished" and rows[4]["settled"] == "false" and rows[4]["previous_regime"] == ""
    assert all(r["string_model"] == "lumped" for r in rows)
    summary = "\n".join(advisor.summary_lines(res))
    assert "nan" not in summary.lower() and "sim.initial_state = steady" in summary
    assert "not_evaluated 1 (1 settled)" in summary


def test_the_map_marks_unsettled_cells_the_window_and_names_start_and_string(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drill_twin.plots import draw_envelope, envelope_map

    settled = np.ones((3, 4))
    settled[0, 0] = 0.0
    res = synthetic([[0, 0, 0, 1], [4, 0, 0, 1], [0, 0, 0, 3]], settled=settled, start="rest")
    fig, ax = plt.subplots()
    drawn = draw_envelope(ax, res, "Fig. 10(d)")
    assert drawn["unsettled"] == [(0, 0)]
    assert "start: rest" in ax.get_title() and "string: lumped" in ax.get_title()
    assert {"not_evaluated", "unsettled", "recommended window"} <= set(drawn["legend"])
    box = drawn["window"]  # columns 1..2, rows 0..2 -> cell edges 0.5 .. 2.5 and -5 .. 25
    assert (box.get_x(), box.get_y(), box.get_width(), box.get_height()) == pytest.approx((0.5, -5.0, 2.0, 30.0))
    plt.close(fig)
    fig, ax = plt.subplots()
    assert "no recommended window" in draw_envelope(ax, synthetic([[1, 1], [1, 4]]))["legend"]
    plt.close(fig)
    png = envelope_map(res, tmp_path / "map.png")
    assert png.stat().st_size > 5000
