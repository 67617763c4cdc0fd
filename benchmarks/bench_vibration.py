"""Cost of the vibration estimators (MODEL.md 5.6): vib_update in an njit loop, VibrationMonitor.update from
Python, vib_metrics from Python. Prints figures; best of 5 runs. Usage: python benchmarks/bench_vibration.py"""
from __future__ import annotations

import time

import numpy as np

from drill_twin.core import vibration as V
from drill_twin.core._jit import HAVE_NUMBA, njit

N = 2_000_000


@njit
def _loop(state, blocks, pv, n, dt):
    acc = 0
    for k in range(n):
        t = (k + 1) * dt
        w = 10.0 + 5.0 * np.sin(t)
        acc += V.vib_update(state, blocks, t, dt, w, 10.47, 0.01, -0.02, 0.0, 0.0, w, (k % 700) < 50, pv)
    return acc


def best(fn, runs: int = 5) -> float:
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def main() -> None:
    params = V.VibrationParams()
    pv = V.pack_vibration(params)
    state, blocks = V.new_vibration_state(params)
    _loop(state, blocks, pv, 10, 1e-3)  # compile
    t = best(lambda: (V.vib_init(state, blocks, pv), _loop(state, blocks, pv, N, 1e-3)))
    print(f"numba: {HAVE_NUMBA}")
    print(f"vib_update in an njit loop: {t / N * 1e9:.1f} ns/update (incl. making the inputs)")
    mon = V.VibrationMonitor(params, 1e-3)
    n = 100_000

    def py():
        mon.reset()
        for k in range(n):
            mon.update((k + 1) * 1e-3, 10.0, 10.47, 0.01, -0.02, 0.0, 0.0, 10.0, False)

    print(f"VibrationMonitor.update from Python: {best(py, 3) / n * 1e6:.2f} us/update")
    out = np.zeros(V.N_OUT)
    m = 100_000
    print(f"vib_metrics ({params.n_blocks} blocks) from Python: "
          f"{best(lambda: [V.vib_metrics(state, blocks, out, pv) for _ in range(m)], 3) / m * 1e6:.2f} us")


if __name__ == "__main__":
    main()
