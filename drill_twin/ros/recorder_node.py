"""``recorder_node``: record the twin's topics into rosbag2-compatible MCAP (``ros2 run drill_twin recorder_node``).

Thin by design: parameters come from :class:`~drill_twin.ros.recorder.RecorderSettings` (declared through
:mod:`.params_bridge`), the recording from :class:`~drill_twin.ros.recorder.Recorder`. Timers run on the steady
clock, so discovery and flushing continue under ``use_sim_time``. SIGINT/SIGTERM finish the file and log the counts.
Parameters, rules and measurements: docs/ROS.md.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .flat_settings import read_flat_settings
from .params_bridge import declare_settings, unknown_overrides
from .sim_support import StartupError, settings_usage, wants_help
from .recorder import Recorder, RecordingReport
from .recorder_settings import RecorderSettings
from .shutdown import stop_on_signals

NODE_NAME = "drill_twin_recorder"


class RecorderNode(Node):
    """The recorder as a node; ``node_kwargs`` go to rclpy (``context``, ``parameter_overrides``, ``namespace``)."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        try:
            names = declare_settings(self, RecorderSettings())
            for name in unknown_overrides(self, names):
                self.get_logger().warn(f"parameter '{name}' from the command line/params file is not a setting")
            self.settings: RecorderSettings = read_flat_settings(self, RecorderSettings(), names)
            self.recorder = Recorder(self, self.settings)
        except Exception as exc:  # noqa: BLE001 - a bad parameter or output: through this node's logger, namespaced
            raise StartupError(f"cannot start the recorder: {exc}", self.get_logger().name) from None
        self.report: RecordingReport | None = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(self.settings.discovery_interval_s, self.recorder.discover,
                                                  clock=steady)
        self._flush_timer = self.create_timer(self.settings.flush_interval_s, self.recorder.flush, clock=steady)
        self.recorder.discover()

    def finish(self) -> RecordingReport:
        """Stop recording, finish the file(s) and log one line with the counts (once)."""
        if self.report is None:
            self.destroy_timer(self._discovery_timer)
            self.destroy_timer(self._flush_timer)
            self.report = self.recorder.close()
            log = self.get_logger().error if self.report.error else self.get_logger().info
            log(self.report.summary_line())
        return self.report

    def destroy_node(self) -> None:
        self.finish()
        super().destroy_node()


#: After a write error the node lingers this long [s], publishing the ERROR on /diagnostics, then exits 1.
FAILED_GRACE_S = 1.5


def main(args=None) -> int:
    import sys

    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(settings_usage("ros2 run drill_twin recorder_node", "Records the twin's topics (and any listed) to "
                             "MCAP that rosbag2, rosbags and Foxglove read (docs/ROS.md).", RecorderSettings()))
        return 0
    # Our own SIGINT/SIGTERM handling: rclpy's would invalidate the context before the file is finished and the
    # summary line logged. The flag is seen within one spin_once timeout.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop, _ = stop_on_signals()
    node, rc = None, 0
    try:
        node = RecorderNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        failed_at = None
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if node.recorder.failed:  # a write error ends the node, once /diagnostics had a moment to carry it
                failed_at = failed_at or time.monotonic()
                if time.monotonic() - failed_at > FAILED_GRACE_S:
                    break
                node.recorder.publish_diagnostics()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:  # FATAL through the node's own (namespaced) logger
        exc.log_fatal()
        rc = 1
    except Exception as exc:  # noqa: BLE001 - e.g. a params file rcl cannot parse: no node to log through
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the recorder: {exc}")
        rc = 1
    finally:
        if node is not None:
            node.destroy_node()
            if node.report is not None and node.report.error:
                rc = 1  # the recording failed (ERROR logged and on /diagnostics): a supervisor must see it
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
