"""sim_node publishes the distributed string's profile, string/joint_states, at string.output_rate_hz."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 200 + os.getpid() % 20  # 200..219: per process, clear of the other modules

import math  # noqa: E402

import pytest  # noqa: E402

from drill_twin.ros import conversions as C  # noqa: E402
from drill_twin.ros.sim_node import SimNode  # noqa: E402

from ros_helpers import WAIT_SLACK, Collector, RosHarness, tap_publisher, twin_config  # noqa: E402


@pytest.fixture(scope="module")
def ros():
    h = RosHarness(DOMAIN_ID)
    yield h
    h.shutdown()


def test_string_profile_is_published_at_its_own_rate(ros):
    twin = ros.add(SimNode(twin_config(**{"string.elements": 40}), context=ros.context))
    try:
        prof = Collector(ros.probe, C.STRING_TOPIC[1], C.STRING_TOPIC[0], 100)
        # the rates compared on what the twin publishes: a probe's queue drops samples on a loaded machine
        sent_bit = tap_publisher(twin, "bit/angular_velocity", lambda m: None)
        sent_prof = tap_publisher(twin, C.STRING_TOPIC[0], lambda m: None)
        assert prof.wait_count(5, 10.0 * WAIT_SLACK), "no string/joint_states"
        prof.clear()
        n_bit, n_prof = len(sent_bit), len(sent_prof)
        assert prof.wait_count(11, 10.0 * WAIT_SLACK)
        n_bit, n_prof = len(sent_bit) - n_bit, len(sent_prof) - n_prof
        msgs = prof.msgs()
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
        steps = [b - a for a, b in zip(stamps, stamps[1:])]
        # 10 Hz in twin time; a tick that merged slots after a stall (a loaded machine) publishes at the next due
        # time, so a step may be a whole multiple of 100 ms, never anything else
        assert all(d > 0 and d % 100_000_000 == 0 for d in steps), steps
        assert sum(d == 100_000_000 for d in steps) >= 0.8 * len(steps), steps
        assert n_prof >= 10 and n_bit >= 8 * (n_prof - 1)  # the state topics go ten times as often
        m = msgs[-1]
        assert list(m.name) == C.element_joint_names(40) and m.header.frame_id == C.FRAME_ID
        assert len(m.position) == len(m.velocity) == len(m.effort) == 40
        assert all(math.isfinite(v) for v in list(m.position) + list(m.velocity) + list(m.effort))
        # 5 kN*m spread evenly: no element carries more than its static share 125 * 0.35/0.30
        assert max(abs(e) for e in m.effort) <= 5000.0 / 40 * 0.35 / 0.30 + 1e-9
    finally:
        ros.remove(twin)


def test_engine_slew_limits_compose_with_the_off_bottom_start():
    from drill_twin.core import rotor as R
    from drill_twin.ros.rt_loop import TwinEngine

    cfg = twin_config(**{"sim.initial_state": "off_bottom", "sim.spinup_s": 1.0, "sim.off_bottom_s": 0.5,
                         "sim.wob_ramp_s": 1.0, "drive.wob_slew_n_s": 20000.0, "bit.wob_n": 10000.0})
    e = TwinEngine(cfg)
    e.command(wob_n=30000.0)  # slewed at 20 kN/s from 10 kN, while the start ramps the applied WOB from 0
    seen = []
    for _ in range(400):  # 4 s of 10-ms slots
        e.advance(1)
        seen.append(e.applied[R.U_WOB])
    assert max(seen[:150]) == 0.0  # off bottom for the first 1.5 s
    assert all(b >= a for a, b in zip(seen, seen[1:]))  # the WOB only rises
    assert seen[-1] == 30000.0 and e.targets[R.U_WOB] == 30000.0


def test_engine_at_the_shipped_off_bottom_start_reaches_the_configured_setpoints():
    from drill_twin.core import rotor as R
    from drill_twin.core.params import rpm_to_rad_s
    from drill_twin.ros.rt_loop import TwinEngine

    cfg = twin_config(**{"sim.initial_state": "off_bottom", "sim.spinup_s": 1.0, "sim.off_bottom_s": 0.5,
                         "sim.wob_ramp_s": 1.0})
    e = TwinEngine(cfg)
    assert e.targets[R.U_SPEED] == rpm_to_rad_s(cfg.drive.rotary_speed_rpm)  # not the first tick's ramp value
    for _ in range(300):  # 3 s
        e.advance(1)
    assert e.applied[R.U_SPEED] == rpm_to_rad_s(cfg.drive.rotary_speed_rpm)
    assert e.applied[R.U_WOB] == cfg.bit.wob_n


def _stamp_ns(m) -> int:
    return m.header.stamp.sec * 10**9 + m.header.stamp.nanosec


def test_well_and_string_markers_in_frame_well(ros):
    import numpy as np
    from rcl_interfaces.msg import Log
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import Marker, MarkerArray

    from drill_twin.core.trajectory import Survey, resolve_well
    from drill_twin.core.well_path import speed_colour
    from drill_twin.ros.markers import PALETTE_LEVELS, palette_index
    from ros_helpers import latched_qos, wait_until

    logs = Collector(ros.probe, Log, "/rosout", 200)
    twin = ros.add(SimNode(twin_config(**{"well.survey": "build_hold_65", "string.elements": 40,
                                          "well.casing_shoe_md_m": 2500.0}), context=ros.context))
    try:
        # latched: a subscriber that comes after the twin still gets the well
        well = Collector(ros.probe, MarkerArray, "well/markers", latched_qos())
        assert well.wait_count(1, 10.0), "no well/markers for a late subscriber"
        ms = {(m.ns, m.id): m for m in well.last().markers}
        assert all(m.header.frame_id == "well" for m in ms.values())
        hole = ms[("well_path", 0)]
        assert hole.type == Marker.LINE_STRIP
        p = Survey.from_csv(resolve_well("build_hold_65")).interpolate(5000.0)  # the bit, 5000 m MD
        first, last = hole.points[0], hole.points[-1]
        assert (first.x, first.y, first.z) == (0.0, 0.0, 0.0)  # the rig floor
        assert (last.x, last.y, last.z) == pytest.approx((float(p.east_m), float(p.north_m), -float(p.tvd_m)),
                                                         abs=1e-6)  # REP-103: x east, y north, z up
        assert last.z == pytest.approx(-3852.05, abs=0.01)  # the survey's TVD at TD (its header says 3852.0 m)
        shoe = ms[("casing_shoe", 0)]
        assert shoe.type == Marker.SPHERE and shoe.pose.position.z == pytest.approx(-2500.0)  # still vertical
        assert ms[("casing_shoe", 1)].text == "casing shoe 2500 m MD"
        # the string at the string rate, coloured by each element's speed, with the same stamps as the profile
        sent_strings: list[int] = []
        views_publish = twin._views._string_pub.publish

        def tap(msg) -> None:
            sent_strings.append(_stamp_ns(msg.markers[0]))
            views_publish(msg)

        twin._views._string_pub.publish = tap
        strings = Collector(ros.probe, MarkerArray, "string/markers", 100)
        prof = Collector(ros.probe, C.STRING_TOPIC[1], C.STRING_TOPIC[0], 100)
        wrench = Collector(ros.probe, C.STATE_TOPICS[3][1], "contact/wrench", 2000)
        def common():  # the three subscriptions match at different moments: wait for samples seen by all three
            seen = {_stamp_ns(a.markers[0]) for a in strings.msgs()}
            return len(seen & {_stamp_ns(m) for m in prof.msgs()} & {_stamp_ns(m) for m in wrench.msgs()}) >= 3

        assert wait_until(common, 10.0), "string/markers, string/joint_states, contact/wrench: no common samples"
        by_stamp = {_stamp_ns(m): m for m in prof.msgs()}
        forces = {_stamp_ns(m): m.wrench.force for m in wrench.msgs()}
        checked = 0
        for arr in strings.msgs():
            sm = {(m.ns, m.id): m for m in arr.markers}
            line = sm[("string", 0)]
            stamp = _stamp_ns(line)
            if stamp not in by_stamp or stamp not in forces:
                continue
            js = by_stamp[stamp]
            assert line.type == Marker.LINE_LIST and len(line.points) == len(line.colors) == 80
            ref = 150.0 * math.pi / 30.0  # the rotary setpoint of twin_config (150 rpm)
            steps = palette_index(np.array(js.velocity), ref)  # the 64 levels of the colour scale
            assert np.all(np.abs(steps * 2.0 / (PALETTE_LEVELS - 1) - np.clip(np.array(js.velocity) / ref, 0, 2))
                          <= 1.0 / (PALETTE_LEVELS - 1) + 1e-12)
            want = speed_colour(steps * 2.0 / (PALETTE_LEVELS - 1), 1.0).repeat(2, axis=0)
            got = np.array([(c.r, c.g, c.b) for c in line.colors])
            np.testing.assert_allclose(got, want, atol=1e-6)
            bha = sm[("bha", 0)]
            assert bha.type == Marker.CYLINDER and bha.scale.z == 20.0  # bha.length_m, along the hole
            f = forces[stamp]
            arrow = sm[("contact_force", 0)]
            if f.x or f.y:  # in contact: an arrow of 1 m per kN from the BHA
                assert arrow.action == Marker.ADD and len(arrow.points) == 2
                a, b = arrow.points
                length = math.dist((a.x, a.y, a.z), (b.x, b.y, b.z))
                assert length == pytest.approx(max(5.0, math.hypot(f.x, f.y) * 1e-3), rel=1e-9)
            else:
                assert arrow.action == Marker.DELETE
            checked += 1
        assert checked >= 3
        # 10 Hz in twin time, judged on what the twin published (tapped at its publish call): every stamp on the
        # 100-ms grid, consecutive except where the loop merged slots (a tick late by more than the publish
        # tolerance runs several slots' physics and publishes once: a string sample inside it is not sent); what
        # the probe received is a subset (its queue may drop samples when this process stalls)
        sent = list(sent_strings)
        assert len(sent) >= 3 and all((s - sent[0]) % 100_000_000 == 0 for s in sent), sent[:5]
        missing = sum((b - a) // 100_000_000 - 1 for a, b in zip(sent, sent[1:]))
        assert all(b > a for a, b in zip(sent, sent[1:])) and missing <= twin.loop.stats.skipped_slots, \
            (missing, twin.loop.stats.skipped_slots)
        assert {_stamp_ns(a.markers[0]) for a in strings.msgs()} <= set(sent)
        # tf2: the PyPI wheels have none, and the twin says so once at INFO (a full install publishes the transform)
        try:
            import tf2_ros  # noqa: F401
        except ImportError:
            said = [m for m in logs.msgs() if "tf2_ros is not importable" in m.msg]
            assert len(said) == 1 and said[0].level == 20, [m.msg for m in said]
        # a new configuration republishes the well: no casing now
        n = len(well.msgs())
        assert twin.set_parameters([Parameter("well.casing_shoe_md_m", value=0.0)])[0].successful
        assert well.wait_count(n + 1, 5.0)
        ms = {(m.ns, m.id): m for m in well.last().markers}
        assert ms[("casing_shoe", 0)].action == Marker.DELETE and ms[("casing", 0)].action == Marker.DELETE
        bad = twin.set_parameters([Parameter("well.casing_shoe_md_m", value=6000.0)])[0]
        assert not bad.successful and "well.casing_shoe_md_m = 6000.0 is invalid" in bad.reason
    finally:
        ros.remove(twin)


class _FakeNode:
    """What WellViews needs of a node: publishers that record, a logger, a clock."""

    def __init__(self) -> None:
        self.sent: dict[str, list] = {}

    def create_publisher(self, _type, topic, _qos):
        sent = self.sent.setdefault(topic, [])
        return type("Pub", (), {"publish": staticmethod(sent.append)})()

    def get_logger(self):
        return type("Log", (), {"info": staticmethod(lambda _text: None)})()

    def get_clock(self):
        from rclpy.clock import Clock

        return Clock()


def test_string_markers_follow_every_sample_in_real_time_and_the_wall_clock_above_it():
    import dataclasses
    import time

    from drill_twin.core.simulator import Simulator
    from drill_twin.ros.markers import STRING_MARKERS_TOPIC, WellViews

    cfg = twin_config(**{"string.elements": 20})
    snap = Simulator(cfg).snapshot()
    node = _FakeNode()
    views = WellViews(node, None)
    views.configure(cfg)
    sent = node.sent[STRING_MARKERS_TOPIC[0]]
    stamp = C.stamp_from_ns(0)
    period = 1.0 / cfg.string.output_rate_hz  # 0.1 s of twin time between string samples
    samples = [dataclasses.replace(snap, t_s=k * 0.01) for k in range(200)]  # 2 s of twin time at 100 Hz
    for s in samples:  # real time (and slower): every string sample has its markers, however fast they come
        views.publish(s, cfg, stamp, 1.0)
    assert len(sent) == 20
    sent.clear()
    t0 = time.monotonic()
    for rtf in (20.0, 0.0):  # faster than real time: at most string.output_rate_hz per wall second
        for s in samples:
            views.publish(s, cfg, stamp, rtf)
    elapsed = time.monotonic() - t0
    assert 1 <= len(sent) <= 1 + elapsed / period, (len(sent), elapsed)
    n = len(sent)
    time.sleep(period)  # a wall period later the next string sample goes out again
    views.publish(samples[10], cfg, stamp, 20.0)
    assert len(sent) == n + 1


def test_the_well_and_string_markers_follow_the_string_as_it_lengthens():
    from drill_twin.core.simulator import Simulator
    from drill_twin.ros.markers import WELL_MARKERS_TOPIC, WellViews

    cfg = twin_config(**{"string.elements": 20, "string.scheme": "chain", "hoist.mode": "autodriller",
                         "bit.model": "rgd", "bit.wob_n": 60e3})
    sim = Simulator(cfg)
    node = _FakeNode()
    views = WellViews(node, None)
    views.configure(cfg)
    wells = node.sent[WELL_MARKERS_TOPIC[0]]
    stamp = C.stamp_from_ns(0)
    views.publish(sim.snapshot(), cfg, stamp, 1.0)
    assert len(wells) == 1 and views._string.geo.bit_depth_m == cfg.pipe.length_m  # nothing drilled: as configured
    sim._lengthen(20.0)  # as drilling 20 m would (test_lengthening covers the physics)
    views.publish(sim.snapshot(), cfg, stamp, 1.0)
    assert len(wells) == 2  # the latched well markers again, drawn to the new depth
    label = next(m.text for m in wells[-1].markers if m.ns == "well_path" and m.text)
    assert label == f"bit {cfg.pipe.length_m + 20.0:g} m MD"
    geo = views._string.geo  # the string's elements drawn along the longer string, ending at the bit
    assert geo.path_md_m[-1] == cfg.pipe.length_m + 20.0 and len(geo.element_ends_m) == 21
    assert math.dist(geo.element_ends_m[-1], geo.bit_m) < 1e-9
    views.publish(sim.snapshot(), cfg, stamp, 1.0)
    assert len(wells) == 2  # once per lengthening, not per sample
