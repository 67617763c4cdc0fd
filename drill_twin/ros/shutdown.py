"""Ending a node on SIGINT/SIGTERM without an exception thrown into whatever the main thread is doing.

rclpy's own handlers invalidate the context at once (a node could then not hand the drive back, finish a file or
publish its last message), and Python's default SIGINT handler raises KeyboardInterrupt wherever the main thread
happens to be: inside one of rclpy's pybind11 calls it arrives as a different error ("Unable to convert call
argument '0' to Python object", seen in a loaded CI run of the controller node) and the node exits as if it had
failed. Instead a signal sets an event that the node's spin loop polls (``executor.spin_once(timeout_sec=...)``).
"""
from __future__ import annotations

import signal
import threading
from typing import Callable


def stop_on_signals() -> tuple[threading.Event, Callable[[], None]]:
    """An event set by SIGINT/SIGTERM, and a function that restores the previous handlers. Off the main thread
    (where handlers cannot be set) the event is never set by a signal."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():  # only the main thread may set handlers
        return stop, lambda: None
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}

    def restore() -> None:
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    return stop, restore


__all__ = ["stop_on_signals"]
