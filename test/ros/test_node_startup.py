"""recorder_node and player_node as installed: --help, and FATAL start-up errors through the node's own logger."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

DOMAIN_ID = 100 + os.getpid() % 100  # as test_mcap_io: per process
BIN = Path(sys.executable).parent


def _run(*argv: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True, timeout=60, env=env)


@pytest.mark.parametrize("exe,param", [("recorder_node", "flush_interval_s"), ("player_node", "rate")])
def test_help_lists_the_parameters_and_starts_nothing(exe, param):
    out = _run(exe, "--help")
    assert out.returncode == 0 and out.stdout.startswith(f"usage: ros2 run drill_twin {exe}")
    assert f"  {param} (default" in out.stdout and out.stderr == ""


def test_recorder_fatal_names_the_node_with_its_namespace():
    out = _run("recorder_node", "--ros-args", "-r", "__ns:=/rigX", "-p", "flush_interval_s:=-5.0")
    assert out.returncode == 1
    fatal = [ln for ln in out.stderr.splitlines() if "[FATAL]" in ln]
    assert len(fatal) == 1 and "[rigX.drill_twin_recorder]" in fatal[0] and "flush_interval_s" in fatal[0]
    assert "Traceback" not in out.stderr
