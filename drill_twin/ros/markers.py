"""The well and the string as visualization_msgs/MarkerArray for RViz and Foxglove's 3D panel (pure builders).

``well/markers`` (latched, republished when the configuration changes): the hole from the survey as a LINE_STRIP
(namespace ``well_path``), the cased section and its shoe (``casing``, ``casing_shoe``, with a label). ``string/markers``
(at ``string.output_rate_hz``, beside ``string/joint_states``): the string as a LINE_LIST of its pipe elements,
each coloured by its speed against the rotary speed (:func:`drill_twin.core.well_path.speed_colour`: blue stuck or
backspin, green at the rotary speed, red at twice it), the BHA as a cylinder along the hole at the bit, and the
wall contact force on it as an arrow (1 m per kN, at least 5 m) with a label. Frame ``well`` (REP-103: x east,
y north, z up, origin at the rig floor); geometry in :mod:`drill_twin.core.well_path`.

Line widths are not to scale: a 0.24-m hole is invisible in a 5-km view, so the lines are ``VIEW_SCALE`` of the
well's extent wide (at least the hole diameter).
"""
from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Point, TransformStamped
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..core import axial_string as AXS
from ..core import rotor as R
from ..core.well_path import WellPath, quaternion, speed_colour, speed_ratio
from . import conversions as C

WELL_FRAME = "well"
WELL_MARKERS_TOPIC: tuple[str, type] = ("well/markers", MarkerArray)
STRING_MARKERS_TOPIC: tuple[str, type] = ("string/markers", MarkerArray)
VIEW_SCALE = 2e-3  # line width / extent of the well
PALETTE_LEVELS = 64  # colours of the speed scale, built once: a marker message reuses them (no per-tick objects)
FORCE_M_PER_N = 1e-3  # arrow length per contact force [m/N]
MIN_ARROW_M = 5.0

_HOLE = (0.55, 0.42, 0.33, 0.6)
_CASING = (0.6, 0.6, 0.65, 0.9)
_BHA = (0.2, 0.2, 0.2, 1.0)
_FORCE = (0.85, 0.26, 0.08, 1.0)


def _pt(p: Any) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _rgba(c: tuple[float, ...]) -> ColorRGBA:
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]) if len(c) > 3 else 1.0)


def line_width_m(geo: WellPath, hole_diameter_m: float) -> float:
    """The drawn width of the lines [m]: VIEW_SCALE of the well's extent, at least the hole diameter."""
    extent = float(np.ptp(geo.path_m, axis=0).max()) if geo.path_m.shape[0] > 1 else geo.bit_depth_m
    return max(hole_diameter_m, VIEW_SCALE * extent)


def _marker(ns: str, mid: int, kind: int, stamp, color, width: float = 0.0) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.frame_id = WELL_FRAME
    if stamp is not None:
        m.header.stamp = stamp
    m.pose.orientation.w = 1.0
    m.color = _rgba(color)
    m.scale.x = m.scale.y = m.scale.z = float(width) if width else 1.0
    return m


def _text(ns: str, mid: int, stamp, at: np.ndarray, text: str, height: float) -> Marker:
    m = _marker(ns, mid, Marker.TEXT_VIEW_FACING, stamp, (0.1, 0.1, 0.1, 1.0), height)
    m.pose.position = _pt(at)
    m.text = text
    return m


def well_markers(geo: WellPath, hole_diameter_m: float, stamp) -> MarkerArray:
    """``well/markers``: the hole (LINE_STRIP ``well_path``), the casing to its shoe (``casing``) and the shoe
    (SPHERE ``casing_shoe`` and its label; DELETE when there is no casing), the bit depth label."""
    w = line_width_m(geo, hole_diameter_m)
    hole = _marker("well_path", 0, Marker.LINE_STRIP, stamp, _HOLE, w)
    hole.points = [_pt(p) for p in geo.path_m]
    out = [hole, _text("well_path", 1, stamp, geo.bit_m + [0, 0, -4 * w], f"bit {geo.bit_depth_m:g} m MD", 6 * w)]
    if geo.shoe_m is None:
        for ns, mid in (("casing", 0), ("casing_shoe", 0), ("casing_shoe", 1)):
            out.append(Marker(ns=ns, id=mid, action=Marker.DELETE))
            out[-1].header.frame_id = WELL_FRAME
    else:
        casing = _marker("casing", 0, Marker.LINE_STRIP, stamp, _CASING, 2.0 * w)
        keep = int(np.searchsorted(geo.path_md_m, geo.shoe_md_m))  # the drawn points above the shoe
        casing.points = [_pt(p) for p in geo.path_m[:keep]] + [_pt(geo.shoe_m)]
        shoe = _marker("casing_shoe", 0, Marker.SPHERE, stamp, _CASING, 5.0 * w)
        shoe.pose.position = _pt(geo.shoe_m)
        out += [casing, shoe, _text("casing_shoe", 1, stamp, geo.shoe_m + [6 * w, 0, 0],
                                    f"casing shoe {geo.shoe_md_m:g} m MD", 6 * w)]
    return MarkerArray(markers=out)


class StringMarkers:
    """``string/markers`` for one configuration: the points are fixed, each call recolours them (the messages
    are reused, as the state messages are)."""

    def __init__(self, geo: WellPath, hole_diameter_m: float, bha_length_m: float, collar_od_m: float) -> None:
        self.geo = geo
        w = line_width_m(geo, hole_diameter_m)
        self._w = w
        self._string = _marker("string", 0, Marker.LINE_LIST, None, (1, 1, 1, 1), 0.6 * w)
        ends = geo.element_ends_m
        self._string.points = [_pt(p) for i in range(ends.shape[0] - 1) for p in (ends[i], ends[i + 1])]
        self._bha = _marker("bha", 0, Marker.CYLINDER, None, _BHA)
        z = geo.bit_axes[:, 2]
        self._bha.pose.position = _pt(geo.bit_m - 0.5 * bha_length_m * z)
        # a cylinder's axis is its own z: the borehole frame's z is along the hole
        qx, qy, qz, qw = quaternion(geo.bit_axes)
        self._bha.pose.orientation.x, self._bha.pose.orientation.y = qx, qy
        self._bha.pose.orientation.z, self._bha.pose.orientation.w = qz, qw
        self._bha.scale.x = self._bha.scale.y = max(collar_od_m, 1.5 * w)
        self._bha.scale.z = bha_length_m
        self._force = _marker("contact_force", 0, Marker.ARROW, None, _FORCE)
        self._force.scale.x, self._force.scale.y, self._force.scale.z = 0.8 * w, 1.6 * w, 2.4 * w
        self._label = _text("contact_force", 1, None, geo.bit_m, "", 6 * w)
        ratios = np.linspace(0.0, 2.0, PALETTE_LEVELS)
        self._palette = [ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=1.0)
                         for c in speed_colour(ratios, 1.0)]

    def message(self, element_speeds_rad_s: np.ndarray, rotary_speed_rad_s: float, force_xy_n: tuple[float, float],
                stamp) -> MarkerArray:
        """The markers for one sample: element speeds (N,) [rad/s] (one colour for the lumped model's single
        segment: pass its bit speed), the rotary setpoint [rad/s], the wall force on the BHA in frame borehole
        (x, y) [N]."""
        level = palette_index(np.asarray(element_speeds_rad_s, dtype=float), rotary_speed_rad_s)
        n_seg = len(self._string.points) // 2
        if level.shape[0] != n_seg:  # not one speed per drawn element (the lumped model): one colour
            level = np.full(n_seg, level[0] if level.shape[0] else 0)
        pal = self._palette
        self._string.colors = [pal[k] for k in level.repeat(2).tolist()]
        fx, fy = (v if math.isfinite(v) else 0.0 for v in (float(f) for f in force_xy_n))
        f = math.hypot(fx, fy)
        for m in (self._string, self._bha, self._force, self._label):
            m.header.stamp = stamp
        if f > 0.0:
            ax = self.geo.bit_axes
            direction = (fx * ax[:, 0] + fy * ax[:, 1]) / f
            start = self.geo.bit_m - 0.5 * self._bha.scale.z * ax[:, 2]
            tip = start + max(MIN_ARROW_M, FORCE_M_PER_N * f) * direction
            self._force.action = self._label.action = Marker.ADD
            self._force.points = [_pt(start), _pt(tip)]
            self._label.pose.position = _pt(tip + 2.0 * self._w * direction)
            self._label.text = f"wall force {f / 1e3:.1f} kN"
        else:  # no contact: no arrow
            self._force.action = self._label.action = Marker.DELETE
        return MarkerArray(markers=[self._string, self._bha, self._force, self._label])


def palette_index(speed_rad_s: np.ndarray, reference_rad_s: float) -> np.ndarray:
    """(N,) speeds -> (N,) indices into the PALETTE_LEVELS colours of speed_colour over [0, 2] x the reference."""
    return np.rint(speed_ratio(speed_rad_s, reference_rad_s) * ((PALETTE_LEVELS - 1) / 2.0)).astype(np.int64)


def borehole_transform(geo: WellPath, stamp) -> TransformStamped:
    """The static transform ``well`` -> ``borehole`` (the lateral topics' frame) at the bit."""
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = WELL_FRAME
    t.child_frame_id = C.FRAME_ID
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in geo.bit_m)
    q = quaternion(geo.bit_axes)
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
    return t




class WellViews:
    """The 3D view of a twin node: ``well/markers`` (latched), ``string/markers`` (state QoS) and, where tf2_ros
    is importable, the static transform ``well`` -> ``borehole``. :meth:`configure` on every accepted
    configuration, :meth:`publish` with each state sample (it publishes at the string rate only)."""

    def __init__(self, node: Any, state_qos: Any) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._node = node
        self._well_pub = node.create_publisher(MarkerArray, WELL_MARKERS_TOPIC[0], latched)
        self._string_pub = node.create_publisher(MarkerArray, STRING_MARKERS_TOPIC[0], state_qos)
        self._string: StringMarkers | None = None
        self._drilled = 0.0  # the pipe added to the configured string as it drilled, as drawn
        self._sent_at = -math.inf  # monotonic time of the last string/markers (the wall-rate limit above 1 x)
        try:
            from tf2_ros import StaticTransformBroadcaster
        except ImportError:  # the PyPI ROS wheels have no tf2
            self._tf = None
            node.get_logger().info(f"tf2_ros is not importable (the PyPI ROS 2 wheels lack tf2): no static "
                                   f"transform {WELL_FRAME} -> {C.FRAME_ID}; well/markers and string/markers are "
                                   f"in frame '{WELL_FRAME}'")
        else:
            self._tf = StaticTransformBroadcaster(node)

    def configure(self, cfg: Any, drilled_m: float = 0.0) -> None:
        """New geometry: republish the latched well markers and the transform; the string markers follow it.
        ``drilled_m``: the pipe the axial string has added as it drilled (MODEL.md 9.8)."""
        from ..core.well_path import well_path

        n = cfg.string.elements if cfg.string.model == "distributed" else 1
        geo = well_path(cfg, n, drilled_m)
        self._drilled = drilled_m
        stamp = self._node.get_clock().now().to_msg()
        self._well_pub.publish(well_markers(geo, cfg.well.hole_diameter_m, stamp))
        if self._tf is not None:
            self._tf.sendTransform(borehole_transform(geo, stamp))
        self._string = StringMarkers(geo, cfg.well.hole_diameter_m, cfg.bha.length_m, cfg.bha.collar_od_m)

    def publish(self, snap: Any, cfg: Any, stamp: Any, real_time_factor: float = 1.0) -> None:
        """``string/markers`` for this state sample when ``string/joint_states`` is due (conversions.string_due).

        A view for RViz and Foxglove, not data: at a ``real_time_factor`` above 1 (or 0, as fast as possible) it
        is sent at most ``string.output_rate_hz`` times per wall second (a MarkerArray of 2N coloured points costs
        the loop about 1 ms; at 20 x real time every string sample would be 20 % of the loop's time)."""
        if len(getattr(snap, "drilling", ())) and AXS.added_pipe_m(snap.axial) != self._drilled:
            self.configure(cfg, AXS.added_pipe_m(snap.axial))  # the string lengthened: the hole and the bit deeper
        markers = self._string
        if markers is None or not C.string_due(snap.t_s, cfg.sim.output_rate_hz, cfg.string.output_rate_hz):
            return
        if real_time_factor <= 0.0 or real_time_factor > 1.0:
            now = time.monotonic()
            if now - self._sent_at < 1.0 / cfg.string.output_rate_hz:
                return
            self._sent_at = now
        else:
            self._sent_at = -math.inf
        speeds = snap.element_speeds_rad_s if snap.n_elements else snap.state[R.S_W:R.S_W + 1]
        force = (snap.outputs[R.O_F1], snap.outputs[R.O_F2])
        # the rotary speed: the setpoint, or in torque mode (no speed setpoint) the top drive's own speed
        ref = snap.state[R.S_WTD] if cfg.drive.mode == "torque" else snap.commands[R.U_SPEED]
        self._string_pub.publish(markers.message(speeds, float(ref), force, stamp))


__all__ = ["FORCE_M_PER_N", "STRING_MARKERS_TOPIC", "StringMarkers", "VIEW_SCALE", "WELL_FRAME",
           "WELL_MARKERS_TOPIC", "WellViews", "borehole_transform", "line_width_m", "well_markers"]
