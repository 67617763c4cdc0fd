"""``drill-twin run``: the real-time twin (sim_node, and the recorder with ``--record``) in one process.

A MultiThreadedExecutor spins the nodes; a one-line status (top-drive rpm, bit rpm, regime, severity, achieved
real-time factor) is rewritten in place twice a second. Ctrl-C (or SIGTERM) shuts down cleanly, exit 0: our own
signal handler stops the spin, the recorder finishes its file while the context is still valid, then the twin.
"""
from __future__ import annotations

import importlib
import math
import signal
import sys
import threading

from .dashboard import add_options as add_dashboard_options

RECORDER_MODULE = "drill_twin.ros.recorder_node"


def register(sub) -> None:
    p = sub.add_parser("run", help="run the real-time ROS 2 twin with a live status line",
                       description="Start the sim_node twin (and the MCAP recorder with --record) in one process.")
    p.add_argument("--config", metavar="FILE", help="YAML config / ROS params file (default: the shipped one)")
    p.add_argument("--mud", default=None, help="a named drilling fluid (core/muds.py: table1, wbm_light, obm), "
                   "applied before --set")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. --set bit.wob_n=30000 (repeatable)")
    p.add_argument("--record", metavar="OUT.mcap", help=f"also record every topic (needs {RECORDER_MODULE})")
    p.add_argument("--namespace", default="", metavar="NS", help="ROS namespace of the twin, e.g. /rig7")
    p.add_argument("--dashboard", nargs="?", type=int, const=-1, default=None, metavar="PORT",
                   help="also serve the live web page (drill-twin dashboard) in this process, on PORT "
                        "(default: the dashboard's port setting)")
    add_dashboard_options(p, prefix="dashboard-")
    p.set_defaults(func=run)


def _recorder(path: str, namespace: str, context):
    """The recorder node writing ``path``, in the twin's namespace (so it records the twin's topics)."""
    from rclpy.parameter import Parameter

    from ..core.errors import ParameterError

    try:
        module = importlib.import_module(RECORDER_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name != RECORDER_MODULE:
            raise
        raise ParameterError("--record", path, f"a build that ships {RECORDER_MODULE}") from None
    return module.RecorderNode(context=context, namespace=namespace or None,
                               parameter_overrides=[Parameter("output", value=str(path))])


def _dashboard(args, context):
    """The dashboard node in the twin's namespace, with the --dashboard-* options (None without --dashboard)."""
    if args.dashboard is None:
        return None
    from ..dashboard.settings import DashboardSettings
    from ..ros.dashboard_node import DashboardNode
    from .dashboard import overrides

    port = DashboardSettings().port if args.dashboard < 0 else args.dashboard
    params = overrides(args.dashboard_host, port, args.dashboard_read_only, args.dashboard_update_rate,
                       args.dashboard_allow_remote, args.dashboard_allow_host)
    node = DashboardNode(context=context, namespace=args.namespace or None, parameter_overrides=params)
    print(f"dashboard: {node.server.url}", flush=True)
    return node


def _resume_when_recording(twin, recorder, namespace: str | None, timeout_s: float = 10.0):
    """A poll function that resumes the paused twin once the recorder subscribes to every state topic and to
    drive/setpoints (which a live log needs to be re-simulated)."""
    import time

    from ..ros.conversions import SETPOINTS_TOPIC, STATE_TOPICS

    prefix = (namespace or "").rstrip("/")
    wanted = {f"{prefix}/{topic}" for topic, _ in STATE_TOPICS + (SETPOINTS_TOPIC,)}
    deadline = time.monotonic() + timeout_s

    def poll() -> bool:
        if wanted <= set(recorder.recorder.channels) or time.monotonic() > deadline:
            twin.engine.set_paused(False)
            return True
        return False

    return poll


def status_line(twin) -> str:
    """One line: twin time, top-drive and bit speed [rpm], regime, stick-slip severity, achieved RTF."""
    from ..core.params import rad_s_to_rpm as _rpm
    from ..ros.conversions import metric

    f = twin.engine.last_frame()
    s, m = f.snapshot, f.metrics
    sev = metric(m, "stick_slip_severity")
    sev_text = f"{sev:4.2f}" if isinstance(sev, float) and math.isfinite(sev) else " n/a"
    state = "FAULT" if f.fault else ("paused" if twin.engine.paused else str(metric(m, "regime")))
    line = (f"t {f.t_s:9.1f} s | top drive {_rpm(s['w_td_rad_s']):6.1f} rpm | bit {_rpm(s['w_rad_s']):6.1f} rpm"
            f" | {state:<19} | severity {sev_text} | RTF {twin.loop_window.get('rtf', 0.0):4.2f}")
    if len(s.drilling):  # the axial string: what the driller's display shows beside the rotation
        line += (f" | hook {s['hook_load_n'] / 1e3:7.1f} kN | WOB {s['bit_wob_n'] / 1e3:5.1f} kN"
                 f" | ROP {s['rop_m_s'] * 3600.0:5.1f} m/h | bit {s['bit_depth_m']:8.2f} m"
                 f" | hole {s['hole_depth_m']:8.2f} m")
    return line


def run(args) -> int:
    from ..config_io import load_config, parse_set
    from ..core.errors import ParameterError

    from ..core.muds import mud_settings

    cfg = load_config(args.config, {**mud_settings(args.mud), **parse_set(args.set)})  # ParameterError: exit 2
    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from ..ros.sim_node import SimNode

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    nodes, executor, rc = [], MultiThreadedExecutor(), 0
    try:
        from rclpy.parameter import Parameter

        # With --record the twin starts paused and resumes once the recorder has its topics, so that the log
        # holds the twin from its start (what `drill-twin resimulate` needs).
        twin = SimNode(cfg, namespace=args.namespace or None,
                       parameter_overrides=[Parameter("start_paused", value=bool(args.record))])
        nodes.append(twin)
        resume, recorder = None, None
        if args.record:
            recorder = _recorder(args.record, args.namespace, twin.context)
            nodes.append(recorder)
            if recorder.recorder.failed:  # e.g. an unwritable path: one line, exit 2, nothing left running
                raise ParameterError("--record", args.record, "a writable .mcap path or directory",
                                     recorder.recorder.output.error)
            resume = _resume_when_recording(twin, recorder, args.namespace)
        dashboard = _dashboard(args, twin.context)
        if dashboard is not None:
            nodes.append(dashboard)
        for node in nodes:
            executor.add_node(node)

        def show() -> None:
            sys.stdout.write("\r" + status_line(twin))
            sys.stdout.flush()

        twin.create_timer(0.5, show)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if resume is not None and resume():
                resume = None
            if recorder is not None and recorder.recorder.failed:
                rc = 1  # writing failed while running: stop, and say so in the exit code
                print(f"\ndrill-twin run: error: recording stopped: {recorder.recorder.output.error}",
                      file=sys.stderr)
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        sys.stdout.write("\n")
        for node in reversed(nodes):  # the recorder first: it finishes its file while the twin still runs
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return rc
