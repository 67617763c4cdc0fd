"""Validation of the rig follower on synthetic rig data (issue 20 item 4), each claim able to fail.

Truth: the twin (100 elements) with a friction factor and a mud the follower is not told; rig data: 1 % torque and
0.5 rpm noise, a 5-s dropout, 200 ms latency. To keep the suite's share short on a shared 2-core machine the
follower runs 12 members (the default is 24) and the hidden mix 6 members over 30 s of drilling;
benchmarks/bench_follow.py runs the defaults at full length and prints the figures.
"""
from __future__ import annotations

import numpy as np
import pytest

from drill_twin.core.params import SimParams
from drill_twin.core.simulator import procedure_end_s
from drill_twin.follow.settings import FollowSettings
from drill_twin.follow.validation import Case, follow_case, hidden_mix, score

START_S = procedure_end_s(SimParams())  # the off_bottom start: scores cover drilling only
DRILLING_S = 120.0
#: The stick-slip case: 65 deg, 20 kN, 30 rpm. With the rig-like PI top drive of issue 19 (the default) and the hidden
#: mud, 40 rpm rotates smoothly (regime normal), 30 rpm sticks (stuck fraction 0.36).
STICK_SLIP_RPM = 30.0
TEST = FollowSettings(members=12)


@pytest.fixture(scope="module")
def smooth():
    truth, est, follower = follow_case(Case(150.0, friction=0.26), DRILLING_S, 10.0, TEST)
    assert not truth.stick_slip  # the case is what it claims to be
    return truth, est, follower


@pytest.fixture(scope="module")
def stick_slip():
    truth, est, follower = follow_case(Case(STICK_SLIP_RPM, friction=0.26), DRILLING_S, 10.0, TEST)
    assert truth.stick_slip
    return truth, est, follower


def test_smooth_rotation_at_10_hz(smooth):
    truth, est, follower = smooth
    sc = score(truth, est, START_S)
    assert abs(sc.friction_est - sc.friction_true) <= 0.02, sc
    assert sc.friction_covered, sc
    assert not sc.est_stick_slip
    stats = follower.innovation_stats()
    assert 0.05 < stats["nis"] < 5.0, stats  # the filter's spread is consistent with its errors
    assert follower.inputs.report()["surface_torque"]["gaps"] == 1  # the 5-s dropout, seen and counted


def test_smooth_bit_speed_within_2_percent(smooth):
    truth, est, _ = smooth
    sc = score(truth, est, START_S)
    assert sc.bit_rms_fraction <= 0.02, sc


def test_stick_slip_at_10_hz(stick_slip):
    truth, est, _ = stick_slip
    sc = score(truth, est, START_S)
    assert abs(sc.friction_est - sc.friction_true) <= 0.02, sc
    assert sc.friction_covered, sc
    assert sc.est_stick_slip


#: The stick-slip cycle is chaotic: the truth's friction factor moved by 1e-10 (Case.trajectory), or any change of
#: the kernel at the rounding level, gives another trajectory of the same limit cycle, and the follower's error over one
#: trajectory moves with it (FOLLOW.md 1: 8.3-10.3 % over 14 of them, mean 9.4 %). The claim is the mean over
#: TRAJECTORIES of them, each within 11.5 %. Their bit speed comes from the waves, which do not depend on the
#: ensemble: 4 members give the 12 members' figures to four decimals, at a quarter of the cost.
TRAJECTORIES = 8


def test_stick_slip_bit_speed_within_10_percent(stick_slip):
    truth, est, _ = stick_slip
    fractions = [score(truth, est, START_S).bit_rms_fraction]
    for k in range(1, TRAJECTORIES):
        truth, est, _ = follow_case(Case(STICK_SLIP_RPM, friction=0.26).trajectory(k), DRILLING_S, 10.0,
                                    FollowSettings(members=4))
        assert truth.stick_slip
        fractions.append(score(truth, est, START_S).bit_rms_fraction)
    print("bit speed RMS error / rotary speed over the trajectories:", np.round(fractions, 4))
    assert np.mean(fractions) <= 0.10 and max(fractions) <= 0.115, fractions


def test_stick_slip_friction_at_1_hz(stick_slip):
    truth, _, _ = stick_slip
    _, est, _ = follow_case(Case(STICK_SLIP_RPM, friction=0.26), DRILLING_S, 1.0, TEST, truth=truth,
                            seed=1)
    sc = score(truth, est, START_S)
    assert abs(sc.friction_est - sc.friction_true) <= 0.02, sc
    assert sc.friction_covered, sc


def test_stick_slip_verdict_on_a_hidden_mix():
    """Ten cases of random inclination, rpm, WOB and friction; shortened runs (30 s of drilling, 6 members)."""
    cases = hidden_mix(10, seed=7)
    agree = []
    for i, case in enumerate(cases):
        truth, est, _ = follow_case(case, 30.0, 10.0, FollowSettings(members=6), seed=i)
        sc = score(truth, est, START_S)
        agree.append(sc.truth_stick_slip == sc.est_stick_slip)
    assert sum(agree) >= 9, list(zip(cases, agree))


def test_the_waves_need_the_smoother_lag_to_reach_the_bit():
    """A string whose torsional wave takes longer to the bit than follow.smoother_lag_s: the follower says so and
    publishes the ensemble's bit speed (and its verdicts), instead of none."""
    from drill_twin.follow.follower import RigFollower

    case = Case(150.0)
    f = RigFollower(case.model_config(), FollowSettings(members=4, smoother_lag_s=1.0))
    assert f.waves is None and "follow.smoother_lag_s = 1 s" in f.warnings[-1]
    assert RigFollower(case.model_config(), FollowSettings(members=4)).waves is not None  # 1.57 s < 2 s


def test_the_members_drill_with_the_measured_wob():
    """The rig's WOB (80 kN, on rig/wob with 2 % noise) where the model was set up at 20 kN: the members' bits take
    the measured WOB and the friction factor still comes out within 0.02."""
    from drill_twin.core import rotor as R
    from drill_twin.follow.follower import RigFollower
    from drill_twin.follow.synthetic import rig_samples, twin_truth

    truth_case, nominal = Case(80.0, wob_n=80e3), Case(80.0, wob_n=20e3)
    cfg = truth_case.truth_config()
    truth = twin_truth(cfg, START_S + 60.0)
    f = RigFollower(nominal.model_config(), FollowSettings(members=6))
    est = f.run(rig_samples(truth, 10.0, latency_s=0.2, wob_noise=0.02))
    sc = score(truth, est, START_S)
    wob = f.ensemble.U[:, R.U_WOB]
    print(f"members' WOB {wob.min():.0f}..{wob.max():.0f} N; {sc}")
    assert np.all(np.abs(wob - 80e3) <= 0.1 * 80e3)  # the last sample's, noise 2 %
    assert f.ensemble.profile_wob_n > 70e3  # the friction profiles were rebuilt at the measured WOB
    assert abs(sc.friction_est - sc.friction_true) <= 0.02, sc


def test_the_friction_from_a_trip_without_rotation():
    """The broomstick: the axial twin picks up 25 s and slacks off 30 s at 0.3 m/s with the rotary stopped (friction
    0.26 and the mud hidden; 1 % hook-load noise); the follower, set up with the nominal 0.30 and 1296 kg/m^3, takes
    nothing from the still rotary's torque and gets the open hole's factor from the pair's hook loads within 0.02,
    its band covering the truth. The pair's difference does not carry the unknown mud's buoyancy: one direction
    alone would be off by the 1.3 % of weight that 84 kg/m^3 of mud makes (FOLLOW.md 1)."""
    from drill_twin.core.params import Config
    from drill_twin.core.settings import replace_dotted
    from drill_twin.follow.follower import RigFollower
    from drill_twin.follow.synthetic import TRIP, trip_samples
    from drill_twin.follow.validation import HIDDEN_MUD

    cfg = replace_dotted(Config(), {**TRIP, "pipe.friction_cased": 0.26, "pipe.friction_open_hole": 0.26,
                                    **HIDDEN_MUD})
    samples, tr = trip_samples(cfg, [(0.0, 3.0), (-0.3, 25.0), (0.3, 30.0), (0.0, 12.0)])
    assert np.ptp(tr["bit_depth_m"]) > 3.0  # the bit moved both ways
    f = RigFollower(replace_dotted(Config(), {"drive.rotary_speed_rpm": 0.0}), FollowSettings(members=12))
    est = f.run(samples)
    mu, sd = est[-1].friction[-1], est[-1].friction_std[-1]
    print(f"trip: open hole {mu:.4f} ± {2 * sd:.4f} (truth 0.26); pairs {f.tripping.pairs}, "
          f"phase means {f.tripping.means}, still torques {f.still_torques}")
    assert f.tripping.pairs == 1 and f.updates == 0  # the still rotary's torque was not assimilated
    assert abs(mu - 0.26) <= 0.02 and abs(mu - 0.26) <= 2 * sd
    before = [e.friction[-1] for e in est if e.t_s < 55.0]
    assert max(abs(m - 0.30) for m in before) < 0.03  # before the pair: the prior (random walk only)
