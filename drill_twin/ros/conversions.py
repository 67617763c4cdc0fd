"""Core snapshot -> ROS messages: the topic contract of the twin, as pure functions.

One definition of the topics (:data:`STATE_TOPICS`, :data:`CONFIG_TOPIC`, :data:`COMMAND_TOPICS`) and of the
messages built from a :class:`drill_twin.core.simulator.Snapshot`, shared by the live node (``sim_node``) and the
offline CLI (which writes the same messages into MCAP with simulated time stamps).

Frame ``borehole`` (REP-103 SI units): x lateral, y toward the high side, z along the hole. Every builder takes a
``stamp`` (builtin_interfaces/Time, see :func:`stamp_from_ns`) and an optional ``out`` message to fill in place (the
node reuses its messages: fewer allocations per tick). No builder ever writes a non-finite number: a NaN or inf in
the snapshot is written as 0.0 and :func:`snapshot_fault` reports it, so that ``vibration/state`` says ERROR.
"""
from __future__ import annotations

import array
import math
from typing import Any, Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

import numpy as np

from ..core import axial_string as AXS
from ..core import drive_control as DC
from ..core import rotor as R
from ..core.simulator import extended_state

FRAME_ID = "borehole"
JOINT_NAMES = ("top_drive", "bit")
HOOK_JOINT = "hook"  # drive/joint_states' third joint with the axial string (prismatic: the block and hook load)
VIBRATION_STATUS_NAME = "drill_twin: vibration"

#: The state topics, published together at ``sim.output_rate_hz`` (relative names: they follow the namespace).
STATE_TOPICS: tuple[tuple[str, type], ...] = (
    ("bha/lateral_position", PointStamped),
    ("bha/velocity", TwistStamped),
    ("bit/angular_velocity", Vector3Stamped),
    ("contact/wrench", WrenchStamped),
    ("drive/joint_states", JointState),
    ("vibration/state", DiagnosticArray),
)
#: The distributed string's profile at its own rate ``string.output_rate_hz`` (a divisor of the state rate): one
#: joint per pipe element, top first (not published by the lumped model, which has no elements).
STRING_TOPIC: tuple[str, type] = ("string/joint_states", JointState)
#: The setpoints the twin applied over the slot that ends at the stamp (the state sample's stamp), with every state
#: sample, latched (transient-local): what a log needs to be re-simulated from any recording start
#: (:func:`setpoints_message`, :data:`SETPOINT_KEYS`; docs/ROS.md).
SETPOINTS_TOPIC: tuple[str, type] = ("drive/setpoints", DiagnosticArray)
#: The axial string only (hoist.mode autodriller | block_velocity), with every state sample: what the rig's depth,
#: hook-load and WOB sensors read, and the bit-rock interaction (:func:`drilling_state`).
DRILLING_TOPIC: tuple[str, type] = ("drilling/state", DiagnosticArray)
#: The axial string only, at ``string.output_rate_hz`` with string/joint_states (same stamps): one joint per pipe
#: element, position = axial displacement [m], velocity = axial speed [m/s], effort = tension above it [N].
AXIAL_TOPIC: tuple[str, type] = ("string/axial_states", JointState)
DRILLING_STATUS_NAME = "drill_twin: drilling"
#: drilling/state keys, SI (a rate of penetration also in m/h, as a driller reads it).
DRILLING_KEYS: tuple[str, ...] = ("bit_depth_m", "hole_depth_m", "rop_m_s", "rop_m_h", "depth_of_cut_m",
                                  "wob_n", "torque_on_bit_n_m", "hook_load_n", "block_position_m",
                                  "block_velocity_m_s", "bit_axial_speed_m_s", "on_bottom")
#: The whole kernel state where the state topics do not hold it (string.scheme = characteristics: the waves in the
#: lines; the axial string: its axial block and the cut rock surface): data = [twin_time_s, sim_time_s (as
#: drive/setpoints), then Snapshot.kernel_state], at the first sample after the start or a reset and then every
#: CHECKPOINT_PERIOD_S of twin time. A live log re-simulates exactly from its first checkpoint (docs/ROS.md).
CHECKPOINT_TOPIC: tuple[str, type] = ("twin/checkpoint", Float64MultiArray)
CHECKPOINT_PERIOD_S = 1.0
CHECKPOINT_HEAD = ("twin_time_s", "sim_time_s")
#: The resolved configuration as YAML, latched (transient-local), republished after each accepted change.
CONFIG_TOPIC: tuple[str, type] = ("twin/config", String)
#: The whole output contract: state topics + the string profile + the applied setpoints + configuration.
TOPICS: tuple[tuple[str, type], ...] = STATE_TOPICS + (STRING_TOPIC, SETPOINTS_TOPIC, CONFIG_TOPIC)
#: Setpoints in (std_msgs/Float64, SI): rotary speed [rad/s], WOB [N], top-drive torque [N m] (torque mode), block
#: velocity [m/s] (positive = lowering; hoist.mode = block_velocity), in the order of the core's inputs (rotor.U_*).
COMMAND_TOPICS: tuple[tuple[str, type], ...] = (
    ("cmd/rotary_speed", Float64),
    ("cmd/wob", Float64),
    ("cmd/top_drive_torque", Float64),
    ("cmd/block_velocity", Float64),
)
#: The Simulator.set_commands keyword of each command topic (order of COMMAND_TOPICS).
COMMAND_KEYWORDS: tuple[str, ...] = ("rotary_speed_rad_s", "wob_n", "top_drive_torque_n_m", "block_velocity_m_s")
CLOCK_TOPIC: tuple[str, type] = ("/clock", Clock)

#: vibration/state key -> the keys accepted from the vibration metrics dict (contract name first, then aliases).
VIBRATION_KEYS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("regime", ("regime",)),
    ("settled", ("settled",)),
    ("settling", ("settling",)),
    ("since_change_s", ("since_change_s",)),
    ("stick_slip_severity", ("stick_slip_severity", "severity")),
    ("stick_time_fraction", ("stick_time_fraction", "stuck_fraction")),
    ("whirl", ("whirl",)),
    ("whirl_rate_rad_s", ("whirl_rate_rad_s",)),
    ("low_side_impacts_per_min", ("low_side_impacts_per_min", "low_impacts_per_min")),
    ("high_side_impacts_per_min", ("high_side_impacts_per_min", "high_impacts_per_min")),
    ("bouncing_evidence", ("bouncing_evidence",)),
    ("off_bottom_fraction", ("off_bottom_fraction",)),
    ("wob_fluctuation", ("wob_fluctuation",)),
)
SETPOINTS_STATUS_NAME = "drill_twin: setpoints"
#: drive/setpoints keys, SI: ``twin_time_s`` the twin time of the sample [s] (since the twin started, continuing
#: across resets); ``sim_time_s`` the simulated time since the last start or reset [s] (the clock of the off_bottom
#: start); the inputs the physics applied over the slot's last step (rotary speed [rad/s], WOB [N], top-drive
#: torque [N m]); the setpoints it follows (``target_*``: the last accepted cmd/* or parameter, after the slew
#: limits; the applied inputs equal them except during the off_bottom start); the PI drive's integral state [rad]
#: (drive.mode = pi; 0 otherwise); ``slots`` the publish slots this sample ends (1; more when the loop ran late and
#: merged slots into one publish, with these setpoints throughout); ``control.*`` the state of the drive's digital
#: control at the sample (drive_control.STATE_NAMES: the PI's rate-limited motor torque [N m], the stick-slip
#: controller's memory), so that a re-simulation continues it exactly. Written with ``repr``: they read back to the
#: exact float64 (:func:`setpoint_values`).
CONTROL_KEYS: tuple[str, ...] = tuple(f"control.{name}" for name in DC.STATE_NAMES)
SETPOINT_KEYS: tuple[str, ...] = ("twin_time_s", "sim_time_s", "rotary_speed_rad_s", "wob_n", "top_drive_torque_n_m",
                                  "target_rotary_speed_rad_s", "target_wob_n", "target_top_drive_torque_n_m",
                                  "drive_pi_integral_rad", "slots") + CONTROL_KEYS + (
                                  "block_velocity_m_s", "target_block_velocity_m_s")
#: Keys a drive/setpoints message of an older twin lacks, with the value that twin followed (no block velocity).
OPTIONAL_SETPOINT_KEYS = {"block_velocity_m_s": 0.0, "target_block_velocity_m_s": 0.0}
NOT_AVAILABLE = "n/a"  # a KeyValue whose metric is not evaluated (e.g. whirl rate of a centred BHA), never "nan"


def type_name(msg_type: type) -> str:
    """``PointStamped`` -> ``"geometry_msgs/msg/PointStamped"`` (the MCAP schema name)."""
    pkg = msg_type.__module__.split(".")[0]
    return f"{pkg}/msg/{msg_type.__name__}"


def stamp_from_ns(t_ns: int) -> Time:
    """Nanoseconds since the clock's epoch -> builtin_interfaces/Time (t_ns >= 0)."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _f(x: Any) -> float:
    """A finite float: NaN/inf become 0.0 (the caller flags the fault via snapshot_fault)."""
    v = float(x)
    return v if math.isfinite(v) else 0.0


def snapshot_fault(snap: Any) -> str:
    """'' if the snapshot is healthy, else the reason (the simulator's fault, or the non-finite fields)."""
    if getattr(snap, "fault", ""):
        return str(snap.fault)
    bad = [n for n, v in zip(R.STATE_NAMES, snap.state) if not math.isfinite(v)]
    bad += [n for n, v in zip(R.OUTPUT_NAMES, snap.outputs) if not math.isfinite(v)]
    if bad:
        return "non-finite value(s) in the snapshot, published as 0: " + ", ".join(bad)
    return ""


def _header(msg: Any, stamp: Time) -> None:
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID


def lateral_position(snap: Any, stamp: Time, out: PointStamped | None = None) -> PointStamped:
    """``bha/lateral_position``: BHA geometric centre x, y [m] (z = 0)."""
    m = out if out is not None else PointStamped()
    _header(m, stamp)
    m.point.x = _f(snap.state[R.S_X])
    m.point.y = _f(snap.state[R.S_Y])
    m.point.z = 0.0
    return m


def bha_velocity(snap: Any, stamp: Time, out: TwistStamped | None = None) -> TwistStamped:
    """``bha/velocity``: linear x, y [m/s]; angular z = BHA rotation rate [rad/s]."""
    m = out if out is not None else TwistStamped()
    _header(m, stamp)
    m.twist.linear.x = _f(snap.state[R.S_VX])
    m.twist.linear.y = _f(snap.state[R.S_VY])
    m.twist.angular.z = _f(snap.state[R.S_W])
    return m


def bit_angular_velocity(snap: Any, stamp: Time, out: Vector3Stamped | None = None) -> Vector3Stamped:
    """``bit/angular_velocity``: z = bit angular velocity [rad/s] (the BHA is rigid: bit speed = BHA speed)."""
    m = out if out is not None else Vector3Stamped()
    _header(m, stamp)
    m.vector.z = _f(snap.state[R.S_W])
    return m


def contact_wrench(snap: Any, stamp: Time, out: WrenchStamped | None = None) -> WrenchStamped:
    """``contact/wrench``: wall force on the BHA x, y [N]; torque z = wall friction torque on the BHA [N m].

    The torque is the wall's torque *on* the BHA, so it opposes a forward rotation (negative while drilling).
    """
    m = out if out is not None else WrenchStamped()
    _header(m, stamp)
    m.wrench.force.x = _f(snap.outputs[R.O_F1])
    m.wrench.force.y = _f(snap.outputs[R.O_F2])
    m.wrench.torque.z = -_f(snap.outputs[R.O_TL])
    return m


def joint_states(snap: Any, stamp: Time, out: JointState | None = None) -> JointState:
    """``drive/joint_states``: joints top_drive, bit. Position [rad], velocity [rad/s], effort [N m].

    Effort: the surface torque (drill-pipe torque at the top drive) and the bit-rock torque. Every array filled.
    With the axial string a third, prismatic joint ``hook``: position = the block's travel [m] (positive = lowered,
    from the start), velocity = the block velocity [m/s] (positive = lowering), effort = the hook load [N].
    """
    m = out if out is not None else JointState()
    _header(m, stamp)
    s, o = snap.state, snap.outputs
    m.name = list(JOINT_NAMES)
    m.position = [_f(s[R.S_TD]), _f(s[R.S_PHI])]
    m.velocity = [_f(s[R.S_WTD]), _f(s[R.S_W])]
    m.effort = [_f(o[R.O_TSURF]), _f(o[R.O_TBIT])]
    d = getattr(snap, "drilling", ())
    if len(d):
        m.name.append(HOOK_JOINT)
        m.position.append(_f(d[AXS.DRILLING_NAMES.index("block_position_m")]))
        m.velocity.append(_f(d[AXS.DRILLING_NAMES.index("block_velocity_m_s")]))
        m.effort.append(_f(o[R.O_HOOK]))
    return m


def drilling_state(snap: Any, well_name: str, stamp: Time, out: DiagnosticArray | None = None) -> DiagnosticArray:
    """``drilling/state`` (axial string): one status ``drill_twin: drilling`` (hardware_id = well name) with
    :data:`DRILLING_KEYS`: bit and hole depth (MD [m]), the ROP over hoist.rop_window_s [m/s and m/h], the depth of
    cut [m per revolution], WOB at the bit [N], torque on bit [N m], hook load [N], the block's travel [m] and
    velocity [m/s] (positive = lowering), the bit's axial speed [m/s] and on_bottom. Level OK; message ``drilling``
    on bottom, ``off bottom`` else."""
    d = dict(zip(AXS.DRILLING_NAMES, snap.drilling))
    o = snap.outputs
    values = (d["bit_depth_m"], d["hole_depth_m"], d["rop_m_s"], d["rop_m_s"] * 3600.0, o[R.O_DOC], o[R.O_WOB],
              o[R.O_TBIT], o[R.O_HOOK], d["block_position_m"], d["block_velocity_m_s"], d["bit_axial_speed_m_s"])
    m = out if out is not None else DiagnosticArray()
    _header(m, stamp)
    if len(m.status) != 1:
        m.status = [DiagnosticStatus(name=DRILLING_STATUS_NAME, values=[KeyValue(key=k) for k in DRILLING_KEYS])]
    st = m.status[0]
    on = bool(d["on_bottom"] > 0.5)
    st.level, st.message, st.hardware_id = DiagnosticStatus.OK, "drilling" if on else "off bottom", well_name
    for kv, v in zip(st.values, values):
        kv.value = _text(_f(v))
    st.values[-1].value = _text(on)
    return m


def axial_joint_states(snap: Any, stamp: Time, out: JointState | None = None) -> JointState:
    """``string/axial_states``: one joint per pipe element (the names of string/joint_states), position = axial
    displacement [m] (positive = downhole, from the start), velocity = axial speed [m/s], effort = the tension of
    the spring above the element [N] (positive = tension)."""
    m = out if out is not None else JointState()
    _header(m, stamp)
    n = snap.n_elements
    if len(m.name) != n:
        m.name = element_joint_names(n)
    m.position = [_f(v) for v in snap.axial[:n]]
    m.velocity = [_f(v) for v in snap.axial[n:2 * n]]
    m.effort = [_f(v) for v in snap.element_tension_n]
    return m


def axial_messages(snap: Any, cfg: Any, well_name: str, stamp: Time, out: dict[str, Any] | None = None
                   ) -> dict[str, Any]:
    """The axial string's messages of this sample, keyed by topic: ``drilling/state`` with every sample and
    ``string/axial_states`` when the string profile is due (:func:`string_due`); empty without the axial string.
    ``out`` holds the messages to fill in place (the node's and the offline writer's, reused)."""
    if not len(getattr(snap, "drilling", ())):
        return {}
    out = out if out is not None else {}
    msgs = {DRILLING_TOPIC[0]: drilling_state(snap, well_name, stamp, out.get(DRILLING_TOPIC[0]))}
    if string_due(snap.t_s, cfg.sim.output_rate_hz, cfg.string.output_rate_hz):
        msgs[AXIAL_TOPIC[0]] = axial_joint_states(snap, stamp, out.get(AXIAL_TOPIC[0]))
    out.update(msgs)
    return msgs


def checkpoint_on(cfg: Any) -> bool:
    """Whether configuration ``cfg``'s kernel state reaches past what the state topics carry (CHECKPOINT_TOPIC)."""
    return extended_state(cfg)


def checkpoint_message(snap: Any, twin_time_s: float,
                       out: Float64MultiArray | None = None) -> Float64MultiArray | None:
    """``twin/checkpoint`` of this sample: [twin time, sim time, the whole kernel state] (exact: float64); None if
    a value is not finite (the kernel keeps its state finite; a checkpoint is never written with a NaN)."""
    data = np.concatenate(([twin_time_s, snap.t_s], snap.kernel_state))
    if not np.isfinite(data).all():
        return None
    m = out if out is not None else Float64MultiArray()
    if not m.layout.dim or m.layout.dim[0].size != data.shape[0]:
        m.layout.dim = [MultiArrayDimension(label="twin_time_s,sim_time_s,kernel_state", size=data.shape[0],
                                            stride=data.shape[0])]
    buf = array.array("d")
    buf.frombytes(data.tobytes())
    m.data = buf
    return m


def checkpoint_values(msg: Float64MultiArray) -> tuple[float, float, np.ndarray]:
    """``twin/checkpoint`` -> (twin time [s], sim time [s], kernel state); ValueError if it is not one."""
    data = np.asarray(msg.data, dtype=float)
    if data.shape[0] < len(CHECKPOINT_HEAD) + R.N_STATE or not np.isfinite(data).all():
        raise ValueError("not a drill_twin checkpoint (too short or not finite)")
    return float(data[0]), float(data[1]), data[2:]


def axial_topics(cfg: Any) -> tuple[tuple[str, type], ...]:
    """The axial string's topics of configuration ``cfg`` (none with hoist.mode = wob)."""
    return (DRILLING_TOPIC, AXIAL_TOPIC) if AXS.axial_on(cfg) else ()


def element_joint_names(n: int) -> list[str]:
    """``pipe_000`` … : the joint names of ``string/joint_states`` (element 0 at the top drive)."""
    return [f"pipe_{i:03d}" for i in range(n)]


def string_joint_states(snap: Any, stamp: Time, out: JointState | None = None) -> JointState:
    """``string/joint_states``: one joint per pipe element, top first. Position = the element's angle [rad],
    velocity = its speed [rad/s], effort = its wall-friction torque [N m] (opposing its rotation)."""
    m = out if out is not None else JointState()
    _header(m, stamp)
    n = snap.n_elements
    if len(m.name) != n:
        m.name = element_joint_names(n)
    m.position = [_f(v) for v in snap.element_angles_rad]
    m.velocity = [_f(v) for v in snap.element_speeds_rad_s]
    m.effort = [_f(v) for v in snap.element_friction_n_m]
    return m


def string_message(snap: Any, cfg: Any, stamp: Time, out: JointState | None = None) -> JointState | None:
    """``string/joint_states`` for this sample when it is due (:func:`string_due`) and the string has elements
    (the lumped model has none), else None. ``cfg`` is the core Config (its output rates)."""
    if not snap.n_elements or not string_due(snap.t_s, cfg.sim.output_rate_hz, cfg.string.output_rate_hz):
        return None
    return string_joint_states(snap, stamp, out)


def string_due(t_s: float, output_rate_hz: float, string_rate_hz: float) -> bool:
    """Whether the state sample at twin time ``t_s`` [s] also carries ``string/joint_states``: every
    (output_rate / string_rate)-th sample, counted from t = 0 (the ratio is a whole number, validation.validate)."""
    every = max(1, int(round(output_rate_hz / string_rate_hz)))
    return int(round(t_s * output_rate_hz)) % every == 0


def _text(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    return f"{v:.9g}" if math.isfinite(v) else NOT_AVAILABLE


def _pick(metrics: Mapping[str, Any] | None, names: tuple[str, ...]) -> Any:
    for n in names:
        if metrics is not None and n in metrics:
            return metrics[n]
    return NOT_AVAILABLE


def metric(metrics: Mapping[str, Any] | None, key: str) -> Any:
    """The vibration metric of contract name ``key`` (e.g. ``stick_slip_severity``), or NOT_AVAILABLE."""
    return _pick(metrics, dict(VIBRATION_KEYS).get(key, (key,)))


def vibration_level(regime: str, fault: str = "") -> bytes:
    """OK = normal or not evaluated, WARN = stick-slip, bouncing or a torsional oscillation, ERROR = stick-slip
    and bouncing or a numerical fault (a DiagnosticStatus level)."""
    stick, bounce = "stick" in regime, "bounc" in regime
    if fault or (stick and bounce):
        return DiagnosticStatus.ERROR
    if stick or bounce or "oscillation" in regime:
        return DiagnosticStatus.WARN
    return DiagnosticStatus.OK


def vibration_message(regime: str, settling: Any, since_change_s: Any) -> str:
    """The status message: the regime, or, while the window still holds samples from before the last setpoint
    change or start (``settling``), ``settling: 12.3 s since the setpoint change or start (window so far:
    normal)``; a stick-slip, bouncing or oscillation verdict stays first (``stick_slip (settling: …)``)."""
    if settling is not True:
        return regime
    try:
        since = float(since_change_s)
    except (TypeError, ValueError):
        since = math.nan
    what = (f"{since:.1f} s since the setpoint change or start" if math.isfinite(since)
            else "no evaluated sample yet (start-up)")
    if regime in ("normal", "not_evaluated", NOT_AVAILABLE):
        return f"settling: {what} (window so far: {regime})"
    return f"{regime} (settling: {what})"


def vibration_state(snap: Any, metrics: Mapping[str, Any] | None, well_name: str, stamp: Time,
                    out: DiagnosticArray | None = None, fault: str = "", drive: str = "") -> DiagnosticArray:
    """``vibration/state``: one status ``drill_twin: vibration`` (hardware_id = well name) with the key-values
    of :data:`VIBRATION_KEYS` plus normal_force_n, friction_force_n [N], in_contact and drive (the drive the
    verdict assumes, drive_control.drive_label: ``pi``, ``speed``, ``pi+softspeed``, ...). Level: the regime's
    (:func:`vibration_level`); message: :func:`vibration_message` (says ``settling`` after a change or start).

    ``fault`` (or a fault found by :func:`snapshot_fault`) gives ERROR with the reason as the message.
    """
    fault = fault or snapshot_fault(snap)
    regime = str(_pick(metrics, ("regime",)))
    message = fault if fault else vibration_message(regime, _pick(metrics, ("settling",)),
                                                    _pick(metrics, ("since_change_s",)))
    values = [_text(_pick(metrics, names)) for _, names in VIBRATION_KEYS]
    values += [_text(_f(snap.outputs[R.O_FN])), _text(_f(snap.outputs[R.O_FT])),
               _text(bool(_f(snap.outputs[R.O_CONTACT]) > 0.5)), drive or NOT_AVAILABLE]
    m = out if out is not None else DiagnosticArray()
    m.header.stamp = stamp
    m.header.frame_id = FRAME_ID
    if len(m.status) != 1 or len(m.status[0].values) != len(values):
        keys = [k for k, _ in VIBRATION_KEYS] + ["normal_force_n", "friction_force_n", "in_contact", "drive"]
        m.status = [DiagnosticStatus(name=VIBRATION_STATUS_NAME, values=[KeyValue(key=k) for k in keys])]
    st = m.status[0]
    st.level = vibration_level(regime, fault)
    st.message = message
    st.hardware_id = well_name
    for kv, v in zip(st.values, values):
        kv.value = v
    return m


def setpoints_message(snap: Any, twin_time_s: float, stamp: Time, out: DiagnosticArray | None = None,
                      timed_out: bool = False, slots: int = 1) -> DiagnosticArray:
    """``drive/setpoints``: one status ``drill_twin: setpoints`` with :data:`SETPOINT_KEYS` from the snapshot (its
    ``commands``, ``targets``, ``t_s`` and PI state), stamped like the state sample it goes with.

    Level OK; WARN with the reason while the command timeout holds the WOB at 0 (``timed_out``).
    """
    control = snap.control if len(snap.control) == len(CONTROL_KEYS) else np.zeros(len(CONTROL_KEYS))
    values = (twin_time_s, snap.t_s, *snap.commands[:R.U_BLOCKV], *snap.targets[:R.U_BLOCKV], snap.state[R.S_ZPI],
              slots, *control, snap.commands[R.U_BLOCKV], snap.targets[R.U_BLOCKV])
    m = out if out is not None else DiagnosticArray()
    _header(m, stamp)  # frame borehole, as on every stamped message of the contract
    if len(m.status) != 1:
        m.status = [DiagnosticStatus(name=SETPOINTS_STATUS_NAME, values=[KeyValue(key=k) for k in SETPOINT_KEYS])]
    st = m.status[0]
    st.level = DiagnosticStatus.WARN if timed_out else DiagnosticStatus.OK
    st.message = ("command timeout: WOB taken off" if timed_out else
                  "at target" if (snap.commands == snap.targets).all() else "off_bottom start")
    for kv, v in zip(st.values, values):
        kv.value = repr(_f(v))
    return m


def setpoint_values(msg: DiagnosticArray) -> dict[str, float]:
    """``drive/setpoints`` -> {key of :data:`SETPOINT_KEYS`: value} (exact). Raises ValueError if it is not one."""
    status = next((s for s in msg.status if s.name == SETPOINTS_STATUS_NAME), None)
    if status is None:
        raise ValueError(f"no '{SETPOINTS_STATUS_NAME}' status in the message")
    out = {kv.key: float(kv.value) for kv in status.values if kv.key in SETPOINT_KEYS}
    for key, value in OPTIONAL_SETPOINT_KEYS.items():
        out.setdefault(key, value)
    missing = [k for k in SETPOINT_KEYS if k not in out]
    if missing:
        raise ValueError(f"'{SETPOINTS_STATUS_NAME}' lacks {', '.join(missing)}")
    return out


def config_message(yaml_text: str) -> String:
    """``twin/config``: the resolved configuration as YAML (``drill_twin.config_io.dump_yaml``)."""
    return String(data=yaml_text)


def clock_message(stamp: Time) -> Clock:
    """``/clock``: the twin's time."""
    return Clock(clock=stamp)


def state_messages(snap: Any, metrics: Mapping[str, Any] | None, well_name: str, stamp: Time,
                   out: dict[str, Any] | None = None, fault: str = "", drive: str = "") -> dict[str, Any]:
    """Every state topic's message for one sample, keyed by topic name (order of :data:`STATE_TOPICS`)."""
    out = out if out is not None else {}
    out["bha/lateral_position"] = lateral_position(snap, stamp, out.get("bha/lateral_position"))
    out["bha/velocity"] = bha_velocity(snap, stamp, out.get("bha/velocity"))
    out["bit/angular_velocity"] = bit_angular_velocity(snap, stamp, out.get("bit/angular_velocity"))
    out["contact/wrench"] = contact_wrench(snap, stamp, out.get("contact/wrench"))
    out["drive/joint_states"] = joint_states(snap, stamp, out.get("drive/joint_states"))
    out["vibration/state"] = vibration_state(snap, metrics, well_name, stamp, out.get("vibration/state"), fault,
                                             drive)
    return out


def status_message(name: str, level: bytes, message: str, hardware_id: str,
                   values: Mapping[str, Any]) -> DiagnosticStatus:
    """A DiagnosticStatus with ``values`` as key-values (numbers formatted, non-finite ones as 'n/a')."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=_text(v)) for k, v in values.items()])


def diagnostics_message(statuses: list[DiagnosticStatus], stamp: Time) -> DiagnosticArray:
    """A ``/diagnostics`` array of ``statuses``."""
    m = DiagnosticArray(status=statuses)
    m.header.stamp = stamp
    return m


__all__ = ["AXIAL_TOPIC", "COMMAND_KEYWORDS", "DRILLING_KEYS", "DRILLING_STATUS_NAME", "DRILLING_TOPIC", "HOOK_JOINT",
           "axial_joint_states", "axial_messages", "axial_topics", "drilling_state",
           "CLOCK_TOPIC", "COMMAND_TOPICS", "CONFIG_TOPIC", "FRAME_ID", "JOINT_NAMES", "NOT_AVAILABLE",
           "CHECKPOINT_HEAD", "CHECKPOINT_PERIOD_S", "CHECKPOINT_TOPIC", "CONTROL_KEYS", "SETPOINTS_STATUS_NAME", "SETPOINTS_TOPIC", "SETPOINT_KEYS", "STATE_TOPICS", "STRING_TOPIC",
           "TOPICS",
           "VIBRATION_KEYS", "VIBRATION_STATUS_NAME", "bha_velocity", "bit_angular_velocity", "clock_message",
           "config_message", "contact_wrench", "diagnostics_message", "joint_states", "lateral_position", "metric",
           "checkpoint_message", "checkpoint_on", "checkpoint_values", "setpoint_values", "setpoints_message", "snapshot_fault", "stamp_from_ns", "state_messages",
           "status_message", "string_due", "string_joint_states", "string_message", "type_name", "vibration_level",
           "vibration_message", "vibration_state"]
