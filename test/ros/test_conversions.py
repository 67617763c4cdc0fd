"""conversions (snapshot -> messages) and params_bridge (settings -> descriptors): pure functions, no ROS graph."""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message, serialize_message

from drill_twin.core import axial_string as AXS
from drill_twin.core import distributed as D
from drill_twin.core import rotor as R
from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import iter_settings, replace_dotted
from drill_twin.core.simulator import Simulator, Snapshot
from drill_twin.ros import conversions as C
from drill_twin.ros.params_bridge import NodeSettings, apply_parameters, descriptor_for, params_file_hint

from ros_helpers import all_finite, twin_config

STAMP = C.stamp_from_ns(1_234_567_890_123)


@pytest.fixture(scope="module")
def snap():
    sim = Simulator(twin_config())
    sim.step(500)
    return sim.snapshot()


def metrics(**kw):
    m = {"regime": "normal", "severity": 0.25, "stuck_fraction": 0.0, "whirl": "forward",
         "whirl_rate_rad_s": 3.5, "low_impacts_per_min": 1.0, "high_impacts_per_min": 2.0}
    m.update(kw)
    return m


def kv(msg):
    return {v.key: v.value for v in msg.status[0].values}


def test_topic_contract():
    assert [(t, C.type_name(m)) for t, m in C.TOPICS] == [
        ("bha/lateral_position", "geometry_msgs/msg/PointStamped"),
        ("bha/velocity", "geometry_msgs/msg/TwistStamped"),
        ("bit/angular_velocity", "geometry_msgs/msg/Vector3Stamped"),
        ("contact/wrench", "geometry_msgs/msg/WrenchStamped"),
        ("drive/joint_states", "sensor_msgs/msg/JointState"),
        ("vibration/state", "diagnostic_msgs/msg/DiagnosticArray"),
        ("string/joint_states", "sensor_msgs/msg/JointState"),
        ("drive/setpoints", "diagnostic_msgs/msg/DiagnosticArray"),
        ("twin/config", "std_msgs/msg/String"),
    ]
    assert all(not t.startswith("/") for t, _ in C.TOPICS + C.COMMAND_TOPICS)
    assert [t for t, _ in C.COMMAND_TOPICS] == ["cmd/rotary_speed", "cmd/wob", "cmd/top_drive_torque",
                                                "cmd/block_velocity"]
    assert [(t, C.type_name(m)) for t, m in C.axial_topics(twin_config(**{"hoist.mode": "block_velocity"}))] == [("drilling/state", "diagnostic_msgs/msg/DiagnosticArray"),
                  ("string/axial_states", "sensor_msgs/msg/JointState")]
    assert C.axial_topics(Config()) == C.axial_topics(twin_config(**{"hoist.mode": "block_velocity"}))  # it drills
    assert C.axial_topics(twin_config()) == ()  # hoist.mode = wob: no axial string, no axial topics


def test_axial_messages_map_the_drilling_snapshot(snap):
    """With the axial string (off bottom, block still): the hook joint on drive/joint_states, drilling/state and
    string/axial_states carry the snapshot's values; the wob-mode snapshot has neither."""
    cfg = twin_config(**{"hoist.mode": "block_velocity", "bit.model": "rgd", "bit.wob_n": 0.0, "string.scheme": "chain",
                         "sim.initial_state": "off_bottom", "hoist.off_bottom_clearance_m": 2.0})
    sim = Simulator(cfg)
    assert sim.step(200).ok
    ax = sim.snapshot()
    assert C.axial_messages(snap, twin_config(), "w", STAMP) == {}
    assert C.joint_states(snap, STAMP).name == ["top_drive", "bit"]
    js = C.joint_states(ax, STAMP)
    assert js.name == ["top_drive", "bit", "hook"] and len(js.position) == len(js.velocity) == len(js.effort) == 3
    hanging = AXS.axial_elements(cfg, D.string_elements(cfg).depth_m, cfg.pipe.length_m / cfg.string.elements)
    assert js.effort[2] == ax.outputs[R.O_HOOK] == pytest.approx(hanging.off_bottom_hook_load_n, rel=0.01)
    msgs = C.axial_messages(ax, cfg, "w", STAMP)
    assert set(msgs) == {"drilling/state", "string/axial_states"}  # t = 0.2 s: a string-rate sample (10 Hz)
    d = kv(msgs["drilling/state"])
    assert list(d) == list(C.DRILLING_KEYS)
    assert msgs["drilling/state"].status[0].message == "off bottom" and d["on_bottom"] == "false"
    assert float(d["hole_depth_m"]) == pytest.approx(cfg.pipe.length_m)
    assert float(d["bit_depth_m"]) == pytest.approx(cfg.pipe.length_m - 2.0, abs=0.01)
    assert float(d["hook_load_n"]) == pytest.approx(js.effort[2], rel=1e-8)
    assert float(d["wob_n"]) == 0.0 and float(d["rop_m_s"]) == 0.0
    prof = msgs["string/axial_states"]
    n = ax.n_elements
    assert prof.name == C.element_joint_names(n) and len(prof.effort) == n
    assert prof.effort[0] == pytest.approx(js.effort[2], rel=1e-9)  # the top spring's tension is the hook load
    assert prof.effort[-1] < prof.effort[0]  # the tension falls down the string by the weight below
    assert list(prof.position) == list(ax.axial[:n])
    for m in list(msgs.values()) + [js]:
        assert deserialize_message(serialize_message(m), type(m)) == m


def test_stamp_from_ns():
    assert (STAMP.sec, STAMP.nanosec) == (1234, 567_890_123)
    t = C.stamp_from_ns(0)
    assert (t.sec, t.nanosec) == (0, 0)


def test_fields_map_the_snapshot(snap):
    s, o = snap.state, snap.outputs
    msgs = C.state_messages(snap, metrics(), "wellX", STAMP, drive="pi+softspeed")
    assert list(msgs) == [t for t, _ in C.STATE_TOPICS]
    for m in msgs.values():
        assert m.header.frame_id == "borehole" and m.header.stamp == STAMP
    p = msgs["bha/lateral_position"].point
    assert (p.x, p.y, p.z) == (s[R.S_X], s[R.S_Y], 0.0)
    tw = msgs["bha/velocity"].twist
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == (s[R.S_VX], s[R.S_VY], s[R.S_W])
    assert msgs["bit/angular_velocity"].vector.z == s[R.S_W]
    w = msgs["contact/wrench"].wrench
    assert (w.force.x, w.force.y, w.torque.z) == (o[R.O_F1], o[R.O_F2], -o[R.O_TL])
    js = msgs["drive/joint_states"]
    assert list(js.name) == ["top_drive", "bit"]
    assert list(js.position) == [s[R.S_TD], s[R.S_PHI]]
    assert list(js.velocity) == [s[R.S_WTD], s[R.S_W]]
    assert list(js.effort) == [o[R.O_TSURF], o[R.O_TBIT]]
    st = msgs["vibration/state"].status[0]
    assert (st.name, st.hardware_id, st.level, st.message) == ("drill_twin: vibration", "wellX",
                                                               DiagnosticStatus.OK, "normal")
    values = kv(msgs["vibration/state"])
    assert list(values) == ["regime", "settled", "settling", "since_change_s", "stick_slip_severity", "stick_time_fraction", "whirl",
                            "whirl_rate_rad_s", "low_side_impacts_per_min", "high_side_impacts_per_min",
                            "bouncing_evidence", "off_bottom_fraction", "wob_fluctuation",
                            "normal_force_n", "friction_force_n", "in_contact", "drive"]
    assert values["drive"] == "pi+softspeed"  # the drive the verdict assumes (MODEL.md 3.8)
    assert float(values["stick_slip_severity"]) == 0.25 and float(values["high_side_impacts_per_min"]) == 2.0
    assert float(values["normal_force_n"]) == pytest.approx(o[R.O_FN])
    assert values["in_contact"] in ("true", "false")


def test_messages_serialize(snap):
    for topic, msg in C.state_messages(snap, metrics(), "w", STAMP).items():
        back = deserialize_message(serialize_message(msg), type(msg))
        assert back == msg, topic


@pytest.mark.parametrize("regime, level", [("normal", DiagnosticStatus.OK), ("stick_slip", DiagnosticStatus.WARN),
                                           ("bouncing", DiagnosticStatus.WARN),
                                           ("stick_slip_bouncing", DiagnosticStatus.ERROR),
                                           ("torsional_oscillation", DiagnosticStatus.WARN),
                                           ("not_evaluated", DiagnosticStatus.OK)])
def test_vibration_levels(snap, regime, level):
    st = C.vibration_state(snap, metrics(regime=regime), "w", STAMP).status[0]
    assert st.level == level and st.message == regime


@pytest.mark.parametrize("regime, since, message", [
    ("normal", 12.34, "settling: 12.3 s since the setpoint change or start (window so far: normal)"),
    ("not_evaluated", math.nan, "settling: no evaluated sample yet (start-up) (window so far: not_evaluated)"),
    ("stick_slip", 3.0, "stick_slip (settling: 3.0 s since the setpoint change or start)")])
def test_a_settling_window_says_so_instead_of_normal(snap, regime, since, message):
    msg = C.vibration_state(snap, metrics(regime=regime, settling=True, since_change_s=since), "w", STAMP)
    st = msg.status[0]
    assert st.message == message and st.level == C.vibration_level(regime)
    values = kv(msg)
    assert values["regime"] == regime and values["settling"] == "true"
    assert values["since_change_s"] == ("n/a" if math.isnan(since) else f"{since:.9g}")


def test_contract_metric_names_and_missing_values(snap):
    values = kv(C.vibration_state(snap, {"regime": "normal", "stick_slip_severity": 0.5,
                                         "whirl_rate_rad_s": math.nan}, "w", STAMP))
    assert values["stick_slip_severity"] == "0.5"
    assert values["whirl_rate_rad_s"] == C.NOT_AVAILABLE and values["whirl"] == C.NOT_AVAILABLE
    values = kv(C.vibration_state(snap, None, "w", STAMP))
    assert values["regime"] == C.NOT_AVAILABLE


def test_non_finite_snapshot_is_sanitized_and_flagged(snap):
    state, outputs = snap.state.copy(), snap.outputs.copy()
    state[R.S_VX], outputs[R.O_TBIT] = math.nan, math.inf
    bad = Snapshot(snap.t_s, state, outputs, snap.commands, snap.torque_loss_n_m, "")
    msgs = C.state_messages(bad, metrics(), "w", STAMP)
    assert all_finite(list(msgs.values()))
    assert msgs["bha/velocity"].twist.linear.x == 0.0 and msgs["drive/joint_states"].effort[1] == 0.0
    reason = C.snapshot_fault(bad)
    assert "vx_m_s" in reason and "bit_torque_n_m" in reason
    st = msgs["vibration/state"].status[0]
    assert st.level == DiagnosticStatus.ERROR and st.message == reason
    faulted = Snapshot(snap.t_s, snap.state, snap.outputs, snap.commands, 0.0, "non-finite state at t = 1 s")
    assert C.vibration_state(faulted, metrics(), "w", STAMP).status[0].message.startswith("non-finite")


def test_out_messages_are_reused_and_equal_fresh(snap):
    out = C.state_messages(snap, metrics(), "w", STAMP)
    ids = {k: id(v) for k, v in out.items()}
    again = C.state_messages(snap, metrics(regime="bouncing"), "w", C.stamp_from_ns(5), out)
    assert {k: id(v) for k, v in again.items()} == ids
    fresh = C.state_messages(snap, metrics(regime="bouncing"), "w", C.stamp_from_ns(5))
    assert again == fresh


def test_setpoints_message_round_trips_exactly():
    """drive/setpoints carries the twin and start times, the applied inputs, the setpoints and the PI integral,
    and reads back to the same float64 after serialization (what resimulate relies on)."""
    cfg = twin_config(**{"drive.mode": "pi", "sim.initial_state": "off_bottom"})
    sim = Simulator(cfg)
    sim.set_commands(rotary_speed_rad_s=1.0 / 3.0, wob_n=12345.678901234567)
    sim.step(3000)  # 3 s into the off_bottom start: the applied inputs lag the setpoints
    snap = sim.snapshot()
    msg = C.setpoints_message(snap, 12.345678901234567, STAMP)
    back = C.setpoint_values(deserialize_message(serialize_message(msg), type(msg)))
    assert list(back) == list(C.SETPOINT_KEYS)
    assert (back["twin_time_s"], back["sim_time_s"]) == (12.345678901234567, snap.t_s)
    assert [back[k] for k in ("rotary_speed_rad_s", "wob_n", "top_drive_torque_n_m", "block_velocity_m_s")] == \
        list(snap.commands)
    assert [back[k] for k in ("target_rotary_speed_rad_s", "target_wob_n", "target_top_drive_torque_n_m",
                              "target_block_velocity_m_s")] == [1.0 / 3.0, 12345.678901234567, 0.0, 0.0]
    assert back["rotary_speed_rad_s"] < back["target_rotary_speed_rad_s"]
    assert back["drive_pi_integral_rad"] == snap.state[R.S_ZPI] != 0.0
    assert msg.header.stamp == STAMP and msg.header.frame_id == C.FRAME_ID
    assert msg.status[0].message == "off_bottom start"
    assert msg.status[0].level == DiagnosticStatus.OK
    timed_out = C.setpoints_message(snap, 1.0, STAMP, timed_out=True)
    assert timed_out.status[0].level == DiagnosticStatus.WARN and "timeout" in timed_out.status[0].message
    sim.step(30000)
    assert C.setpoints_message(sim.snapshot(), 1.0, STAMP).status[0].message == "at target"
    with pytest.raises(ValueError, match="setpoints"):
        C.setpoint_values(C.vibration_state(snap, metrics(), "w", STAMP))


def test_clock_and_config_messages():
    assert C.clock_message(STAMP).clock == STAMP
    assert C.config_message("a: 1\n").data == "a: 1\n"


# -- params_bridge --------------------------------------------------------------------------------------------------
def settings_by_name(obj):
    return {name: (value, spec, t) for name, value, spec, t in iter_settings(obj)}


def test_descriptors_from_specs():
    s = settings_by_name(Config())
    value, spec, t = s["bit.wob_n"]
    d = descriptor_for("bit.wob_n", spec, t)
    assert "[N]" in d.description and not d.read_only
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0.0, 1e6)
    assert "[0, 1e+06] N" in d.additional_constraints
    _, spec, t = s["sim.dt_s"]
    assert descriptor_for("sim.dt_s", spec, t).read_only
    _, spec, t = s["drive.mode"]
    d = descriptor_for("drive.mode", spec, t)
    assert "'torque'" in d.additional_constraints and not d.floating_point_range
    _, spec, t = s["vibration.n_blocks"]
    d = descriptor_for("vibration.n_blocks", spec, t)
    assert t is int and (d.integer_range[0].from_value, d.integer_range[0].to_value) == (2, 1000)


def test_node_settings():
    s = settings_by_name(NodeSettings())
    assert set(s) == {"publish_clock", "real_time_factor", "start_paused", "thread_priority", "qos.reliability",
                      "qos.depth"}
    assert s["start_paused"][0] is False and s["thread_priority"][0] == 50
    assert s["real_time_factor"][0] == 1.0 and s["qos.reliability"][0] == "reliable"
    assert apply_parameters(NodeSettings(), {"real_time_factor": 2}, ["real_time_factor"]).real_time_factor == 2.0
    with pytest.raises(ValueError, match="qos.reliability"):
        apply_parameters(NodeSettings(), {"qos.reliability": "sometimes"}, ["qos.reliability"])


def test_every_core_setting_gets_a_descriptor():
    for name, value, spec, t in iter_settings(Config()):
        d = descriptor_for(name, spec, t)
        assert d.description, name
        if t is float and spec.lo is not None and spec.hi is not None:
            assert d.floating_point_range[0].from_value <= value <= d.floating_point_range[0].to_value, name


def test_params_file_hint(tmp_path):
    plain, wild = tmp_path / "plain.yaml", tmp_path / "wild.yaml"
    plain.write_text("drill_twin:\n  ros__parameters:\n    bit: {wob_n: 1.0}\n")
    wild.write_text("/**/drill_twin:\n  ros__parameters:\n    bit: {wob_n: 1.0}\n")
    ns = ["-r", "__ns:=/rig7"]
    assert "/**/drill_twin" in params_file_hint(["--ros-args", "--params-file", str(plain)] + ns, "drill_twin")
    assert params_file_hint(["--ros-args", "--params-file", str(wild)] + ns, "drill_twin") == ""
    assert params_file_hint(["--ros-args", "--params-file", str(plain)], "drill_twin") == ""


def test_checkpoint_carries_the_whole_kernel_state_exactly_and_never_a_nan():
    """twin/checkpoint (docs/ROS.md): [twin time, sim time, kernel state] round-trips bit for bit through CDR, is
    only needed where the state topics do not hold the whole state, and is not built from a non-finite state."""
    import dataclasses

    from std_msgs.msg import Float64MultiArray

    cfg = Config()  # the default: the characteristics scheme (with the axial string)
    assert C.checkpoint_on(cfg)
    assert C.checkpoint_on(replace_dotted(cfg, TORSIONAL_MODEL))  # the lines alone
    assert not C.checkpoint_on(replace_dotted(cfg, {"string.scheme": "chain", **TORSIONAL_MODEL}))
    sim = Simulator(cfg)
    assert sim.step(300).ok
    snap = sim.snapshot()
    msg = deserialize_message(serialize_message(C.checkpoint_message(snap, 12.5)), Float64MultiArray)
    twin_s, sim_s, state = C.checkpoint_values(msg)
    assert (twin_s, sim_s) == (12.5, snap.t_s)
    np.testing.assert_array_equal(state, sim.kernel_arrays()[0])
    assert C.checkpoint_message(dataclasses.replace(snap, state=snap.state * np.nan), 12.5) is None
