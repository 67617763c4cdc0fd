"""What the page shows, in driller units: the samples of the twin's topics, gathered into frames for the browser.

No ROS and no web server here: ``dashboard_node`` feeds plain numbers (SI, from the messages of the topic contract)
into :class:`DashboardModel`; the web server takes a frame (:meth:`DashboardModel.take_frame`, JSON-ready) at its
update rate and sends it to every open page. A page that connects gets :meth:`DashboardModel.history` first.

Units on the page: rpm, kN, kN·m, mm (orbit), m (depth). Thread-safe: the feeders and the taker may run on
different threads.
"""
from __future__ import annotations

import math
import re
import threading
import time
from collections import deque
from typing import Any, Mapping

import yaml

RPM_PER_RAD_S = 30.0 / math.pi
#: A twin time step backwards by more than this [s], or forwards by more than JUMP_S, starts a new time line
#: (a twin restarted, a replay looped): the charts are cleared.
BACK_S = 0.5
JUMP_S = 30.0
MAX_ROWS = 60_000  # chart rows kept (600 s at 100 Hz)


def rpm(rad_s: float) -> float:
    return rad_s * RPM_PER_RAD_S


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


_NUM = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|inf|nan)"
#: SI unit on the twin's messages -> (unit on the page, factor); the longest names first ("N m" before "N").
PAGE_UNITS = (("rad/s", "rpm", RPM_PER_RAD_S), ("N m", "kN·m", 1e-3), ("N", "kN", 1e-3))
_SUFFIX = {"rad_s": "rad/s", "n_m": "N m", "n": "N"}


def _conv(text: str, si: str) -> str:
    unit, factor = next((u, f) for s, u, f in PAGE_UNITS if s == si)
    return f"{float(text) * factor:.4g}"


def page_units(text: str) -> str:
    """A message of the twin in SI -> the same in the page's units: ``rotary_speed_rad_s = 36.65 is invalid:
    expected a finite value in [0, 31.4159] rad/s`` -> ``rotary_speed = 350 rpm is invalid: expected a finite
    value in [0, 300] rpm``; N -> kN, N m -> kN·m. Text it does not recognise is returned unchanged."""
    def value(m: re.Match) -> str:
        si = _SUFFIX[m.group(2)]
        return f"{m.group(1)} = {_conv(m.group(3), si)} {next(u for s, u, _ in PAGE_UNITS if s == si)}"

    def interval(m: re.Match) -> str:
        si = m.group(4)
        unit = next(u for s, u, _ in PAGE_UNITS if s == si)
        return f"[{_conv(m.group(1), si)}, {_conv(m.group(2), si)}{m.group(3)} {unit}"

    out = re.sub(rf"\b(\w+?)_(rad_s|n_m|n) = ({_NUM})\b", value, text)
    return re.sub(rf"\[({_NUM}), ({_NUM})([\])]) (rad/s|N m|N)\b", interval, out)


def geometry_from_config(yaml_text: str) -> dict[str, Any]:
    """``twin/config`` YAML -> what the page draws: hole and collar diameters [mm], pipe length [m], well name,
    the largest speed setpoint [rpm], the vibration window [s]. Raises ValueError on a text that is not such a configuration."""
    doc = yaml.safe_load(yaml_text)
    if not isinstance(doc, dict) or len(doc) != 1:
        raise ValueError("twin/config is not a params file with one node section")
    body = next(iter(doc.values()))
    p = body.get("ros__parameters", body) if isinstance(body, dict) else None
    try:
        return {"hole_mm": float(p["well"]["hole_diameter_m"]) * 1e3,
                "collar_mm": float(p["bha"]["collar_od_m"]) * 1e3,
                "pipe_length_m": float(p["pipe"]["length_m"]),
                "well": str(p["well"]["name"]),
                "max_rpm": float(p["drive"]["max_rotary_speed_rpm"]),
                "wob_kn": float(p["bit"]["wob_n"]) / 1e3,
                "rotary_speed_rpm": float(p["drive"]["rotary_speed_rpm"]),
                "window_s": float(p["vibration"]["window_s"])}
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"twin/config lacks a geometry field: {exc!r}") from None


def string_profile(velocities_rad_s: list[float], names: list[str], pipe_length_m: float | None) -> dict[str, Any]:
    """``string/joint_states`` (one joint per pipe element, top-down) -> speed [rpm] against depth [m].

    Element *i* of *N* is drawn at the centre of its share of the pipe, ``(i + 0.5) / N * pipe_length_m``; without
    a known pipe length, at its index (``depth_m`` is then None and ``index`` is given).
    """
    n = len(velocities_rad_s)
    speeds = [rpm(v) if (v := _finite(w)) is not None else None for w in velocities_rad_s]
    out: dict[str, Any] = {"rpm": speeds, "names": list(names)[:n]}
    out["depth_m"] = ([(i + 0.5) / n * pipe_length_m for i in range(n)] if pipe_length_m and n else None)
    return out


class DashboardModel:
    """The latest values and the recent history of the twin, and the frames made of them."""

    def __init__(self, history_s: float = 30.0, trail_s: float = 2.0, stale_s: float = 1.0,
                 controls: bool = True, clock=time.monotonic) -> None:
        self.history_s, self.trail_s, self.stale_s, self.controls = history_s, trail_s, stale_s, controls
        self._clock = clock
        self._lock = threading.Lock()
        self._rows: deque[tuple[float, ...]] = deque(maxlen=MAX_ROWS)  # t, td_rpm, bit_rpm, surf_knm, bit_knm
        self._orbit: deque[tuple[float, float, float]] = deque(maxlen=MAX_ROWS)  # t, x_mm, y_mm
        self._new_rows: list[tuple[float, ...]] = []
        self._new_orbit: list[tuple[float, float, float]] = []
        self._t0: float | None = None
        self._last_t: float | None = None
        self._cleared = False
        self._latest: dict[str, Any] = {"force_kn": None, "vibration": None, "string": None, "setpoints": None,
                                        "loop": None, "geometry": None, "drilling": None}
        self._events: list[dict[str, Any]] = []
        self._last_msg_wall: float | None = None
        self._string_wall: float | None = None
        self._drilling_wall: float | None = None
        self.frames = 0

    # -- feeders (executor thread) ---------------------------------------------------------------------------------
    def _touch(self) -> None:
        self._last_msg_wall = self._clock()

    def _time(self, t_s: float) -> float:
        """Twin time [s] -> chart time relative to the time line's start; a new time line clears the history."""
        if self._last_t is not None and (t_s < self._last_t - BACK_S or t_s > self._last_t + JUMP_S):
            self._rows.clear()
            self._orbit.clear()
            self._new_rows.clear()
            self._new_orbit.clear()
            self._t0, self._cleared = None, True
        if self._t0 is None:
            self._t0 = t_s
        self._last_t = t_s
        return t_s - self._t0

    def add_drive(self, t_s: float, td_rad_s: float, bit_rad_s: float, surface_n_m: float, bit_n_m: float) -> None:
        """One ``drive/joint_states`` sample: speeds [rad/s], surface and bit torque [N m]."""
        vals = [_finite(v) for v in (td_rad_s, bit_rad_s, surface_n_m, bit_n_m)]
        if any(v is None for v in vals):
            return
        with self._lock:
            self._touch()
            row = (round(self._time(t_s), 4), round(rpm(vals[0]), 3), round(rpm(vals[1]), 3),
                   round(vals[2] / 1e3, 4), round(vals[3] / 1e3, 4))
            self._rows.append(row)
            self._new_rows.append(row)
            if len(self._new_rows) > MAX_ROWS:  # nobody takes frames (server stopped): keep memory bounded
                del self._new_rows[:MAX_ROWS // 2]
            while self._rows[0][0] < row[0] - self.history_s:
                self._rows.popleft()

    def add_position(self, t_s: float, x_m: float, y_m: float) -> None:
        """One ``bha/lateral_position`` sample [m]; kept as mm for the orbit."""
        x, y = _finite(x_m), _finite(y_m)
        if x is None or y is None:
            return
        with self._lock:
            self._touch()
            pt = (round(self._time(t_s), 4), round(x * 1e3, 4), round(y * 1e3, 4))
            self._orbit.append(pt)
            self._new_orbit.append(pt)
            if len(self._new_orbit) > MAX_ROWS:
                del self._new_orbit[:MAX_ROWS // 2]
            while self._orbit[0][0] < pt[0] - self.trail_s:
                self._orbit.popleft()

    def set_contact(self, fx_n: float, fy_n: float) -> None:
        """``contact/wrench`` force on the BHA [N]; an exact zero means no contact."""
        fx, fy = _finite(fx_n) or 0.0, _finite(fy_n) or 0.0
        with self._lock:
            self._touch()
            self._latest["force_kn"] = [fx / 1e3, fy / 1e3] if (fx or fy) else None

    def set_vibration(self, level: int, message: str, values: Mapping[str, str]) -> None:
        """``vibration/state``: level (0 OK, 1 WARN, 2 ERROR), message, the key-values as text."""
        v = dict(values)

        def num(key: str) -> float | None:
            return _finite(v.get(key))

        with self._lock:
            self._touch()
            self._latest["vibration"] = {
                "level": int(level), "message": str(message), "regime": v.get("regime", "n/a"),
                "settling": v.get("settling") == "true", "since_change_s": num("since_change_s"),
                "severity": num("stick_slip_severity"), "stuck_fraction": num("stick_time_fraction"),
                "impacts_low_per_min": num("low_side_impacts_per_min"),
                "impacts_high_per_min": num("high_side_impacts_per_min"),
                "bouncing_evidence": v.get("bouncing_evidence", "n/a"),
                "off_bottom_fraction": num("off_bottom_fraction"), "wob_fluctuation": num("wob_fluctuation"),
                "whirl": v.get("whirl", "n/a"), "whirl_rate_rpm": (rpm(w) if (w := num("whirl_rate_rad_s"))
                                                                   is not None else None),
                "normal_force_kn": (f / 1e3 if (f := num("normal_force_n")) is not None else None),
                "in_contact": v.get("in_contact") == "true"}

    def set_string(self, velocities_rad_s: list[float], names: list[str]) -> None:
        """``string/joint_states``: one joint per pipe element, top-down, velocity [rad/s]."""
        with self._lock:
            geo = self._latest["geometry"] or {}
            self._latest["string"] = string_profile(list(velocities_rad_s), list(names), geo.get("pipe_length_m"))
            self._string_wall = self._clock()

    def set_drilling(self, values: Mapping[str, str]) -> None:
        """``drilling/state`` (the axial string): what a driller's display shows, in its units (kN, kN m, m/h, m)."""
        v = dict(values)

        def num(key: str, scale: float = 1.0) -> float | None:
            x = _finite(v.get(key))
            return None if x is None else x * scale

        with self._lock:
            self._latest["drilling"] = {
                "hook_load_kn": num("hook_load_n", 1e-3), "wob_kn": num("wob_n", 1e-3),
                "torque_on_bit_knm": num("torque_on_bit_n_m", 1e-3), "rop_m_h": num("rop_m_s", 3600.0),
                "bit_depth_m": num("bit_depth_m"), "hole_depth_m": num("hole_depth_m"),
                "block_position_m": num("block_position_m"), "on_bottom": v.get("on_bottom") == "true"}
            self._drilling_wall = self._clock()

    def set_config(self, yaml_text: str) -> None:
        """``twin/config`` (latched): the geometry to draw. A text that is not a configuration is ignored."""
        try:
            geo = geometry_from_config(yaml_text)
        except (ValueError, yaml.YAMLError):
            return
        with self._lock:
            self._latest["geometry"] = geo

    def set_diagnostics(self, setpoints: Mapping[str, str] | None, loop: Mapping[str, str] | None) -> None:
        """The twin's ``/diagnostics`` statuses ``setpoints`` and ``loop`` (key-values as text), when present."""
        with self._lock:
            if setpoints is not None:
                sp = dict(setpoints)
                self._latest["setpoints"] = {
                    "rotary_speed_rpm": rpm(_finite(sp.get("applied_rotary_speed_rad_s")) or 0.0),
                    "target_rotary_speed_rpm": rpm(_finite(sp.get("target_rotary_speed_rad_s")) or 0.0),
                    "wob_kn": (_finite(sp.get("applied_wob_n")) or 0.0) / 1e3,
                    "target_wob_kn": (_finite(sp.get("target_wob_n")) or 0.0) / 1e3,
                    "rejected": int(_finite(sp.get("rejected")) or 0),
                    "last_rejection": page_units(sp.get("last_rejection", "none")),
                    "command_timeout": sp.get("command_timeout") == "true"}
            if loop is not None:
                lp = dict(loop)
                self._latest["loop"] = {"paused": lp.get("paused") == "true", "rate_hz": _finite(lp.get("rate_hz")),
                                        "rtf": _finite(lp.get("real_time_factor_achieved"))}

    def set_paused(self, paused: bool) -> None:
        """The twin answered a pause call: shown at once (``/diagnostics`` says it within a second too)."""
        with self._lock:
            self._latest["loop"] = {**(self._latest["loop"] or {"rate_hz": None, "rtf": None}),
                                    "paused": bool(paused)}

    def add_event(self, kind: str, text: str) -> None:
        """A message for the page's status line: ``kind`` is 'rejected', 'error' or 'info'."""
        with self._lock:
            self._events = self._events[-99:] + [{"kind": kind, "text": text}]

    # -- takers (web server thread) --------------------------------------------------------------------------------
    def _status(self) -> dict[str, Any]:
        now = self._clock()
        age = None if self._last_msg_wall is None else now - self._last_msg_wall
        s_age = None if self._string_wall is None else now - self._string_wall
        d_age = None if self._drilling_wall is None else now - self._drilling_wall
        return {"age_s": age, "stale": age is None or age > self.stale_s,
                "string_age_s": s_age, "string_stale": s_age is None or s_age > max(self.stale_s, 2.0),
                # drilling/state comes with the string samples (the axial string only): none for a while = none
                "drilling_stale": d_age is None or d_age > max(self.stale_s, 2.0)}

    def _frame(self, rows: list, orbit: list, kind: str) -> dict[str, Any]:
        frame = {"type": kind, "controls": self.controls, "history_s": self.history_s, "trail_s": self.trail_s,
                 "rows": [list(c) for c in zip(*rows)] if rows else [[], [], [], [], []],
                 "orbit": [list(c) for c in zip(*orbit)] if orbit else [[], [], []]}
        frame.update(self._latest)
        frame.update(self._status())
        return frame

    def take_frame(self) -> dict[str, Any]:
        """The news since the last frame: new chart rows (columns t [s], top-drive rpm, bit rpm, surface and bit
        torque kN m), new orbit points (t [s], x, y [mm]), the latest values, events, and whether the charts must be
        cleared first (``clear``: a new time line began)."""
        with self._lock:
            frame = self._frame(self._new_rows, self._new_orbit, "frame")
            frame["clear"], frame["events"] = self._cleared, self._events
            self._new_rows, self._new_orbit, self._events, self._cleared = [], [], [], False
            self.frames += 1
        return frame

    def history(self) -> dict[str, Any]:
        """A frame with everything still in the chart and trail windows (for a page that just connected)."""
        with self._lock:
            frame = self._frame(list(self._rows), list(self._orbit), "history")
            frame["clear"], frame["events"] = True, []
        return frame


__all__ = ["DashboardModel", "PAGE_UNITS", "RPM_PER_RAD_S", "geometry_from_config", "page_units", "rpm",
           "string_profile"]
