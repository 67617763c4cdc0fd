"""``sim_node``: the real-time ROS 2 twin (node ``drill_twin``; every topic relative, so ``-r __ns:=/rig7`` works).

Thin by design: parameters come from :mod:`.params_bridge`, messages from :mod:`.conversions`, pacing and physics
from :mod:`.rt_loop`. Interface, QoS, timing and policies: docs/ROS.md.
"""
from __future__ import annotations

import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from ..config_io import NODE_NAME, dump_yaml
from ..core.params import Config, validate
from ..core.settings import replace_dotted
from . import conversions as C
from .params_bridge import (NodeSettings, declare_settings, params_file_hint, read_settings, unknown_overrides,
                            values_of)
from .rt_loop import RealTimeLoop, TwinEngine

_LEVEL = {True: DiagnosticStatus.WARN, False: DiagnosticStatus.OK}


class SimNode(Node):
    """The twin as a node. ``config`` gives the parameter defaults (overrides from the command line still win)."""

    def __init__(self, config: Config | None = None, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        base = config or Config()
        self._core_names = declare_settings(self, base)
        self._node_names = declare_settings(self, NodeSettings())
        for name in unknown_overrides(self, self._core_names + self._node_names):
            self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
        cfg = validate(read_settings(self, base, self._core_names))
        self.settings: NodeSettings = read_settings(self, NodeSettings(), self._node_names)
        self.engine = TwinEngine(cfg, notify=self._notify)
        self.engine.set_paused(self.settings.start_paused)
        q = self.settings.qos
        rel = ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
        qos = QoSProfile(depth=q.depth, reliability=rel)
        self._pubs = {topic: self.create_publisher(t, topic, qos) for topic, t in C.STATE_TOPICS + (C.STRING_TOPIC,)}
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._config_pub = self.create_publisher(C.CONFIG_TOPIC[1], C.CONFIG_TOPIC[0], latched)
        self._clock_pub = (self.create_publisher(C.CLOCK_TOPIC[1], C.CLOCK_TOPIC[0], QoSProfile(depth=1))
                           if self.settings.publish_clock else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for i, (topic, msg_type) in enumerate(C.COMMAND_TOPICS):
            self.create_subscription(msg_type, topic, lambda msg, i=i: self._on_command(i, msg), 10)
        self.create_service(Trigger, "reset", self._on_reset)
        self.create_service(SetBool, "pause", self._on_pause)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._epoch_ns = self.get_clock().now().nanoseconds
        self._msgs: dict = {}
        self._string_msg = None  # string/joint_states, reused like the state messages
        self._faulted = ""
        self._rejected_seen = 0
        self.loop_window: dict = {}  # the loop statistics of the last second (also on /diagnostics)
        self._publish_config()
        self.create_timer(1.0, self._publish_diagnostics)
        self.loop = RealTimeLoop(self._tick, self.engine.slot_s, self.settings.real_time_factor,
                                 on_error=self._on_loop_error)
        self.loop.start()
        rate = 1.0 / self.engine.slot_s()
        self.get_logger().info(f"twin of well '{cfg.well.name}' running: {rate:g} Hz output, dt {cfg.sim.dt_s:g} s, "
                               f"real_time_factor {self.settings.real_time_factor:g}")
        if abs(rate - cfg.sim.output_rate_hz) > 1e-6 * rate:
            self.get_logger().warn(f"sim.output_rate_hz = {cfg.sim.output_rate_hz:g} Hz is not a whole number of "
                                   f"dt steps: publishing every {self.engine.steps_per_slot} steps ({rate:g} Hz)")

    def destroy_node(self) -> None:
        self.loop.stop()  # first: the loop thread publishes
        super().destroy_node()

    def _on_loop_error(self, exc: BaseException) -> None:
        if self.context.ok():  # after shutdown began, a failed publish is expected
            self.get_logger().error(f"loop tick failed: {exc!r}")

    def _stamp(self, t_s: float):
        return C.stamp_from_ns(self._epoch_ns + round(t_s * 1e9))

    def _notify(self, level: str, text: str) -> None:
        getattr(self.get_logger(), level)(text)

    # -- real-time loop thread ---------------------------------------------------------------------------------------
    def _tick(self, slots: int) -> float:
        frame = self.engine.advance(slots)
        if frame is None or not self.context.ok():  # paused, faulted, or shutting down (Ctrl-C)
            return 0.0
        stamp = self._stamp(frame.t_s)
        if self._clock_pub is not None:
            self._clock_pub.publish(C.clock_message(stamp))
        msgs = C.state_messages(frame.snapshot, frame.metrics, self.engine.config.well.name, stamp, self._msgs)
        for topic, msg in msgs.items():
            self._pubs[topic].publish(msg)
        cfg, snap = self.engine.config, frame.snapshot
        if snap.n_elements and C.string_due(snap.t_s, cfg.sim.output_rate_hz, cfg.string.output_rate_hz):
            self._string_msg = C.string_joint_states(snap, stamp, self._string_msg)
            self._pubs[C.STRING_TOPIC[0]].publish(self._string_msg)
        if frame.fault and frame.fault != self._faulted:
            self.get_logger().error(f"numerical fault: {frame.fault}")
        self._faulted = frame.fault
        return frame.steps * self.engine.config.sim.dt_s

    # -- executor threads ----------------------------------------------------------------------------------------------
    def _on_command(self, index: int, msg: Float64) -> None:
        kw = ("rotary_speed_rad_s", "wob_n", "top_drive_torque_n_m")[index]
        try:
            self.engine.command(**{kw: msg.data})
        except ValueError as exc:  # ParameterError: the core's message says what and why
            self.get_logger().warn(f"{C.COMMAND_TOPICS[index][0]} rejected, last good setpoint kept: {exc}")

    def _on_set_parameters(self, params) -> SetParametersResult:
        core = values_of(params, self._core_names)
        node = values_of(params, self._node_names)
        try:
            settings = replace_dotted(self.settings, node) if node else self.settings
            if core:
                self.engine.reconfigure(core)
        except Exception as exc:  # noqa: BLE001 - any failure is a rejection whose reason the caller sees
            return SetParametersResult(successful=False, reason=str(exc))
        self.settings = settings
        self.loop.real_time_factor = settings.real_time_factor
        if core:
            self._publish_config()
        return SetParametersResult(successful=True)

    def _on_reset(self, request, response):
        self.engine.reset()
        self._faulted = ""
        response.success, response.message = True, f"initial state restored at twin time {self.engine.t_s():.3f} s"
        return response

    def _on_pause(self, request, response):
        self.engine.set_paused(request.data)
        response.success, response.message = True, "paused" if request.data else "running"
        return response

    def _publish_config(self) -> None:
        self._config_pub.publish(C.config_message(dump_yaml(self.engine.config)))

    def _publish_diagnostics(self) -> None:
        e, w = self.engine, self.loop.stats.take_window(self.loop.period_s())
        self.loop_window = w
        stamp = self.get_clock().now().to_msg()
        nominal = 1.0 / self.loop.period_s() if self.loop.period_s() > 0 else 0.0
        late = nominal > 0 and not e.paused and abs(w["rate_hz"] - nominal) > 0.05 * nominal
        loop = {"rate_hz": w["rate_hz"], "nominal_rate_hz": nominal, "period_err_p99_ms": w["period_err_p99_ms"],
                "period_err_max_ms": w["period_err_max_ms"], "late_p99_ms": w["late_p99_ms"],
                "overruns": w["overruns"], "skipped_slots": w["skipped_slots"], "slips": w["slips"],
                "real_time_factor": self.loop.real_time_factor, "real_time_factor_achieved": w["rtf"],
                "twin_time_s": e.t_s(), "paused": e.paused}
        fqn = self.get_fully_qualified_name()
        rejected, self._rejected_seen = e.rejected > self._rejected_seen, e.rejected
        applied, target = e.applied, e.targets
        cmd = {"applied_rotary_speed_rad_s": applied[0], "applied_wob_n": applied[1],
               "applied_top_drive_torque_n_m": applied[2], "target_rotary_speed_rad_s": target[0],
               "target_wob_n": target[1], "target_top_drive_torque_n_m": target[2], "rejected": e.rejected,
               "last_rejection": e.last_rejection or "none", "command_timeout": e.timed_out}
        text = "command timeout: WOB off" if e.timed_out else (e.last_rejection if rejected else "ok")
        well = e.config.well.name
        self._diag_pub.publish(C.diagnostics_message([
            C.status_message(f"{fqn}: loop", _LEVEL[bool(late)], "behind schedule" if late else "ok", well, loop),
            C.status_message(f"{fqn}: setpoints", _LEVEL[rejected or e.timed_out], text, well, cmd)], stamp))
        frame = e.last_frame()
        if frame.fault:  # the loop no longer publishes: keep the ERROR visible
            self._pubs["vibration/state"].publish(C.vibration_state(frame.snapshot, frame.metrics, well,
                                                                    self._stamp(frame.t_s)))


def main(args=None) -> int:
    hint = params_file_hint(list(sys.argv if args is None else args), NODE_NAME)
    rclpy.init(args=args)
    node, rc = None, 0
    try:
        node = SimNode()
        if hint:
            node.get_logger().warn(hint.strip(" ()"))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - a bad configuration: say why and exit non-zero
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the twin: {exc}{hint}")
        rc = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
