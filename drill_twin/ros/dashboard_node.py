"""``dashboard_node``: a live web page of the twin, fed only by the topic contract (node ``drill_twin_dashboard``).

It subscribes to the state topics, ``twin/config``, ``string/joint_states`` (when the twin publishes it) and the
twin's ``/diagnostics`` and ``/rosout`` lines, so it works the same on a live twin, on a twin in another namespace
(start it in that namespace) and on ``drill-twin replay``. The page's controls publish ``cmd/rotary_speed`` and
``cmd/wob`` (SI) and call ``pause`` / ``reset``; a rejection is shown with the twin's own WARN text from /rosout.
Settings: :class:`drill_twin.dashboard.settings.DashboardSettings`. Page and server: :mod:`drill_twin.dashboard`.
"""
from __future__ import annotations

import concurrent.futures
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from ..dashboard.model import RPM_PER_RAD_S, DashboardModel, page_units
from ..dashboard.server import DashboardServer
from ..dashboard.settings import NODE_NAME, DashboardSettings
from . import conversions as C
from .batch_subscriptions import BatchSubscriptions
from .params_bridge import declare_settings, read_settings, unknown_overrides
from .sim_support import settings_usage, wants_help

#: The distributed string's profile: one joint per pipe element, top-down (absent with string.model = lumped).
STRING_TOPIC = C.STRING_TOPIC
WARN = 30


def _t(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _status_values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


class DashboardNode(Node):
    """Subscribes to the twin of its namespace, serves the page; :attr:`server` has the URL once started."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        names = declare_settings(self, DashboardSettings())
        for name in unknown_overrides(self, names):
            self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
        s = self.settings = read_settings(self, DashboardSettings(), names)
        self.model = DashboardModel(s.history_s, s.trail_s, s.stale_s, controls=s.controls_enabled)
        ns = self.get_namespace().rstrip("/")
        self._twin_fqn = f"{ns}/{s.twin_node}"
        self._twin_logger = self._twin_fqn.lstrip("/").replace("/", ".")
        # The state topics are taken in batches, twice per page update: every sample for the charts and the
        # trail, the newest only for the rest (no executor round per 100-Hz message: see batch_subscriptions).
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self._feed = BatchSubscriptions(self, NODE_NAME + "_feed")
        types = dict(C.STATE_TOPICS)
        self._feed.add(types["drive/joint_states"], "drive/joint_states", self._on_drive, qos)
        self._feed.add(types["bha/lateral_position"], "bha/lateral_position", self._on_position, qos)
        self._feed.add(types["contact/wrench"], "contact/wrench", self._on_contact, qos, latest_only=True)
        self._feed.add(types["vibration/state"], "vibration/state", self._on_vibration, qos, latest_only=True)
        self._feed.add(STRING_TOPIC[1], STRING_TOPIC[0], self._on_string, qos, latest_only=True)
        self._feed.add(C.DRILLING_TOPIC[1], C.DRILLING_TOPIC[0], self._on_drilling, qos, latest_only=True)
        self.create_timer(0.5 / s.update_rate_hz, self._feed.drain)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(C.CONFIG_TOPIC[1], C.CONFIG_TOPIC[0], lambda m: self.model.set_config(m.data),
                                 latched)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.create_subscription(Log, "/rosout", self._on_rosout, 50)
        self._cmd_pubs = self._srv_clients = None
        if s.controls_enabled:
            self._cmd_pubs = {"rotary_speed_rpm": self.create_publisher(Float64, "cmd/rotary_speed", 10),
                              "wob_kn": self.create_publisher(Float64, "cmd/wob", 10)}
            self._srv_clients = {"pause": self.create_client(SetBool, "pause"),
                                 "reset": self.create_client(Trigger, "reset")}
        extra = tuple(h.strip() for h in s.allowed_hosts.split(",") if h.strip())
        self.server = DashboardServer(self.model, self._command if s.controls_enabled else None, s.host, s.port,
                                      s.update_rate_hz, allow_remote=s.allow_remote, allowed_hosts=extra,
                                      warn=self.get_logger().warn)
        self.server.start()  # DashboardError (port in use): the caller reports it
        mode = "" if s.controls_enabled else " (read-only)"
        self.get_logger().info(f"dashboard of {self._twin_fqn} on {self.server.url}{mode}")

    def destroy_node(self) -> None:
        self.server.stop()
        self._feed.destroy()
        super().destroy_node()

    # -- topics in -------------------------------------------------------------------------------------------------
    def _on_position(self, m) -> None:
        self.model.add_position(_t(m), m.point.x, m.point.y)

    def _on_contact(self, m) -> None:
        self.model.set_contact(m.wrench.force.x, m.wrench.force.y)

    def _on_drive(self, m) -> None:
        if len(m.velocity) >= 2 and len(m.effort) >= 2:
            self.model.add_drive(_t(m), m.velocity[0], m.velocity[1], m.effort[0], m.effort[1])

    def _on_vibration(self, m) -> None:
        for st in m.status:
            if st.name == C.VIBRATION_STATUS_NAME:
                self.model.set_vibration(int.from_bytes(st.level, "little") if isinstance(st.level, bytes)
                                         else int(st.level), st.message, _status_values(st))

    def _on_drilling(self, m) -> None:
        for st in m.status:
            if st.name == C.DRILLING_STATUS_NAME:
                self.model.set_drilling(_status_values(st))

    def _on_string(self, m) -> None:
        self.model.set_string(list(m.velocity), list(m.name))

    def _on_diagnostics(self, m) -> None:
        found = {st.name.rsplit(": ", 1)[-1]: _status_values(st) for st in m.status
                 if st.name.startswith(self._twin_fqn + ": ")}
        if found:
            self.model.set_diagnostics(found.get("setpoints"), found.get("loop"))

    def _on_rosout(self, m) -> None:
        if m.name == self._twin_logger and m.level >= WARN and " rejected" in m.msg:
            self.model.add_event("rejected", page_units(m.msg))  # the twin speaks SI, the page rpm and kN

    # -- commands from the page (web server thread) ------------------------------------------------------------
    def _command(self, op: str, what: str, value):
        if op == "set":
            pub = self._cmd_pubs[what]
            si, unit = (value / RPM_PER_RAD_S, "rad/s") if what == "rotary_speed_rpm" else (value * 1e3, "N")
            pub.publish(Float64(data=si))
            return True, f"{pub.topic_name} = {si:.6g} {unit} sent"
        client = self._srv_clients[what]
        name = self.resolve_service_name(client.srv_name)
        if not client.service_is_ready():
            return False, f"service {name} is not available (is the twin running?)"
        req = SetBool.Request(data=bool(value)) if what == "pause" else Trigger.Request()
        out: concurrent.futures.Future = concurrent.futures.Future()

        def done(fut) -> None:
            res = fut.result()
            if res is not None and res.success and what == "pause":
                self.model.set_paused(bool(value))  # the banner says PAUSED now, not at the next /diagnostics
            out.set_result((False, f"{name}: no response") if res is None
                           else (bool(res.success), f"{name}: {res.message}"))

        client.call_async(req).add_done_callback(done)
        return out


def usage() -> str:
    """The ``dashboard_node --help`` text: what it serves and its parameters (from their one definition)."""
    return settings_usage("ros2 run drill_twin dashboard_node", "A live web page of the twin in this namespace (drill_twin.dashboard): "
                          "it subscribes to the twin's topics and serves http://HOST:PORT/.", DashboardSettings())


def main(args=None) -> int:
    if wants_help(list(sys.argv if args is None else args)):
        print(usage())
        return 0
    rclpy.init(args=args)
    node, rc = None, 0
    try:
        node = DashboardNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - a bad setting or a port in use: say why and exit non-zero
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the dashboard: {exc}")
        rc = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
