"""mcap_io.cdr: the twin's own CDR encoder of its per-sample messages, against rclpy's deserialiser and an
independent reader (rosbags), on the messages conversions builds from real snapshots (no ROS graph)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted
from drill_twin.core.simulator import Simulator
from drill_twin.mcap_io import cdr
from drill_twin.mcap_io.writer import message_type_name
from drill_twin.ros import conversions as C

STAMP = C.stamp_from_ns(1_234_567_890_123)
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
CASES = {
    "default": {},  # (the axial string on the lines, MODEL.md 9.9)
    "torsional": dict(TORSIONAL_MODEL),
    "lumped": {**TORSIONAL_MODEL, "string.model": "lumped", "contact.friction_model": "regularised"},
    "axial": {"string.scheme": "chain", "hoist.mode": "autodriller", "bit.model": "rgd", "bit.wob_n": 60e3,
              "sim.initial_state": "steady"},
}


def _messages(case: str) -> list:
    cfg = replace_dotted(Config(), CASES[case])
    sim = Simulator(cfg)
    assert sim.step(300).ok
    snap = sim.snapshot()
    msgs = list(C.state_messages(snap, sim.vibration(), "build_hold_65 — ü", STAMP, drive="pi").values())
    msgs.append(C.setpoints_message(snap, 12.5, STAMP))
    msgs.extend(C.axial_messages(snap, cfg, "w", STAMP).values())
    profile = C.string_message(snap, cfg, STAMP)
    if profile is not None:
        msgs.append(profile)
    msgs.append(C.clock_message(STAMP))
    return msgs


def _plain(value, like=None):
    """A message's field tree as plain Python values, walked along the fields of the rclpy message ``like`` (the
    value itself if it is one): rclpy and rosbags messages compare by these."""
    like = value if like is None else like
    if hasattr(like, "get_fields_and_field_types"):
        return {k: _plain(getattr(value, k), getattr(like, k)) for k in like.get_fields_and_field_types()}
    if isinstance(like, (list, tuple)):
        return [_plain(v, w) for v, w in zip(value, like)] + ([None] if len(value) != len(like) else [])
    if isinstance(value, (bytes, bytearray)):
        return int(value[0]) if len(value) == 1 else list(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_encoder_writes_what_rclpy_and_rosbags_read_back(case):
    msgs = _messages(case)
    assert all(cdr.encodable(m) for m in msgs)
    for msg in msgs:
        raw = cdr.encode(msg)
        assert raw[:4] == b"\x00\x01\x00\x00"  # CDR little endian, as every ROS 2 middleware writes it
        assert len(raw) == len(serialize_message(msg)) or type(msg) is JointState  # (rclpy's may end padded)
        assert deserialize_message(raw, type(msg)) == msg, type(msg).__name__
        theirs = TYPESTORE.deserialize_cdr(raw, message_type_name(msg))
        assert _plain(theirs, msg) == _plain(msg), type(msg).__name__


def test_edge_cases_of_strings_and_sequences():
    text = ["", "a", "ab", "abc", "abcd", "abcde", "ü", "€uro"]  # every length modulo 4, multibyte UTF-8
    msgs = [DiagnosticArray(), DiagnosticArray(status=[DiagnosticStatus(name="x", level=DiagnosticStatus.ERROR)])]
    for t in text:
        msgs.append(DiagnosticArray(status=[DiagnosticStatus(name=t, message=t, hardware_id=t,
                                                             values=[KeyValue(key=t, value=t)])]))
        js = JointState(name=[t, t + "z"], position=[1.5], velocity=[], effort=[-2.0, math.pi])
        js.header.frame_id = t
        msgs.append(js)
    for msg in msgs:
        raw = cdr.encode(msg)
        assert deserialize_message(raw, type(msg)) == msg
        assert _plain(TYPESTORE.deserialize_cdr(raw, message_type_name(msg)), msg) == _plain(msg)


def test_other_types_are_refused_and_published_by_rclpy():
    from std_msgs.msg import String

    assert not cdr.encodable(String(data="x"))
    with pytest.raises(TypeError, match="no CDR encoder"):
        cdr.encode(String(data="x"))

    class Recorder:
        def publish(self, msg):
            self.sent = msg

    pub = Recorder()
    cdr.publish(pub, String(data="x"))
    assert isinstance(pub.sent, String)
    cdr.publish(pub, C.clock_message(STAMP))
    assert isinstance(pub.sent, bytes)
