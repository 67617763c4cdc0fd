"""Every rejection rule of validate(), and the one-definition settings machinery."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest

from drill_twin.core.equivalent import critical_wob_n, equivalent
from drill_twin.core.errors import ParameterError
from drill_twin.core.validation import validate
from drill_twin.core.settings import flatten, replace_dotted
from drill_twin.core.simulator import Simulator

from core_helpers import make_config


@pytest.mark.parametrize("key", ["bha.length_m", "bha.collar_od_m", "pipe.length_m", "bit.wob_n",
                                 "contact.stiffness_n_m", "well.inclination_deg"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(key, bad):
    with pytest.raises(ParameterError) as ei:
        make_config(**{key: bad})
    assert key in str(ei.value) and "finite" in str(ei.value)


@pytest.mark.parametrize("key", ["bha.length_m", "bha.collar_od_m", "bha.collar_id_m", "pipe.length_m",
                                 "pipe.od_m", "pipe.id_m", "well.hole_diameter_m", "pipe.tool_joint_od_m"])
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_lengths_rejected(key, bad):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        make_config(**{key: bad})


@pytest.mark.parametrize("key", ["bha.density_kg_m3", "pipe.density_kg_m3", "contact.stiffness_n_m",
                                 "bha.youngs_modulus_pa", "pipe.shear_modulus_pa"])
def test_non_positive_density_and_stiffness_rejected(key):
    for bad in (0.0, -5.0):
        with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
            make_config(**{key: bad})


def test_inner_diameter_must_be_below_outer():
    with pytest.raises(ParameterError, match=r"bha\.collar_id_m.*< bha\.collar_od_m"):
        validate(make_config(**{"bha.collar_id_m": 0.1778}))
    with pytest.raises(ParameterError, match=r"pipe\.id_m"):
        validate(make_config(**{"pipe.id_m": 0.2}))


def test_hole_must_be_larger_than_collar():
    for dz in (0.1778, 0.15):
        with pytest.raises(ParameterError, match=r"well\.hole_diameter_m.*clearance"):
            validate(make_config(**{"well.hole_diameter_m": dz}))


@pytest.mark.parametrize("inc", [-0.1, 90.5, 120.0])
def test_inclination_outside_0_90_rejected(inc):
    with pytest.raises(ParameterError, match=r"well\.inclination_deg.*\[0, 90\]"):
        make_config(**{"well.inclination_deg": inc})


def test_wob_at_buckling_rejected_with_critical_value():
    cfg = make_config()
    crit = critical_wob_n(cfg)
    eq = equivalent(cfg)
    assert 2.0e5 < crit < eq.kr0 / eq.kr_wob  # bit torque lowers it below the pure-WOB 241 kN
    for wob in (crit, crit * 1.01):
        with pytest.raises(ParameterError) as ei:
            validate(make_config(**{"bit.wob_n": wob}))
        assert "bit.wob_n" in str(ei.value) and f"{crit:.0f}" in str(ei.value)
    validate(make_config(**{"bit.wob_n": crit * 0.99}))


def test_unknown_key_and_bad_type_named():
    with pytest.raises(ParameterError, match=r"bha\.lenght_m.*unknown"):
        replace_dotted(make_config(), {"bha.lenght_m": 3.0})
    with pytest.raises(ParameterError, match=r"bit\.wob_n"):
        replace_dotted(make_config(), {"bit.wob_n": "lots"})
    with pytest.raises(ParameterError, match=r"drive\.mode.*'speed'"):
        replace_dotted(make_config(), {"drive.mode": "warp"})


def test_step_too_large_for_contact_spring():
    with pytest.raises(ParameterError, match=r"sim\.dt_s"):
        Simulator(make_config(**{"contact.stiffness_n_m": 1e10, "sim.dt_s": 5e-3}))


@pytest.mark.parametrize("overrides,reason", [
    ({"contact.damping_n_s_m": 1e8}, "wall contact"),
    ({"drive.mode": "pi", "drive.inertia_kg_m2": 1e-6, "drive.pi_kp_n_m_s_rad": 1e7, "drive.pi_ki_n_m_rad": 1e7},
     "top drive"),
    ({"drive.mode": "torque", "drive.inertia_kg_m2": 1e-6}, "top drive"),
    ({"string.model": "distributed", "string.elements": 500, "pipe.length_m": 1000.0, "well.survey": "auto",
      "well.inclination_deg": 25.0}, "pipe elements"),
])
def test_unstable_combinations_are_rejected_up_front_with_the_reason(overrides, reason):
    # issue 12, item 8: these passed validation and then faulted at the first steps
    with pytest.raises(ParameterError, match=rf"sim\.dt_s.*{reason}.*unstable"):
        Simulator(make_config(**overrides))


def test_the_shipped_configurations_pass_the_stability_check():
    for model in ("distributed", "lumped"):
        for mode in ("speed", "torque", "pi"):
            assert Simulator(make_config(**{"string.model": model, "drive.mode": mode})).step(100).ok


def test_setpoints_checked_and_last_good_kept():
    sim = Simulator(make_config())
    before = sim.commands
    for kwargs in ({"rotary_speed_rad_s": math.nan}, {"rotary_speed_rad_s": -1.0},
                   {"rotary_speed_rad_s": 1e4}, {"wob_n": math.inf}, {"wob_n": -10.0}, {"wob_n": 1e7}):
        with pytest.raises(ParameterError):
            sim.set_commands(**kwargs)
        assert (sim.commands == before).all()


def test_flatten_covers_every_group():
    keys = flatten(make_config())
    for group in ("bha.", "pipe.", "well.", "contact.", "bit.", "drive.", "sim."):
        assert any(k.startswith(group) for k in keys)


def test_core_imports_without_rclpy():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['std_msgs'] = None;"
            "import drill_twin.core.simulator, drill_twin.core.params, drill_twin.core.equivalent;"
            "import drill_twin.core as c; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_the_lumped_model_keeps_the_regularised_law_with_a_clear_error():
    from drill_twin.config_io import load_config
    from drill_twin.core.errors import ParameterError
    from drill_twin.core.params import TORSIONAL_MODEL

    lumped = {**TORSIONAL_MODEL, "string.model": "lumped"}  # (the lumped model has no axial string either)
    with pytest.raises(ParameterError, match=r"contact.friction_model = 'karnopp'.*'regularised' with string.model"):
        load_config(overrides=lumped)
    cfg = load_config(overrides={**lumped, "contact.friction_model": "regularised"})
    assert cfg.string.model == "lumped"


def test_older_logs_get_the_keys_of_their_time():
    from drill_twin.core.params import legacy_keys

    old = {"pipe.friction_coeff": 0.35, "contact.critical_velocity_m_s": 0.03, "string.model": "distributed"}
    filled = legacy_keys(old)
    assert filled["pipe.friction_open_hole"] == filled["pipe.friction_cased"] == 0.35
    assert filled["pipe.weakening_speed_m_s"] == 0.03 and filled["contact.friction_model"] == "regularised"
    assert filled["well.casing_shoe_md_m"] == 0.0 and "string.model" not in filled
