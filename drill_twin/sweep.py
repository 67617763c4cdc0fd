"""Operating-envelope sweeps (the seed's Fig. 10): a 2-D grid of scenarios through the batch engine.

Either axis is any numeric configuration key (``drive.rotary_speed_rpm``, ``bit.wob_n``, ``pipe.length_m``,
``pipe.friction_coeff``, ``bit.b0_m`` ...; a bare field name such as ``rotary_speed_rpm`` is accepted when it is
unique). Cells are run in chunks, locally (numba threads, or ``workers`` processes) or on a dask.distributed
cluster; every cell is independent, so the results are identical whichever way they were computed.
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .core import vibration as V
from .core.batch import DEFAULT_CHUNK, run_batch
from .core.errors import ParameterError
from .core.params import Config, validate
from .core.settings import flatten, replace_dotted

METRIC_COLUMNS = (("severity", V.OUT_SEVERITY), ("stick_fraction", V.OUT_STUCK_FRACTION),
                  ("low_side_impacts_per_min", V.OUT_LOW_PER_MIN), ("high_side_impacts_per_min", V.OUT_HIGH_PER_MIN),
                  ("mean_bit_speed_rad_s", V.OUT_BIT_MEAN), ("whirl_rate_rad_s", V.OUT_WHIRL_RATE))
UNFINISHED = -1  # regime code of a cell not computed (interrupted sweep)


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple[float, ...]

    @staticmethod
    def parse(text: str, base: Config | None = None) -> "Axis":
        """``key=start:stop:step`` (stop inclusive when on the grid) or ``key=v1,v2,...``."""
        key, sep, spec = text.partition("=")
        if not sep or not spec:
            raise ParameterError("axis", text, "key=start:stop:step or key=v1,v2,...")
        key = resolve_key(key.strip(), base or Config())
        try:
            if ":" in spec:
                start, stop, step = (float(v) for v in spec.split(":"))
                if not (step > 0 and stop >= start and math.isfinite(start + stop + step)):
                    raise ValueError
                n = int(math.floor((stop - start) / step + 1e-9)) + 1
                _check_axis_size(key, spec, n)  # before building anything
                values = tuple(start + i * step for i in range(n))
            else:
                _check_axis_size(key, spec, spec.count(",") + 1)
                values = tuple(float(v) for v in spec.split(","))
        except ParameterError:
            raise
        except ValueError:
            raise ParameterError(key, spec, "start:stop:step with step > 0 and stop >= start, or v1,v2,...") from None
        if not all(math.isfinite(v) for v in values):
            raise ParameterError(key, spec, "finite values")
        return Axis(key, values)


#: Most values per axis, and most cells per grid (checked before any array or configuration is built).
MAX_AXIS_VALUES = 2000
MAX_CELLS = 100_000


def _check_axis_size(key: str, spec: str, n: int) -> None:
    if n > MAX_AXIS_VALUES:
        raise ParameterError(key, spec, f"at most {MAX_AXIS_VALUES} values per axis", f"this gives {n}")


def check_grid_size(x: "Axis", y: "Axis") -> None:
    """Refuse a grid of more than :data:`MAX_CELLS` cells."""
    n = len(x.values) * len(y.values)
    if n > MAX_CELLS:
        raise ParameterError("grid", f"{len(x.values)} x {len(y.values)}", f"at most {MAX_CELLS} cells",
                             f"this gives {n}")


def resolve_key(key: str, base: Config) -> str:
    """A dotted key, or a bare field name that names exactly one numeric setting."""
    keys = {k: v for k, v in flatten(base).items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if key in keys:
        return key
    matches = [k for k in keys if k.rsplit(".", 1)[-1] == key]
    if len(matches) == 1:
        return matches[0]
    raise ParameterError(key, key, "a numeric setting such as drive.rotary_speed_rpm or bit.wob_n",
                         f"candidates: {', '.join(matches)}" if matches else "unknown key")


@dataclass
class SweepResult:
    x: Axis
    y: Axis
    regime: np.ndarray  # (ny, nx) codes, UNFINISHED where not computed
    metrics: np.ndarray  # (ny, nx, vibration.N_OUT)
    status: np.ndarray  # (ny, nx)

    @property
    def n_cells(self) -> int:
        return self.regime.size

    def rows(self):
        for j, yv in enumerate(self.y.values):
            for i, xv in enumerate(self.x.values):
                code = int(self.regime[j, i])
                label = "unfinished" if code == UNFINISHED else V.REGIMES[code]
                yield xv, yv, label, self.metrics[j, i], int(self.status[j, i])


def grid_configs(base: Config, x: Axis, y: Axis, extra: dict | None = None) -> list[Config]:
    """Row-major (y outer, x inner) validated configurations of the grid."""
    base = replace_dotted(base, extra or {})
    out = []
    for yv in y.values:
        for xv in x.values:
            out.append(validate(replace_dotted(base, {x.key: xv, y.key: yv})))
    return out


def _run_chunk(args, progress=None):
    cfgs, duration_s, settle_s = args
    res = run_batch(cfgs, duration_s, settle_s, progress=progress)
    return res.metrics, res.status


def run_sweep(base: Config, x: Axis, y: Axis, duration_s: float, settle_s: float = 0.0, workers: int = 0,
              dask_address: str | None = None, chunk: int = DEFAULT_CHUNK, extra: dict | None = None,
              progress: Callable[[int], None] | None = None, client=None) -> SweepResult:
    """Run the grid. ``progress(n)`` is told the scenario-steps done (total: cells x duration/dt).

    Ctrl-C returns the cells finished so far (the others are marked UNFINISHED).
    """
    cfgs = grid_configs(base, x, y, extra)
    n = len(cfgs)
    chunk = max(1, min(chunk, math.ceil(n / max(1, workers or 1))))
    tasks = [(cfgs[i:i + chunk], duration_s, settle_s) for i in range(0, n, chunk)]
    metrics = np.full((n, V.N_OUT), np.nan)
    status = np.zeros(n, dtype=np.int64)
    done = np.zeros(n, dtype=bool)

    steps = int(round(duration_s / base.sim.dt_s))

    def collect(k, res, report=True):
        lo = k * chunk
        metrics[lo:lo + len(res[1])], status[lo:lo + len(res[1])] = res
        done[lo:lo + len(res[1])] = True
        if progress is not None and report:
            progress(len(res[1]) * steps)

    try:
        if dask_address or client is not None:
            _run_dask(tasks, dask_address, client, collect)
        elif workers and workers > 1:
            _run_processes(tasks, workers, collect)
        else:
            for k, t in enumerate(tasks):
                collect(k, _run_chunk(t, progress), report=False)
    except KeyboardInterrupt:
        pass  # keep the finished cells: the caller writes the partial map
    regime = np.where(done, np.nan_to_num(metrics[:, V.OUT_REGIME], nan=UNFINISHED), UNFINISHED).astype(int)
    shape = (len(y.values), len(x.values))
    return SweepResult(x, y, regime.reshape(shape), metrics.reshape(shape + (V.N_OUT,)), status.reshape(shape))


def _run_processes(tasks, workers, collect) -> None:
    from concurrent.futures import as_completed

    pool = ProcessPoolExecutor(max_workers=workers, initializer=_single_thread)
    try:
        futures = {pool.submit(_run_chunk, t): k for k, t in enumerate(tasks)}
        for fut in as_completed(futures):
            collect(futures[fut], fut.result())
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _single_thread():
    import numba

    numba.set_num_threads(1)  # one process per core


def _run_dask(tasks, address, client, collect) -> None:
    from dask.distributed import Client, as_completed

    own = client is None
    client = client or Client(address)
    try:
        futures = {client.submit(_run_chunk, t, pure=False): k for k, t in enumerate(tasks)}
        for fut in as_completed(futures):
            collect(futures[fut], fut.result())
    finally:
        if own:
            client.close()


def recommended_window(result: SweepResult) -> tuple[tuple[float, float], tuple[float, float], int] | None:
    """The largest axis-aligned rectangle of ``normal`` cells: ((x_lo, x_hi), (y_lo, y_hi), n_cells), or None."""
    ok = result.regime == 0
    ny, nx = ok.shape
    best = (0, None)
    heights = np.zeros(nx, dtype=int)
    for j in range(ny):
        heights = np.where(ok[j], heights + 1, 0)
        stack: list[int] = []
        for i in range(nx + 1):
            h = heights[i] if i < nx else 0
            while stack and heights[stack[-1]] >= h:
                top = stack.pop()
                left = stack[-1] + 1 if stack else 0
                area = heights[top] * (i - left)
                if area > best[0]:
                    best = (area, (left, i - 1, j - heights[top] + 1, j))
            stack.append(i)
    if best[1] is None:
        return None
    i0, i1, j0, j1 = best[1]
    xs, ys = result.x.values, result.y.values
    return (xs[i0], xs[i1]), (ys[j0], ys[j1]), best[0]


def write_csv(result: SweepResult, path) -> None:
    import csv
    from pathlib import Path

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([result.x.key, result.y.key, "regime"] + [c for c, _ in METRIC_COLUMNS] + ["numerical_fault"])
        for xv, yv, label, m, st in result.rows():
            w.writerow([f"{xv:g}", f"{yv:g}", label] + [f"{m[i]:.6g}" for _, i in METRIC_COLUMNS] + [st])


COLORS = {"normal": "#2ca02c", "stick_slip": "#1f77b4", "bouncing": "#ff7f0e", "stick_slip_bouncing": "#d62728",
          "unfinished": "#dddddd"}


def plot_map(result: SweepResult, path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    labels = list(V.REGIMES) + ["unfinished"]
    codes = np.where(result.regime == UNFINISHED, len(V.REGIMES), result.regime)
    cmap = ListedColormap([COLORS[k] for k in labels])
    fig, ax = plt.subplots(figsize=(7, 5))
    xs, ys = np.array(result.x.values), np.array(result.y.values)
    ax.pcolormesh(_edges(xs), _edges(ys), codes, cmap=cmap, vmin=-0.5, vmax=len(labels) - 0.5, shading="flat")
    ax.set(xlabel=_axis_label(result.x.key), ylabel=_axis_label(result.y.key), title=title or "bit state")
    present = sorted(set(codes.ravel().tolist()))
    ax.legend(handles=[Patch(color=COLORS[labels[c]], label=labels[c]) for c in present], loc="upper left",
              bbox_to_anchor=(1.01, 1.0), fontsize=8)
    win = recommended_window(result)
    if win:
        (x0, x1), (y0, y1), _ = win
        dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
        dy = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
        ax.add_patch(plt.Rectangle((x0 - dx, y0 - dy), x1 - x0 + 2 * dx, y1 - y0 + 2 * dy, fill=False, lw=2,
                                   ec="k", ls="--", label="recommended"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _axis_label(key: str) -> str:
    """``bit.wob_n`` -> ``bit.wob_n [N]`` (the unit of the setting's one definition)."""
    from .core.settings import iter_settings

    for name, _, spec, _ in iter_settings(Config()):
        if name == key and spec.unit not in ("", "-"):
            return f"{key} [{spec.unit}]"
    return key


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


__all__ = ["Axis", "MAX_AXIS_VALUES", "MAX_CELLS", "check_grid_size", "SweepResult", "run_sweep", "recommended_window", "write_csv", "plot_map", "grid_configs"]
