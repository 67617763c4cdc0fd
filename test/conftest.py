"""Suite-wide set-up: compile the twin's physics kernel once, before any test runs.

On a clean clone numba's cache is cold, and the first ``Simulator.step`` of a pytest process compiles the kernel
(13 s on a quiet 2-core machine, much more on a loaded one). Inside a real-time test that compile is the twin's
first tick: a twin that publishes nothing for tens of seconds. Several tests failed in clean-clone CI runs for that
reason alone, each after its own fixed wait. Compiling here (``cache=True`` writes the kernel to disk, so
subprocesses load it instead of compiling) takes the compile out of every test's timing.
"""
from __future__ import annotations

import signal

import pytest

# Ctrl-C reaches the processes the tests start, as it does a user's at a terminal. A suite started as a background
# job of a non-interactive shell (`.ci/run &`, nohup) inherits SIGINT *ignored*, and an ignored signal stays ignored
# across fork and exec: every child the tests start then ignores the SIGINT they send it (a Python child does not
# even install its KeyboardInterrupt handler). Whether a child got it depended on whether an rclpy context with
# signal handlers happened to be alive in this process at that moment (rclpy installs its handler over the ignored
# disposition and restores "ignored" at shutdown): `test_interrupted_run_leaves_no_partial_file` and the controller's
# hand-back test hung in a loaded clean-clone run for that reason alone. A caught signal is reset to the default on
# exec, so installing Python's handler here gives every child the default disposition.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernel():
    from drill_twin.core.params import SEED_MODEL, Config
    from drill_twin.core.settings import replace_dotted
    from drill_twin.core.simulator import Simulator

    for dotted in ({}, SEED_MODEL):  # the distributed default and the seed's lumped model (one signature today)
        Simulator(replace_dotted(Config(), dotted)).step(2)
    yield
