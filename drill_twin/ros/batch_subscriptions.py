"""Subscriptions read in batches by a timer, instead of one executor round per message.

A viewer such as the dashboard needs the twin's 100-Hz samples only when it draws (20 times a second). rclpy's
executor costs tens of microseconds per message; when the viewer shares a process with the twin (``drill-twin run
--dashboard``) that time is taken from the twin's loop thread through the GIL. Here the subscriptions belong to a
helper node that no executor spins, so no callback runs per message; :meth:`BatchSubscriptions.drain` (called from a
timer of the owning node) takes every queued message with ``Subscription.handle.take_message`` (what rclpy's
executor itself calls). A ``latest_only`` subscription takes its messages raw and deserializes only the newest.

If that rclpy API is missing, one WARN is logged and plain executor subscriptions on the owning node are used.
"""
from __future__ import annotations

from typing import Any, Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message

DRAIN_LIMIT = 1000  # messages taken per subscription per drain at most (the queue depth bounds it anyway)


class BatchSubscriptions:
    """Subscriptions of ``owner``'s namespace, delivered to their handlers when :meth:`drain` is called."""

    def __init__(self, owner: Node, name: str) -> None:
        self._owner = owner
        self._node: Node | None = Node(name, context=owner.context, namespace=owner.get_namespace(),
                                       enable_rosout=False, start_parameter_services=False)
        self._subs: list[tuple[Any, Callable[[Any], None], bool]] = []
        self.batched = True

    def add(self, msg_type: type, topic: str, handler: Callable[[Any], None], qos: QoSProfile,
            latest_only: bool = False) -> None:
        """Deliver ``topic``'s messages to ``handler`` at each drain (only the newest if ``latest_only``)."""
        if not self.batched:
            self._owner.create_subscription(msg_type, topic, handler, qos)
            return
        sub = self._node.create_subscription(msg_type, topic, lambda _m: None, qos, raw=latest_only)
        self._subs.append((sub, handler, latest_only))

    def drain(self) -> None:
        """Take every queued message now and hand it over (in order; newest only for ``latest_only``)."""
        for sub, handler, latest_only in list(self._subs):
            try:
                last = None
                for _ in range(DRAIN_LIMIT):
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, latest_only)
                    if taken is None:
                        break
                    if latest_only:
                        last = taken[0]
                    else:
                        handler(taken[0])
                if last is not None:
                    handler(deserialize_message(last, sub.msg_type))
            except (AttributeError, TypeError) as exc:  # rclpy internals changed: plain subscriptions instead
                self._fall_back(exc)
                return

    def _fall_back(self, exc: BaseException) -> None:
        self._owner.get_logger().warn(f"taking queued messages in batches is not possible ({exc!r}); using one "
                                      "executor callback per message")
        subs, self._subs, self.batched = self._subs, [], False
        for sub, handler, _ in subs:
            self._owner.create_subscription(sub.msg_type, sub.topic_name, handler, sub.qos_profile)
        self.destroy()

    def destroy(self) -> None:
        if self._node is not None:
            self._node.destroy_node()
            self._node = None
        self._subs = []


__all__ = ["BatchSubscriptions"]
