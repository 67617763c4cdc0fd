"""The dashboard in a real browser (Debian's headless chromium, driven by playwright) against a running twin.

One twin and one dashboard in this process (own Context and domain id); the page is opened once and kept across
the tests, as a user would: charts receive the twin's data and move, the banner follows vibration/state, the rpm
control changes the twin's top-drive speed (read back from drive/joint_states), an invalid value shows the twin's
own rejection, pause/reset work, the page survives the twin and the server restarting, several tabs, read-only.
"""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 215 + os.getpid() % 15  # 215..229: per process, clear of the other modules

import math  # noqa: E402
import time  # noqa: E402

import pytest  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from drill_twin.ros.dashboard_node import DashboardNode  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from dashboard_helpers import launch_browser  # noqa: E402
from ros_helpers import Collector, RosHarness, tap_publisher, twin_config, wait_until  # noqa: E402

RPM = 30.0 / math.pi
#: Names the browser resolves to 127.0.0.1: a DNS-rebinding attacker's, and a foreign web site's.
REBIND, FOREIGN = "rebind.attacker.test", "evil.test"
LEVEL_RGB = {0: "rgb(46, 125, 50)", 1: "rgb(239, 143, 0)", 2: "rgb(198, 40, 40)", -1: "rgb(120, 144, 156)"}
STATE_RGB = {"settling": "rgb(21, 101, 192)", "not_evaluated": "rgb(84, 110, 122)", "paused": "rgb(94, 53, 177)"}


class Rig:
    """The twin (replaceable: the restart test), the dashboard, the probe's collectors."""

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        self.twin = self.start_twin()
        self.dash = ros.add(DashboardNode(context=ros.context, parameter_overrides=[Parameter("port", value=0)]))
        self.drive = Collector(ros.probe, JointState, "drive/joint_states", 500)
        self.vib = Collector(ros.probe, DiagnosticArray, "vibration/state", 500)
        self.string = Collector(ros.probe, JointState, "string/joint_states", 100)

    def start_twin(self) -> SimNode:
        twin = self.ros.add(SimNode(twin_config(**{"bit.wob_n": 40000.0}), context=self.ros.context))
        # what the twin sent, as the page rounds it (rpm to 3 decimals, kN m to 4; severity to 2)
        self.sent_rows = tap_publisher(twin, "drive/joint_states", lambda m: (
            round(m.velocity[0] * RPM, 3), round(m.velocity[1] * RPM, 3), round(m.effort[0] / 1e3, 4),
            round(m.effort[1] / 1e3, 4)))
        self.sent_severity = tap_publisher(twin, "vibration/state", lambda m: vib_status(m)[1]["stick_slip_severity"])
        return twin

    def top_drive_rad_s(self) -> float | None:
        m = self.drive.last()
        return None if m is None else m.velocity[0]


@pytest.fixture(scope="module")
def rig():
    ros = RosHarness(DOMAIN_ID)
    r = Rig(ros)
    yield r
    ros.remove(r.dash)
    ros.remove(r.twin)
    ros.shutdown()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    b = launch_browser(pw, (f"--host-resolver-rules=MAP {REBIND} 127.0.0.1, MAP {FOREIGN} 127.0.0.1",))
    yield b
    b.close()
    pw.stop()


@pytest.fixture(scope="module")
def page(rig, browser):
    p = browser.new_page(viewport={"width": 1400, "height": 900})
    p.errors = []
    p.on("pageerror", lambda e: p.errors.append(str(e)))
    p.goto(rig.dash.server.url)
    yield p
    p.close()


def js(page, expr):
    return page.evaluate(expr)


def wait_js(page, expr, timeout=5.0):
    return wait_until(lambda: js(page, expr), timeout, 0.05)


def vib_status(msg):
    st = msg.status[0]
    return st.level[0] if isinstance(st.level, bytes) else int(st.level), {kv.key: kv.value for kv in st.values}


def test_charts_receive_the_twins_data_and_move(rig, page):
    assert wait_js(page, "dashboard.rowsReceived > 100", 10.0)
    x0 = js(page, "dashboard.speedChart.scales.x.max")
    png0 = page.locator("#speed-chart canvas").screenshot()
    time.sleep(1.0)
    tw1 = rig.twin.engine.t_s()
    # The window scrolls with the twin's time: it reaches the twin's time of now (the page lags by the transport,
    # more on a loaded machine, so this is a bounded wait) and never runs ahead of the twin.
    assert wait_until(lambda: js(page, "dashboard.speedChart.scales.x.max") >= tw1 - 0.05, 5.0), \
        (js(page, "dashboard.speedChart.scales.x.max"), tw1)
    x1 = js(page, "dashboard.speedChart.scales.x.max")
    assert x1 - x0 > 0.9 and x1 <= rig.twin.engine.t_s() + 1e-9, (x0, x1, tw1)
    assert page.locator("#speed-chart canvas").screenshot() != png0  # and the drawing changes
    # The values on the page are the twin's: every chart row is a drive/joint_states sample converted to rpm, kN m.
    rows = js(page, "dashboard.rows.map(c => c.slice(-50))")
    page_rows = list(zip(rows[1], rows[2], rows[3], rows[4]))
    assert len(page_rows) == 50

    sent = set(list(rig.sent_rows))  # the twin's publisher itself (a probe subscription drops samples under load)
    assert all(r in sent for r in page_rows), "a chart row that the twin never published"
    assert js(page, "dashboard.orbit[0].length") > 20  # the trail
    n_torque, n_speed = js(page, "[dashboard.torqueChart.data[0].length, dashboard.speedChart.data[0].length]")
    assert n_torque == n_speed > 20  # both charts drawn from the same rows
    assert page.errors == []


def test_string_profile_follows_string_joint_states(rig, page):
    """The twin's distributed string publishes its profile (10 Hz): the page draws every element's speed."""
    assert rig.string.wait_count(3, 5.0), "the twin publishes no string/joint_states"
    assert wait_until(lambda: page.get_attribute("#profile", "data-state") == "live", 5.0)
    p = js(page, "dashboard.lastFrame.string")
    sent = [[round(v * RPM, 6) for v in m.velocity] for m in rig.string.msgs()]
    n = len(sent[-1])
    assert len(p["rpm"]) == n > 10 and [round(v, 6) for v in p["rpm"]] in sent
    L = rig.twin.engine.config.pipe.length_m
    assert p["depth_m"] == pytest.approx([(i + 0.5) * L / n for i in range(n)])


def test_page_updates_at_least_10_times_a_second(rig, page):
    f0, t0 = js(page, "dashboard.frames"), time.monotonic()
    time.sleep(3.0)
    rate = (js(page, "dashboard.frames") - f0) / (time.monotonic() - t0)
    assert rate >= 10.0, f"{rate:.1f} frames/s"


BANNER = ("({r: document.getElementById('regime-banner').dataset.regime,"
          " l: document.getElementById('regime-banner').dataset.level,"
          " s: document.getElementById('regime-banner').dataset.state,"
          " t: document.getElementById('regime-banner').textContent,"
          " bg: getComputedStyle(document.getElementById('regime-banner')).backgroundColor})")


def test_regime_banner_matches_vibration_state(rig, page):
    def same():
        level, values = vib_status(rig.vib.last())
        b = js(page, BANNER)
        ok = b["r"] == values["regime"] and int(b["l"]) == level and (b["s"] == "settling") == (
            values["settling"] == "true" and values["regime"] in ("normal", "not_evaluated"))
        return (b, level, values) if ok else None

    found = wait_until(same, 5.0, 0.05)
    assert found, "banner never matched vibration/state"
    b, level, values = found
    if b["s"] == "settling":  # the first window after the start: never green NORMAL
        assert b["t"].startswith("SETTLING ") and b["bg"] == STATE_RGB["settling"]
    else:
        assert b["t"].startswith(values["regime"].replace("_", "-").upper())
        assert b["bg"] == (STATE_RGB["not_evaluated"] if b["s"] == "not_evaluated" else LEVEL_RGB[level])
    # the severity shown is one the twin published (the page may show an older sample than the probe's last one;
    # on a loaded machine seconds older, while the window's severity moves by tenths)
    shown = float(page.inner_text("#m-severity"))
    published = [float(v) for v in list(rig.sent_severity) if v != "n/a"]
    assert any(abs(shown - v) <= 0.005 + 1e-9 for v in published), (shown, published[-5:])


def test_rpm_control_changes_the_top_drive_speed(rig, page):
    page.fill("#rpm-input", "90")
    page.click("#rpm-set")
    assert wait_until(lambda: abs((rig.top_drive_rad_s() or 0.0) - 90.0 / RPM) < 1e-9, 5.0)
    # the slider is a control too: moving it sends its value
    page.evaluate("s = document.getElementById('rpm-slider'); s.value = '120';"
                  " s.dispatchEvent(new Event('change'))")
    assert wait_until(lambda: abs((rig.top_drive_rad_s() or 0.0) - 120.0 / RPM) < 1e-9, 5.0)
    assert page.input_value("#rpm-input") == "120"
    # the page shows the setpoint the twin reports on /diagnostics (1 Hz)
    assert wait_until(lambda: page.inner_text("#sp-rpm").startswith("120.0 / 120.0"), 4.0)


def test_invalid_value_shows_the_twins_rejection(rig, page):
    before = rig.top_drive_rad_s()
    page.fill("#rpm-input", "350")  # above drive.max_rotary_speed_rpm = 300
    page.click("#rpm-set")
    assert wait_until(lambda: page.get_attribute("#cmd-status", "data-kind") == "rejected", 5.0)
    text = page.inner_text("#cmd-status")
    reason = rig.twin.engine.last_rejection
    assert reason.startswith("rotary_speed_rad_s = 36.65") and "31.4159" in reason  # 350 rpm > 300 rpm, in SI
    # the twin's own WARN line, in the units of the page
    assert text == ("cmd/rotary_speed rejected, last good setpoint kept: rotary_speed = 350 rpm is invalid: "
                    "expected a finite value in [0, 300] rpm")
    time.sleep(0.2)
    assert rig.top_drive_rad_s() == pytest.approx(before, abs=1e-12)
    page.fill("#wob-input", "500")  # inside the setting's range [0, 1000] kN, above the twin's buckling limit
    page.click("#wob-set")
    assert wait_until(lambda: page.inner_text("#cmd-status").startswith("cmd/wob rejected"), 5.0)
    assert rig.twin.engine.last_rejection.startswith("wob_n = 500000.0 is invalid")  # the twin's own, in SI
    assert "wob = 500 kN is invalid" in page.inner_text("#cmd-status")  # shown in the page's units
    page.fill("#wob-input", "-5")  # outside every range: the server refuses it itself, nothing reaches the twin
    page.click("#wob-set")
    assert wait_until(lambda: page.inner_text("#cmd-status") == "value = -5 is invalid: expected a finite number "
                      "in [0, 1000] kN", 5.0)
    assert page.get_attribute("#cmd-status", "data-kind") == "error"
    page.fill("#rpm-input", "fast")  # not a number: the page says so itself, nothing is sent
    page.click("#rpm-set")
    assert page.inner_text("#cmd-status") == "'fast' is not a number of rpm"
    assert page.get_attribute("#cmd-status", "data-kind") == "error"


def test_pause_and_reset_buttons_call_the_twins_services(rig, page):
    assert wait_until(lambda: page.inner_text("#pause") == "Pause", 3.0)
    page.click("#pause")
    assert wait_until(lambda: rig.twin.engine.paused, 5.0)
    assert wait_until(lambda: "PAUSED" in page.inner_text("#loop"), 4.0)
    b = js(page, BANNER)  # the service's answer sets it at once: never a grey NO DATA that reads as a lost link
    assert b["s"] == "paused" and b["t"].startswith("PAUSED") and b["bg"] == STATE_RGB["paused"], b
    time.sleep(2.5)  # the state topics are silent now, /diagnostics still says paused
    b = js(page, BANNER)
    assert b["s"] == "paused" and b["t"].startswith("PAUSED"), b
    assert "/pause: paused at twin time" in page.inner_text("#cmd-status")
    assert wait_until(lambda: page.inner_text("#pause") == "Resume", 2.0)
    page.click("#pause")
    assert wait_until(lambda: not rig.twin.engine.paused, 5.0)
    page.click("#reset")
    assert wait_until(lambda: "initial state restored" in page.inner_text("#cmd-status"), 5.0)


def test_page_survives_the_twin_restarting(rig, page):
    rig.ros.remove(rig.twin)
    assert wait_until(lambda: page.get_attribute("#conn", "data-state") == "silent", 5.0)
    assert page.get_attribute("#regime-banner", "data-level") == "-1"
    assert page.inner_text("#regime-banner").startswith("NO DATA")
    rig.twin = rig.start_twin()
    n0 = js(page, "dashboard.rowsReceived")
    assert wait_until(lambda: page.get_attribute("#conn", "data-state") == "live", 10.0)
    assert wait_js(page, f"dashboard.rowsReceived > {n0 + 100}", 10.0)
    page.fill("#rpm-input", "100")  # and the controls reach the new twin
    page.click("#rpm-set")
    assert wait_until(lambda: abs((rig.top_drive_rad_s() or 0.0) - 100.0 / RPM) < 1e-9, 5.0)
    assert page.errors == []


def test_page_reconnects_after_the_dashboard_server_restarts(rig, page):
    port = rig.dash.server.port
    rig.ros.remove(rig.dash)
    assert wait_until(lambda: page.get_attribute("#conn", "data-state") == "disconnected", 5.0)
    rig.dash = rig.ros.add(DashboardNode(context=rig.ros.context, parameter_overrides=[Parameter("port", value=port)]))
    f0 = js(page, "dashboard.frames")
    assert wait_js(page, f"dashboard.frames > {f0 + 20}", 10.0)
    assert page.get_attribute("#conn", "data-state") == "live"
    assert page.errors == []


def test_several_tabs_at_once(rig, browser):
    tabs = [browser.new_page() for _ in range(3)]
    try:
        for t in tabs:
            t.goto(rig.dash.server.url)
        assert all(wait_js(t, "dashboard.frames > 5", 10.0) for t in tabs)
        f0 = [js(t, "dashboard.frames") for t in tabs]
        t0 = time.monotonic()
        time.sleep(2.0)
        dt = time.monotonic() - t0
        rates = [(js(t, "dashboard.frames") - f) / dt for t, f in zip(tabs, f0)]
        assert min(rates) >= 10.0, rates
        assert all(js(t, "dashboard.rowsReceived") > 100 for t in tabs)
    finally:
        for t in tabs:
            t.close()


def test_read_only_view_has_no_controls(rig, browser):
    ro = rig.ros.add(DashboardNode(context=rig.ros.context, namespace="/",
                                   parameter_overrides=[Parameter("port", value=0),
                                                        Parameter("controls_enabled", value=False)]))
    p = browser.new_page()
    try:
        p.goto(ro.server.url)
        assert wait_js(p, "dashboard.rowsReceived > 10", 10.0)  # it shows the twin
        assert p.is_disabled("#rpm-set") and p.is_disabled("#rpm-input") and p.is_disabled("#pause")
        assert p.is_visible("#readonly-note")
        before = rig.top_drive_rad_s()
        # a hand-made command on the WebSocket is refused by the server too
        p.evaluate("dashboard.ws.send(JSON.stringify({op: 'set', what: 'rotary_speed_rpm', value: 60, id: 99}))")
        assert wait_until(lambda: "read-only" in p.inner_text("#cmd-status"), 3.0)
        time.sleep(0.3)
        assert rig.top_drive_rad_s() == pytest.approx(before, abs=1e-12)
    finally:
        p.close()
        rig.ros.remove(ro)


# -- security (issue 21, S1): a page of another origin, DNS rebinding ---------------------------------------------
ATTACK_PAGE = """<!DOCTYPE html><html><body><script>
window.results = {events: []};
const target = "TARGET";
function tryWs(url) {
  return new Promise((done) => {
    let opened = false;
    const ws = new WebSocket(url);
    ws.onopen = () => {
      opened = true;
      ws.send(JSON.stringify({op: "set", what: "rotary_speed_rpm", value: 33, id: 1}));
      ws.send(JSON.stringify({op: "call", service: "pause", data: true, id: 2}));
    };
    ws.onmessage = (e) => window.results.events.push(e.data.slice(0, 300));
    ws.onerror = () => {};
    ws.onclose = (e) => done({opened, code: e.code});
    setTimeout(() => { try { ws.close(); } catch (err) {} }, 3000);
  });
}
(async () => {
  results.plain = await tryWs(`ws://${target}/ws`);
  results.guessed = await tryWs(`ws://${target}/ws?token=AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA`);
  try { const r = await fetch(`http://${target}/`); results.fetched = await r.text(); }
  catch (err) { results.fetched = "blocked: " + err; }
  results.done = true;
})();
</script></body></html>"""


@pytest.fixture
def foreign_site():
    """A web site of another origin (http://evil.test:PORT/, on this machine) serving the attack page."""
    import http.server
    import threading

    pages = {}

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 - http.server's name
            body = pages.get("attack", "").encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield pages, f"http://{FOREIGN}:{server.server_address[1]}/"
    server.shutdown()
    thread.join(5)
    server.server_close()


def test_a_page_of_another_origin_cannot_command_or_pause_the_twin(rig, browser, foreign_site):
    pages, url = foreign_site
    pages["attack"] = ATTACK_PAGE.replace("TARGET", f"127.0.0.1:{rig.dash.server.port}")
    before, refused0 = rig.top_drive_rad_s(), rig.dash.server.refused
    p = browser.new_page()
    try:
        p.goto(url)
        assert wait_js(p, "window.results && window.results.done === true", 20.0)
        r = js(p, "window.results")
    finally:
        p.close()
    assert not r["plain"]["opened"] and not r["guessed"]["opened"], r  # the upgrade itself is refused (403)
    assert r["events"] == [], r  # not one frame, not one reply
    assert r["fetched"].startswith("blocked"), r["fetched"][:200]  # the page (and its token) cannot be read
    assert rig.dash.server.refused >= refused0 + 2
    time.sleep(0.3)
    assert not rig.twin.engine.paused
    assert rig.top_drive_rad_s() == pytest.approx(before, abs=1e-12)
    assert abs(rig.twin.engine.targets[0] - 33.0 / RPM) > 1e-6


def test_a_forged_host_is_refused(rig, browser):
    """DNS rebinding: the attacker's name resolves to this machine; the server refuses any Host that is not its own."""
    p = browser.new_page()
    try:
        resp = p.goto(f"http://{REBIND}:{rig.dash.server.port}/")
        assert resp.status == 403
        body = p.inner_text("body")
        assert f"Host '{REBIND}:{rig.dash.server.port}' is not this dashboard" in body
        assert rig.dash.server.token not in p.content()
        ok = js(p, f"""new Promise((done) => {{
            const ws = new WebSocket("ws://{REBIND}:{rig.dash.server.port}/ws");
            ws.onopen = () => done(true); ws.onclose = () => done(false); ws.onerror = () => {{}};
        }})""")
        assert ok is False
    finally:
        p.close()


def test_the_page_works_under_a_loopback_name(rig, browser):
    """The project's own page, opened as http://localhost:PORT/: its token works, its controls command the twin."""
    p = browser.new_page()
    try:
        p.goto(f"http://localhost:{rig.dash.server.port}/")
        assert wait_js(p, "dashboard.rowsReceived > 10", 10.0)
        assert js(p, "dashboard.token") == rig.dash.server.token
        p.fill("#rpm-input", "95")
        p.click("#rpm-set")
        assert wait_until(lambda: abs((rig.top_drive_rad_s() or 0.0) - 95.0 / RPM) < 1e-9, 5.0)
        assert p.errors == [] if hasattr(p, "errors") else True
    finally:
        p.close()


class ScriptedTwin:
    """A fake twin in namespace /scripted: publishes a chosen vibration/state at 20 Hz from the probe node (and
    a chosen loop status on /diagnostics), so that each banner state can be shown on purpose."""

    def __init__(self, ros: RosHarness) -> None:
        import threading

        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        self._status, self._kv = DiagnosticStatus, KeyValue
        self.ros = ros
        self.vib_pub = ros.probe.create_publisher(DiagnosticArray, "/scripted/vibration/state", 10)
        self.diag_pub = ros.probe.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.state: tuple[int, str, dict] | None = None
        self.paused = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def show(self, level: int, message: str, **values: str) -> None:
        self.state = (level, message, values)

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            if self.state is not None and not self.paused:
                level, message, values = self.state
                st = self._status(level=bytes([level]), name="drill_twin: vibration", message=message,
                                  values=[self._kv(key=k, value=v) for k, v in values.items()])
                self.vib_pub.publish(DiagnosticArray(status=[st]))
            loop = self._status(name="/scripted/drill_twin: loop", message="ok",
                                values=[self._kv(key="paused", value="true" if self.paused else "false")])
            self.diag_pub.publish(DiagnosticArray(status=[loop]))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.ros.destroy_publisher(self.vib_pub)
        self.ros.destroy_publisher(self.diag_pub)


def test_banner_states_settling_not_evaluated_oscillation_and_paused(rig, browser):
    fake = ScriptedTwin(rig.ros)
    dash = rig.ros.add(DashboardNode(context=rig.ros.context, namespace="/scripted",
                                     parameter_overrides=[Parameter("port", value=0)]))
    p = browser.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    try:
        p.goto(dash.server.url)

        def banner_is(state, text, rgb):
            b = wait_until(lambda: (lambda b: b if b["s"] == state and b["t"].startswith(text) else None)(
                js(p, BANNER)), 5.0, 0.05)
            assert b, f"banner never showed {state} {text!r}: {js(p, BANNER)}"
            assert b["bg"] == rgb, b
            return b

        # after a setpoint change the window still holds the old samples: SETTLING, not a green NORMAL
        fake.show(0, "settling: 4.2 s since the setpoint change or start (window so far: normal)",
                  regime="normal", settling="true", since_change_s="4.2")
        b = banner_is("settling", "SETTLING 4.2 s", STATE_RGB["settling"])
        assert "window of 20 s so far: normal" in b["t"] or "window so far: normal" in b["t"]
        assert b["bg"] != LEVEL_RGB[0]
        # nothing was judged: grey, not the colour of normal
        fake.show(0, "not_evaluated", regime="not_evaluated", settling="false", since_change_s="40")
        assert banner_is("not_evaluated", "NOT-EVALUATED", STATE_RGB["not_evaluated"])["bg"] != LEVEL_RGB[0]
        # the bit swings more than the rotary speed: amber, never normal
        fake.show(1, "torsional_oscillation", regime="torsional_oscillation", settling="false", since_change_s="40")
        banner_is("verdict", "TORSIONAL-OSCILLATION", LEVEL_RGB[1])
        # a settling stick-slip keeps its verdict and says it is settling
        fake.show(1, "stick_slip (settling: 2.0 s since the setpoint change or start)", regime="stick_slip",
                  settling="true", since_change_s="2")
        b = banner_is("verdict", "STICK-SLIP", LEVEL_RGB[1])
        assert "settling 2.0 s since the setpoint change or start" in b["t"]
        fake.show(0, "normal", regime="normal", settling="false", since_change_s="40")
        banner_is("verdict", "NORMAL", LEVEL_RGB[0])
        # paused (said by /diagnostics): PAUSED, not a grey NO DATA
        fake.paused = True
        b = banner_is("paused", "PAUSED", STATE_RGB["paused"])
        assert "last: normal" in b["t"]
        # once the state topics have been silent for stale_s (1 s), the header says why
        assert wait_until(lambda: p.inner_text("#conn") == "twin paused", 5.0), p.inner_text("#conn")
        assert js(p, BANNER)["s"] == "paused"  # still PAUSED, not NO DATA
        fake.paused = False
        banner_is("verdict", "NORMAL", LEVEL_RGB[0])
        assert errors == []
    finally:
        p.close()
        rig.ros.remove(dash)
        fake.stop()
