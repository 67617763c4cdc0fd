"""Shared helpers for the in-process ROS tests (imported as ``from ros_helpers import ...``; no conftest).

Each test module owns one :class:`RosHarness`: its own Context and ROS domain id, a SingleThreadedExecutor spun in
a thread that is joined at the end (ROS_NOTES: without the join the process aborts at exit).
"""
from __future__ import annotations

import math
import os
import threading
import time
from typing import Any, Callable, Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from drill_twin.core.params import TABLE1_WOB_N, TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted


def twin_config(**dotted: Any) -> Config:
    """Config() on a straight hole with a fixed T_z (no torque-drag needed), started from rest, with the ideal speed
    drive (setpoints apply at once: these tests are about the ROS plumbing; the stiff PI default of the rig's top
    drive takes seconds to reach a new speed, test/core/test_drive_control.py tests it), torsional with the WOB
    imposed at Table 1's 20 kN (params.TORSIONAL_MODEL; the tests of the axial string's topics set hoist.mode, and
    then the wall friction is the straight hole's, not a fixed T_z), plus dotted overrides."""
    base = {"well.survey": "", "pipe.torque_loss_n_m": 5000.0, "sim.initial_state": "rest", "drive.mode": "speed",
            **TORSIONAL_MODEL, "bit.wob_n": TABLE1_WOB_N}
    if dotted.get("hoist.mode", "wob") != "wob":
        base["pipe.torque_loss_n_m"] = -1.0
    base.update(dotted)
    return replace_dotted(Config(), base)


#: Waits are upper bounds: a passing wait returns as soon as its condition holds, so a generous budget costs
#: nothing, while DDS discovery on a loaded 2-core machine (CI, other test runs) can take seconds.
WAIT_SLACK = float(os.environ.get("DRILL_TWIN_TEST_WAIT_SLACK", "3"))


def wait_until(pred: Callable[[], Any], timeout: float, interval: float = 0.01) -> Any:
    """Poll ``pred`` until truthy (returned) or ``timeout`` * WAIT_SLACK [s] (returns the last falsy value)."""
    end = time.monotonic() + timeout * WAIT_SLACK
    while True:
        value = pred()
        if value or time.monotonic() > end:
            return value
        time.sleep(interval)


def wait_for_log(capfd: Any, text: str, timeout: float) -> str:
    """The stderr captured by ``capfd`` until it holds ``text`` or ``timeout`` (wait_until) has passed: a node's
    counter or state can change before its executor thread has written the log line that goes with it."""
    seen: list[str] = []

    def logged() -> bool:
        seen.append(capfd.readouterr().err)
        return text in "".join(seen)
    wait_until(logged, timeout)
    return "".join(seen)


def tap_publisher(node: Node, topic: str, convert: Callable[[Any], Any]) -> list:
    """Every message that ``node`` (a twin in this process) publishes on ``topic``, converted by ``convert`` at
    publish time (the twin reuses its message objects). The ground truth of what was sent: a probe subscription
    is not, on a loaded machine its executor falls behind and its queue drops samples that another subscriber
    (the dashboard) still receives."""
    from rclpy.serialization import deserialize_message

    pub = node._pubs[topic]
    seen: list = []
    lock = threading.Lock()
    original = pub.publish

    def publish(msg: Any) -> None:  # (the twin sends its per-sample messages serialised: mcap_io.cdr)
        with lock:
            seen.append(convert(deserialize_message(msg, pub.msg_type) if isinstance(msg, bytes) else msg))
        original(msg)

    pub.publish = publish
    return seen


class Collector:
    """Every message of one topic with its receive time (monotonic [s]); thread-safe reads."""

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile | int = 100) -> None:
        self.topic = topic
        self._lock = threading.Lock()
        self._items: list[tuple[float, Any]] = []
        self.sub = node.create_subscription(msg_type, topic, self._cb, qos)

    def _cb(self, msg: Any) -> None:
        with self._lock:
            self._items.append((time.monotonic(), msg))

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def items(self, since: float = -math.inf, until: float = math.inf) -> list[tuple[float, Any]]:
        with self._lock:
            return [(t, m) for t, m in self._items if since <= t <= until]

    def msgs(self, since: float = -math.inf) -> list[Any]:
        return [m for _, m in self.items(since)]

    def last(self) -> Any:
        with self._lock:
            return self._items[-1][1] if self._items else None

    def wait_count(self, n: int, timeout: float, since: float = -math.inf) -> bool:
        return bool(wait_until(lambda: len(self.items(since)) >= n, timeout))


def latched_qos() -> QoSProfile:
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RosHarness:
    """A Context on its own domain, a probe node, and an executor thread.

    The thread spins in short ``spin_once`` slices under a lock; entities are destroyed only while it holds the
    lock (``remove``, ``destroy_subscription``), so the executor never waits on a handle being destroyed (which
    kills a plain ``executor.spin`` thread with InvalidHandle and silences every later test). A node that destroys
    its own entities from the test thread (``RecorderNode.finish``) can still race it: that InvalidHandle is
    caught and the spin goes on (a loaded clean-clone run lost the executor that way, and with it every later
    test of the module).
    """

    def __init__(self, domain_id: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.probe = rclpy.create_node("test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.probe)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            with self._lock:
                try:
                    self.executor.spin_once(timeout_sec=0.02)
                except ExternalShutdownException:
                    return
                except _rclpy.InvalidHandle:  # an entity destroyed by another thread while the wait set was built
                    continue  # (e.g. RecorderNode.finish from the test thread): the next spin builds a new one
            time.sleep(0)  # let a waiting remove() take the lock

    def add(self, node: Node) -> Node:
        self.executor.add_node(node)
        return node

    def remove(self, node: Node) -> None:
        with self._lock:
            self.executor.remove_node(node)
            node.destroy_node()

    def destroy_subscription(self, sub: Any) -> None:
        with self._lock:
            self.probe.destroy_subscription(sub)

    def destroy_publisher(self, pub: Any) -> None:
        with self._lock:
            self.probe.destroy_publisher(pub)

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 5.0) -> Any:
        """Call a service from the probe node and wait for the response (None on timeout)."""
        client = self.probe.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                return None
            future = client.call_async(request)
            wait_until(future.done, timeout)
            return future.result() if future.done() else None
        finally:
            with self._lock:
                self.probe.destroy_client(client)

    def shutdown(self) -> None:
        self._stop.set()
        self._thread.join(10.0)
        self.executor.shutdown()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)


def numbers(msg: Any) -> Iterator[float]:
    """Every numeric value of a message, recursively; KeyValue values that parse as numbers included."""
    if isinstance(msg, (bool, bytes, str)):
        if isinstance(msg, str):
            try:
                yield float(msg)
            except ValueError:
                pass
        return
    if isinstance(msg, (int, float)):
        yield float(msg)
        return
    if hasattr(msg, "get_fields_and_field_types"):
        for field in msg.get_fields_and_field_types():
            yield from numbers(getattr(msg, field))
        return
    try:
        items = list(msg)
    except TypeError:
        return
    for item in items:
        yield from numbers(item)


def all_finite(msgs: list[Any]) -> bool:
    return all(math.isfinite(v) for m in msgs for v in numbers(m))
