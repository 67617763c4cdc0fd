// drill_twin live dashboard: frames from /ws (see drill_twin/dashboard/model.py), drawn with uPlot and canvas.
// Units on the page: rpm, kN, kN·m, mm; the server converts from the SI of the topics.
"use strict";

const COLORS = { td: "#1565c0", bit: "#c62828", trail: [21, 101, 192], hole: "#5d4037", force: "#d84315" };
const LEVEL_NAMES = { 0: "OK", 1: "WARN", 2: "ERROR" };

// State of the page, also read by the browser tests.
const dash = window.dashboard = {
  frames: 0, rowsReceived: 0, connected: false, reconnects: 0, lastFrame: null,
  rows: [[], [], [], [], []], orbit: [[], [], []], historyS: 30, trailS: 2, controls: true,
  speedChart: null, torqueChart: null, nextId: 1,
};

const $ = (id) => document.getElementById(id);
const shown = {};  // the text last written to each element: unchanged text is not written again (no relayout)
function setText(id, text) {
  if (shown[id] !== text) { shown[id] = text; $(id).textContent = text; }
}
const fmt = (v, d = 1) => {
  if (v === null || v === undefined || !isFinite(v)) return "n/a";
  const s = Number(v).toFixed(d);
  return Number(s) === 0 ? Number(0).toFixed(d) : s;  // no "-0.0"
};

function chartOpts(title, series, rightTitle) {
  // rightTitle: the second series gets a scale and an axis of its own, on the right (bit torque is ~100x
  // smaller than the surface torque).
  const o = {
    width: 600, height: 220, title: "",
    scales: { x: { time: false, range: (u, min, max) => [Math.max(0, max - dash.historyS), Math.max(max, dash.historyS * 0.01)] } },
    axes: [{ label: "twin time [s]" }, { label: title, scale: "y" }],
    series: [{ label: "t [s]" }].concat(series.map(([label, stroke], i) =>
      ({ label, stroke, width: 1.5, scale: rightTitle && i === 1 ? "y2" : "y" }))),
    legend: { live: false },
    cursor: { show: false },
  };
  if (rightTitle) o.axes.push({ label: rightTitle, scale: "y2", side: 1, grid: { show: false }, stroke: series[1][1] });
  return o;
}

function makeCharts() {
  const w = Math.max(400, $("charts-panel").clientWidth - 20);
  const so = chartOpts("rpm", [["top drive [rpm]", COLORS.td], ["bit [rpm]", COLORS.bit]]);
  const to = chartOpts("surface kN·m", [["surface torque [kN·m]", COLORS.td], ["bit torque [kN·m], right axis", COLORS.bit]],
                       "bit kN·m");
  so.width = to.width = w;
  dash.speedChart = new uPlot(so, [[], [], []], $("speed-chart"));
  dash.torqueChart = new uPlot(to, [[], [], []], $("torque-chart"));
}

// -- data ------------------------------------------------------------------------------------------------------
function appendColumns(store, cols, keepS) {
  const t = store[0];
  const last = t.length ? t[t.length - 1] : -Infinity;
  const n = cols[0].length;
  for (let i = 0; i < n; i++) {
    if (cols[0][i] <= last) continue;  // already have it (history overlaps the first frame)
    for (let c = 0; c < store.length; c++) store[c].push(cols[c][i]);
  }
  if (t.length) {
    const cut = t[t.length - 1] - keepS;
    let k = 0;
    while (k < t.length && t[k] < cut) k++;
    if (k > 0) for (let c = 0; c < store.length; c++) store[c].splice(0, k);
  }
  return n;
}

function handleFrame(f) {
  if (f.type === "reply") return showReply(f);
  dash.historyS = f.history_s; dash.trailS = f.trail_s;
  if (f.clear) { dash.rows = [[], [], [], [], []]; dash.orbit = [[], [], []]; }
  dash.rowsReceived += appendColumns(dash.rows, f.rows, dash.historyS);
  appendColumns(dash.orbit, f.orbit, dash.trailS);
  dash.frames += 1;
  dash.lastFrame = f;
  setControls(f.controls, f.geometry);
  for (const ev of f.events || []) showStatus(ev.kind, ev.text);
  // Draw at the browser's next frame: frames that arrive meanwhile are drawn once, and a hidden tab draws nothing.
  if (!dash.drawPending) { dash.drawPending = true; requestAnimationFrame(render); }
}

// -- drawing ---------------------------------------------------------------------------------------------------
// More samples than pixels: keep each series' minimum and maximum per pixel column (two points per column, at
// its first and last time), so that peaks and stick phases stay visible and the chart draws ~2 points per pixel.
function decimate(t, ys, px) {
  const n = t.length, per = Math.floor(n / Math.max(1, px));
  if (per < 3) return [t].concat(ys);
  const out = [[]].concat(ys.map(() => []));
  for (let a = 0; a < n; a += per) {
    const b = Math.min(n, a + per);
    out[0].push(t[a], t[b - 1]);
    ys.forEach((y, k) => {
      let lo = a, hi = a;
      for (let i = a + 1; i < b; i++) { if (y[i] < y[lo]) lo = i; if (y[i] > y[hi]) hi = i; }
      const first = Math.min(lo, hi), last = Math.max(lo, hi);
      out[k + 1].push(y[first], y[last]);
    });
  }
  return out;
}

function setData(id, key, value) {
  const el = $(id);
  if (el.dataset[key] !== value) el.dataset[key] = value;
}

function render() {
  dash.drawPending = false;
  const f = dash.lastFrame, r = dash.rows;
  dash.draws = (dash.draws || 0) + 1;
  const px = dash.speedChart.bbox.width / devicePixelRatio || 600;
  dash.speedChart.setData(decimate(r[0], [r[1], r[2]], px));
  dash.torqueChart.setData(decimate(r[0], [r[3], r[4]], px));
  drawOrbit(f);
  drawProfile(f);
  renderBanner(f);
  renderMetrics(f);
  renderHeader(f);
}

function renderHeader(f) {
  const live = !f.stale, paused = f.loop && f.loop.paused;
  setData("conn", "state", live ? "live" : "silent");
  setText("conn", live ? "live" : paused ? "twin paused" :
    (f.age_s === null ? "waiting for the twin…" : `no data from the twin for ${fmt(f.age_s, 0)} s`));
  setText("well", "well: " + (f.geometry ? f.geometry.well : "?"));
  const t = dash.rows[0];
  setText("twin-time", "t = " + (t.length ? fmt(t[t.length - 1], 1) + " s" : "–"));
  const lp = f.loop;
  setText("loop", lp ? (lp.paused ? "PAUSED" : `RTF ${fmt(lp.rtf, 2)}`) : "");
  setText("pause", lp && lp.paused ? "Resume" : "Pause");
}

// The banner's state (data-state; the colour follows it, and the level's colour only for a verdict):
// nodata, paused, stale, settling (the window still holds samples from before the last setpoint change or start),
// not_evaluated (grey: nothing was judged), verdict (normal green, stick-slip / bouncing / oscillation by level).
function bannerState(f) {
  const v = f.vibration, label = (r) => r.replace(/_/g, "-");
  const last = v ? ` (last: ${label(v.regime)})` : "";
  if (f.loop && f.loop.paused) return { state: "paused", text: "PAUSED", sub: "the twin is not stepping" + last };
  if (!v) return { state: "nodata", text: "NO DATA", sub: "" };
  if (f.stale) return { state: "stale", text: `NO DATA${last}`, sub: f.age_s === null ? "" : `no message from the twin for ${fmt(f.age_s, 0)} s` };
  const level = `${LEVEL_NAMES[v.level] || v.level}`;
  const win = f.geometry && f.geometry.window_s ? ` of ${fmt(f.geometry.window_s, 0)} s` : "";
  const since = v.since_change_s === null ? "starting" : `${fmt(v.since_change_s, 1)} s`;
  if (v.settling && (v.regime === "normal" || v.regime === "not_evaluated"))
    return { state: "settling", text: `SETTLING ${since}`, sub: `since the setpoint change or start; window${win} so far: ${label(v.regime)}` };
  const sub = v.settling ? `${level}: settling ${since} since the setpoint change or start` :
    level + (v.message && v.message !== v.regime ? `: ${v.message}` : "");
  return { state: v.regime === "not_evaluated" ? "not_evaluated" : "verdict", text: label(v.regime).toUpperCase(), sub };
}

function renderBanner(f) {
  const v = f.vibration, st = bannerState(f);
  const live = v && !f.stale && !(f.loop && f.loop.paused);
  setData("regime-banner", "state", st.state);
  setData("regime-banner", "level", live ? String(v.level) : "-1");
  setData("regime-banner", "regime", v ? v.regime : "");
  const key = st.text + "\u0000" + st.sub;
  if (shown["regime-banner"] === key) return;
  shown["regime-banner"] = key;
  const b = $("regime-banner");
  b.textContent = st.text;
  if (st.sub) {
    const s = document.createElement("span");
    s.className = "sub";
    s.textContent = st.sub;
    b.appendChild(s);
  }
}

function renderMetrics(f) {
  const v = f.vibration;
  if (!v) return;
  setText("m-severity", fmt(v.severity, 2));
  setText("m-stuck", v.stuck_fraction === null ? "n/a" : fmt(100 * v.stuck_fraction, 0) + " %");
  setText("m-impacts", `${fmt(v.impacts_low_per_min, 1)} / ${fmt(v.impacts_high_per_min, 1)} /min`);
  // bit bouncing: the bit off bottom while drilling (the axial string), else the seed's wall-impact proxy
  setText("m-bounce", v.off_bottom_fraction === null || v.off_bottom_fraction === undefined
    ? (v.bouncing_evidence === "wall_impacts" ? "WOB imposed: wall impacts decide" : "n/a")
    : `off bottom ${fmt(100 * v.off_bottom_fraction, 1)} %, WOB ±${fmt(100 * v.wob_fluctuation, 0)} %`);
  setText("m-whirl", v.whirl + (v.whirl_rate_rpm === null ? "" : ` (${fmt(v.whirl_rate_rpm, 0)} rpm)`));
  setText("m-force", f.force_kn ? fmt(Math.hypot(f.force_kn[0], f.force_kn[1]), 2) + " kN" : "no contact");
  renderDrilling(f);
  const sp = f.setpoints;
  if (sp) {
    setText("sp-rpm", `${fmt(sp.rotary_speed_rpm, 1)} / ${fmt(sp.target_rotary_speed_rpm, 1)} rpm`);
    setText("sp-wob", `${fmt(sp.wob_kn, 1)} / ${fmt(sp.target_wob_kn, 1)} kN`);
    setText("sp-rejected", String(sp.rejected) + (sp.command_timeout ? " (command timeout: WOB off)" : ""));
  }
}

function renderDrilling(f) {
  // drilling/state (the axial string): the driller's numbers; "no axial string" when the twin sends none
  const d = f.drilling, live = d && !f.drilling_stale;
  document.getElementById("drilling").dataset.state = live ? "live" : (d ? "stale" : "absent");
  if (!live) {
    for (const id of ["d-hook", "d-wob", "d-rop", "d-depth"]) setText(id, d ? "stale" : "n/a (WOB imposed)");
    return;
  }
  setText("d-hook", `${fmt(d.hook_load_kn, 1)} kN`);
  setText("d-wob", `${fmt(d.wob_kn, 1)} kN / ${fmt(d.torque_on_bit_knm, 2)} kN·m`);
  setText("d-rop", `${fmt(d.rop_m_h, 1)} m/h` + (d.on_bottom ? "" : " (off bottom)"));
  setText("d-depth", `${fmt(d.bit_depth_m, 2)} / ${fmt(d.hole_depth_m, 2)} m`);
}

function drawHole(g, W, H, cx, cy, rh, clear, s, Y) {
  g.fillStyle = "#d7ccc8"; g.fillRect(0, 0, W, H);  // formation
  g.beginPath(); g.arc(cx, cy, rh * s, 0, 2 * Math.PI); g.fillStyle = "#eceff1"; g.fill();
  g.lineWidth = 2; g.strokeStyle = COLORS.hole; g.stroke();
  g.setLineDash([4, 4]); g.lineWidth = 1; g.strokeStyle = "#90a4ae";
  g.beginPath(); g.arc(cx, cy, clear * s, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
  g.fillStyle = "#4e342e"; g.font = "bold 12px sans-serif"; g.textAlign = "center";  // the low side
  g.fillText("LOW SIDE", cx, H - 5); g.fillText("high side", cx, 13);
  g.beginPath(); g.moveTo(cx - 7, Y(-rh) + 1); g.lineTo(cx + 7, Y(-rh) + 1); g.lineTo(cx, Y(-rh) + 10); g.fill();
}

function drawOrbit(f) {
  const cv = $("orbit"), g = cv.getContext("2d");
  const W = cv.width, H = cv.height, cx = W / 2, cy = H / 2;
  const geo = f.geometry || { hole_mm: 241.3, collar_mm: 177.8 };
  const rh = geo.hole_mm / 2, rc = geo.collar_mm / 2, clear = rh - rc;
  const s = (Math.min(W, H) / 2 - 22) / rh;  // px per mm
  const X = (x) => cx + x * s, Y = (y) => cy - y * s;  // y toward the high side = up
  const key = `${W}x${H}:${rh}:${rc}`;
  if (dash.orbitBgKey !== key) {  // the hole, the clearance circle, the labels: drawn once per geometry
    dash.orbitBgKey = key;
    dash.orbitBg = document.createElement("canvas");
    dash.orbitBg.width = W; dash.orbitBg.height = H;
    drawHole(dash.orbitBg.getContext("2d"), W, H, cx, cy, rh, clear, s, Y);
  }
  g.drawImage(dash.orbitBg, 0, 0);
  const o = dash.orbit, n = o[0].length;
  if (n) {
    const x = o[1][n - 1], y = o[2][n - 1];
    g.beginPath(); g.arc(X(x), Y(y), rc * s, 0, 2 * Math.PI);
    g.fillStyle = "rgba(96,125,139,0.35)"; g.fill(); g.strokeStyle = "#455a64"; g.lineWidth = 1.5; g.stroke();
    strokeTrail(g, o, X, Y, 2);  // fading trail of the BHA centre
    g.beginPath(); g.arc(X(x), Y(y), 3, 0, 2 * Math.PI); g.fillStyle = "#0d47a1"; g.fill();
    if (f.force_kn) drawForce(g, X, Y, x, y, rc, s, f.force_kn);
    drawInset(g, W, clear, s, o);
  }
  setText("orbit-legend", `hole Ø ${fmt(geo.hole_mm, 1)} mm, collar Ø ${fmt(geo.collar_mm, 1)} mm, ` +
    `radial clearance ${fmt(clear, 1)} mm (dashed: where the collar centre touches the wall)`);
}

const TRAIL_SHADES = 8;
function strokeTrail(g, o, X, Y, width) {
  // Older segments fainter: the segments are grouped into TRAIL_SHADES shades, one stroke per shade.
  const n = o[0].length, tEnd = o[0][n - 1];
  g.lineWidth = width;
  for (let b = 0; b < TRAIL_SHADES; b++) {
    g.beginPath();
    for (let i = 1; i < n; i++) {
      const age = (tEnd - o[0][i]) / dash.trailS;
      if (Math.min(TRAIL_SHADES - 1, Math.floor(age * TRAIL_SHADES)) !== b) continue;
      g.moveTo(X(o[1][i - 1]), Y(o[2][i - 1])); g.lineTo(X(o[1][i]), Y(o[2][i]));
    }
    g.strokeStyle = `rgba(${COLORS.trail.join(",")},${(1 - b / TRAIL_SHADES).toFixed(3)})`;
    g.stroke();
  }
}

function drawInset(g, W, clear, s, o) {
  // A magnified window around the collar centre: its trail against the clearance circle (where the collar touches
  // the wall), zoomed so that the trail fills about half of it.
  const R = 52, cx = W - R - 8, cy = R + 24, n = o[0].length;
  const x0 = o[1][n - 1], y0 = o[2][n - 1];
  let ext = 0.5;  // mm
  for (let i = 0; i < n; i++) ext = Math.max(ext, Math.abs(o[1][i] - x0), Math.abs(o[2][i] - y0));
  const k = R / (2 * ext);  // px per mm
  g.save();
  g.beginPath(); g.arc(cx, cy, R, 0, 2 * Math.PI); g.fillStyle = "rgba(255,255,255,0.95)"; g.fill();
  g.strokeStyle = "#607d8b"; g.lineWidth = 1; g.stroke(); g.clip();
  const X = (x) => cx + (x - x0) * k, Y = (y) => cy - (y - y0) * k;
  g.setLineDash([4, 4]); g.strokeStyle = "#90a4ae"; g.lineWidth = 1.5;
  g.beginPath(); g.arc(X(0), Y(0), clear * k, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
  strokeTrail(g, o, X, Y, 2);
  g.fillStyle = "#0d47a1"; g.beginPath(); g.arc(cx, cy, 3, 0, 2 * Math.PI); g.fill();
  g.restore();
  g.fillStyle = "#4e342e"; g.font = "11px sans-serif"; g.textAlign = "center";
  g.fillText(`trail ×${fmt(k / s, 0)} (${fmt(4 * ext, 1)} mm across)`, cx - 10, cy + R + 13);
}

function drawForce(g, X, Y, x, y, rc, s, fkn) {
  const fmag = Math.hypot(fkn[0], fkn[1]);
  if (!(fmag > 0)) return;
  const r = Math.hypot(x, y) || 1;
  const px = x + rc * x / r, py = y + rc * y / r;  // contact point on the collar, toward the wall
  const len = 25 + 60 * Math.min(1, Math.log10(1 + fmag) / 2);  // 1 kN ~ 34 px, 100 kN and up: 85 px
  const ux = fkn[0] / fmag, uy = fkn[1] / fmag;
  const x1 = X(px), y1 = Y(py), x2 = x1 + ux * len, y2 = y1 - uy * len;
  g.strokeStyle = g.fillStyle = COLORS.force; g.lineWidth = 3;
  g.beginPath(); g.moveTo(x1, y1); g.lineTo(x2, y2); g.stroke();
  const a = Math.atan2(y2 - y1, x2 - x1);
  g.beginPath(); g.moveTo(x2, y2);
  g.lineTo(x2 - 10 * Math.cos(a - 0.4), y2 - 10 * Math.sin(a - 0.4));
  g.lineTo(x2 - 10 * Math.cos(a + 0.4), y2 - 10 * Math.sin(a + 0.4)); g.fill();
  g.font = "bold 12px sans-serif"; g.textAlign = "left";
  g.fillText(`${fmt(fmag, 1)} kN`, x2 + 4, y2 - 4);
}

function drawProfile(f) {
  const cv = $("profile"), g = cv.getContext("2d");
  const W = cv.width, H = cv.height, L = 46, R = 10, T = 14, B = 30;
  const key = JSON.stringify([f.string, f.string_stale, f.geometry && f.geometry.pipe_length_m]);
  if (dash.profileKey === key) return;  // unchanged (the topic comes at 10 Hz, the frames at 20 Hz)
  dash.profileKey = key;
  g.clearRect(0, 0, W, H);
  g.font = "12px sans-serif"; g.fillStyle = "#555"; g.textAlign = "center";
  const p = f.string;
  if (!p || !p.rpm.length) {
    cv.dataset.state = "absent";
    g.fillText("string/joint_states is not published", W / 2, H / 2 - 8);
    g.fillText("(this twin has no per-element string model)", W / 2, H / 2 + 10);
    return;
  }
  cv.dataset.state = f.string_stale ? "stale" : "live";
  const n = p.rpm.length;
  const depth = p.depth_m || p.rpm.map((_, i) => i + 0.5);
  const dMax = p.depth_m && f.geometry ? f.geometry.pipe_length_m : n;
  const vals = p.rpm.filter((v) => v !== null);
  const vMax = Math.max(10, ...vals.map(Math.abs)) * 1.1, vMin = Math.min(0, ...vals) * 1.1;
  const X = (v) => L + (v - vMin) / (vMax - vMin) * (W - L - R), Y = (d) => T + d / dMax * (H - T - B);
  g.strokeStyle = "#ccc"; g.strokeRect(L, T, W - L - R, H - T - B);
  g.fillText(`speed [rpm] (0 … ${fmt(vMax, 0)})`, (L + W - R) / 2, H - 4);
  g.textAlign = "right";
  g.fillText("0", L - 4, T + 10); g.fillText(fmt(dMax, 0), L - 4, H - B);
  g.save(); g.translate(12, (T + H - B) / 2); g.rotate(-Math.PI / 2); g.textAlign = "center";
  g.fillText(p.depth_m ? "depth [m]" : "element", 0, 0); g.restore();
  g.strokeStyle = f.string_stale ? "#999" : COLORS.td; g.lineWidth = 2; g.beginPath();
  let started = false;
  for (let i = 0; i < n; i++) {
    if (p.rpm[i] === null) continue;
    if (!started) { g.moveTo(X(p.rpm[i]), Y(depth[i])); started = true; } else g.lineTo(X(p.rpm[i]), Y(depth[i]));
  }
  g.stroke();
}

// -- controls --------------------------------------------------------------------------------------------------
let controlsSet = null, rangesSet = false;
function setControls(enabled, geo) {
  if (controlsSet !== enabled) {
    controlsSet = enabled;
    $("controls").disabled = !enabled;
    $("readonly-note").hidden = enabled;
  }
  if (geo && !rangesSet) {
    rangesSet = true;
    $("rpm-slider").max = String(geo.max_rpm);
    $("rpm-slider").value = String(geo.rotary_speed_rpm);
    $("rpm-input").value = String(geo.rotary_speed_rpm);
    $("wob-slider").max = String(Math.max(100, 2 * geo.wob_kn));
    $("wob-slider").value = String(geo.wob_kn);
    $("wob-input").value = String(geo.wob_kn);
  }
}

function showStatus(kind, text) {
  const s = $("cmd-status");
  s.dataset.kind = kind;
  s.textContent = text;
}

function showReply(f) {
  showStatus(f.ok ? "sent" : "error", f.text);
}

function send(req) {
  if (!dash.ws || dash.ws.readyState !== WebSocket.OPEN) { showStatus("error", "not connected to the dashboard server"); return; }
  req.id = dash.nextId++;
  dash.ws.send(JSON.stringify(req));
}

function setFromInput(inputId, what, unit) {
  const raw = $(inputId).value.trim();
  const v = Number(raw);
  if (raw === "" || !isFinite(v)) { showStatus("error", `'${raw}' is not a number of ${unit}`); return; }
  send({ op: "set", what, value: v });
}

function wireControls() {
  $("rpm-set").onclick = () => setFromInput("rpm-input", "rotary_speed_rpm", "rpm");
  $("wob-set").onclick = () => setFromInput("wob-input", "wob_kn", "kN");
  $("rpm-input").onkeydown = (e) => { if (e.key === "Enter") $("rpm-set").click(); };
  $("wob-input").onkeydown = (e) => { if (e.key === "Enter") $("wob-set").click(); };
  $("rpm-slider").onchange = () => { $("rpm-input").value = $("rpm-slider").value; $("rpm-set").click(); };
  $("wob-slider").onchange = () => { $("wob-input").value = $("wob-slider").value; $("wob-set").click(); };
  $("pause").onclick = () => {
    const paused = dash.lastFrame && dash.lastFrame.loop && dash.lastFrame.loop.paused;
    send({ op: "call", service: "pause", data: !paused });
  };
  $("reset").onclick = () => send({ op: "call", service: "reset" });
}

// -- connection ------------------------------------------------------------------------------------------------
// Commands need the session token that the server writes into this page only (docs/DASHBOARD.md, security).
const TOKEN_RE = /<meta name="drill-twin-token" content="([^"]*)">/;
dash.token = document.querySelector('meta[name="drill-twin-token"]').content;

function refreshToken() {  // a restarted server has a new token: read it from the page it serves now
  return fetch("/", { cache: "no-store" }).then((r) => r.text())
    .then((html) => { const m = TOKEN_RE.exec(html); if (m) dash.token = m[1]; }).catch(() => {});
}

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(dash.token)}`);
  dash.ws = ws;
  ws.onopen = () => { dash.connected = true; };
  ws.onmessage = (e) => handleFrame(JSON.parse(e.data));
  ws.onclose = () => {
    dash.connected = false;
    setData("conn", "state", "disconnected");
    setText("conn", "dashboard server unreachable: reconnecting…");
    dash.reconnects += 1;
    setTimeout(() => refreshToken().then(connect), 1000);
  };
}

makeCharts();
wireControls();
connect();
