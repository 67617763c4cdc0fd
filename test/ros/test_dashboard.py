"""Dashboard without a browser: the model's units and time lines, the WebSocket protocol, namespaces, a replayed
log, ``drill-twin run --dashboard`` and ``drill-twin dashboard`` as processes, and the Foxglove layout."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 200 + os.getpid() % 15  # 200..214: per process, clear of the other modules

import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

import pytest  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from drill_twin.config_io import dump_yaml  # noqa: E402
from drill_twin.core import rotor as R  # noqa: E402
from drill_twin.core.params import Config  # noqa: E402
from drill_twin.dashboard.model import DashboardModel, geometry_from_config, page_units, string_profile  # noqa: E402
from drill_twin.dashboard.server import DashboardError, parse_request  # noqa: E402
from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.dashboard_node import STRING_TOPIC, DashboardNode  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from dashboard_helpers import ws_collect, ws_url  # noqa: E402
from recorder_helpers import PYTHON, REPO, subprocess_env  # noqa: E402
from ros_helpers import Collector, RosHarness, latched_qos, tap_publisher, twin_config, wait_until  # noqa: E402

RPM = 30.0 / math.pi
GOLDEN = REPO / "test" / "data" / "golden_default.mcap"
LAYOUT = REPO / "docs" / "foxglove_layout.json"


# -- the model, no ROS --------------------------------------------------------------------------------------------
class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_geometry_comes_from_twin_config():
    geo = geometry_from_config(dump_yaml(Config()))
    assert geo["hole_mm"] == pytest.approx(241.3) and geo["collar_mm"] == pytest.approx(177.8)
    assert geo["pipe_length_m"] == 5000.0 and geo["max_rpm"] == 300.0 and geo["wob_kn"] == 60.0
    assert geo["window_s"] == 20.0  # the banner says how long a window of the estimators is
    with pytest.raises(ValueError, match="geometry field"):
        geometry_from_config("/**/drill_twin:\n  ros__parameters:\n    bha: {}\n")
    m = DashboardModel()
    m.set_config("not: [a, config")  # bad YAML: ignored, not raised into the executor
    m.set_config("just text")
    assert m.take_frame()["geometry"] is None


def test_samples_become_driller_units_and_nan_is_dropped():
    m = DashboardModel()
    m.add_drive(10.0, 150.0 / RPM, 60.0 / RPM, 25_000.0, 3_500.0)
    m.add_drive(10.01, math.nan, 1.0, 1.0, 1.0)
    m.add_position(10.0, 0.01, -0.03)
    m.set_contact(-1200.0, 5000.0)
    f = m.take_frame()
    assert f["rows"] == [[0.0], [150.0], [60.0], [25.0], [3.5]]
    assert f["orbit"] == [[0.0], [10.0], [-30.0]]
    assert f["force_kn"] == [-1.2, 5.0]
    m.set_contact(0.0, 0.0)
    assert m.take_frame()["force_kn"] is None and m.take_frame()["rows"] == [[], [], [], [], []]


def test_a_new_time_line_clears_the_charts_and_history_keeps_the_window():
    m = DashboardModel(history_s=30.0, trail_s=2.0)
    for k in range(4000):  # 40 s at 100 Hz
        m.add_drive(1000.0 + k * 0.01, 1.0, 1.0, 1.0, 1.0)
        m.add_position(1000.0 + k * 0.01, 0.0, 0.0)
    h = m.history()
    assert h["clear"] and 29.9 < h["rows"][0][-1] - h["rows"][0][0] <= 30.0
    assert 1.9 < h["orbit"][0][-1] - h["orbit"][0][0] <= 2.0
    m.take_frame()
    m.add_drive(5.0, 2.0, 2.0, 2.0, 2.0)  # the twin restarted (or a replay looped): time went back
    f = m.take_frame()
    assert f["clear"] and f["rows"][0] == [0.0]
    assert not m.take_frame()["clear"]


def test_silence_is_reported_as_stale():
    clock = FakeClock()
    m = DashboardModel(stale_s=1.0, clock=clock)
    assert m.take_frame()["stale"] and m.take_frame()["age_s"] is None
    m.add_drive(1.0, 1.0, 1.0, 1.0, 1.0)
    clock.t += 0.5
    assert not m.take_frame()["stale"]
    clock.t += 0.6
    f = m.take_frame()
    assert f["stale"] and f["age_s"] == pytest.approx(1.1)
    assert f["string_stale"] and f["string"] is None


@pytest.mark.parametrize("si, page", [
    ("cmd/rotary_speed rejected, last good setpoint kept: rotary_speed_rad_s = 36.65191429188092 is invalid: "
     "expected a finite value in [0, 31.4159] rad/s",
     "cmd/rotary_speed rejected, last good setpoint kept: rotary_speed = 350 rpm is invalid: "
     "expected a finite value in [0, 300] rpm"),
    ("wob_n = -5000.0 is invalid: expected a finite value in [0, 123456) N",
     "wob = -5 kN is invalid: expected a finite value in [0, 123.5) kN"),
    ("top_drive_torque_n_m = nan is invalid: expected a finite value in [-5e+04, 5e+04] N m",
     "top_drive_torque = nan kN·m is invalid: expected a finite value in [-50, 50] kN·m"),
    ("ok", "ok")])
def test_the_twins_rejections_are_shown_in_the_pages_units(si, page):
    assert page_units(si) == page
    m = DashboardModel()
    m.set_diagnostics({"last_rejection": si, "rejected": "1"}, None)
    assert m.take_frame()["setpoints"]["last_rejection"] == page


def test_settling_and_pause_reach_the_frame():
    m = DashboardModel()
    m.set_vibration(0, "settling: 3.0 s since the setpoint change or start (window so far: normal)",
                    {"regime": "normal", "settling": "true", "since_change_s": "3"})
    v = m.take_frame()["vibration"]
    assert v["settling"] is True and v["since_change_s"] == 3.0 and v["regime"] == "normal"
    m.set_vibration(0, "normal", {"regime": "normal", "settling": "false", "since_change_s": "25"})
    assert m.take_frame()["vibration"]["settling"] is False
    m.set_paused(True)  # the pause service answered: shown before the next /diagnostics
    assert m.take_frame()["loop"]["paused"] is True
    m.set_diagnostics(None, {"paused": "false", "rate_hz": "100", "real_time_factor_achieved": "1"})
    assert m.take_frame()["loop"] == {"paused": False, "rate_hz": 100.0, "rtf": 1.0}


def test_a_tab_closed_during_the_handshake_or_a_reply_logs_no_traceback(caplog):
    import base64
    import logging
    import socket
    import struct

    from drill_twin.dashboard.server import DashboardServer

    srv = DashboardServer(DashboardModel(), None, port=0)
    srv.start()
    try:
        with caplog.at_level(logging.DEBUG):
            for i in range(20):  # a browser tab closed at once: the socket is reset under the server's writes
                s = socket.create_connection(("127.0.0.1", srv.port))
                key = base64.b64encode(os.urandom(16)).decode()
                s.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\nUpgrade: websocket\r\n"
                           "Connection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
                if i % 2:
                    s.recv(200)  # the handshake answer came: the reset hits the history or the reply instead
                payload, mask = b'{"op": "call", "service": "reset", "id": 1}', os.urandom(4)
                s.sendall(bytes([0x81, 0x80 | len(payload)]) + mask
                          + bytes(b ^ mask[j % 4] for j, b in enumerate(payload)))
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                s.close()
            time.sleep(1.0)
    finally:
        srv.stop()
    bad = [r for r in caplog.records if r.levelno >= logging.WARNING or r.exc_info]
    assert bad == [], [r.getMessage() for r in bad]
    assert srv.clients == set()
    assert any("went away" in r.getMessage() for r in caplog.records)  # the resets did happen, seen at DEBUG


def test_string_profile_depths():
    p = string_profile([1.0, 2.0, math.inf, 4.0], ["e0", "e1", "e2", "e3"], 1000.0)
    assert p["depth_m"] == [125.0, 375.0, 625.0, 875.0]
    assert p["rpm"][0] == pytest.approx(RPM) and p["rpm"][2] is None
    assert string_profile([1.0], ["e0"], None)["depth_m"] is None


@pytest.mark.parametrize("text, error", [
    ("{", "not JSON"),
    ("[1]", "expected an object"),
    ('{"op": "fly"}', "op = 'fly' is invalid"),
    ('{"op": "set", "what": "torque", "value": 1}', "what = 'torque' is invalid: expected one of rotary_speed_rpm"),
    ('{"op": "set", "what": "wob_kn", "value": "20"}', "value = '20' is invalid: expected a finite number"),
    ('{"op": "set", "what": "wob_kn", "value": null}', "value = None is invalid"),
    ('{"op": "set", "what": "wob_kn", "value": true}', "value = True is invalid"),
    ('{"op": "call", "service": "shutdown"}', "service = 'shutdown' is invalid: expected one of pause, reset"),
])
def test_bad_page_messages_are_refused_with_a_reason(text, error):
    with pytest.raises(ValueError, match=re.escape(error)):
        parse_request(text)
    assert parse_request('{"op": "set", "what": "wob_kn", "value": 25, "id": 3}') == \
        {"op": "set", "what": "wob_kn", "value": 25.0, "id": 3}


# -- live, in this process ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


@pytest.fixture(scope="module")
def rig7(ros):
    """A twin and its dashboard in /rig7, and a dashboard in the root namespace (no twin there)."""
    twin = ros.add(SimNode(twin_config(), context=ros.context, namespace="/rig7"))
    dash = ros.add(DashboardNode(context=ros.context, namespace="/rig7",
                                 parameter_overrides=[Parameter("port", value=0)]))
    root = ros.add(DashboardNode(context=ros.context, parameter_overrides=[Parameter("port", value=0)]))
    drive = Collector(ros.probe, JointState, "/rig7/drive/joint_states", 1000)
    # what the twin sent, at publish time: the probe's queue drops samples on a loaded machine (it did, in a
    # clean-clone run with both cores busy) while the dashboard's subscription still receives them
    sent = tap_publisher(twin, "drive/joint_states", lambda m: (round(m.velocity[0] * RPM, 3),
                                                                round(m.velocity[1] * RPM, 3)))
    twin.sent_speeds = sent
    yield twin, dash, root, drive
    ros.destroy_subscription(drive.sub)
    for n in (root, dash, twin):
        ros.remove(n)


def frames_of(msgs):
    return [m for m in msgs if m.get("type") in ("frame", "history")]


def test_namespaced_twin_reaches_its_dashboard_only(ros, rig7):
    twin, dash, root, drive = rig7
    assert drive.wait_count(100, 5.0)
    time.sleep(1.2)  # a /diagnostics period, so that the setpoints are known
    msgs = frames_of(ws_collect(dash.server.url, 1.0))
    assert msgs[0]["type"] == "history" and len(msgs) >= 15  # 20 frames/s
    rows = [r for f in msgs[1:] for r in zip(*f["rows"])]  # (the history began before the probe subscribed)
    sent = set(twin.sent_speeds)
    assert len(rows) > 70 and all((r[1], r[2]) in sent for r in rows)
    last = msgs[-1]
    assert last["geometry"]["well"] == twin.engine.config.well.name and not last["stale"]
    assert last["vibration"]["regime"] in ("normal", "stick_slip", "bouncing", "stick_slip_bouncing")
    assert last["setpoints"]["rotary_speed_rpm"] == pytest.approx(150.0)
    other = frames_of(ws_collect(root.server.url, 0.5))
    assert other and all(f["stale"] and f["rows"] == [[], [], [], [], []] for f in other)


def test_commands_over_the_websocket(ros, rig7):
    twin, dash, root, drive = rig7
    replies = [m for m in ws_collect(dash.server.url, 5.0, [
        {"op": "set", "what": "rotary_speed_rpm", "value": 60, "id": 1},
        {"op": "set", "what": "wob_kn", "value": 25.5, "id": 2}], until_replies=True) if m["type"] == "reply"]
    assert [(r["id"], r["ok"]) for r in replies] == [(1, True), (2, True)]
    assert replies[0]["text"] == f"/rig7/cmd/rotary_speed = {60 / RPM:.6g} rad/s sent"
    assert wait_until(lambda: abs(drive.last().velocity[0] - 60 / RPM) < 1e-12, 3.0)
    assert wait_until(lambda: twin.engine.applied[1] == 25_500.0, 3.0)
    r = [m for m in ws_collect(dash.server.url, 5.0, [{"op": "call", "service": "pause", "data": True, "id": 7}],
                               until_replies=True) if m["type"] == "reply"][0]
    assert r["type"] == "reply" and r["id"] == 7 and r["ok"] and twin.engine.paused
    assert r["text"].startswith("/rig7/pause: paused at twin time ")  # the service's own answer, passed through
    ws_collect(dash.server.url, 5.0, [{"op": "call", "service": "pause", "data": False}], until_replies=True)
    assert not twin.engine.paused
    r = [m for m in ws_collect(root.server.url, 3.0, [{"op": "call", "service": "reset", "id": 1}],
                               until_replies=True) if m["type"] == "reply"][0]
    assert not r["ok"] and r["text"] == "service /reset is not available (is the twin running?)"


async def _raw(url: str, headers: dict[str, str], texts: list[str] | None = None) -> tuple[int, list[dict]]:
    """(HTTP status of the upgrade, or 101; the replies to ``texts``) for a WebSocket opened with ``headers``."""
    import aiohttp

    async with aiohttp.ClientSession() as s:
        try:
            async with s.ws_connect(url, headers=headers) as ws:
                got = []
                for t in texts or []:
                    await ws.send_str(t)
                    while True:
                        m = json.loads((await ws.receive(timeout=10)).data)
                        if m.get("type") == "reply":
                            got.append(m)
                            break
                return 101, got
        except aiohttp.WSServerHandshakeError as exc:
            return exc.status, []


def _get(url: str, host: str) -> tuple[int, str]:
    import http.client
    from urllib.parse import urlsplit

    u = urlsplit(url)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=10)
    c.putrequest("GET", "/", skip_host=True)
    c.putheader("Host", host)
    c.endheaders()
    r = c.getresponse()
    return r.status, r.read().decode()


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "https://attacker.test", "http://127.0.0.2:8999"])
def test_a_foreign_origin_is_refused_before_the_upgrade(ros, rig7, origin):
    import asyncio

    twin, dash, _, _ = rig7
    status, _ = asyncio.run(_raw(ws_url(dash.server.url, dash.server.token), {"Origin": origin}))
    assert status == 403
    assert not twin.engine.paused


def test_a_forged_host_gets_403_and_no_token(ros, rig7):
    _, dash, _, _ = rig7
    status, body = _get(dash.server.url, "rebind.attacker.example")
    assert status == 403 and "Host 'rebind.attacker.example' is not this dashboard" in body
    assert dash.server.token not in body
    status, body = _get(dash.server.url, f"localhost:{dash.server.port}")
    assert status == 200 and f'content="{dash.server.token}"' in body


def test_commands_need_the_token_and_every_message_is_answered(ros, rig7):
    import asyncio

    twin, dash, _, drive = rig7
    own = f"http://127.0.0.1:{dash.server.port}"
    before = twin.engine.targets[0]
    _, replies = asyncio.run(_raw(ws_url(dash.server.url), {"Origin": own}, [
        json.dumps({"op": "set", "what": "rotary_speed_rpm", "value": 77, "id": 1})]))
    assert not replies[0]["ok"] and "commands need this dashboard's session token" in replies[0]["text"]
    assert twin.engine.targets[0] == before
    hostile = ['{"op": "call", "service": "pause", "data": "false", "id": 2}',
               '{"op": "set", "what": "wob_kn", "value": ' + "9" * 401 + ', "id": 3}',
               "[" * 100_000 + "]" * 100_000, "{\"op\": \"set\"", "null",
               '{"op": "set", "what": "wob_kn", "value": 1e999}']
    _, replies = asyncio.run(_raw(ws_url(dash.server.url, dash.server.token), {"Origin": own}, hostile + [
        json.dumps({"op": "set", "what": "rotary_speed_rpm", "value": 61, "id": 9})]))
    assert [r["ok"] for r in replies] == [False] * len(hostile) + [True]  # one connection answered every one
    assert replies[0]["text"] == "data = 'false' is invalid: expected true (pause) or false (resume)"
    assert "401 characters" in replies[1]["text"] and "200000 characters" in replies[2]["text"]
    assert not twin.engine.paused
    assert wait_until(lambda: abs(twin.engine.targets[0] - 61 / RPM) < 1e-12, 3.0)


def test_serving_beyond_loopback_needs_the_flag_and_warns(tmp_path):
    env = subprocess_env(DOMAIN_ID)
    out = subprocess.run([PYTHON, "-m", "drill_twin.cli", "dashboard", "--host", "0.0.0.0", "--port", "0"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1] == (
        "drill-twin dashboard: error: host = '0.0.0.0' is not a loopback address: serving the dashboard beyond "
        "this machine needs allow_remote = true (--allow-remote)")
    proc = subprocess.Popen([PYTHON, "-m", "drill_twin.cli", "dashboard", "--host", "0.0.0.0", "--port", "0",
                             "--allow-remote", "--read-only"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        end = time.monotonic() + 60
        while time.monotonic() < end and not any("dashboard: http://" in x for x in lines):
            lines.append(proc.stdout.readline())
        warn = [x for x in lines if "[WARN]" in x and "reachable from the network on 0.0.0.0:" in x]
        assert warn, lines
        port = int(re.search(r"0\.0\.0\.0:(\d+)", warn[0]).group(1))
        assert f"http://127.0.0.1:{port}/" in "".join(lines)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(20)


def test_string_profile_from_string_joint_states(ros):
    """The per-element topic of issue 10, published here by hand in a namespace of its own."""
    dash = ros.add(DashboardNode(context=ros.context, namespace="/syn",
                                 parameter_overrides=[Parameter("port", value=0)]))
    pub = ros.probe.create_publisher(STRING_TOPIC[1], "/syn/" + STRING_TOPIC[0], 10)
    cfg = ros.probe.create_publisher(String, "/syn/twin/config", latched_qos())
    try:
        assert frames_of(ws_collect(dash.server.url, 0.3))[-1]["string"] is None  # absent until published
        speeds = [15.0 - i for i in range(12)]  # rad/s, top-down
        msg = JointState(name=[f"pipe_{i}" for i in range(12)], position=[0.0] * 12, velocity=speeds,
                         effort=[0.0] * 12)
        assert wait_until(lambda: pub.get_subscription_count() > 0, 3.0)
        pub.publish(msg)
        assert wait_until(lambda: frames_of(ws_collect(dash.server.url, 0.2))[-1]["string"] is not None, 3.0)
        s = frames_of(ws_collect(dash.server.url, 0.2))[-1]["string"]
        assert s["rpm"] == pytest.approx([v * RPM for v in speeds]) and s["depth_m"] is None  # no config: index
        cfg.publish(String(data=dump_yaml(replace_pipe(2000.0))))
        assert wait_until(lambda: (frames_of(ws_collect(dash.server.url, 0.2))[-1]["geometry"] or {})
                          .get("pipe_length_m") == 2000.0, 3.0)
        pub.publish(msg)
        assert wait_until(lambda: (frames_of(ws_collect(dash.server.url, 0.2))[-1]["string"] or {})
                          .get("depth_m") == pytest.approx([(i + 0.5) * 2000.0 / 12 for i in range(12)]), 3.0)
    finally:
        ros.destroy_publisher(pub)
        ros.destroy_publisher(cfg)
        ros.remove(dash)


def test_the_drilling_panel_from_drilling_state(ros):
    """Issue 18 item 6: the page shows hook load, WOB, ROP and depth from drilling/state (the axial string), built
    here by the twin's own conversion from a drilling simulator's snapshot; nothing (``drilling`` None) until the
    topic comes, and stale when it stops."""
    from drill_twin.core.simulator import Simulator

    cfg = replace_dotted_cfg({"string.scheme": "chain", "string.elements": 20, "hoist.mode": "autodriller",
                              "bit.model": "rgd", "bit.wob_n": 60e3, "sim.initial_state": "steady"})
    sim = Simulator(cfg)
    assert sim.step(2000).ok
    snap = sim.snapshot()
    dash = ros.add(DashboardNode(context=ros.context, namespace="/drl",
                                 parameter_overrides=[Parameter("port", value=0), Parameter("stale_s", value=1.0)]))
    pub = ros.probe.create_publisher(C.DRILLING_TOPIC[1], "/drl/" + C.DRILLING_TOPIC[0], 10)
    try:
        assert frames_of(ws_collect(dash.server.url, 0.3))[-1]["drilling"] is None  # absent until published
        assert wait_until(lambda: pub.get_subscription_count() > 0, 3.0)
        pub.publish(C.drilling_state(snap, "w", C.stamp_from_ns(10**9)))
        assert wait_until(lambda: frames_of(ws_collect(dash.server.url, 0.2))[-1]["drilling"] is not None, 3.0)
        f = frames_of(ws_collect(dash.server.url, 0.2))[-1]
        d = f["drilling"]
        assert not f["drilling_stale"]
        assert d["hook_load_kn"] == pytest.approx(snap["hook_load_n"] / 1e3, rel=1e-6)
        assert d["wob_kn"] == pytest.approx(snap.outputs[R.O_WOB] / 1e3, rel=1e-6) and d["wob_kn"] > 30.0
        assert d["rop_m_h"] == pytest.approx(snap["rop_m_s"] * 3600.0, rel=1e-6, abs=1e-9)
        assert d["bit_depth_m"] == pytest.approx(snap["bit_depth_m"], rel=1e-6)
        assert d["hole_depth_m"] == pytest.approx(snap["hole_depth_m"], rel=1e-6) and d["on_bottom"]
        assert wait_until(lambda: frames_of(ws_collect(dash.server.url, 0.2))[-1]["drilling_stale"], 5.0)
    finally:
        ros.destroy_publisher(pub)
        ros.remove(dash)


def replace_dotted_cfg(dotted: dict) -> Config:
    from drill_twin.core.settings import replace_dotted

    return replace_dotted(Config(), dotted)


def replace_pipe(length_m: float) -> Config:
    from drill_twin.core.settings import replace_dotted

    return replace_dotted(Config(), {"pipe.length_m": length_m})


def test_port_in_use_is_a_clear_error(ros, rig7):
    _, dash, _, _ = rig7
    with pytest.raises(DashboardError, match=rf"cannot serve the dashboard on 127.0.0.1:{dash.server.port}: "):
        DashboardNode(context=ros.context, namespace="/busy",
                      parameter_overrides=[Parameter("port", value=dash.server.port)])


def test_a_replayed_log_drives_the_dashboard(ros, rig7):
    """`drill-twin replay` of the golden log (12 s at 25 Hz) in another process, to the root-namespace dashboard."""
    dash = rig7[2]
    drive = Collector(ros.probe, JointState, "/drive/joint_states", 1000)
    shown = ("bha/lateral_position", "contact/wrench", "drive/joint_states", "vibration/state", "twin/config")
    topics = [f"/{t}" for t in shown]  # what the dashboard subscribes to (--wait-for-subscribers waits for each)
    proc = subprocess.Popen([PYTHON, "-m", "drill_twin.cli", "replay", str(GOLDEN), "--rate", "4", "--topics",
                             *topics, "--wait-for-subscribers"], env=subprocess_env(DOMAIN_ID),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_until(lambda: drive.items(), 20.0), "the replay never arrived"
        msgs = frames_of(ws_collect(dash.server.url, 1.5))
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 0, out
        rows = [r for f in msgs for r in zip(*f["rows"])]
        sent = {(round(m.velocity[0] * RPM, 3), round(m.velocity[1] * RPM, 3)) for m in drive.msgs()}
        assert len(rows) > 30 and all((r[1], r[2]) in sent for r in rows)
        assert msgs[-1]["geometry"]["well"] == "build_hold_65" and msgs[-1]["vibration"] is not None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ros.destroy_subscription(drive.sub)


def _url_from(proc, timeout_s: float = 60.0) -> str:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        line = proc.stdout.readline()
        m = re.search(r"dashboard: (http://\S+/)", line)
        if m:
            return m.group(1)
        if not line and proc.poll() is not None:
            break
    raise AssertionError("no dashboard URL printed")


def test_run_with_dashboard_and_the_dashboard_verb_as_processes(tmp_path):
    """`drill-twin run --dashboard 0` (twin and page in one process), then `drill-twin dashboard --read-only` on it."""
    env = subprocess_env(DOMAIN_ID)  # in a namespace of its own, away from the in-process twins
    run = subprocess.Popen([PYTHON, "-m", "drill_twin.cli", "run", "--set", "well.survey=", "--set",
                            "pipe.torque_loss_n_m=5000", "--set", "hoist.mode=wob", "--set", "bit.model=seed",
                            "--namespace", "/proc", "--dashboard", "0"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    view = None
    try:
        url = _url_from(run)
        msgs = frames_of(ws_collect(url, 1.0))
        assert sum(len(f["rows"][0]) for f in msgs) > 50 and msgs[-1]["controls"]
        view = subprocess.Popen([PYTHON, "-m", "drill_twin.cli", "dashboard", "--port", "0", "--read-only",
                                 "--namespace", "/proc"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        vurl = _url_from(view)
        assert wait_until(lambda: sum(len(f["rows"][0]) for f in frames_of(ws_collect(vurl, 0.5))) > 20, 10.0)
        r = [m for m in ws_collect(vurl, 3.0, [{"op": "set", "what": "wob_kn", "value": 1}], until_replies=True)
             if m["type"] == "reply"][0]
        assert not r["ok"] and "read-only" in r["text"]
        for p in (view, run):
            p.send_signal(signal.SIGINT)
            assert p.wait(20) == 0
    finally:
        for p in (view, run):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()


def test_cli_rejects_a_bad_port():
    out = subprocess.run([PYTHON, "-m", "drill_twin.cli", "dashboard", "--port", "70000"], env=subprocess_env(0),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == ("drill-twin dashboard: error: port = 70000 is invalid: expected a finite value "
                                  "in [0, 65535]")


# -- Foxglove layout ------------------------------------------------------------------------------------------------
def _fields(msg_type) -> dict[str, str]:
    return msg_type.get_fields_and_field_types()


def _element(ftype: str) -> tuple[object, bool]:
    """A ROS field type -> (message class or primitive name, is an array)."""
    import importlib

    m = re.fullmatch(r"sequence<([^,>]+)(?:, \d+)?>", ftype) or re.fullmatch(r"(.+)\[\d+\]", ftype)
    base, array = (m.group(1), True) if m else (ftype, False)
    if "/" in base:
        pkg, name = base.split("/")
        base = getattr(importlib.import_module(f"{pkg}.msg"), name)
    return base, array


def _resolve(msg_type, path: str, keys: list[str]) -> None:
    """Walk ``.field``, ``[i]``, ``[:]`` and ``{key=="x"}`` of a Foxglove message path through the ROS type."""
    t, array = msg_type, False
    rest = path
    for tok in re.findall(r'\.[A-Za-z_]\w*|\[\d*:?\d*\]|\{key=="[^"]*"\}', path):
        assert rest.startswith(tok), f"{path}: cannot parse {rest!r}"
        rest = rest[len(tok):]
        if tok.startswith("."):
            assert isinstance(t, type) and not array, f"{path}: {tok} below a primitive or an array"
            fields = _fields(t)
            assert tok[1:] in fields, f"{path}: {t.__name__} has no field {tok[1:]}"
            t, array = _element(fields[tok[1:]])
        elif tok.startswith("["):
            assert array, f"{path}: {tok} on a non-array"
            array = False
        else:
            assert not array and getattr(t, "__name__", "") == "KeyValue", f"{path}: filter on {t}"
            assert tok[len('{key=="'):-2] in keys, f"{path}: {tok} is not a vibration/state key"
    assert rest == "", f"{path}: cannot parse {rest!r}"


def test_foxglove_layout_names_only_the_contract():
    from std_srvs.srv import SetBool, Trigger

    doc = json.loads(LAYOUT.read_text())
    topics = {f"/{t}": m for t, m in C.TOPICS + C.COMMAND_TOPICS + (STRING_TOPIC,)}
    from diagnostic_msgs.msg import DiagnosticArray
    topics["/diagnostics"] = DiagnosticArray
    services = {"/pause": SetBool, "/reset": Trigger}
    keys = [k for k, _ in C.VIBRATION_KEYS] + ["normal_force_n", "friction_force_n", "in_contact"]

    def ids(node):
        return [node] if isinstance(node, str) else ids(node["first"]) + ids(node["second"])

    assert sorted(ids(doc["layout"])) == sorted(doc["configById"])  # every panel placed, none missing
    paths, three_d = [], False
    for pid, cfg in doc["configById"].items():
        kind = pid.split("!")[0]
        paths += [p["value"] for p in cfg.get("paths", [])] + [cfg[k] for k in ("path", "topicPath") if k in cfg]
        if cfg.get("xAxisPath"):
            paths.append(cfg["xAxisPath"]["value"])
        if kind == "Publish":
            assert C.type_name(topics[cfg["topicName"]]) == cfg["datatype"]
            assert set(json.loads(cfg["value"])) <= set(_fields(topics[cfg["topicName"]]))
        if kind == "CallService":
            req = services[cfg["serviceName"]].Request
            assert set(json.loads(cfg["requestPayload"])) <= set(_fields(req))
        if kind == "DiagnosticSummary":
            assert cfg["topicToRender"] in topics
        if kind == "3D":  # the well and the string (ros/markers.py) in the frame 'well'
            from drill_twin.ros.markers import STRING_MARKERS_TOPIC, WELL_FRAME, WELL_MARKERS_TOPIC

            assert set(cfg["topics"]) == {"/" + WELL_MARKERS_TOPIC[0], "/" + STRING_MARKERS_TOPIC[0]}
            assert cfg["followTf"] == WELL_FRAME and all(t["visible"] for t in cfg["topics"].values())
            three_d = True
    assert three_d, "no 3D panel"
    assert len(paths) >= 12
    for p in paths:
        topic = next((t for t in sorted(topics, key=len, reverse=True) if p.startswith(t + ".")), None)
        assert topic is not None, f"{p}: not a topic of the contract"
        _resolve(topics[topic], p[len(topic):], keys)
    for t in ("/bha/lateral_position", "/drive/joint_states", "/vibration/state", "/contact/wrench",
              "/string/joint_states"):
        assert any(p.startswith(t + ".") for p in paths), f"no panel shows {t}"
