"""Peak memory of ``drill-twin simulate`` against the simulated duration (issue 12: bounded by the work).

Each run is its own process (the installed console script); its peak resident set size comes from ``wait4``'s
rusage. The summary-only runs must stay flat in the duration (1e3 s and 1e5 s within 50 MB); the streamed runs
(MCAP + CSV) must stay flat too, at shorter durations because their files grow with the run (about 30 MB of MCAP
and 20 MB of CSV per 1000 s).

    python benchmarks/bench_memory.py            # ~4 min on the 2-core CI machine
    python benchmarks/bench_memory.py --quick    # 1e2 and 1e4 s only
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = Path(sys.executable).parent / "drill-twin"


def peak_rss_mb(args: list[str], cwd: str) -> tuple[float, float]:
    """(peak RSS [MB], wall time [s]) of one CLI run."""
    t0 = time.monotonic()
    proc = subprocess.Popen([str(CLI), *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode not in (0, 1):
        raise SystemExit(f"drill-twin {' '.join(args)} failed ({proc.returncode}): {err}")
    return usage.ru_maxrss / 1024.0, time.monotonic() - t0  # ru_maxrss is in kB on Linux


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1e2 and 1e4 s instead of 1e3 and 1e5 s")
    opts = parser.parse_args()
    durations = (1e2, 1e4) if opts.quick else (1e3, 1e5)
    streamed = (1e2, 1e3)
    with tempfile.TemporaryDirectory() as tmp:
        print("run                                   duration [s]   peak RSS [MB]   wall [s]")
        summary = []
        for d in durations:
            rss, wall = peak_rss_mb(["simulate", "--duration", f"{d:g}", "--no-progress"], tmp)
            summary.append(rss)
            print(f"simulate (summary only)               {d:12.0f}   {rss:13.1f}   {wall:8.1f}")
        stream = []
        for d in streamed:
            args = ["simulate", "--duration", f"{d:g}", "--no-progress", "--force", "--out", "run.mcap",
                    "--csv", "run.csv"]
            rss, wall = peak_rss_mb(args, tmp)
            stream.append(rss)
            size = sum(os.path.getsize(os.path.join(tmp, f)) for f in ("run.mcap", "run.csv")) / 1e6
            print(f"simulate --out --csv ({size:7.1f} MB files) {d:10.0f}   {rss:13.1f}   {wall:8.1f}")
        print(f"summary-only growth {durations[0]:g} s -> {durations[1]:g} s: {summary[1] - summary[0]:+.1f} MB "
              f"(goal: within 50 MB)")
        print(f"streamed growth {streamed[0]:g} s -> {streamed[1]:g} s: {stream[1] - stream[0]:+.1f} MB")


if __name__ == "__main__":
    main()
