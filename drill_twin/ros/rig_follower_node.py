"""``rig_follower``: the twin following a real rig from its surface signals (docs/FOLLOW.md).

Thin by design: the model settings (every twin setting) and the ``follow.*`` settings are parameters; messages come
from :mod:`.follow_conversions`; the estimator is :class:`drill_twin.follow.follower.RigFollower` (no rclpy).
Subscribes ``rig/*`` (Vector3Stamped, z), publishes ``estimate/*`` at ``follow.output_rate_hz`` as the data allow,
and /diagnostics at 1 Hz (inputs, innovations, timing).
"""
from __future__ import annotations

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..core.derived import follow_survey_name
from ..core.params import Config
from ..core.validation import validate
from ..follow.follower import RigFollower
from ..follow.settings import NODE_NAME, PREFIX, FollowSettings, settings_from
from . import follow_conversions as F
from .params_bridge import declare_settings, read_settings, unknown_overrides
from .sim_support import StartupError, Throttle, settings_usage, wants_help

RIG_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)  # 2 s of 100-Hz data between timer calls


class RigFollowerNode(Node):
    """The follower as a node. ``config`` / ``settings`` give the parameter defaults (overrides still win)."""

    def __init__(self, config: Config | None = None, settings: FollowSettings | None = None, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        try:
            base = config or Config()
            core = declare_settings(self, base)
            follow = declare_settings(self, settings or FollowSettings(), PREFIX)
            for name in unknown_overrides(self, core + follow):
                self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
            cfg = validate(follow_survey_name(read_settings(self, base, core), base))
            s = settings_from({n: self.get_parameter(n).value for n in follow})
            self.follower = RigFollower(cfg, s)
        except Exception as exc:  # noqa: BLE001 - a bad configuration: one FATAL line from main()
            raise StartupError(str(exc), self.get_logger().name) from None
        self._hw = cfg.well.name
        self._pubs = {topic: self.create_publisher(t, topic, 10) for topic, t in F.ESTIMATE_TOPICS}
        self._diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for topic, msg_type in F.RIG_TOPICS:
            name = topic.split("/", 1)[1]
            self.create_subscription(msg_type, topic, lambda m, n=name: self._on_sample(n, m), RIG_QOS)
        self._throttle = Throttle(5.0)
        self._published = 0
        self._busy_s = 0.0  # wall time in process() since the last diagnostics
        self._max_update_s = 0.0
        self._cpu_at = (time.monotonic(), time.process_time())
        self.create_timer(1.0 / s.output_rate_hz, self._on_timer)
        self.create_timer(1.0, self._on_diagnostics)
        self.get_logger().info(f"following rig/* on well '{cfg.well.name}' with {s.members} members of "
                               f"{s.model_elements} elements")

    def _on_sample(self, name: str, msg) -> None:
        now = time.monotonic()
        reason = self.follower.add(name, F.stamp_s(msg, self.get_clock().now().nanoseconds * 1e-9), msg.vector.z,
                                   now)
        if reason:
            suppressed = self._throttle.event(f"rig/{name}")
            if suppressed is not None:
                self.get_logger().warn(reason + (f" ({suppressed} more since the last line)" if suppressed else ""))

    def _on_timer(self) -> None:
        start = time.monotonic()
        try:
            estimates = self.follower.process()
        except Exception as exc:  # noqa: BLE001 - never crash on data: say it, keep running
            self.get_logger().error(f"estimator failed: {exc}")
            return
        took = time.monotonic() - start
        self._busy_s += took
        self._max_update_s = max(self._max_update_s, took)
        ens = self.follower.ensemble
        intervals, observed = (ens.intervals, ens.observed) if ens else ((), None)
        for est in estimates:
            for topic, msg in F.estimate_messages(est, intervals, self._hw, observed).items():
                self._pubs[topic].publish(msg)
            self._published += 1

    def _on_diagnostics(self) -> None:
        now, cpu = time.monotonic(), time.process_time()
        wall = max(1e-9, now - self._cpu_at[0])
        timing = {"estimates_published": self._published, "cpu_share": (cpu - self._cpu_at[1]) / wall,
                  "busy_share": self._busy_s / wall, "max_update_s": self._max_update_s}
        self._cpu_at, self._busy_s, self._max_update_s = (now, cpu), 0.0, 0.0
        statuses = F.diagnostics_statuses(self.follower, now, timing, self._hw)
        self._diag.publish(F.C.diagnostics_message(statuses, self.get_clock().now().to_msg()))


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(settings_usage("ros2 run drill_twin rig_follower", "Follows a rig from rig/* and publishes "
                             "estimate/* (docs/FOLLOW.md). Model settings: those of sim_node.", FollowSettings()))
        return 0
    rclpy.init(args=args)
    node, rc = None, 0
    try:
        node = RigFollowerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:
        exc.log_fatal()
        rc = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
