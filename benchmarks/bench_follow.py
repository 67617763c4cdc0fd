"""The rig follower's validation at full length (issue 20 item 4) and its real-time figures.

Synthetic rig data from the twin (100 elements, friction factor and mud hidden from the follower; 1 % torque and
0.5 rpm noise, a 5-s dropout, 200 ms latency), followed with the default settings:
  1. friction factor after --drilling s (default 120) of drilling, at 1 Hz and 10 Hz, smooth and stick-slip:
     error and whether the ±2σ band covers the truth; bit-speed RMS error / rotary speed (10 Hz);
  2. the stick-slip verdict from surface data on a hidden mix of --mix cases (random inclination, rpm, WOB);
  3. real time at 10 Hz input: CPU seconds per second of data and the latency of each ``process()`` call, as the
     node's timer makes them (every 0.1 s of data).
Run it niced on the shared machine: ``nice python benchmarks/bench_follow.py [--drilling 120] [--mix 10]``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

#: The stick-slip case of test/follow/test_validation.py (65 deg, 20 kN, friction 0.26, the hidden mud): it sticks.
STICK_SLIP_RPM = 30.0


def _fmt(sc) -> str:
    return (f"friction {sc.friction_est:.3f} ± {2 * sc.friction_std:.3f} (true {sc.friction_true:.3f}, error "
            f"{sc.friction_est - sc.friction_true:+.3f}, band covers: {sc.friction_covered}); bit RMS error "
            f"{sc.bit_rms_error_rad_s:.3f} rad/s = {100 * sc.bit_rms_fraction:.1f} % of the rotary speed, band "
            f"coverage {100 * sc.band_coverage:.0f} %; stick-slip true/est {sc.truth_stick_slip}/{sc.est_stick_slip}")


def accuracy(drilling_s: float, figure: str | None, only_figure: bool = False) -> None:
    from drill_twin.core.params import SimParams
    from drill_twin.core.simulator import procedure_end_s
    from drill_twin.follow.validation import Case, follow_case, score

    start = procedure_end_s(SimParams())
    # 30 rpm: with the rig-like PI top drive (the default) and the hidden mud, 40 rpm rotates smoothly
    cases = (("smooth, 150 rpm", Case(150.0)), (f"stick-slip, {STICK_SLIP_RPM:g} rpm", Case(STICK_SLIP_RPM)))
    for label, case in cases[1:] if only_figure else cases:
        truth = None
        for rate in (10.0,) if only_figure else (10.0, 1.0):
            t0, c0 = time.perf_counter(), time.process_time()
            truth, est, follower = follow_case(case, drilling_s, rate, truth=truth)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            sc = score(truth, est, start)
            print(f"{label}, {rate:g} Hz: {_fmt(sc)} [{wall:.0f} s wall, {cpu:.0f} s CPU]", flush=True)
            if figure and case.rpm == STICK_SLIP_RPM and rate == 10.0:
                from drill_twin.follow.report import plot

                plot(figure, [e for e in est if e.t_s >= start], [iv.name for iv in follower.ensemble.intervals],
                     truth=truth,
                     title=f"stick-slip, {STICK_SLIP_RPM:g} rpm, 10 Hz rig data: hidden friction {case.friction:g}, hidden mud; "
                     f"bit RMS error {100 * sc.bit_rms_fraction:.0f} % of the rotary speed")
                print(f"wrote {figure}")


def verdicts(n: int, drilling_s: float, seed: int) -> None:
    from drill_twin.core.params import SimParams
    from drill_twin.core.simulator import procedure_end_s
    from drill_twin.follow.validation import follow_case, hidden_mix, score

    start = procedure_end_s(SimParams())
    agree = 0
    for i, case in enumerate(hidden_mix(n, seed)):
        truth, est, _ = follow_case(case, drilling_s, 10.0, seed=i)
        sc = score(truth, est, start)
        agree += sc.truth_stick_slip == sc.est_stick_slip
        print(f"  mix {i}: {case.rpm:.0f} rpm, {case.wob_n / 1e3:.0f} kN, {case.inclination_deg:.0f} deg, mu "
              f"{case.friction:.3f}: {_fmt(sc)}", flush=True)
    print(f"stick-slip verdict agrees with the truth on {agree} of {n} cases (seed {seed})")


def noise_seeds(n: int, drilling_s: float) -> None:
    """The stick-slip 10-Hz case with ``n`` draws of the sensors' noise (one truth): the spread of the bit speed's
    error that one draw (the tests' seed 0) does not show."""
    from drill_twin.core.params import SimParams
    from drill_twin.core.simulator import procedure_end_s
    from drill_twin.follow.validation import Case, follow_case, score

    start = procedure_end_s(SimParams())
    truth, errors = None, []
    for seed in range(n):
        truth, est, _ = follow_case(Case(STICK_SLIP_RPM), drilling_s, 10.0, seed=seed, truth=truth)
        sc = score(truth, est, start)
        errors.append(100 * sc.bit_rms_fraction)
        print(f"  stick-slip, 10 Hz, noise seed {seed}: {_fmt(sc)}", flush=True)
    print(f"stick-slip bit RMS error over {n} noise seeds: {min(errors):.1f}-{max(errors):.1f} % (mean "
          f"{np.mean(errors):.1f} %)")


def trajectories(n: int, drilling_s: float) -> None:
    """The stick-slip 10-Hz case on ``n`` trajectories of the truth (validation.Case.trajectory) with the tests'
    noise draw (seed 0): the spread of the bit speed's error that one trajectory does not show. 4 members (the bit
    speed is the waves', which do not depend on them)."""
    from drill_twin.core.params import SimParams
    from drill_twin.core.simulator import procedure_end_s
    from drill_twin.follow.settings import FollowSettings
    from drill_twin.follow.validation import Case, follow_case, score

    start = procedure_end_s(SimParams())
    errors = []
    for k in range(n):
        truth, est, _ = follow_case(Case(STICK_SLIP_RPM).trajectory(k), drilling_s, 10.0, FollowSettings(members=4))
        errors.append(100 * score(truth, est, start).bit_rms_fraction)
        print(f"  stick-slip, 10 Hz, trajectory {k}: bit RMS error {errors[-1]:.2f} %", flush=True)
    print(f"stick-slip bit RMS error over {n} trajectories: {min(errors):.1f}-{max(errors):.1f} % (mean "
          f"{np.mean(errors):.2f} %, std {np.std(errors):.2f} %)")


def real_time(seconds: float) -> None:
    from drill_twin.follow.follower import RigFollower
    from drill_twin.follow.synthetic import rig_samples, twin_truth
    from drill_twin.follow.validation import Case

    case = Case(STICK_SLIP_RPM)
    truth = twin_truth(case.truth_config(), seconds)
    samples = rig_samples(truth, 10.0, latency_s=0.2)
    f = RigFollower(case.model_config())
    lat, i, tick = [], 0, samples[0][0] + 0.1
    c0, t0 = time.process_time(), time.perf_counter()
    while i < len(samples):
        while i < len(samples) and samples[i][0] <= tick:  # what arrived before this timer tick
            _, name, stamp, value = samples[i]
            f.add(name, stamp, value, samples[i][0])
            i += 1
        s = time.perf_counter()
        f.process()
        lat.append(time.perf_counter() - s)
        tick += 0.1
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    data_s = samples[-1][2] - samples[0][2]
    lat_ms = 1e3 * np.array(lat[20:])
    print(f"real time, 10 Hz input, {f.settings.members} members x {f.settings.model_elements} elements: "
          f"{cpu / data_s:.3f} CPU s per s of data ({wall / data_s:.3f} wall s per s), process() latency p50 "
          f"{np.percentile(lat_ms, 50):.1f} ms, p99 {np.percentile(lat_ms, 99):.1f} ms, max {lat_ms.max():.1f} ms "
          f"over {lat_ms.size} ticks of 100 ms")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--drilling", type=float, default=120.0, help="seconds of drilling after the start")
    ap.add_argument("--mix", type=int, default=10, help="cases of the hidden mix (0: skip)")
    ap.add_argument("--seed", type=int, default=2026, help="seed of the hidden mix")
    ap.add_argument("--real-time", type=float, default=120.0, help="seconds of data for the timing (0: skip)")
    ap.add_argument("--noise-seeds", type=int, default=0, help="stick-slip 10-Hz case with this many noise draws")
    ap.add_argument("--trajectories", type=int, default=0,
                    help="stick-slip 10-Hz case on this many trajectories of the truth (Case.trajectory)")
    ap.add_argument("--skip-accuracy", action="store_true")
    ap.add_argument("--figure", default=None, help="write the stick-slip 10-Hz case's figure here (RESULTS.md)")
    ap.add_argument("--only-figure", action="store_true", help="run only the stick-slip 10-Hz case")
    args = ap.parse_args()
    if args.real_time > 0:
        real_time(args.real_time)
    if not args.skip_accuracy:
        accuracy(args.drilling, args.figure, args.only_figure)
    if args.noise_seeds > 0:
        noise_seeds(args.noise_seeds, args.drilling)
    if args.trajectories > 0:
        trajectories(args.trajectories, args.drilling)
    if args.mix > 0:
        verdicts(args.mix, args.drilling, args.seed)


if __name__ == "__main__":
    main()
