"""The core's modules import each other without a circle (issue 22 item 8): a reader following a setting from
params.py to the kernel never goes back up a level. Counts module-level and function-level relative imports."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / "drill_twin" / "core"


def _graph() -> dict[str, set[str]]:
    graph = {}
    for path in CORE.glob("*.py"):
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps.update([node.module.split(".")[0]] if node.module else [a.name for a in node.names])
        graph[path.stem] = deps
    return graph


def test_no_import_circle_in_the_core():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        for dep in sorted(graph.get(name, ())):
            if dep not in graph:
                continue
            assert state.get(dep) != 1, "import circle: " + " -> ".join(path[path.index(dep):] + [dep])
            if dep not in state:
                visit(dep, path + [dep])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert {"params", "equivalent", "distributed", "derived", "validation", "stability"} <= set(graph)
    assert not graph["params"] & {"equivalent", "distributed", "derived", "stability", "validation"}


def test_the_shipped_twin_starts_without_scipy_optimize():
    """Issue 22 item 6 (first message within 2 s): scipy.optimize costs 0.35 s of imports and is needed only by the
    torsional-frequency search and the steady start, which sim_node's start on the shipped default never runs. A
    module-level import would put it back on every start. (scipy.linalg is imported by numba itself, on its first
    cache load, so it is not ours to avoid.)"""
    code = ("import sys; import drill_twin.ros.sim_node; from drill_twin.config_io import load_config; "
            "from drill_twin.core.simulator import Simulator; s = Simulator(load_config()); s.step(0.01); "
            "bad = sorted(m for m in sys.modules if m.startswith('scipy.optimize')); assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=600)
