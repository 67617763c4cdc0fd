"""The axial string lengthens as the bit drills (docs/MODEL.md 9.8): the pipe drilled is added at the top, the
geometry follows the bit depth, and the state carries over. Each assertion compares with a string built at the
longer length from the start, or with the same run on a string that keeps its length."""
from __future__ import annotations

import numpy as np
import pytest

from drill_twin.core import axial as AX
from drill_twin.core import axial_string as AXS
from drill_twin.core.errors import ParameterError
from drill_twin.core import rotor as R
from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted
from drill_twin.core.simulator import Simulator

#: Rotating off bottom: the rotation takes the axial drag off (the wall friction acts against the resultant
#: sliding velocity, so the axial share fades as the block stops, and it damps the axial waves that the block's
#: start and stop excite), N = 50 (100-m elements: 50 m of added pipe is half an element, so the carried-over
#: fields are interpolated).
HANG = {"string.scheme": "chain", "string.elements": 50, "hoist.mode": "block_velocity", "bit.model": "rgd",
        "bit.wob_n": 0.0, "drive.rotary_speed_rpm": 120.0, "sim.initial_state": "off_bottom",
        "sim.spinup_s": 2.0, "sim.off_bottom_s": 0.0, "sim.wob_ramp_s": 0.0, "pipe.static_friction_ratio": 1.0,
        "hoist.max_block_accel_m_s2": 0.2, "hoist.off_bottom_clearance_m": 51.0}


def config(**dotted) -> Config:
    return replace_dotted(Config(), dotted)


def _mean(sim: Simulator, seconds: float) -> dict:
    rows = []
    for _ in range(int(seconds / 0.01)):
        assert sim.step(10).ok
        snap = sim.snapshot()
        rows.append((snap.outputs[R.O_HOOK], snap["surface_torque_n_m"], snap["bit_depth_m"]))
    hook, torque, depth = np.mean(rows, axis=0)
    return {"hook": hook, "torque": torque, "depth": depth, "tension": AXS.element_tensions_n(
        sim.snapshot().axial, sim._ax)}


@pytest.fixture(scope="module", params=("chain", "characteristics"))
def lowered_and_lengthened(request):
    """A 4950-m string lowered 50 m (its bit 51 m above the bottom at the start), then lengthened by 50 m,
    beside one built 5000 m long with its bit where the first one's is (51 m above a hole bottom at 5000 m): the
    same string in the same place (the geometry is the survey's at the unstretched string's coordinates, 9.6)."""
    hang = {**HANG, "string.scheme": request.param}
    short = Simulator(config(**hang, **{"pipe.length_m": 4950.0}))
    assert short.step(2000).ok  # spun up
    short.set_commands(block_velocity_m_s=1.0)
    assert short.step(50_000).ok  # 50 s at 1 m/s, 5-s ramps of the drawworks at each end
    short.set_commands(block_velocity_m_s=0.0)
    moved = short.snapshot()["block_position_m"]
    assert short.step(int((50.0 - moved) / 1.0 * 1000)).ok  # the rest of the 50 m (the ramp's 2.5 m)
    short.set_commands(block_velocity_m_s=0.0)
    assert short.step(4000).ok  # still
    hanging = _mean(short, 2.0)
    before = short.snapshot()
    short._lengthen(before["block_position_m"])  # as the drilling would once the hole is that much deeper
    after = short.snapshot()
    assert short.step(3000).ok  # the carried-over state is not quite at rest in the new geometry: 3 s to settle
    long = Simulator(config(**hang, **{"pipe.length_m": 5000.0}))
    assert long.step(9000).ok
    return {"before": before, "after": after, "hanging": hanging, "settled": _mean(short, 2.0), "ref": _mean(long, 2.0),
            "sim": short, "long": long}


def test_a_lengthened_string_hangs_as_one_built_that_long(lowered_and_lengthened):
    c = lowered_and_lengthened
    before, after, settled, ref = c["before"], c["after"], c["settled"], c["ref"]
    print(f"hook: before {c['hanging']['hook']:.0f} N, right after {after.outputs[R.O_HOOK]:.0f} N, settled "
          f"{settled['hook']:.0f} N, built 5000 m long {ref['hook']:.0f} N; bit depth {after['bit_depth_m']:.4f} "
          f"/ {ref['depth']:.4f} m")
    assert after["bit_depth_m"] == pytest.approx(before["bit_depth_m"], abs=1e-9)  # the bit does not move
    assert after["hole_depth_m"] == pytest.approx(before["hole_depth_m"], abs=1e-9)
    assert after["block_position_m"] == pytest.approx(before["block_position_m"], abs=1e-9)
    assert after["bit_depth_m"] == pytest.approx(ref["depth"], abs=0.05)
    # the longer string's constants and geometry (masses, springs, weight along the hole, wall-force geometry,
    # friction intervals) are those of a string built that long: the wall forces follow the pipe
    got, want = c["sim"]._ax, c["long"]._ax
    for name in ("mass_kg", "stiffness_n_m", "gravity_n", "tangent_change_sq", "tangent_change_dot_load",
                 "load_sq", "friction"):
        w = np.asarray(getattr(want, name))
        np.testing.assert_allclose(getattr(got, name), w, rtol=1e-9, atol=1e-9 * np.max(np.abs(w)), err_msg=name)
    # 50 m of pipe (10 kN along this hole, 0.6 % of the hook load): the hook takes it at once, and the string
    # stays where it hangs
    assert abs(c["hanging"]["hook"] - ref["hook"]) > 0.004 * ref["hook"]
    assert settled["hook"] == pytest.approx(ref["hook"], rel=2e-4)
    assert np.max(np.abs(settled["tension"] - ref["tension"])) < 1e-3 * ref["hook"]
    # the top torque carries over (the added pipe twisted by it)
    assert after["surface_torque_n_m"] == pytest.approx(before["surface_torque_n_m"], rel=1e-9)


def test_a_lengthened_state_resumes_exactly_and_reset_restores_the_configured_string(lowered_and_lengthened):
    sim = lowered_and_lengthened["sim"]
    snap = sim.snapshot()
    twin = Simulator(sim.config)
    twin.set_state(snap.kernel_state, t_s=snap.t_s, control=snap.control)
    assert twin._el.length_m == sim._el.length_m
    assert sim.step(1000).ok and twin.step(1000).ok
    assert np.array_equal(twin.snapshot().kernel_state, sim.snapshot().kernel_state)
    absurd = snap.kernel_state.copy()
    absurd[-AX.N_AX_TAIL + AX.AT_ADDED] = 1e6  # a damaged or forged checkpoint: refused, the state kept
    with pytest.raises(ParameterError, match=r"added pipe length in \[0, 15050\] m"):
        twin.set_state(absurd)
    assert np.array_equal(twin.snapshot().kernel_state, sim.snapshot().kernel_state)
    twin.reset()
    assert twin._el.length_m * twin.config.string.elements == pytest.approx(4950.0)
    assert AXS.added_pipe_m(twin.snapshot().axial) == 0.0


DRILL = {"string.scheme": "chain", "string.elements": 50, "hoist.mode": "autodriller", "bit.model": "rgd",
         "bit.wob_n": 60e3, "sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0, "drive.mode": "speed",
         "bit.rock_strength_pa": 20e6, "hoist.rop_window_s": 3.0}


def _drill(every_m: float, scheme: str = "chain") -> tuple[Simulator, np.ndarray]:
    sim = Simulator(config(**{**DRILL, "hoist.lengthen_every_m": every_m, "string.scheme": scheme}))
    rows = []
    for _ in range(140):  # 14 s: about 0.2 m at 50 m/h
        assert sim.step(100).ok
        s = sim.snapshot()
        rows.append((s["hole_depth_m"], s["block_position_m"], s.outputs[R.O_WOB], s["rop_m_s"],
                     s["bit_torque_n_m"], s.outputs[R.O_HOOK]))
    return sim, np.array(rows)


@pytest.mark.parametrize("scheme", ("chain", "characteristics"))
def test_drilling_lengthens_the_string_without_disturbing_the_drilling(scheme):
    sim, rows = _drill(0.05, scheme)
    fixed, ref = _drill(0.0, scheme)
    added = AXS.added_pipe_m(sim.snapshot().axial)
    hole = rows[-1, 0]
    length = sim._el.length_m * sim.config.string.elements
    print(f"drilled {hole - 5000.0:.3f} m, pipe added {added:.3f} m; last 4 s: WOB {rows[-40:, 2].mean():.0f} / "
          f"{ref[-40:, 2].mean():.0f} N, ROP {rows[-40:, 3].mean() * 3600:.2f} / {ref[-40:, 3].mean() * 3600:.2f} m/h, "
          f"TOB {rows[-40:, 4].mean():.0f} / {ref[-40:, 4].mean():.0f} N m")
    assert added >= 0.1 and length == pytest.approx(5000.0 + added)  # it lengthened (twice or more)
    assert 0.0 <= hole - length < 0.05 + 0.01  # by the hole drilled, every 0.05 m
    assert AXS.added_pipe_m(fixed.snapshot().axial) == 0.0
    # continuous depths and block: no 0.1-s sample jumps by more than three times the mean advance
    for col in (0, 1):
        steps = np.abs(np.diff(rows[:, col]))
        assert steps.max() < 3.0 * steps.mean() + 1e-5, (col, steps.max(), steps.mean())
    # the same drilling as on the string that keeps its length (0.2 m on 5000 m changes nothing measurable)
    for col in (2, 3, 4):
        assert rows[-40:, col].mean() == pytest.approx(ref[-40:, col].mean(), rel=0.01)


def test_an_offline_run_reports_what_it_drilled():
    from drill_twin.offline import run_offline

    cfg = config(**{**DRILL, "string.elements": 20, "sim.initial_state": "off_bottom", "hoist.lengthen_every_m": 0.05,
                    "sim.output_rate_hz": 10.0})
    res = run_offline(cfg, 40.0, keep=False)
    s = res.summary()
    print({k: s[k] for k in ("bit_depth_m", "hole_depth_m", "drilled_m", "mean_rop_m_s", "rop_m_s", "string_added_m")})
    assert s["hole_depth_m"] == pytest.approx(cfg.pipe.length_m + s["drilled_m"], abs=1e-9)  # from a 5000-m hole
    assert s["drilled_m"] > 0.1 and s["mean_rop_m_s"] == pytest.approx(s["drilled_m"] / 40.0)
    assert s["drilled_m"] - 0.05 <= s["string_added_m"] <= s["drilled_m"]  # lengthened every 0.05 m
    assert 0.0 <= s["hole_depth_m"] - s["bit_depth_m"] < 0.01 and s["bit_wob_n"] > 0.0  # on bottom, cutting
    torsional = config(**{**TORSIONAL_MODEL, "string.elements": 20})  # no axial string: no drilling to report
    assert "hole_depth_m" not in run_offline(torsional, 1.0, keep=False).summary()
