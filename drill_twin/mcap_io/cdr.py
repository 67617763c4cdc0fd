"""A fast CDR encoder for the messages the twin publishes with every state sample (docs/ROS.md, Timing).

rclpy's ``Publisher.publish(msg)`` converts the Python message to its C structure and lets the middleware
serialise it; ``publish(bytes)`` sends an already serialised message (``publish_raw``). With a subscriber in
another process the first costs 45-60 us for a PointStamped and 85-140 us for the twin's DiagnosticArrays, the
second 20-40 us (measured on the 2-core machine, Fast DDS, under load): at 20x real time the state topics are
14 000 messages a second, and the conversion was most of the loop. :func:`encode` writes the same bytes a ROS 2 reader
decodes to the same message (plain CDR, little endian, the encapsulation header of every ROS 2 middleware), from
the built message object: the messages are still built by ``conversions`` (one mapping from the twin's state to
the contract), only their serialisation is done here. Padding bytes are zero (the middleware's own serialiser
leaves them undefined); ``test/ros/test_cdr.py`` checks every encoder against rclpy's deserialiser and rosbags.

Types: geometry_msgs PointStamped, Vector3Stamped, TwistStamped, WrenchStamped; sensor_msgs JointState;
diagnostic_msgs DiagnosticArray; rosgraph_msgs Clock. :func:`encodable` says whether a message has an encoder.
"""
from __future__ import annotations

import struct
import sys
from typing import Any, Callable

_HEAD = b"\x00\x01\x00\x00"  # CDR, little endian; no options
_U32 = struct.Struct("<I").pack
_LEN = struct.Struct("<I").unpack_from
_STAMP = struct.Struct("<iI").pack
_D3 = struct.Struct("<3d").pack
_D6 = struct.Struct("<6d").pack
#: a string of n bytes with its NUL ends at 4 + n: the NUL and the padding to the next multiple of 4, by n % 4
_TAIL = (b"\x00", b"\x00\x00\x00\x00", b"\x00\x00\x00", b"\x00\x00")
_ZERO4 = b"\x00\x00\x00\x00"
_NATIVE_LE = sys.byteorder == "little"  # array('d').tobytes() is then CDR's little-endian float64


def _string(text: str) -> bytes:
    """A CDR string at a 4-aligned position (length with the NUL, bytes, NUL), padded to the next multiple of 4."""
    b = text.encode()
    return _U32(len(b) + 1) + b + _TAIL[(len(b) + 1) % 4]


def _padding(chunk: bytes) -> int:
    """The padding bytes at the end of a :func:`_string` chunk (after its NUL)."""
    return len(chunk) - 4 - _LEN(chunk)[0]


_KEYS: dict[str, bytes] = {}  # the key-values' keys, encoded once (the contract's keys are a fixed set)


def _key(key: str) -> bytes:
    chunk = _KEYS.get(key)
    if chunk is None:
        chunk = _KEYS[key] = _string(key)
    return chunk


def _header(h: Any) -> tuple[bytes, int]:
    """(std_msgs/Header, its length): the stamp and the frame id (ends 4-aligned)."""
    s = h.stamp
    chunk = _STAMP(s.sec, s.nanosec) + _string(h.frame_id)
    return chunk, len(chunk)


def _doubles(n_bytes: int, packed: bytes) -> bytes:
    """Doubles after ``n_bytes`` of data (a multiple of 4): the padding to 8, then ``packed``."""
    return packed if n_bytes % 8 == 0 else _ZERO4 + packed


def _point_stamped(m: Any) -> bytes:
    h, n = _header(m.header)
    p = m.point
    return _HEAD + h + _doubles(n, _D3(p.x, p.y, p.z))


def _vector3_stamped(m: Any) -> bytes:
    h, n = _header(m.header)
    v = m.vector
    return _HEAD + h + _doubles(n, _D3(v.x, v.y, v.z))


def _twist_stamped(m: Any) -> bytes:
    h, n = _header(m.header)
    a, b = m.twist.linear, m.twist.angular
    return _HEAD + h + _doubles(n, _D6(a.x, a.y, a.z, b.x, b.y, b.z))


def _wrench_stamped(m: Any) -> bytes:
    h, n = _header(m.header)
    a, b = m.wrench.force, m.wrench.torque
    return _HEAD + h + _doubles(n, _D6(a.x, a.y, a.z, b.x, b.y, b.z))


_NAMES: dict[tuple, bytes] = {}  # JointState name sequences, encoded once (the twin's are a few fixed lists)


def _names(names: Any) -> bytes:
    key = tuple(names)
    chunk = _NAMES.get(key)
    if chunk is None:
        if len(_NAMES) > 64:
            _NAMES.clear()
        chunk = _NAMES[key] = _U32(len(key)) + b"".join(_string(name) for name in key)
    return chunk


def _joint_state(m: Any) -> bytes:
    h, n = _header(m.header)
    names = _names(m.name)
    parts = [_HEAD, h, names]
    n += len(names)
    for arr in (m.position, m.velocity, m.effort):  # array('d') each: count, then the doubles 8-aligned
        parts.append(_U32(len(arr)))
        n += 4
        if len(arr):
            if n % 8:
                parts.append(_ZERO4)
                n += 4
            raw = arr.tobytes() if _NATIVE_LE and hasattr(arr, "tobytes") else struct.pack(f"<{len(arr)}d", *arr)
            parts.append(raw)
            n += len(raw)
    return b"".join(parts)


def _diagnostic_array(m: Any) -> bytes:
    h, _ = _header(m.header)
    statuses = m.status
    parts = [_HEAD, h, _U32(len(statuses))]
    for st in statuses:
        values = st.values
        parts.append(st.level + b"\x00\x00\x00")  # a byte, then the padding to the name's length
        parts.append(_string(st.name))
        parts.append(_string(st.message))
        parts.append(_string(st.hardware_id))
        parts.append(_U32(len(values)))
        for kv in values:
            parts.append(_key(kv.key))
            parts.append(_string(kv.value))
    data = b"".join(parts)
    last = parts[-1]  # a count (4 bytes: no padding) or the last value (its padding is not part of the message)
    tail = _padding(last) if len(last) > 4 else 0
    return data[:len(data) - tail] if tail else data


def _clock(m: Any) -> bytes:
    c = m.clock
    return _HEAD + _STAMP(c.sec, c.nanosec)


_ENCODERS: dict[str, Callable[[Any], bytes]] = {
    "geometry_msgs/msg/PointStamped": _point_stamped,
    "geometry_msgs/msg/Vector3Stamped": _vector3_stamped,
    "geometry_msgs/msg/TwistStamped": _twist_stamped,
    "geometry_msgs/msg/WrenchStamped": _wrench_stamped,
    "sensor_msgs/msg/JointState": _joint_state,
    "diagnostic_msgs/msg/DiagnosticArray": _diagnostic_array,
    "rosgraph_msgs/msg/Clock": _clock,
}
_BY_CLASS: dict[type, Callable[[Any], bytes] | None] = {}


def _encoder(cls: type) -> Callable[[Any], bytes] | None:
    try:
        return _BY_CLASS[cls]
    except KeyError:
        pkg = cls.__module__.split(".")[0]
        enc = _BY_CLASS[cls] = _ENCODERS.get(f"{pkg}/msg/{cls.__name__}")
        return enc


def encodable(msg: Any) -> bool:
    """Whether :func:`encode` has an encoder for ``msg``'s type."""
    return _encoder(type(msg)) is not None


def publish(publisher: Any, msg: Any) -> None:
    """``publisher.publish`` of ``msg``, serialised by :func:`encode` where it can (else by rclpy)."""
    enc = _encoder(type(msg))
    publisher.publish(enc(msg) if enc is not None else msg)


def encode(msg: Any) -> bytes:
    """The serialised CDR bytes of ``msg`` (a type of the module docstring), for ``Publisher.publish(bytes)``.
    Raises TypeError for another type."""
    enc = _encoder(type(msg))
    if enc is None:
        raise TypeError(f"no CDR encoder for {type(msg).__module__}.{type(msg).__name__}")
    return enc(msg)


__all__ = ["encodable", "encode", "publish"]
