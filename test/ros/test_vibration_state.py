"""vibration/state carries evidence: not_evaluated when nothing turned, settled once two windows agree, no 'nan'."""
from __future__ import annotations

from drill_twin.core.simulator import Simulator
from drill_twin.ros import conversions as C

from ros_helpers import twin_config

STAMP = C.stamp_from_ns(1_000_000_000)


def kv(msg):
    return {v.key: v.value for v in msg.status[0].values}


def state_after(seconds: float, **dotted):
    sim = Simulator(twin_config(**dotted))
    sim.step(int(round(seconds / sim.config.sim.dt_s)))
    return C.vibration_state(sim.snapshot(), sim.vibration(), "w", STAMP)


def test_a_stopped_top_drive_is_not_evaluated_and_says_so():
    msg = state_after(25.0, **{"drive.rotary_speed_rpm": 0.0})
    values = kv(msg)
    assert msg.status[0].message == "not_evaluated" and values["regime"] == "not_evaluated"
    assert values["settled"] == "false"  # only one window so far
    assert all(v.value.lower() != "nan" for v in msg.status[0].values)


def test_settled_flag_once_the_last_two_windows_agree():
    values = kv(state_after(45.0, **{"sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0}))
    assert values["regime"] == "normal" and values["settled"] == "true"


def test_five_rpm_is_stick_slip_on_the_topic():
    values = kv(state_after(30.0, **{"drive.rotary_speed_rpm": 5.0}))
    assert values["regime"] == "stick_slip" and float(values["stick_time_fraction"]) >= 0.5
