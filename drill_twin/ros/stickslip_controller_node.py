"""``stickslip_controller``: a stick-slip mitigation controller as rig software, closed around the twin over ROS.

It uses only the twin's topic contract (docs/CONTROL.md): it reads ``drive/joint_states`` (top-drive speed =
velocity[0], surface torque = effort[0]) and the latched ``twin/config`` (the pipe and drive the gains are tuned
from), and writes the speed setpoint ``cmd/rotary_speed``. The control law is :class:`drill_twin.core.drive_control.
Controller`, the very code the in-loop runs use (``--set drive.controller=softspeed``); this node is a thin wrapper:

- one control update per ``drive/joint_states`` message, with the step h taken from the message stamps (twin
  time, so the node is right at any real_time_factor);
- it refuses to command while the measurements are stale (no message for ``stale_timeout_s`` of wall time) or
  before the twin's configuration is known, and restarts bumplessly when they come back;
- on stop (Ctrl-C, ``enabled:=false``) it hands back: one last ``cmd/rotary_speed`` = the driller's setpoint,
  then silence (the twin's ``drive.command_timeout_s`` policy and its speed loop take over);
- ``controller/status`` (diagnostic_msgs/DiagnosticArray, at ``status_rate_hz``): method, active, the reason when
  inactive, estimated period, gains, last command, latency; ``/diagnostics`` at 1 Hz (OK active, WARN inactive).
"""
from __future__ import annotations

import collections
import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import rclpy
import rclpy.signals
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from ..config_io import parameters_section
from ..core.drive_control import Controller, estimate_period, stick_slip_period
from ..core.errors import ParameterError
from ..core.params import Config, ControllerParams
from ..core.validation import validate
from ..core.settings import flatten_mapping, iter_settings, replace_dotted, setting
from . import conversions as C
from .params_bridge import declare_settings, read_settings, unknown_overrides, values_of
from .sim_support import settings_usage, wants_help
from .shutdown import stop_on_signals

NODE_NAME = "stickslip_controller"
#: The spin loop polls the stop event (SIGINT/SIGTERM, shutdown.py) at least this often [s].
SPIN_TIMEOUT_S = 0.05
STATUS_TOPIC = "controller/status"
STATUS_NAME = "stickslip_controller: status"
MEASUREMENT_TOPIC = "drive/joint_states"
COMMAND_TOPIC = "cmd/rotary_speed"
#: Largest step of twin time [s] between two measurements that the controller integrates over; beyond it (a reset
#: of the twin, a long pause) it restarts from the new measurement.
MAX_GAP_S = 0.5


@dataclass(frozen=True)
class ControllerNodeSettings:
    """The node's own settings (the gains are ``controller.*``, the same settings as the in-loop runs)."""

    method: str = setting("softspeed", "", doc="softspeed (impedance-matched) | ztorque (torque feedback)",
                          choices=("softspeed", "ztorque"))
    enabled: bool = setting(True, "", doc="command the drive; false = hand back (one setpoint = the driller's, "
                            "then silence)")
    rotary_speed_rpm: float = setting(0.0, "rpm", 0.0, 400.0, "the driller's setpoint Omega the controller "
                                      "holds on average; 0 = drive.rotary_speed_rpm of twin/config")
    stale_timeout_s: float = setting(0.25, "s", 0.0, 10.0, "wall time without drive/joint_states after which the "
                                     "node stops commanding", lo_open=True)
    estimate_period: bool = setting(True, "", doc="estimate the stick-slip period from the surface torque (used "
                                    "when controller.period_s = 0; until then 2 pi/w_1 of the twin's string)")
    estimate_window_s: float = setting(40.0, "s", 5.0, 600.0, "window of surface torque for the period estimate")
    status_rate_hz: float = setting(10.0, "Hz", 0.0, 100.0, "rate of controller/status", lo_open=True)


@dataclass(frozen=True)
class _AllSettings:
    node: ControllerNodeSettings = field(default_factory=ControllerNodeSettings)
    controller: ControllerParams = field(default_factory=ControllerParams)


def twin_config_from_yaml(text: str) -> Config:
    """The twin's Config from its ``twin/config`` message (a params file as written by config_io.dump_yaml)."""
    doc = yaml.safe_load(text)
    return validate(replace_dotted(Config(), flatten_mapping(parameters_section(doc, "twin/config"))))


def measurement(msg: JointState) -> tuple[float, float, float] | None:
    """(stamp [s], top-drive speed [rad/s], surface torque [N m]) of a ``drive/joint_states`` message, or None if
    it lacks them or they are not finite."""
    try:
        i = list(msg.name).index("top_drive") if msg.name else 0
        w, t = float(msg.velocity[i]), float(msg.effort[i])
    except (ValueError, IndexError):
        return None
    stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
    if not (math.isfinite(w) and math.isfinite(t)):
        return None
    return stamp, w, t


class StickSlipControllerNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        base = _AllSettings()
        self._names = declare_settings(self, base.node) + declare_settings(self, base.controller, "controller.")
        for name in unknown_overrides(self, self._names):
            self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
        self.settings: ControllerNodeSettings = read_settings(self, base.node,
                                                              [n for n in self._names if "." not in n])
        self.gains_cfg: ControllerParams = self._read_gains()
        self.twin: Config | None = None
        self.ctrl: Controller | None = None
        self.period_s = 0.0
        self.period_source = "none"
        self.active = False
        self.reason = "waiting for twin/config and drive/joint_states"
        self.last_cmd = math.nan
        self.commands = 0
        self.refused = 0
        self._last = None  # (stamp, w, T) of the previous measurement
        self._last_rx = None  # monotonic receive time of the last measurement
        self._proc_ms = collections.deque(maxlen=1000)  # per-message processing time [ms]
        self._hist = collections.deque()  # (stamp, torque) for the period estimate
        self._handed_back = False
        self._cmd_pub = self.create_publisher(Float64, COMMAND_TOPIC, 10)
        self._status_pub = self.create_publisher(DiagnosticArray, STATUS_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, C.CONFIG_TOPIC[0], self._on_config, latched)
        self.create_subscription(JointState, MEASUREMENT_TOPIC, self._on_measurement, 10)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(0.02, self._watchdog)
        self._status_timer = self.create_timer(1.0 / self.settings.status_rate_hz, self._publish_status)
        self.create_timer(1.0, self._publish_diagnostics)
        self.create_timer(2.0, self._estimate)
        self.get_logger().info(f"stick-slip controller '{self.settings.method}' started; waiting for the twin")

    # -- settings ------------------------------------------------------------------------------------------------------
    def _read_gains(self) -> ControllerParams:
        return replace_dotted(ControllerParams(), {n.split(".", 1)[1]: self.get_parameter(n).value
                                                   for n in self._names if n.startswith("controller.")})

    def _on_set_parameters(self, params) -> SetParametersResult:
        updates = values_of(params, self._names)
        try:
            node = replace_dotted(self.settings, {k: v for k, v in updates.items() if not k.startswith("controller.")})
            gains = replace_dotted(self.gains_cfg, {k.split(".", 1)[1]: v for k, v in updates.items()
                                                    if k.startswith("controller.")})
            if self.twin is not None:
                validate(dataclasses.replace(self.twin, controller=gains))
        except (ParameterError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        was_enabled = self.settings.enabled
        self.settings, self.gains_cfg = node, gains
        if was_enabled and not node.enabled:
            self._hand_back("disabled")
        elif node.enabled:
            self._handed_back = False
        self._build()
        return SetParametersResult(successful=True)

    def omega(self) -> float:
        """The driller's setpoint [rad/s] the controller holds on average."""
        rpm = self.settings.rotary_speed_rpm
        if rpm <= 0.0 and self.twin is not None:
            rpm = self.twin.drive.rotary_speed_rpm
        return rpm * math.pi / 30.0

    def _tuning_config(self) -> Config:
        return dataclasses.replace(self.twin, controller=self.gains_cfg)

    def _build(self) -> None:
        """(Re)build the controller from the twin's configuration and the gains; it restarts from the next
        measurement (bumpless)."""
        if self.twin is None:
            return
        cfg = self._tuning_config()
        if cfg.controller.period_s > 0.0:
            self.period_s, self.period_source = cfg.controller.period_s, "parameter"
        elif self.period_source != "estimated" or not self.settings.estimate_period:
            self.period_s, self.period_source = stick_slip_period(cfg), "first torsional mode"
        self.ctrl = Controller(cfg, self.settings.method, self.period_s)
        self._last = None

    # -- inputs --------------------------------------------------------------------------------------------------------
    def _on_config(self, msg: String) -> None:
        try:
            twin = twin_config_from_yaml(msg.data)
        except Exception as exc:  # noqa: BLE001 - a config the controller cannot read: say so, do not command
            self.get_logger().error(f"twin/config unreadable, not commanding: {exc}")
            self.twin, self.ctrl = None, None
            return
        first = self.twin is None
        self.twin = twin
        if first or self.ctrl is None:
            self._build()
            g = self.ctrl.gains
            self.get_logger().info(
                f"tuned to the twin's string: Z = {g['impedance_n_m_s_rad']:.1f} N*m*s/rad, period "
                f"{g['period_s']:.2f} s ({self.period_source}), K_i = {g['ki_n_m_rad']:.0f} N*m/rad, "
                f"J_v = {g['inertia_kg_m2']:.0f} kg*m^2; Omega = {self.omega():.3f} rad/s")

    def _on_measurement(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        m = measurement(msg)
        if m is None:
            self._set_inactive("drive/joint_states without a finite top_drive velocity and effort")
            return
        self._last_rx = time.monotonic()
        stamp, w, torque = m
        self._hist.append((stamp, torque))
        while self._hist and self._hist[0][0] < stamp - self.settings.estimate_window_s:
            self._hist.popleft()
        if not self.settings.enabled or self.ctrl is None:
            if self.ctrl is None:
                self._set_inactive("waiting for twin/config")
            self._last = m
            return
        prev, self._last = self._last, m
        if prev is None or not 0.0 < stamp - prev[0] <= MAX_GAP_S:  # first sample, a reset or a jump: restart
            self.ctrl.reset()
            return
        cmd = self.ctrl.update(self.omega(), w, torque, stamp - prev[0])
        self._cmd_pub.publish(Float64(data=cmd))
        self.last_cmd, self.commands = cmd, self.commands + 1
        if not self.active:
            self.get_logger().info("commanding the drive (cmd/rotary_speed)")
        self.active, self.reason = True, "active"
        self._proc_ms.append((time.perf_counter() - t0) * 1e3)

    def _set_inactive(self, reason: str) -> None:
        """Stop commanding. The controller's state is kept: if the next measurement continues the same time line
        (a stamp step in (0, MAX_GAP_S]), it resumes from there; otherwise it restarts from that measurement."""
        if self.active or reason != self.reason:
            self.get_logger().warn(f"not commanding: {reason}")
        self.active, self.reason = False, reason
        self.refused += 1

    def _watchdog(self) -> None:
        if not self.settings.enabled:
            self.active, self.reason = False, "disabled (enabled = false)"
            return
        if self._last_rx is not None and time.monotonic() - self._last_rx > self.settings.stale_timeout_s:
            if self.active or self.reason != "stale":
                self._set_inactive(f"drive/joint_states stale (none for > {self.settings.stale_timeout_s:g} s)")
                self.reason = "stale"

    def _estimate(self) -> None:
        if not self.settings.estimate_period or self.gains_cfg.period_s > 0.0 or self.ctrl is None:
            return
        if len(self._hist) < 100 or self._hist[-1][0] - self._hist[0][0] < 0.9 * self.settings.estimate_window_s:
            return
        t, x = np.array(self._hist).T
        period = estimate_period(t, x)
        if period > 0.0 and abs(period - self.period_s) > 0.05 * self.period_s:
            self.get_logger().info(f"stick-slip period estimated {period:.2f} s (was {self.period_s:.2f} s): retuned")
            self.period_s, self.period_source = period, "estimated"
            self.ctrl.retune(period)

    # -- outputs -------------------------------------------------------------------------------------------------------
    def _hand_back(self, why: str) -> None:
        if self._handed_back or self.twin is None or self.commands == 0:
            return
        self._cmd_pub.publish(Float64(data=self.omega()))
        self._handed_back = True
        self.active, self.reason = False, why
        self.get_logger().info(f"handed back ({why}): cmd/rotary_speed = the driller's {self.omega():.3f} rad/s")

    def status(self) -> DiagnosticStatus:
        g = self.ctrl.gains if self.ctrl is not None else {}
        proc = np.array(self._proc_ms) if self._proc_ms else np.zeros(1)
        values = {"method": self.settings.method, "active": self.active, "reason": self.reason,
                  "period_s": self.period_s, "period_source": self.period_source,
                  "omega_setpoint_rad_s": self.omega() if self.twin is not None else math.nan,
                  "last_command_rad_s": self.last_cmd, "commands": self.commands, "refused": self.refused,
                  "processing_p50_ms": float(np.percentile(proc, 50)),
                  "processing_p99_ms": float(np.percentile(proc, 99))}
        values.update({k: v for k, v in g.items() if k != "period_s"})
        level = DiagnosticStatus.OK if self.active else DiagnosticStatus.WARN
        twin = self.twin.well.name if self.twin is not None else ""
        return C.status_message(STATUS_NAME, level, self.reason, twin, values)

    def _publish_status(self) -> None:
        self._status_pub.publish(C.diagnostics_message([self.status()], self.get_clock().now().to_msg()))

    def _publish_diagnostics(self) -> None:
        self._diag_pub.publish(C.diagnostics_message([self.status()], self.get_clock().now().to_msg()))

    def destroy_node(self) -> None:
        if self.context.ok() and not self._handed_back and self.commands:
            self._hand_back("stopped")
            time.sleep(0.2)  # let the last setpoint leave before the publisher goes
        super().destroy_node()


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        gains = [f"  {name} (default {value!r}; {spec.range_text()}): {spec.doc}"
                 for name, value, spec, _ in iter_settings(ControllerParams(), "controller.")]
        print(settings_usage(NODE_NAME, "Stick-slip mitigation controller on the twin's topics (docs/CONTROL.md).",
                             ControllerNodeSettings()) + "\n" + "\n".join(gains))
        return 0
    # Our own SIGINT/SIGTERM handling: the context must still be up after Ctrl-C to hand the drive back, and the
    # signal must not arrive as an exception inside an rclpy call (shutdown.py); a second Ctrl-C sets it again.
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop, _ = stop_on_signals()
    node, rc = None, 0
    try:
        node = StickSlipControllerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - e.g. a bad parameter at start-up
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the controller: {exc}")
        rc = 1
    finally:
        if node is not None:
            node.destroy_node()  # hands back while the context is still up
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
