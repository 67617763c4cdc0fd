"""The package as a ROS user meets it: `colcon build`, `source install/setup.bash`, then the real `ros2` CLI.

One colcon build into a temporary workspace and one twin started with `ros2 run` serve every check of the module
(module-scoped fixtures); every command runs in a fresh `bash` that sources the workspace's setup.bash (not under
`set -u`, which setup.bash does not support) and has a timeout. The ros2 CLI (ros2cli 0.32.2, launch, colcon-bash)
is not on PyPI: `make test` installs it from ../shared/ros2cli when that folder exists (`make ros2cli`); without
it (and without a `ros2` on PATH from a ROS install), the module is skipped and says why.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray

from drill_twin.ros import conversions as C
from hang_report import report as hang_report

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
SHARED_ROS2CLI = ROOT.parent / "shared" / "ros2cli"
DOMAIN_ID = 220 + os.getpid() % 13  # 220..232 (Fast DDS allows up to 232): per process, clear of the others
NS = "/rigT"
NODE = f"{NS}/drill_twin"
LATCHED = "--qos-durability transient_local --qos-reliability reliable --full-length"  # twin/config: latched, long
SLACK = float(os.environ.get("DRILL_TWIN_TEST_WAIT_SLACK", "3"))
LOST_REPORT = re.compile(r"A message was lost!!!\n\ttotal count change:\d+\n\ttotal count: \d+---\n")


def _ros2() -> Path | None:
    own = VENV_BIN / "ros2"
    if own.exists():
        return own
    found = shutil.which("ros2")
    return Path(found) if found else None


ROS2 = _ros2()
if ROS2 is None:
    reason = (f"{SHARED_ROS2CLI} is present but the ros2 CLI is not installed in {VENV_BIN.parent}: run `make ros2cli`"
              if SHARED_ROS2CLI.is_dir() else
              f"no ros2 command line: {SHARED_ROS2CLI} is absent (CI machines have it; `make ros2cli` installs it) "
              "and no ros2 is on PATH (on a ROS 2 install, source /opt/ros/jazzy/setup.bash first)")
    if SHARED_ROS2CLI.is_dir():
        pytest.fail(reason, pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def _env(log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.update(PATH=f"{ROS2.parent}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(VENV_BIN.parent),
               AMENT_PREFIX_PATH=env.get("AMENT_PREFIX_PATH") or sys.prefix, ROS_DOMAIN_ID=str(DOMAIN_ID),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0", ROS_LOG_DIR=str(log_dir),
               PYTHONFAULTHANDLER="1")  # a command killed for hanging writes its Python stacks (hang_report)
    return env


class Workspace:
    """A colcon workspace with the package under src/, built once; runs commands in a sourced bash."""

    def __init__(self, base: Path) -> None:
        self.base = base
        self.env = _env(base / "ros_log")
        self.install = base / "install"
        self.share = self.install / "drill_twin" / "share" / "drill_twin"

    def script(self, command: str) -> list[str]:
        return ["bash", "-c", f'source "{self.install}/setup.bash" && {command}']

    def run(self, command: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run to completion; on timeout report what the group was doing (hang_report: per-thread CPU, Python
        stacks), then kill the whole process group (``ros2 run`` leaves its child otherwise)."""
        proc = subprocess.Popen(self.script(command), cwd=self.base, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            stdout, stderr = proc.communicate(timeout=timeout * SLACK)
        except subprocess.TimeoutExpired:
            hung = hang_report(proc.pid)
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
            stderr += f"\n(killed after {timeout * SLACK:g} s)\n{hung}"
        return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)

    def start(self, command: str, log: Path) -> subprocess.Popen:
        """A long-running command in its own process group (so Ctrl-C reaches every process, as in a terminal)."""
        fh = open(log, "w")
        try:
            return subprocess.Popen(self.script(f"exec {command}"), cwd=self.base, env=self.env, stdout=fh,
                                    stderr=subprocess.STDOUT, text=True, start_new_session=True)
        finally:
            fh.close()


def _copy_sources(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
    names = files.stdout.split() if files.returncode == 0 else []
    if not names:
        shutil.copytree(ROOT, dst, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log"))
        return
    for name in names:
        if (ROOT / name).is_file():
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dst / name)


def _wait_for(path: Path, pattern: str, timeout: float, proc: subprocess.Popen | None = None) -> re.Match | None:
    end = time.monotonic() + timeout * SLACK
    while time.monotonic() < end:
        m = re.search(pattern, path.read_text() if path.exists() else "")
        if m or (proc is not None and proc.poll() is not None):
            return m
        time.sleep(0.2)
    return None


def _interrupt(proc: subprocess.Popen, timeout: float = 20.0) -> int:
    """Ctrl-C to the process group; the exit code (killed after ``timeout`` s, then -9)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            return proc.wait(timeout * SLACK)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
            return -9
    return proc.returncode


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Workspace:
    base = tmp_path_factory.mktemp("colcon_ws")
    src = base / "src" / "drill_twin"
    src.mkdir(parents=True)
    _copy_sources(src)
    w = Workspace(base)
    build = subprocess.run(["bash", "-c", "colcon build --event-handlers console_cohesion+"], cwd=base, env=w.env,
                           capture_output=True, text=True, timeout=300 * SLACK)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    assert (w.install / "setup.bash").is_file(), "colcon-bash is missing: install.sh installs it"
    started = w.run("ros2 daemon start", timeout=30)  # the graph cache `ros2 param` uses, as in a user's shell
    assert started.returncode == 0, started.stdout + started.stderr
    yield w
    w.run("ros2 daemon stop", timeout=30)


@pytest.fixture(scope="module")
def twin(ws):
    """`ros2 run drill_twin sim_node` with the installed default.yaml, in namespace /rigT."""
    log = ws.base / "sim_node.log"
    params = ws.share / "config" / "default.yaml"
    proc = ws.start(f"ros2 run drill_twin sim_node --ros-args --params-file {params} -r __ns:={NS}", log)
    started = _wait_for(log, r"running: .* Hz output|FATAL|Traceback", 60, proc)
    assert started and "running" in started.group(0), log.read_text()
    yield proc, log
    _interrupt(proc)


def test_the_install_is_what_runs(ws):
    """The sourced shell imports drill_twin from the install, and finds the shipped data there."""
    out = ws.run('python -c "import drill_twin, drill_twin.core.trajectory as t, drill_twin.config_io as c; '
                 "print(drill_twin.__file__); print(t.resolve_well('build_hold_25')); print(c.default_config_path())\"")
    assert out.returncode == 0, out.stderr
    module, well, config = out.stdout.split()
    for path in (module, well, config):
        assert Path(path).is_relative_to(ws.install), (path, ws.install)
    assert Path(well) == ws.share / "config" / "wells" / "build_hold_25.csv"


def test_pkg_executables_and_prefix(ws):
    out = ws.run("ros2 pkg executables drill_twin && ros2 pkg prefix drill_twin")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().split("\n")
    for exe in ("sim_node", "recorder_node", "player_node", "stickslip_controller", "rig_follower",
                "drill-twin"):
        assert f"drill_twin {exe}" in lines
    assert Path(lines[-1]) == ws.install / "drill_twin"
    assert (ws.share / "launch" / "twin.launch.py").is_file()


def test_cli_commands_of_the_install_find_the_shipped_wells(ws):
    """`drill-twin simulate` and `torque-drag` by well name, run from the colcon install (they failed there)."""
    out = ws.run("ros2 run drill_twin drill-twin simulate --duration 0.2 --no-progress --set well.survey=build_hold_25 "
                 "--set well.inclination_deg=25 && ros2 run drill_twin drill-twin torque-drag --well build_hold_65 "
                 "--wob-n 20000 --bit-torque-n-m 3000", timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "well build_hold_25: 20 samples" in out.stdout, out.stdout  # well.name followed well.survey
    assert "build_hold_65" in out.stdout.split("well build_hold_25", 1)[1], out.stdout


def test_sim_node_help_prints_usage_without_starting(ws):
    out = ws.run("ros2 run drill_twin sim_node --help", timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "usage: sim_node" in out.stdout and "--params-file" in out.stdout
    assert "running" not in out.stdout + out.stderr


def test_twin_starts_in_the_namespace(twin):
    _, log = twin
    text = log.read_text()
    assert f"[{NS[1:]}.drill_twin]: twin of well 'build_hold_65' running: 100 Hz output" in text
    assert "FATAL" not in text and "WARN" not in text, text


def test_topic_hz_is_100(ws, twin):
    log = ws.base / "hz.log"
    proc = ws.start(f"ros2 topic hz {NS}/bit/angular_velocity --window 200", log)
    try:  # until three 1-s reports (discovery of a fresh CLI process can take seconds on a loaded machine)
        _wait_for(log, r"(?s)(average rate: .*){3}", 20, proc)
    finally:
        _interrupt(proc)
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+)", log.read_text())]
    assert rates, log.read_text()
    print(f"ros2 topic hz: {rates}")
    assert abs(rates[-1] - 100.0) < 5.0, rates


def _echo(ws, topic: str, msg_type: type, extra: str = "", timeout: float = 30.0) -> dict:
    out = ws.run(f"ros2 topic echo --once --no-daemon {extra} {topic} {C.type_name(msg_type)}", timeout=timeout)
    assert out.returncode == 0, (topic, out.stdout, out.stderr)
    # echo's own report of a lost message (its QoS event: a reliable keep-last writer overwrote samples a slow
    # reader had not acknowledged) is printed into stdout as a document of its own, ahead of the message
    text, lost = LOST_REPORT.subn("", out.stdout)
    if lost:
        print(f"ros2 topic echo {topic}: {lost} lost-message report(s)")
    return yaml.safe_load(text.split("\n---")[0])


def _finite(doc) -> bool:
    if isinstance(doc, dict):
        return all(_finite(v) for v in doc.values())
    if isinstance(doc, list):
        return all(_finite(v) for v in doc)
    return not isinstance(doc, float) or math.isfinite(doc)


def test_echo_once_of_every_topic_of_the_contract(ws, twin):
    """Every output topic of the contract (conversions.TOPICS: the state topics, the string profile and
    twin/config), so that topics added later are covered too."""
    with ThreadPoolExecutor(len(C.TOPICS)) as pool:  # concurrently: one CLI start-up costs ~1-2 s
        docs = dict(zip([t for t, _ in C.TOPICS],
                        pool.map(lambda tt: _echo(ws, f"{NS}/{tt[0]}", tt[1], LATCHED if tt == C.CONFIG_TOPIC else "",
                                                  timeout=60), C.TOPICS)))
    for topic, doc in docs.items():
        assert _finite(doc), (topic, doc)
        if topic == C.CONFIG_TOPIC[0]:
            assert "ros__parameters" in doc["data"] and "build_hold_65" in doc["data"], doc
            continue
        assert doc["header"]["frame_id"] == C.FRAME_ID, (topic, doc)
        if topic == "vibration/state":
            assert doc["status"][0]["name"] == C.VIBRATION_STATUS_NAME
            assert doc["status"][0]["hardware_id"] == "build_hold_65"
        if msg_is_joint_state(doc):
            assert len(doc["name"]) == len(doc["position"]) == len(doc["velocity"]) == len(doc["effort"]) >= 2


def msg_is_joint_state(doc: dict) -> bool:
    return {"name", "position", "velocity", "effort"} <= set(doc)


def _param(ws, verb: str, *args: str, check: bool = True) -> str:
    """``ros2 param VERB`` (through the ros2 daemon, as a user's shell would); stdout + stderr.

    ``check``: exit code 0 required (ros2param 0.32 exits 0 after "Setting parameter failed" too).
    """
    out = ws.run(f"ros2 param {verb} {NODE} {' '.join(args)}", timeout=30)
    assert out.returncode == 0 or not check, out.stdout + out.stderr
    return out.stdout + out.stderr


def test_param_set_valid_takes_effect(ws, twin):
    assert "Set parameter successful" in _param(ws, "set", "drive.rotary_speed_rpm", "90.0")
    assert "Double value is: 90.0" in _param(ws, "get", "drive.rotary_speed_rpm")
    expected = 90.0 * math.pi / 30.0  # no slew limit: the setpoint the twin applies is the new one at once
    doc = _echo(ws, f"{NS}/drive/setpoints", DiagnosticArray, "--qos-durability transient_local")
    applied = {kv["key"]: kv["value"] for kv in doc["status"][0]["values"]}
    assert float(applied["rotary_speed_rad_s"]) == pytest.approx(expected, rel=1e-9), applied
    # the shipped drive is the rig-like PI speed loop (drive.mode = pi, issue 19): the top drive follows the
    # setpoint through its controller and holds it to within a few per cent under the string's load
    doc = _echo(ws, f"{NS}/drive/joint_states", C.STATE_TOPICS[4][1])
    assert doc["name"][0] == "top_drive" and doc["velocity"][0] == pytest.approx(expected, rel=0.05)
    _, log = twin
    assert _wait_for(log, r"parameter drive.rotary_speed_rpm: 150(\.0)? -> 90(\.0)?", 5), log.read_text()[-2000:]


def test_param_get_follows_a_cmd_setpoint(ws, twin):
    """After cmd/rotary_speed = 120 rpm (in rad/s), `ros2 param get` says 120.0 (docs/ROS.md "Parameters")."""
    before = _param(ws, "get", "drive.rotary_speed_rpm")
    pub = ws.run(f"ros2 topic pub --once -w 1 {NS}/cmd/rotary_speed std_msgs/msg/Float64 "
                 f"'{{data: {120.0 * math.pi / 30.0!r}}}'", timeout=30)
    assert pub.returncode == 0, pub.stdout + pub.stderr
    end = time.monotonic() + 5.0 * SLACK
    while "Double value is: 120.0" not in (got := _param(ws, "get", "drive.rotary_speed_rpm")):
        assert time.monotonic() < end, (before, got)
        time.sleep(0.2)
    assert "Set parameter successful" in _param(ws, "set", "drive.rotary_speed_rpm", "90.0")  # as it was


@pytest.mark.parametrize("name, value, reason", [
    ("drive.rotary_speed_rpm", "350.0", r"drive.rotary_speed_rpm = 350.0 is invalid: expected <= "
                                        r"drive.max_rotary_speed_rpm = 300 rpm"),
    ("sim.output_rate_hz", "333.0", r"sim.output_rate_hz = 333.0 is invalid: expected a rate whose period is a "
                                    r"whole number of steps"),
    ("sim.output_rate_hz", "10000.0", r"sim.output_rate_hz = 10000.0 is invalid"),
    ("bit.wob_n", "-5.0", r"out of range"),
])
def test_param_set_out_of_range_is_rejected_with_the_reason(ws, twin, name, value, reason):
    before = _param(ws, "get", name)
    out = _param(ws, "set", name, value, check=False)
    assert "Setting parameter failed" in out and re.search(reason, out), out
    assert _param(ws, "get", name) == before


def test_param_describe_states_the_enforced_range(ws, twin):
    out = _param(ws, "describe", "drive.rotary_speed_rpm", "sim.output_rate_hz")
    assert "<= drive.max_rotary_speed_rpm" in out, out
    assert "whole number of sim.dt_s steps" in out, out


def test_service_call_reset(ws, twin):
    _, log = twin
    done = r"reset: initial state restored"
    before = len(re.findall(done, log.read_text()))
    out = ws.run(f"ros2 service call {NS}/reset std_srvs/srv/Trigger", timeout=30)
    if (out.returncode != 0 and "making request" in out.stdout and len(re.findall(done, log.read_text())) > before
            and "failed to send response" not in log.read_text()):
        # The twin took the request and answered it (its log says so, with no "failed to send response"), but the
        # CLI never received the answer: every thread of `ros2 service call` idle in spin_until_future_complete, in
        # a loaded clean-clone run. A response lost between the Fast DDS endpoints while they are still matching
        # (rmw_fastrtps#842, open for Jazzy); Jazzy's `ros2 service call` has no timeout and waits for ever. The
        # twin did its part, so the CLI is asked once more, loudly; a twin that did not answer still fails here.
        print(f"ros2 service call: the twin answered but the response was lost in transport; calling again\n"
              f"{out.stderr[-1500:]}")
        before = len(re.findall(done, log.read_text()))
        out = ws.run(f"ros2 service call {NS}/reset std_srvs/srv/Trigger", timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    assert re.search(r"success=True, message='initial state restored at twin time [0-9.]+ s'", out.stdout), out.stdout
    end = time.monotonic() + 5 * SLACK
    while len(re.findall(done, log.read_text())) <= before and time.monotonic() < end:
        time.sleep(0.2)
    assert len(re.findall(done, log.read_text())) > before, log.read_text()[-2000:]


def _mcap_topics(path: Path) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    with open(path, "rb") as fh:
        for _, channel, _, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out.setdefault(channel.topic, []).append(msg)
    return out


def test_installed_recorder_writes_a_readable_mcap(ws, twin):
    out_file = ws.base / "rec.mcap"
    log = ws.base / "recorder.log"
    rec = ws.start(f"ros2 run drill_twin recorder_node --ros-args -r __ns:={NS} -p output:={out_file}", log)
    try:
        assert _wait_for(log, rf"recording {NS}/vibration/state", 30, rec), log.read_text()
        time.sleep(2.0)
    finally:
        rc = _interrupt(rec)
    assert rc == 0, log.read_text()
    assert re.search(r"recorded \d+ messages", log.read_text()), log.read_text()
    topics = _mcap_topics(out_file)
    for topic, _ in C.STATE_TOPICS:
        assert topics.get(f"{NS}/{topic}"), (topic, sorted(topics))
    assert len(topics[f"{NS}/bit/angular_velocity"]) >= 100
    assert all(m.header.frame_id == C.FRAME_ID for m in topics[f"{NS}/bit/angular_velocity"])
    _assert_resimulates(out_file, late=True)  # the recorder started long after the twin


def _assert_resimulates(path: Path, late: bool | None) -> None:
    """The live log re-simulates at its documented tolerance from its first recorded state (MODEL.md 6)."""
    from drill_twin.resimulate import LIVE_TOLERANCE, resimulate

    dev = resimulate(path)
    print(f"{path.name}: {dev.n_samples} samples from twin time {dev.start_s:.3f} s, deviation {dev.max_relative:.3e}")
    assert dev.origin == "live" and dev.n_samples >= 50, (dev.origin, dev.n_samples)
    assert dev.max_relative <= LIVE_TOLERANCE, (dev.max_abs, dev.warnings)
    if late is not None:
        assert any("starts late" in w for w in dev.warnings) == late, dev.warnings


def test_ros2_launch_twin_with_recorder(ws, tmp_path):
    params = tmp_path / "rate50.yaml"
    params.write_text("/**/drill_twin:\n  ros__parameters:\n    sim:\n      output_rate_hz: 50.0\n")
    out_file = tmp_path / "launch.mcap"
    log = tmp_path / "launch.log"
    shown = ws.run("ros2 launch drill_twin twin.launch.py --show-args", timeout=60)
    for name in ("use_sim_time", "publish_clock", "log_level"):
        assert f"'{name}':" in shown.stdout, shown.stdout + shown.stderr
    # the twin's time is the graph's clock: it publishes /clock and both nodes follow it
    proc = ws.start(f"ros2 launch drill_twin twin.launch.py namespace:=/rigL record:=true output:={out_file} "
                    f"params_file:={params} use_sim_time:=true publish_clock:=true log_level:=info", log)
    try:
        assert _wait_for(log, r"recording /rigL/vibration/state", 60, proc), log.read_text()
        assert _wait_for(log, r"\[rigL.drill_twin\]: twin of well .* running: 50 Hz output", 30, proc), log.read_text()
        doc = _echo(ws, "/rigL/bit/angular_velocity", C.STATE_TOPICS[2][1])
        assert doc["header"]["frame_id"] == C.FRAME_ID
        got = ws.run("ros2 param get /rigL/drill_twin sim.output_rate_hz", timeout=30)
        assert "Double value is: 50.0" in got.stdout, got.stdout + got.stderr
        clock = _echo(ws, "/clock", C.CLOCK_TOPIC[1])
        assert clock["clock"]["sec"] < 3600  # the twin's time, counted from 0 under use_sim_time
        for node in ("/rigL/drill_twin", "/rigL/drill_twin_recorder"):
            got = ws.run(f"ros2 param get {node} use_sim_time", timeout=30)
            assert "Boolean value is: True" in got.stdout, (node, got.stdout + got.stderr)
    finally:
        rc = _interrupt(proc)
    text = log.read_text()
    assert rc == 0, text
    assert "process has finished cleanly" in text and "Traceback" not in text, text
    topics = _mcap_topics(out_file)
    assert len(topics.get("/rigL/bit/angular_velocity", [])) >= 50, sorted(topics)
    _assert_resimulates(out_file, late=None)  # at 50 Hz: two ticks of the off_bottom start per slot; the recorder
    # starts with the twin and records from its first discovery poll, which may be a second later


def test_twin_stops_cleanly_on_ctrl_c(twin):
    proc, log = twin
    assert _interrupt(proc) == 0, log.read_text()[-3000:]
    text = log.read_text()
    assert "Traceback" not in text and "terminate called" not in text, text[-3000:]
