"""``sim_node``: the real-time ROS 2 twin (node ``drill_twin``; every topic relative, so ``-r __ns:=/rig7`` works).

Thin by design: parameters come from :mod:`.params_bridge`, messages from :mod:`.conversions`, pacing and physics
from :mod:`.rt_loop`. Interface, QoS, timing and policies: docs/ROS.md.
"""
from __future__ import annotations

import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from ..config_io import NODE_NAME, dump_yaml
from ..core.derived import follow_survey_name
from ..core.drive_control import drive_label
from ..core.params import Config
from ..core.validation import validate
from ..core.settings import replace_dotted
from ..mcap_io import cdr
from . import conversions as C
from .markers import WellViews
from .params_bridge import (NodeSettings, SetpointMirror, declare_settings, params_file_hint, read_settings,
                            unknown_overrides, values_of)
from .rt_loop import RealTimeLoop, TwinEngine
from .sim_support import (StartupError, Throttle, incompatible_command_qos, loop_status, mud_status,
                          parameter_change_lines, setpoint_status, usage, wants_help)

#: Services keep every request (the default keep-last 10 drops calls fired together: 300 at once got 20 answers).
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


class SimNode(Node):
    """The twin as a node. ``config`` gives the parameter defaults (overrides from the command line still win).

    ``startup_hint`` is appended to a FATAL start-up error (e.g. a params-file section that does not match).
    """

    def __init__(self, config: Config | None = None, startup_hint: str = "", **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        try:
            self._start(config or Config())
        except Exception as exc:  # noqa: BLE001 - a bad configuration: FATAL with the node's name, then raise
            self.get_logger().fatal(f"cannot start the twin: {exc}{startup_hint}")
            self.destroy_node()
            raise StartupError(str(exc)) from exc

    def _start(self, base: Config) -> None:
        self._core_names = declare_settings(self, base)
        self._node_names = declare_settings(self, NodeSettings())
        for name in unknown_overrides(self, self._core_names + self._node_names):
            self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
        cfg = follow_survey_name(read_settings(self, base, self._core_names), base)
        if cfg.well.name != self.get_parameter("well.name").value:  # well.name follows a given well.survey
            self.set_parameters([Parameter("well.name", value=cfg.well.name)])
        validate(cfg)
        self.settings: NodeSettings = read_settings(self, NodeSettings(), self._node_names)
        self.engine = TwinEngine(cfg, notify=self._notify)
        self.engine.set_paused(self.settings.start_paused)
        q = self.settings.qos
        rel = ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
        qos = QoSProfile(depth=q.depth, reliability=rel)
        self._pubs = {topic: self.create_publisher(t, topic, qos)  # hoist.mode is not live: the axial topics stay
                      for topic, t in C.STATE_TOPICS + (C.STRING_TOPIC,) + C.axial_topics(cfg)}
        # string.scheme and hoist.mode are not live either: the checkpoint is needed for the node's whole life or never
        self._checkpoint_pub = (self.create_publisher(C.CHECKPOINT_TOPIC[1], C.CHECKPOINT_TOPIC[0], qos)
                                if C.checkpoint_on(cfg) else None)
        self._checkpoint_msg = None
        self._checkpoint_sim_s: float | None = None  # sim time of the last checkpoint (None: none since the start)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._config_pub = self.create_publisher(C.CONFIG_TOPIC[1], C.CONFIG_TOPIC[0], latched)
        # latched with the state topics' depth: a late subscriber gets the last slots' setpoints at once
        self._setpoints_pub = self.create_publisher(C.SETPOINTS_TOPIC[1], C.SETPOINTS_TOPIC[0], QoSProfile(
            depth=q.depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._setpoints_msg = None
        self._clock_pub = (self.create_publisher(C.CLOCK_TOPIC[1], C.CLOCK_TOPIC[0], QoSProfile(depth=1))
                           if self.settings.publish_clock else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._views = WellViews(self, qos)  # well/markers, string/markers, the well -> borehole transform
        for i, (topic, msg_type) in enumerate(C.COMMAND_TOPICS):  # reliable: a best-effort publisher gets a WARN
            warn = SubscriptionEventCallbacks(incompatible_qos=lambda ev, t=topic: self.get_logger().warn(
                incompatible_command_qos(t, ev.last_policy_kind.name.removeprefix("RMW_QOS_POLICY_"))))
            self.create_subscription(msg_type, topic, lambda msg, i=i: self._on_command(i, msg), 10,
                                     event_callbacks=warn)
        self.create_service(Trigger, "reset", self._on_reset, qos_profile=SERVICE_QOS)
        self.create_service(SetBool, "pause", self._on_pause, qos_profile=SERVICE_QOS)
        self.add_pre_set_parameters_callback(self._follow_survey)
        self._mirror = SetpointMirror(self, self._warn_throttled)  # setpoint parameters follow the accepted cmd/*
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._epoch_ns = self.get_clock().now().nanoseconds
        self._msgs: dict = {}
        self._string_msg = None  # string/joint_states, reused like the state messages
        self._axial_msgs: dict = {}  # drilling/state and string/axial_states, the same
        self._faulted = ""
        self._fault_since: float | None = None  # monotonic time the current fault was first seen
        self._fault_gap_s = 0.0  # twin time of the steps the faulted slot did not take
        self._held_s = 0.0  # wall time spent faulted before resets: keeps the stamps increasing (see _stamp)
        self._published = 0  # state samples published (loop thread), for the published rate on /diagnostics
        self._diag_at = (time.monotonic(), 0)
        self._rejected_seen = 0
        self._rejected_by_topic = {topic: 0 for topic, _ in C.COMMAND_TOPICS}
        self._throttle = Throttle(1.0)
        self.loop_window: dict = {}  # the loop statistics of the last second (also on /diagnostics)
        self._publish_config()
        first = self.engine.last_frame()  # the setpoints in force before the first step, stamped at twin time 0
        self._publish_setpoints(first, first.t_s, self._stamp(first.t_s))
        self.create_timer(1.0, self._publish_diagnostics)
        self.loop = RealTimeLoop(self._tick, self.engine.slot_s, self.settings.real_time_factor,
                                 on_error=self._on_loop_error, priority=self.settings.thread_priority,
                                 on_priority=lambda ok, text: self._notify("info" if ok else "warn", text),
                                 on_saturated=lambda on, text: self._notify("warn" if on else "info", text))
        self.loop.start()
        self.get_logger().info(f"twin of well '{cfg.well.name}' running: {1.0 / self.engine.slot_s():g} Hz output, "
                               f"dt {cfg.sim.dt_s:g} s, real_time_factor {self.settings.real_time_factor:g}"
                               + (" (paused)" if self.engine.paused else ""))

    def destroy_node(self) -> None:
        loop = getattr(self, "loop", None)
        if loop is not None:
            loop.stop()  # first: the loop thread publishes
        super().destroy_node()

    def _on_loop_error(self, exc: BaseException) -> None:
        if self.context.ok():  # after shutdown began, a failed publish is expected
            self.get_logger().error(f"loop tick failed: {exc!r}")

    def _stamp(self, t_s: float):
        """Twin time -> stamp: epoch + twin time + the wall time spent faulted (stamps never repeat)."""
        return C.stamp_from_ns(self._epoch_ns + round((t_s + self._held_s) * 1e9))

    def _notify(self, level: str, text: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes between calls.
        if level == "warn":
            self.get_logger().warn(text)
        elif level == "error":
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)

    # -- real-time loop thread ---------------------------------------------------------------------------------------
    def _tick(self, slots: int) -> float:
        frame = self.engine.advance(slots)
        if frame is None or not self.context.ok():  # paused, faulted, or shutting down (Ctrl-C)
            return 0.0
        t_s = frame.t_s
        if frame.fault and frame.fault != self._faulted:  # stamped at the end of the slot it failed in: the
            dt = self.engine.config.sim.dt_s  # steps not taken would give the previous sample's stamp again
            self._fault_gap_s = (slots * self.engine.steps_per_slot - frame.steps) * dt
            t_s += self._fault_gap_s
            self._fault_since = time.monotonic()
            self.get_logger().error(f"numerical fault: {frame.fault}; stepping stopped, call reset to resume")
        self._faulted = frame.fault
        stamp = self._stamp(t_s)
        if self._clock_pub is not None:
            cdr.publish(self._clock_pub, C.clock_message(stamp))
        self._publish_setpoints(frame, t_s, stamp, slots)
        msgs = C.state_messages(frame.snapshot, frame.metrics, self.engine.config.well.name, stamp, self._msgs,
                                drive=drive_label(self.engine.config))
        for topic, msg in msgs.items():  # serialised here: rclpy's conversion was most of the loop (cdr.py)
            cdr.publish(self._pubs[topic], msg)
        cfg, snap = self.engine.config, frame.snapshot
        profile = C.string_message(snap, cfg, stamp, self._string_msg)
        if profile is not None:
            self._string_msg = profile
            cdr.publish(self._pubs[C.STRING_TOPIC[0]], profile)
        for topic, msg in C.axial_messages(snap, cfg, cfg.well.name, stamp, self._axial_msgs).items():
            cdr.publish(self._pubs[topic], msg)
        if self._checkpoint_pub is not None and self._checkpoint_due(snap.t_s, cfg.sim.dt_s):
            msg = C.checkpoint_message(snap, t_s, self._checkpoint_msg)
            if msg is not None:
                self._checkpoint_msg = msg
                self._checkpoint_pub.publish(msg)
                self._checkpoint_sim_s = snap.t_s
        self._views.publish(snap, cfg, stamp, self.loop.real_time_factor)
        self._published += 1
        return frame.steps * self.engine.config.sim.dt_s

    def _checkpoint_due(self, sim_s: float, dt_s: float) -> bool:
        """twin/checkpoint with the first sample after the start or a reset (the sim clock went back), then every
        CHECKPOINT_PERIOD_S."""
        last = self._checkpoint_sim_s
        return last is None or sim_s < last or sim_s - last >= C.CHECKPOINT_PERIOD_S - 0.5 * dt_s

    def _publish_setpoints(self, frame, t_s: float, stamp, slots: int = 1) -> None:
        self._setpoints_msg = C.setpoints_message(frame.snapshot, t_s, stamp, self._setpoints_msg, frame.timed_out,
                                                  slots)
        cdr.publish(self._setpoints_pub, self._setpoints_msg)

    # -- executor threads ----------------------------------------------------------------------------------------------
    def _on_command(self, index: int, msg: Float64) -> None:
        topic = C.COMMAND_TOPICS[index][0]
        kw = C.COMMAND_KEYWORDS[index]
        try:
            self.engine.command(**{kw: msg.data})
        except ValueError as exc:  # ParameterError: the core's message says what and why
            self._rejected_by_topic[topic] += 1
            self._warn_throttled(topic, f"{topic} rejected, last good setpoint kept: {exc}", "rejected")
            return
        self._mirror.sync(self.engine.targets)

    def _warn_throttled(self, key: str, text: str, what: str) -> None:
        suppressed = self._throttle.event(key)  # at most one line per second per key; all counted
        if suppressed is not None:
            more = f" ({suppressed} more {what} since the last line)" if suppressed else ""
            self.get_logger().warn(f"{text}{more}")

    def _follow_survey(self, params: list[Parameter]) -> list[Parameter]:
        """Pre-set: a change of well.survey alone also sets well.name, if the name followed the survey before."""
        names = {p.name for p in params}
        survey = next((p.value for p in params if p.name == "well.survey"), None)
        if "well.name" in names or not isinstance(survey, str):
            return params
        old = self.engine.config
        new = follow_survey_name(replace_dotted(old, {"well.survey": survey}), old)
        return params + [Parameter("well.name", value=new.well.name)] if new.well.name != old.well.name else params

    def _on_set_parameters(self, params) -> SetParametersResult:
        if self._mirror.active:  # the setpoint parameters following an accepted cmd/*: nothing to apply
            return SetParametersResult(successful=True)
        core = values_of(params, self._core_names)
        node = values_of(params, self._node_names)
        try:
            settings = replace_dotted(self.settings, node) if node else self.settings
            if core:
                self.engine.reconfigure(core)
        except Exception as exc:  # noqa: BLE001 - any failure is a rejection whose reason the caller sees
            return SetParametersResult(successful=False, reason=str(exc))
        old = {n: self.get_parameter(n).value for n in {**core, **node}}
        for line in parameter_change_lines(old, {**core, **node}):
            self.get_logger().info(line)
        self.settings = settings
        self.loop.real_time_factor = settings.real_time_factor
        if core:
            self._publish_config()
        return SetParametersResult(successful=True)

    def _on_reset(self, request, response):
        since, self._fault_since = self._fault_since, None
        if since is not None:  # the republished fault stamps ran on with the wall clock: so do the next ones
            self._held_s += self._fault_gap_s + time.monotonic() - since
        self.engine.reset()  # after the offset: the loop's first sample is stamped after every republished one
        self._faulted = ""
        response.success, response.message = True, f"initial state restored at twin time {self.engine.t_s():.3f} s"
        self.get_logger().info(f"reset: {response.message}")
        return response

    def _on_pause(self, request, response):
        was = self.engine.paused
        self.engine.set_paused(request.data)
        state = "paused" if request.data else "running"
        response.success = True
        response.message = f"{state} at twin time {self.engine.t_s():.3f} s" + (" (unchanged)" if was == request.data
                                                                                 else "")
        verb = "pause" if request.data else "resume"
        self.get_logger().info(f"{verb}: {response.message}")
        return response

    def _publish_config(self) -> None:
        self._config_pub.publish(C.config_message(dump_yaml(self.engine.config)))
        self._views.configure(self.engine.config)

    def _publish_diagnostics(self) -> None:
        e, period = self.engine, self.loop.period_s()
        self.loop_window = w = self.loop.stats.take_window(period)
        now, published = time.monotonic(), self._published
        published_hz = (published - self._diag_at[1]) / max(now - self._diag_at[0], 1e-9)
        self._diag_at = (now, published)
        fqn, well = self.get_fully_qualified_name(), e.config.well.name
        new_rejections, self._rejected_seen = e.rejected > self._rejected_seen, e.rejected
        self._diag_pub.publish(C.diagnostics_message([
            loop_status(fqn, well, w, period, published_hz, e, self.loop.real_time_factor,
                        self.loop.priority if self.loop.realtime else 0, saturated=self.loop.saturated),
            setpoint_status(fqn, well, e, self._rejected_by_topic, new_rejections), mud_status(fqn, well, e)],
            self.get_clock().now().to_msg()))
        self._mirror.sync(e.targets)  # e.g. the command timeout took the WOB off
        frame, since = e.last_frame(), self._fault_since
        if frame.fault and since is not None:  # the loop no longer publishes: keep the ERROR visible
            held = time.monotonic() - since  # stamped on with the wall clock: never a repeated stamp
            self._pubs["vibration/state"].publish(C.vibration_state(frame.snapshot, frame.metrics, well,
                                                                    self._stamp(frame.t_s + self._fault_gap_s
                                                                                + held), drive=drive_label(e.config)))


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(usage())
        return 0
    hint = params_file_hint(argv, NODE_NAME)
    rclpy.init(args=args)
    node, rc = None, 0
    try:
        node = SimNode(startup_hint=hint)
        if hint:
            node.get_logger().warn(hint.strip(" ()"))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError:  # logged FATAL by the node itself
        rc = 1
    except Exception as exc:  # noqa: BLE001 - e.g. a params file rcl cannot parse: no node to log through
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the twin: {exc}{hint}")
        rc = 1
    finally:
        # A terminal's Ctrl-C reaches `ros2 launch` and its processes, and launch forwards it: ignore a second
        # SIGINT during this short clean-up (SIGTERM and SIGKILL still work).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
