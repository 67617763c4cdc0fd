"""Sweeps: axes, verdicts with evidence, settled verdicts (--settle auto), local = dask cell by cell, partial maps,
the recommended window on real grids, CLI output and errors. The advisor on synthetic maps: test_advisor.py."""
from __future__ import annotations

import numpy as np
import pytest

from drill_twin import advisor
from drill_twin.cli import main
from drill_twin.core import vibration as V
from drill_twin.core.errors import ParameterError
from drill_twin.core.params import SEED_MODEL, Config, rpm_to_rad_s
from drill_twin.core.settings import replace_dotted
from drill_twin.sweep import UNFINISHED, Axis, recommended_window, run_sweep, write_csv

# the seed's lumped model on a straight hole with a fixed T_z, from rest: fast, and the cells below are known on it
BASE = replace_dotted(Config(), {"well.survey": "", "pipe.torque_loss_n_m": 4000.0, "sim.initial_state": "rest",
                                 **SEED_MODEL})
STEADY = replace_dotted(BASE, {"sim.initial_state": "steady"})


def test_axis_parsing_and_bare_keys():
    a = Axis.parse("rotary_speed_rpm=20:200:10", BASE)
    assert a.key == "drive.rotary_speed_rpm" and a.values[0] == 20 and a.values[-1] == 200 and len(a.values) == 19
    assert Axis.parse("bit.wob_n=1e4,2e4", BASE).values == (1e4, 2e4)
    with pytest.raises(ParameterError, match="length_m"):
        Axis.parse("length_m=1:2:1", BASE)  # ambiguous: bha.length_m or pipe.length_m
    with pytest.raises(ParameterError):
        Axis.parse("drive.rotary_speed_rpm=20:10:5", BASE)


def test_dask_local_cluster_equals_local_run():
    import dask.distributed as distributed
    x, y = Axis.parse("rotary_speed_rpm=40:160:60", BASE), Axis.parse("bit.wob_n=10000:90000:40000", BASE)
    local = run_sweep(BASE, x, y, duration_s=4.0, settle_s=1.0)
    # in-process workers (inproc transport: nothing leaves this process), reached through the scheduler address
    # exactly as `drill-twin sweep --dask ADDRESS` does
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_sweep(BASE, x, y, duration_s=4.0, settle_s=1.0, dask_address=cluster.scheduler_address,
                           chunk=2)
    assert np.array_equal(local.regime, remote.regime)
    assert np.array_equal(local.metrics, remote.metrics, equal_nan=True)


def test_interrupted_sweep_keeps_finished_cells():
    x, y = Axis.parse("rotary_speed_rpm=40:160:40", BASE), Axis.parse("bit.wob_n=10000:30000:10000", BASE)
    calls = []

    def progress(n):
        calls.append(n)
        if len(calls) > 1:
            raise KeyboardInterrupt

    res = run_sweep(BASE, x, y, duration_s=1.0, chunk=4, progress=progress)
    finished = (res.regime != UNFINISHED).sum()
    assert 0 < finished < res.n_cells


def test_cli_bad_axis_exits_2(capsys):
    assert main(["sweep", "--x", "nosuch=1:2:1", "--y", "bit.wob_n=1:2:1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nosuch" in err


# ---- issue 13: no verdict without evidence, settled verdicts, a window that drills ------------------------------

def test_five_rpm_is_stick_slip_not_a_normal_window(tmp_path):
    """5 rpm is below min_surface_speed_rad_s; the bit creeps (mean 0.035 rad/s) while the top drive turns."""
    # the issue's case: the default well (65 deg, 5000 m) and string model, from rest
    issue = replace_dotted(Config(), {"sim.initial_state": "rest"})
    rest = run_sweep(issue, Axis("drive.rotary_speed_rpm", (5.0,)), Axis("bit.wob_n", (4000.0, 80000.0)), 60.0, 20.0)
    m = rest.metrics[:, 0]
    assert (rest.regime == 1).all() and (m[:, V.OUT_STUCK_FRACTION] == 1.0).all()
    assert (m[:, V.OUT_EVALUATED_S] == 0.0).all() and rest.settled.all() and recommended_window(rest) is None
    x, y = Axis.parse("rotary_speed_rpm=5,100,150", STEADY), Axis.parse("bit.wob_n=10000,40000", STEADY)
    res = run_sweep(STEADY, x, y, duration_s=60.0, settle_s=20.0)
    five = res.metrics[:, 0]
    assert (res.regime[:, 0] == 1).all() and (five[:, V.OUT_STUCK_FRACTION] > 0.5).all()
    assert (five[:, V.OUT_EVALUATED_S] == 0.0).all() and (five[:, V.OUT_TURNING_S] > 19.0).all()
    assert (res.regime[:, 1:] == 0).all() and res.settled.all()
    win = recommended_window(res)
    assert win.x == (100.0, 150.0) and win.y == (10000.0, 40000.0)
    write_csv(res, tmp_path / "m.csv")
    text = (tmp_path / "m.csv").read_text()
    assert "nan" not in text and text.splitlines()[1].startswith("5,10000,stick_slip,true,stick_slip,steady,")


def test_a_stopped_top_drive_is_not_evaluated():
    x, y = Axis.parse("rotary_speed_rpm=0,120", STEADY), Axis.parse("bit.wob_n=20000", STEADY)
    res = run_sweep(STEADY, x, y, duration_s=45.0, settle_s=2.0)
    assert V.REGIMES[res.regime[0, 0]] == "not_evaluated" and res.regime[0, 1] == 0
    assert res.metrics[0, 0, V.OUT_TURNING_S] == 0.0
    assert not advisor.drills(res)[0, 0]


def test_unsettled_cell_is_not_recommended_and_settle_auto_runs_it_until_it_settles():
    # from steady rotation, 50 rpm at 120 kN is still turning into stick-slip: normal in (20, 40] s, not later
    x, y = Axis.parse("rotary_speed_rpm=50,65", STEADY), Axis.parse("bit.wob_n=80000,120000", STEADY)
    fixed = run_sweep(STEADY, x, y, duration_s=60.0, settle_s=20.0)
    assert not fixed.settled[1, 0] and fixed.settled.sum() == 3
    assert not advisor.drills(fixed)[1, 0]
    auto = run_sweep(STEADY, x, y, duration_s=60.0, settle_s=20.0, max_duration_s=300.0)
    assert auto.settled.all() and auto.duration_s[1, 0] == 120.0
    assert (auto.duration_s[[0, 0, 1], [0, 1, 1]] == 60.0).all()
    # a cell run again gives exactly what one run of that length gives
    once = run_sweep(STEADY, Axis("drive.rotary_speed_rpm", (50.0,)), Axis("bit.wob_n", (120000.0,)), 120.0, 20.0)
    np.testing.assert_array_equal(once.metrics[0, 0], auto.metrics[1, 0])
    capped = run_sweep(STEADY, x, y, duration_s=60.0, settle_s=20.0, max_duration_s=70.0)
    assert capped.duration_s[1, 0] == 70.0
    with pytest.raises(ParameterError, match="max_duration_s"):
        run_sweep(STEADY, x, y, duration_s=60.0, max_duration_s=30.0)


def test_property_random_small_grids_every_window_cell_drills():
    """On random small grids, from either start, every cell of the recommended window is normal, settled and
    has a finite mean bit speed of at least half the rotary speed."""
    rng = np.random.default_rng(2013)
    windows = 0
    for trial in range(6):
        start = ("rest", "steady")[trial % 2]
        base = replace_dotted(BASE, {"sim.initial_state": start,
                                     "pipe.friction_open_hole": float(rng.uniform(0.15, 0.45))})
        rpm = np.sort(rng.choice(np.arange(5.0, 205.0, 5.0), size=int(rng.integers(2, 5)), replace=False))
        wob = np.sort(rng.choice(np.arange(5e3, 165e3, 5e3), size=int(rng.integers(2, 4)), replace=False))
        res = run_sweep(base, Axis("drive.rotary_speed_rpm", tuple(rpm)), Axis("bit.wob_n", tuple(wob)), 60.0, 20.0)
        win = recommended_window(res)
        if win is None:
            continue
        windows += 1
        (i0, i1), (j0, j1) = win.cols, win.rows
        assert i1 > i0 and j1 > j0  # a rectangle, never a line
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                m = res.metrics[j, i]
                assert res.regime[j, i] == 0 and m[V.OUT_SETTLED] == 1.0 and res.status[j, i] == 0
                assert np.isfinite(m[V.OUT_BIT_MEAN]) and m[V.OUT_BIT_MEAN] >= 0.5 * rpm_to_rad_s(rpm[i])
    assert windows >= 2  # the property was exercised (the steady starts have normal regions)


def test_cli_summary_names_the_start_and_holds_no_nan(tmp_path, capsys):
    out = tmp_path / "m.csv"
    assert main(["sweep", "--set", "well.survey=", "--set", "pipe.torque_loss_n_m=4000", "--set",
                 "string.model=lumped", "--set", "bha.lateral_load=paper", "--set", "drive.mode=speed",
                 "--set", "hoist.mode=wob", "--set", "bit.model=seed",
                 "--set", "sim.initial_state=steady",
                 "--set", "contact.friction_model=regularised", "--set", "vibration.stick_speed_rad_s=0.5",
                 "--x", "rotary_speed_rpm=5,80,120", "--y", "bit.wob_n=10000,40000",
                 "--duration", "60", "--settle", "auto", "--max-duration", "120", "--no-progress",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "nan" not in text and "sim.initial_state = steady (string.model = lumped, drive = speed)" in text
    assert "recommended window (4 normal settled cells, from steady): drive.rotary_speed_rpm 80 .. 120" in text
    assert "nan" not in out.read_text()
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--x", "rotary_speed_rpm=5,10", "--y", "bit.wob_n=1:2:1", "--settle", "soon"])
    assert exc.value.code == 2 and "'soon': expected seconds (e.g. 20) or 'auto'" in capsys.readouterr().err


def test_each_start_is_named_off_bottom_included(tmp_path):
    base = replace_dotted(BASE, {"sim.initial_state": "off_bottom"})
    x, y = Axis("drive.rotary_speed_rpm", (80.0, 120.0)), Axis("bit.wob_n", (20000.0,))
    # the estimators restart when drilling begins (25 s): 60 s leave less than two windows, and the summary says so
    short = run_sweep(base, x, y, 60.0, 20.0)
    assert not short.settled.any() and short.min_settled_s == 65.0
    lines = advisor.summary_lines(short)
    assert "sim.initial_state = off_bottom" in lines[0] and any(line.startswith("note: 60 s") for line in lines)
    auto = run_sweep(base, x, y, 60.0, 20.0, max_duration_s=120.0)  # the first run is long enough to settle
    assert auto.initial_state == "off_bottom" and auto.string_model == "lumped"
    assert (auto.duration_s >= 65.0).all() and auto.settled.all()
    write_csv(auto, tmp_path / "m.csv")
    rows = (tmp_path / "m.csv").read_text().splitlines()[1:]
    assert all(",off_bottom,lumped," in r for r in rows)
    assert not any(line.startswith("note:") for line in advisor.summary_lines(auto))


def test_cli_default_duration_lets_the_shipped_start_settle(tmp_path, capsys):
    import csv

    out = tmp_path / "s.csv"
    assert main(["sweep", "--x", "drive.rotary_speed_rpm=150", "--y", "bit.wob_n=20000",
                 "--out", str(out), "--no-progress"]) == 0
    row = next(csv.DictReader(open(out)))
    # off_bottom drills from 25 s: two 20-s windows after that is 65 s, so the default run is 65 s, not 60
    assert row["initial_state"] == "off_bottom" and float(row["simulated_s"]) == 65.0
    # ... and both windows agree: settled. With the regularised friction law (contact.friction_model = regularised,
    # the law before issue 17) and the ideal speed drive, the first window after the hand-over rang
    # (normal / torsional_oscillation / not settled at 65 s, measured with `drill-twin sweep --set ...`); with the
    # true-stick default it does not, with the speed and the PI drive alike.
    assert (row["regime"], row["previous_regime"], row["settled"]) == ("normal", "normal", "true")
