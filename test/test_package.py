"""The package is a real ament_python package: metadata, shipped config, and `colcon build`."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from drill_twin.config_io import annotated_yaml, load_config
from drill_twin.core.params import Config

ROOT = Path(__file__).resolve().parent.parent
VENV_BIN = Path(sys.executable).parent


def test_package_xml_format3_with_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "drill_twin"
    email = root.find("maintainer").get("email")
    assert "@" in email and "." in email.split("@")[1]
    deps = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "std_msgs", "geometry_msgs", "sensor_msgs", "diagnostic_msgs", "std_srvs",
                "rosgraph_msgs", "python3-numpy", "python3-scipy"):
        assert dep in deps
    assert "python3-pytest" in {e.text for e in root.findall("test_depend")}
    assert root.find("export/build_type").text == "ament_python"


def test_shipped_default_yaml_is_the_defaults():
    text = (ROOT / "config" / "default.yaml").read_text()
    assert text == annotated_yaml(), "regenerate: python -c 'from drill_twin.config_io import annotated_yaml;...'"
    assert load_config(ROOT / "config" / "default.yaml") == Config()


def _copy_sources(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True)
    names = files.stdout.split() if files.returncode == 0 else []
    if not names:
        shutil.copytree(ROOT, dst, ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log"))
        return
    for name in names:
        src = ROOT / name
        if src.is_file():
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / name)


def test_colcon_build_installs_console_scripts(tmp_path):
    colcon = VENV_BIN / "colcon"
    if not colcon.exists():
        pytest.fail("colcon is not installed in the venv: `pip install .[test]`")
    src = tmp_path / "src" / "drill_twin"
    src.mkdir(parents=True)
    _copy_sources(src)
    env = dict(os.environ, PATH=f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    out = subprocess.run([str(colcon), "--log-base", str(tmp_path / "log"), "build", "--base-paths",
                          str(tmp_path / "src"), "--build-base", str(tmp_path / "build"), "--install-base",
                          str(tmp_path / "install")], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Finished <<< drill_twin" in out.stdout
    lib = tmp_path / "install" / "drill_twin" / "lib" / "drill_twin"
    scripts = {p.name for p in lib.iterdir()}
    assert "drill-twin" in scripts
    share = tmp_path / "install" / "drill_twin" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "drill_twin").is_file()
    assert (share / "drill_twin" / "package.xml").is_file()
    assert (share / "drill_twin" / "config" / "default.yaml").is_file()
    for name in ("sim_node", "recorder_node", "player_node", "dashboard_node"):
        if name in _declared_scripts():
            assert name in scripts
    static = list((tmp_path / "install" / "drill_twin").glob("lib/python*/site-packages/drill_twin/dashboard/static"))
    assert static and {"index.html", "dashboard.js", "dashboard.css"} <= {p.name for p in static[0].iterdir()}
    assert {"uPlot.iife.min.js", "uPlot.min.css", "uPlot.LICENSE"} <= {p.name for p in (static[0] / "vendor").iterdir()}


def _declared_scripts() -> set[str]:
    text = (ROOT / "setup.py").read_text()
    return {n for n in ("sim_node", "recorder_node", "player_node", "dashboard_node") if f'"{n} =' in text}
