"""``player_node``: play an MCAP log onto the graph (``ros2 run drill_twin player_node --ros-args -p file:=x.mcap``).

Thin by design: parameters come from :class:`~drill_twin.ros.player.PlayerSettings` (the options of
``drill-twin replay``), the playback from :class:`~drill_twin.ros.player.Player`. The node ends when the log has
played (never with ``loop``), on SIGINT or SIGTERM. A missing, foreign or truncated file is one FATAL line and exit
code 2. See docs/ROS.md.
"""
from __future__ import annotations

import threading
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..core.errors import DrillTwinError
from .params_bridge import declare_settings, unknown_overrides
from .sim_support import StartupError, settings_usage, wants_help
from .player import Player, PlayerSettings
from .flat_settings import read_flat_settings
from .shutdown import stop_on_signals

NODE_NAME = "drill_twin_player"


class PlayerNode(Node):
    """A node that plays one log. ``defaults`` gives the parameter defaults (overrides still win)."""

    def __init__(self, defaults: PlayerSettings | None = None, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        base = defaults or PlayerSettings()
        try:
            names = declare_settings(self, base)
            for name in unknown_overrides(self, names):
                self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
            self.settings: PlayerSettings = read_flat_settings(self, base, names)
            self.player = Player(self, self.settings)
        except Exception as exc:  # noqa: BLE001 - missing / foreign / truncated file, bad parameter: one line
            raise StartupError(str(exc), self.get_logger().name) from None  # main() logs it through that logger

    def destroy_node(self) -> None:
        self.player.stop()  # first: the playback thread publishes
        super().destroy_node()


def play(node: PlayerNode, stop: threading.Event) -> None:
    """Play the node's log to the end (or until ``stop``), spinning the node meanwhile."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    node.player.start()
    try:
        while not stop.is_set() and not node.player.done.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
        node.player.stop(wait_acked_s=1.0)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def main(args=None) -> int:
    import sys

    if wants_help(list(sys.argv if args is None else args)):
        print(settings_usage("ros2 run drill_twin player_node", "Plays an MCAP log with its timing (docs/ROS.md).",
                             PlayerSettings()))
        return 0
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop, restore = stop_on_signals()
    node, rc = None, 0
    try:
        node = PlayerNode()
        play(node, stop)
        node.get_logger().info(node.player.summary_line())
        rc = 1 if node.player.error else 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:  # FATAL through the node's own (namespaced) logger
        exc.log_fatal()
        rc = 2
    except DrillTwinError as exc:  # a failure while playing: one line, no traceback
        rclpy.logging.get_logger(NODE_NAME).fatal(str(exc))
        rc = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        restore()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
