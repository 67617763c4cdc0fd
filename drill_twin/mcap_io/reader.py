"""Read MCAP logs (ours or rosbag2's) as raw CDR, with clear errors for missing, foreign and truncated files.

No rclpy needed: messages come out as ``(topic, type_name, log_time_ns, publish_time_ns, cdr)`` and the caller
decides what to deserialize. Types that are not installed here are still listed and yielded (as bytes).
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from typing import IO, Iterable, Iterator, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel
from mcap.summary import Summary

from .errors import CorruptMcapError
from .framing import check_complete
from .integrity import IntegrityReport, verify
from .writer import DRILL_TWIN_METADATA, RECOVERY_METADATA

# What a damaged file makes the mcap package raise while decoding: short reads, bad lengths, CRC mismatches
# (ValueError), unknown ids (KeyError), lz4 (RuntimeError) and zstd errors.
_DECODE_ERRORS: tuple[type[BaseException], ...] = (McapError, EOFError, struct.error, ValueError, KeyError, OSError,
                                                   MemoryError, RuntimeError)
try:
    from zstandard import ZstdError

    _DECODE_ERRORS += (ZstdError,)
except ImportError:  # zstd chunks then fail with mcap's UnsupportedCompressionError, an McapError
    pass


class LoggedMessage(NamedTuple):
    """One message of a log.

    Attributes:
        topic: channel topic.
        type_name: schema name, e.g. ``geometry_msgs/msg/PointStamped`` ("" for a channel without schema).
        log_time_ns: receive time, nanoseconds since the Unix epoch (or the sim-time epoch of the recording).
        publish_time_ns: send time, same clock.
        cdr: serialized message, CDR with its 4-byte encapsulation header.
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    cdr: bytes


@dataclass(frozen=True)
class ChannelInfo:
    """A channel (topic) of a log, with rosbag2's channel metadata.

    Attributes:
        id: MCAP channel id.
        topic: topic name.
        type_name: schema name ("" if the channel has no schema).
        message_encoding: ``cdr`` for ROS 2.
        schema_encoding: ``ros2msg``, ``ros2idl`` or "".
        offered_qos_profiles: the YAML text ("" if absent).
        type_hash: ``RIHS01_…`` ("" if absent, as in bags older than Iron).
        message_count: messages on the channel, from the statistics record (0 if the file has none).
    """

    id: int
    topic: str
    type_name: str
    message_encoding: str
    schema_encoding: str
    offered_qos_profiles: str
    type_hash: str
    message_count: int


class McapLog:
    """A complete (footer and summary present) MCAP file opened for reading; a context manager.

    Args:
        path: the ``.mcap`` file.
        validate_crcs: check each chunk's CRC while reading messages (on by default: a damaged chunk is an error,
            never garbage). :meth:`verify` checks every CRC of the file up front.

    Raises:
        McapNotFoundError, NotMcapError, TruncatedMcapError, CorruptMcapError: see :func:`check_complete`.
    """

    def __init__(self, path: str | os.PathLike[str], *, validate_crcs: bool = True) -> None:
        self.path = os.fspath(path)
        check_complete(self.path)
        self._file: IO[bytes] = open(self.path, "rb")
        try:
            self._reader = SeekingReader(self._file, validate_crcs=validate_crcs)
            self.profile = self._reader.get_header().profile
            summary = self._reader.get_summary()
        except _DECODE_ERRORS as exc:
            self._file.close()
            raise CorruptMcapError(self.path, f"the header or summary cannot be decoded: {exc}") from None
        self._summary = summary if summary is not None else Summary()
        self.channels = {cid: _channel_info(ch, self._summary) for cid, ch in self._summary.channels.items()}

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> type name, for every channel."""
        return {c.topic: c.type_name for c in self.channels.values()}

    @property
    def message_count(self) -> int:
        """Messages in the file, from the statistics record (0 if it has none)."""
        stats = self._summary.statistics
        return stats.message_count if stats is not None else 0

    @property
    def time_range_ns(self) -> tuple[int, int] | None:
        """(first, last) message log time, nanoseconds since the Unix epoch; None if no statistics or messages."""
        stats = self._summary.statistics
        if stats is None or stats.message_count == 0:
            return None
        return stats.message_start_time, stats.message_end_time

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[LoggedMessage]:
        """Messages in log-time order (file order among equal times).

        Args:
            topics: only these topics (default all).
            start_ns, end_ns: only log times in ``[start_ns, end_ns)``, nanoseconds.

        Raises:
            CorruptMcapError: a chunk cannot be decoded (reported with the messages before it already yielded).
        """
        wanted = None if topics is None else list(topics)
        try:
            for schema, channel, message in self._reader.iter_messages(
                    topics=wanted, starting_at=start_ns, ending_before=end_ns, log_time_order=True):
                yield LoggedMessage(channel.topic, schema.name if schema is not None else "", message.log_time,
                                    message.publish_time, message.data)
        except _DECODE_ERRORS as exc:
            report = self.verify()
            where = f"; {report.problems[0]}" if report.problems else ""
            raise CorruptMcapError(self.path, f"a chunk cannot be decoded: {exc}{where}",
                                   "the messages before it were read") from None

    def verify(self) -> IntegrityReport:
        """Check every CRC of the file (chunks, data section, summary); see :func:`.integrity.verify`."""
        return verify(self.path)

    def check_intact(self) -> IntegrityReport:
        """Raise :class:`CorruptMcapError` (naming the byte offset) unless :meth:`verify` finds nothing; the
        report otherwise (its ``unverified_note()`` says what no CRC covers)."""
        report = self.verify()
        if not report.ok:
            raise report.error()
        return report

    def metadata(self) -> list[tuple[str, dict[str, str]]]:
        """All metadata records, in file order, as (name, key/value pairs)."""
        try:
            return [(m.name, dict(m.metadata)) for m in self._reader.iter_metadata()]
        except _DECODE_ERRORS as exc:
            raise CorruptMcapError(self.path, f"a metadata record cannot be decoded: {exc}") from None

    def drill_twin_metadata(self) -> dict[str, str] | None:
        """The last ``drill_twin`` record (``config_yaml``, ``drill_twin_version``, …), or None if absent."""
        records = [data for name, data in self.metadata() if name == DRILL_TWIN_METADATA]
        return records[-1] if records else None

    def recovery_note(self) -> str:
        """One line saying that ``drill-twin recover`` rebuilt this log, from what, and what it kept ("" if not)."""
        records = [data for name, data in self.metadata() if name == RECOVERY_METADATA]
        return recovery_note(records[-1]) if records else ""

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> "McapLog":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def open_log(path: str | os.PathLike[str], *, validate_crcs: bool = True) -> McapLog:
    """Open a complete MCAP file for reading (see :class:`McapLog`)."""
    return McapLog(path, validate_crcs=validate_crcs)


def iter_messages(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Iterator[LoggedMessage]:
    """Messages of the file at ``path`` in log-time order; the file is closed when the iterator ends."""
    with open_log(path) as log:
        yield from log.messages(topics)


def read_drill_twin_metadata(path: str | os.PathLike[str]) -> dict[str, str] | None:
    """The ``drill_twin`` metadata record of a log (``config_yaml``, ``drill_twin_version``), or None."""
    with open_log(path) as log:
        return log.drill_twin_metadata()


def recovery_note(record: dict[str, str] | None) -> str:
    """One line describing a ``drill_twin_recovery`` record ("" for a log that was not recovered)."""
    if not record:
        return ""
    return (f"this log was rebuilt by `drill-twin recover` from {record.get('recovered_from', '?')} at "
            f"{record.get('recovered_at', '?')}: {record.get('messages_kept', '?')} messages kept, "
            f"{record.get('dropped', '?')} item(s) dropped, {record.get('unverified', '?')} kept without a CRC "
            f"covering them ({record.get('stop_reason', '?')})")


def _channel_info(channel: Channel, summary: Summary) -> ChannelInfo:
    schema = summary.schemas.get(channel.schema_id)
    counts = summary.statistics.channel_message_counts if summary.statistics is not None else {}
    return ChannelInfo(
        id=channel.id, topic=channel.topic, type_name=schema.name if schema else "",
        message_encoding=channel.message_encoding, schema_encoding=schema.encoding if schema else "",
        offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
        type_hash=channel.metadata.get("topic_type_hash", ""), message_count=counts.get(channel.id, 0))
