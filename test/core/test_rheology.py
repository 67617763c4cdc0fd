"""Mud rheology (MODEL.md 7.3): the Couette torque of each law against its closed form, the driller's units, the
flow-regime check and the presets."""
from __future__ import annotations

import math

import numpy as np
import pytest

from drill_twin.config_io import load_config
from drill_twin.core import rheology as H
from drill_twin.core.errors import ParameterError
from drill_twin.core.muds import MUD_PRESETS, mud_settings
from drill_twin.core.params import TORSIONAL_MODEL
from drill_twin.core.simulator import Simulator
from drill_twin.core.units import CP_PA_S, LBF_100FT2_PA, PPG_KG_M3, to_si

A, B = 0.127 / 2, 0.2413 / 2  # 5-in pipe in an 8.5-in hole [m]


def reiner_riwlin_speed(torque_per_m: float, mu_p: float, tau_y: float) -> float:
    """Closed form w(T') of Bingham Couette flow (Reiner-Riwlin; the plug where the stress is below tau_y)."""
    r_p = math.sqrt(torque_per_m / (2 * math.pi * tau_y))
    r_out = min(B, r_p)
    return (torque_per_m / (4 * math.pi * mu_p) * (1 / A**2 - 1 / r_out**2)
            - tau_y / mu_p * math.log(r_out / A))


def test_newtonian_is_the_exact_couette_torque():
    for mu, w in ((0.2, 10.47), (0.02, 0.3), (1.5, 25.0)):
        exact = 4 * math.pi * mu * w * A**2 * B**2 / (B**2 - A**2)
        assert H.per_length(w, A, B, H.NEWTONIAN, mu, 0.0, 1.0) == pytest.approx(exact, rel=1e-12)
        assert H.bingham_per_length(w, A, B, mu, 0.0) == pytest.approx(exact, rel=1e-9)
        assert H.couette_per_length(mu, A, B) * w == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("mu_p, tau_y", [(0.025, 7.2), (0.015, 4.79), (0.04, 14.4)])
def test_bingham_torque_speed_curve_is_reiner_riwlin_on_both_branches(mu_p, tau_y):
    t_yield = 2 * math.pi * A**2 * tau_y  # T' at which the mud at the pipe starts to shear
    t_full = 2 * math.pi * B**2 * tau_y  # T' at which the whole gap shears (no plug)
    torques = np.concatenate([t_yield * (1 + np.geomspace(1e-6, 1, 30)) , t_full * np.geomspace(1.0001, 50, 30)])
    plug = no_plug = 0
    for tq in torques:
        w = reiner_riwlin_speed(tq, mu_p, tau_y)
        assert H.bingham_per_length(w, A, B, mu_p, tau_y) == pytest.approx(tq, rel=1e-9)
        plug += tq < t_full
        no_plug += tq > t_full
    assert plug >= 25 and no_plug >= 25
    # the yield stress gives a torque that does not vanish at low speed
    assert H.bingham_per_length(1e-9, A, B, mu_p, tau_y) == pytest.approx(t_yield, rel=1e-3)


def test_herschel_bulkley_with_n_1_is_bingham_and_without_yield_a_power_law():
    for w in (1e-4, 0.05, 1.0, 10.0, 30.0):
        bing = H.bingham_per_length(w, A, B, 0.025, 7.2)
        assert H.hb_per_length(w, A, B, 0.025, 7.2, 1.0) == pytest.approx(bing, rel=1e-9)
        # power law, no yield: w = n/(2 ... ) closed form  w = (n/2) (T'/(2 pi K))^(1/n) (a^(-2/n) - b^(-2/n))
        k, n = 0.45, 0.75
        tq = H.hb_per_length(w, A, B, k, 0.0, n)
        back = n / 2 * (tq / (2 * math.pi * k)) ** (1 / n) * (A ** (-2 / n) - B ** (-2 / n))
        assert back == pytest.approx(w, rel=1e-9)


def test_driller_units_convert_with_the_published_factors():
    assert PPG_KG_M3 == pytest.approx(119.826427, rel=1e-8)  # 1 lb/US gal
    assert CP_PA_S == 1e-3
    assert LBF_100FT2_PA == pytest.approx(0.4788026, rel=1e-6)
    assert to_si("10 ppg", "kg/m^3") == pytest.approx(1198.26427, rel=1e-8)
    assert to_si("25 cP", "Pa*s") == pytest.approx(0.025)
    assert to_si("15 lbf/100ft2", "Pa") == pytest.approx(7.182039, rel=1e-6)
    assert to_si("15", "Pa") is None and to_si("15 ppg", "Pa") is None
    cfg = load_config(overrides={"well.mud_density_kg_m3": "10.8 ppg", "fluid.plastic_viscosity_pa_s": "30 cP",
                                 "fluid.yield_point_pa": "20 lbf/100ft2", "fluid.rheology": "bingham"})
    assert cfg.well.mud_density_kg_m3 == pytest.approx(10.8 * 119.826427, rel=1e-8)
    assert cfg.fluid.plastic_viscosity_pa_s == pytest.approx(0.030)
    assert cfg.fluid.yield_point_pa == pytest.approx(20 * 0.4788026, rel=1e-6)
    with pytest.raises(ParameterError, match="ppg"):
        load_config(overrides={"well.mud_density_kg_m3": "10.8 furlongs"})


def test_the_flow_regime_of_table1_mud_is_outside_the_laminar_range():
    cfg = load_config()
    r = H.flow_regime(cfg, 150 * math.pi / 30)
    nu = 0.2 / 1296.0
    d = B - A
    assert r["taylor_number"] == pytest.approx((150 * math.pi / 30) ** 2 * A * d**3 / nu**2, rel=1e-12)
    assert r["taylor_number"] > 1e5 and not r["laminar"]
    slow = H.flow_regime(cfg, 0.05)
    assert slow["laminar"]


@pytest.mark.parametrize("name", sorted(MUD_PRESETS))
def test_presets_load_and_run(name):
    cfg = load_config(overrides={**mud_settings(name), "string.elements": 20, "sim.initial_state": "rest"})
    assert cfg.fluid.rheology == MUD_PRESETS[name]["fluid.rheology"]
    sim = Simulator(cfg)
    assert sim.step(2000).ok
    snap = sim.snapshot()
    assert np.isfinite(snap.state).all()
    with pytest.raises(ParameterError, match="--mud"):
        mud_settings("mayonnaise")


def test_steady_surface_torque_carries_the_bingham_mud_along_pipe_and_collars():
    """Steady rotation, no pipe friction, no WOB: the surface torque is the Reiner-Riwlin torque of the mud on the
    5000 m of pipe and the 20 m of collars plus the wall's friction torque."""
    cfg = load_config(overrides={**TORSIONAL_MODEL, "sim.initial_state": "steady", "drive.rotary_speed_rpm": 30.0,
                                 "string.elements": 20, "well.survey": "", "pipe.torque_loss_n_m": 0.0,
                                 "bit.wob_n": 0.0, **mud_settings("wbm_light")})
    snap = Simulator(cfg).snapshot()
    w, f = math.pi, cfg.fluid
    pipe = H.bingham_per_length(w, A, B, f.plastic_viscosity_pa_s, f.yield_point_pa) * cfg.pipe.length_m
    collars = H.bingham_per_length(w, cfg.bha.collar_od_m / 2, B, f.plastic_viscosity_pa_s,
                                   f.yield_point_pa) * cfg.bha.length_m
    assert pipe > 2 * H.couette_per_length(f.plastic_viscosity_pa_s, A, B) * w * cfg.pipe.length_m  # the yield
    assert snap["surface_torque_n_m"] == pytest.approx(pipe + collars + snap["wall_torque_n_m"], rel=1e-6)
