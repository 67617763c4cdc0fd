"""Sweeps: axes, the recommended window, local = dask cell by cell, partial maps, CLI errors."""
from __future__ import annotations

import numpy as np
import pytest

from drill_twin.cli import main
from drill_twin.core import vibration as V
from drill_twin.core.errors import ParameterError
from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.sweep import UNFINISHED, Axis, SweepResult, recommended_window, run_sweep

BASE = replace_dotted(Config(), {"well.survey": "", "pipe.torque_loss_n_m": 4000.0, "sim.initial_state": "rest"})


def test_axis_parsing_and_bare_keys():
    a = Axis.parse("rotary_speed_rpm=20:200:10", BASE)
    assert a.key == "drive.rotary_speed_rpm" and a.values[0] == 20 and a.values[-1] == 200 and len(a.values) == 19
    assert Axis.parse("bit.wob_n=1e4,2e4", BASE).values == (1e4, 2e4)
    with pytest.raises(ParameterError, match="length_m"):
        Axis.parse("length_m=1:2:1", BASE)  # ambiguous: bha.length_m or pipe.length_m
    with pytest.raises(ParameterError):
        Axis.parse("drive.rotary_speed_rpm=20:10:5", BASE)


def _synthetic(codes):
    codes = np.array(codes)
    ny, nx = codes.shape
    return SweepResult(Axis("a", tuple(range(nx))), Axis("b", tuple(10 * j for j in range(ny))), codes,
                       np.zeros(codes.shape + (V.N_OUT,)), np.zeros(codes.shape, dtype=int))


def test_recommended_window_is_the_largest_normal_rectangle():
    res = _synthetic([[1, 0, 0, 0, 1],
                      [1, 0, 0, 0, 0],
                      [0, 0, 0, 1, 0],
                      [2, 0, 0, 2, 2]])
    (x0, x1), (y0, y1), n = recommended_window(res)
    assert n == 8 and (x0, x1) == (1, 2) and (y0, y1) == (0, 30)
    assert recommended_window(_synthetic([[1, 2], [3, 1]])) is None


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
