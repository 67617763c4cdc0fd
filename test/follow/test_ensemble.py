"""The ensemble's pieces against closed forms: friction per unit factor, the quasi-static twist, the shrinkage, the
scalar EAKF update, and the refusal of what the follower cannot model."""
from __future__ import annotations

import numpy as np
import pytest

from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.coupling import element_friction
from drill_twin.core.errors import ParameterError
from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.core.simulator import Simulator
from drill_twin.core.steady import steady_state
from drill_twin.follow.ensemble import (Ensemble, friction_intervals, model_config, shrinkage, twist_per_friction,
                                        unit_profiles)
from drill_twin.follow.settings import FollowSettings

SMALL = FollowSettings(members=8, model_elements=20, friction_max=0.5)


def test_element_friction_is_the_factor_times_the_unit_profile():
    cfg = model_config(Config(), SMALL)
    unit = unit_profiles(cfg, friction_intervals(cfg))
    for mu in (0.15, 0.3, 0.45):
        c = replace_dotted(cfg, {"pipe.friction_cased": mu, "pipe.friction_open_hole": mu})
        np.testing.assert_allclose(mu * unit.sum(axis=0), element_friction(c, c.bit.wob_n), rtol=1e-12, atol=1e-9)


def test_quasi_static_twist_matches_the_kernels_steady_state():
    """Two steady states of the same string at mu and mu + 0.05 differ in their angles by 0.05 x the twist."""
    cfg = model_config(replace_dotted(Config(), {"drive.rotary_speed_rpm": 120.0}), SMALL)
    unit = unit_profiles(cfg, friction_intervals(cfg))
    angles = []
    for mu in (0.25, 0.30):
        sim = Simulator(replace_dotted(cfg, {"pipe.friction_cased": mu, "pipe.friction_open_hole": mu, "sim.initial_state": "rest"}))
        s, u, p, _ = sim.kernel_arrays()
        st = steady_state(p, u, s)
        n = int(p[R.P_NEL])
        angles.append(np.append(st[R.N_STATE:R.N_STATE + n], st[R.S_PHI]) - st[R.S_TD])
    k = p[D.offsets(n)[1]:D.offsets(n)[1] + n + 1]
    twist = twist_per_friction(unit, k).sum(axis=0)  # both intervals' factors moved together
    np.testing.assert_allclose(angles[1] - angles[0], 0.05 * twist, rtol=2e-3, atol=1e-6)


def test_shrinkage_drops_noise_level_correlations():
    r2 = np.array([0.0, 0.05, 2.0 / 24, 0.3, 1.0])
    f = shrinkage(r2, 24)
    assert f[0] == f[1] == f[2] == 0.0 and 0.0 < f[3] < 1.0 and f[4] == pytest.approx(1.0)


def test_one_update_pulls_the_friction_toward_a_consistent_torque():
    cfg = replace_dotted(Config(), {"drive.rotary_speed_rpm": 120.0, "pipe.friction_cased": 0.3, "pipe.friction_open_hole": 0.3})
    ens = Ensemble(cfg, SMALL, 0.0, 4 * np.pi)
    ens.predict(0.5, 4 * np.pi)
    mu0 = ens.mu[:, -1].copy()  # the open hole's (the cased hole above the shoe is vertical: not observed)
    torque = ens.O[:, R.O_TSURF].copy()
    # the torque of the member with the lowest friction: the update must lower the mean friction
    target = float(torque[np.argmin(mu0)])
    inn = ens.update(target)
    assert inn.predicted_n_m == pytest.approx(float(torque.mean()))
    assert ens.mu[:, -1].mean() < mu0.mean()
    assert np.all(ens.mu[:, 0] == 0.3) and not ens.observed[0] and ens.observed[-1]  # the cased: its prior
    assert np.all(np.isfinite(ens.S)) and np.all(ens.mu >= SMALL.friction_min)


@pytest.mark.parametrize("dotted,match", [({"string.model": "lumped"}, "string.model"),
                                          ({"pipe.torque_loss_n_m": 5000.0}, "torque_loss"),
                                          ({"well.survey": ""}, "survey")])
def test_what_the_follower_cannot_model_is_refused(dotted, match):
    with pytest.raises(ParameterError, match=match):
        model_config(replace_dotted(Config(), dotted), SMALL)


def test_friction_max_is_capped_where_rk4_would_be_unstable():
    s = FollowSettings(members=4, model_elements=25, friction_max=1.5)
    ens = Ensemble(Config(), s, 0.0, 0.0)
    assert 0.2 < ens.friction_max < 1.5 and ens.mu.max() <= ens.friction_max
    both = ("pipe.friction_cased", "pipe.friction_open_hole")
    Simulator(replace_dotted(ens.cfg, dict.fromkeys(both, ens.friction_max)))  # stable: no error
    # beyond the cap: the regularised law's friction ramp made RK4 unstable (dt_s); the true-stick law (issue 17)
    # has no ramp, so the cap is the factors' own range [0, 1]
    with pytest.raises(ParameterError, match=r"dt_s|\[0, 1\]"):
        Simulator(replace_dotted(ens.cfg, dict.fromkeys(both, ens.friction_max + 0.01)))


def test_the_measured_wob_is_imposed_at_the_members_bit():
    """rig/wob: every member's bit takes it; beyond WOB_PROFILE_TOL_N from the profiles' WOB the friction profiles
    are those of the torque-drag at the measured WOB, and a member turning steadily at the old WOB is moved to the
    steady state of the new one (the quasi-static twist), not kicked into an oscillation."""
    from drill_twin.follow.ensemble import WOB_PROFILE_TOL_N

    cfg = model_config(replace_dotted(Config(), {"drive.rotary_speed_rpm": 120.0}), SMALL)
    ens = Ensemble(cfg, SMALL, 0.0, 120.0 * np.pi / 30.0)
    unit0 = ens.unit.copy()
    ens.set_wob(cfg.bit.wob_n + 0.5 * WOB_PROFILE_TOL_N)  # within the tolerance: the bit's load only
    assert np.all(ens.U[:, R.U_WOB] == cfg.bit.wob_n + 0.5 * WOB_PROFILE_TOL_N)
    np.testing.assert_array_equal(ens.unit, unit0)
    wob = cfg.bit.wob_n + 40e3
    ens.set_wob(wob)
    assert np.all(ens.U[:, R.U_WOB] == wob) and ens.profile_wob_n == wob
    np.testing.assert_allclose(ens.unit, unit_profiles(cfg, ens.intervals, wob), rtol=1e-12)
    assert not np.allclose(ens.unit, unit0, rtol=1e-3)  # the string's tension, hence its wall forces, changed
    # member 0 against the kernel's own steady state at the new WOB and its friction factor: the pipe's twist
    s, u, p = ens.S[0].copy(), ens.U[0].copy(), ens.P[0].copy()
    st = steady_state(p, u, s)
    n = ens.n_el
    twist = lambda x: x[R.N_STATE:R.N_STATE + n] - x[R.S_TD]  # noqa: E731 (the angles below the top drive)
    moved = np.abs(twist(s) - twist(st)).max()
    print(f"member 0 after the WOB step: {moved:.2e} rad from its steady twist (total {np.abs(twist(st)).max():.2f})")
    assert moved < 2e-3 * np.abs(twist(st)).max()


def test_the_trip_observer_pairs_a_pick_up_with_a_recent_slack_off():
    """Phases from the bit depth's rate with the rotary still: a pick-up then a slack-off make one pair (measured
    difference of their means); a turning string makes none; a slack-off long after the pick-up makes none."""
    from drill_twin.follow.tripping import TrippingObserver

    def trip(observer, t0, rate, seconds, hook, speed=0.0):
        pairs = []
        for k in range(int(seconds * 10)):
            t = t0 + 0.1 * k
            observer.add_depth(t, 5000.0 + rate * (t - t0))
            pair = observer.add_hook(t, hook, speed)
            if pair is not None:
                pairs.append(pair)
        return pairs

    s = FollowSettings(trip_pair_max_s=100.0)
    ob = TrippingObserver(model_config(Config(), s), s, 0.02, 0.6, split=True)
    assert trip(ob, 0.0, -0.3, 10.0, 2.0e6) == []  # picking up: one phase, no pair yet
    pairs = trip(ob, 10.0, 0.3, 10.0, 1.5e6) + trip(ob, 20.0, 0.0, 2.0, 1.7e6)  # slack off, then stand
    assert ob.samples["pick_up"] > 80 and ob.samples["slack_off"] > 80
    assert len(pairs) == 1 and pairs[0][0] == pytest.approx(0.5e6) and 0.0 < pairs[0][1] < 0.01 * 0.5e6
    assert trip(ob, 30.0, -0.3, 10.0, 2.0e6, speed=5.0) == [] and ob.direction == ""  # turning: not a trip
    ob2 = TrippingObserver(model_config(Config(), s), s, 0.02, 0.6, split=True)
    late = trip(ob2, 0.0, -0.3, 10.0, 2.0e6) + trip(ob2, 10.0, 0.0, 200.0, 1.7e6) + trip(ob2, 210.0, 0.3, 10.0, 1.5e6)
    assert late + trip(ob2, 220.0, 0.0, 2.0, 1.7e6) == [] and ob2.pairs == 0  # 200 s apart, more than 100 s
    h = ob.drag_difference(np.array([0.2, 0.3]))
    assert 0.0 < h[0] < h[1]  # the drag grows with the factor
