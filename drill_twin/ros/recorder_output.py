"""The file side of a recording, without ROS: one or several MCAP files (splitting), faults, and the counts.

:class:`SplitOutput` writes ``BASE`` or ``BASE_0``, ``BASE_1``, … through :class:`drill_twin.mcap_io.McapLogWriter`,
each file created exclusively (never over an existing file, never through a symbolic link). After a fault the
counts of the report are what the files really hold (:func:`file_counts`, as ``drill-twin recover`` counts them),
not what was handed to the writer. The ROS side (selection, subscriptions, QoS) is :mod:`drill_twin.ros.recorder`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from mcap.exceptions import McapError

from ..core.errors import DrillTwinError
from ..mcap_io import McapLogWriter, MessageDefinitionError, message_definition
from .recorder_settings import RecorderSettings

#: Bytes an MCAP message record and its index entry add to the CDR (opcode, length, channel, sequence, times).
_RECORD_OVERHEAD = 31 + 16
#: Summary bytes of a file (statistics, offsets, footer, magic) and of each chunk (its index), estimated high.
_SUMMARY_BYTES, _CHUNK_INDEX_BYTES = 512, 100
_MB = 1_000_000


@dataclass
class Channel:
    """A recorded topic: what each output file registers, and the counters."""

    topic: str
    type_name: str
    qos_yaml: str
    type_hash: str
    written: int = 0
    dropped: int = 0
    ids: dict[int, int] = field(default_factory=dict)  # file index -> channel id in that file
    subscribed_at: float = 0.0  # time.monotonic() of the subscription; 0 once the first message was logged


@dataclass(frozen=True)
class RecordingReport:
    """What a recording produced: per-topic counts (written, dropped after a fault) and the files."""

    files: tuple[str, ...]
    written: dict[str, int]
    dropped: dict[str, int]
    error: str = ""

    def summary_line(self) -> str:
        total, dropped = sum(self.written.values()), sum(self.dropped.values())
        files = ", ".join(self.files) or "no file"
        tail = f"; {dropped} dropped after the error: {self.error}" if self.error else ""
        return f"recorded {total} messages on {len(self.written)} topics into {files}{tail}"


def _why(exc: BaseException) -> str:
    """The reason of a file error without repeating the path (an McapFileError already names it)."""
    return getattr(exc, "problem", None) or getattr(exc, "strerror", None) or str(exc)


class SplitOutput:
    """The MCAP file(s) of one recording: opens ``BASE`` or ``BASE_0``, ``BASE_1``, …; tracks faults.

    Args:
        base: the resolved output path (``.mcap``).
        settings: compression, chunk size, splitting limits.
        on_error: called once with a one-line description when a file cannot be created or written.
    """

    def __init__(self, base: Path, settings: RecorderSettings, on_error: Callable[[str], None]) -> None:
        self.base = base
        self.settings = settings
        self._split = settings.max_file_size_mb > 0 or settings.max_duration_s > 0
        self._max_bytes = settings.max_file_size_mb * _MB if settings.max_file_size_mb > 0 else float("inf")
        self._max_ns = settings.max_duration_s * 1e9 if settings.max_duration_s > 0 else float("inf")
        self._on_error = on_error
        self.files: list[str] = []
        self.error = ""
        self.writer: McapLogWriter | None = None
        self._channels: list[Channel] = []
        self._first_ns: int | None = None
        self._reset_size()

    def path_of(self, index: int) -> Path:
        return self.base.with_name(f"{self.base.stem}_{index}{self.base.suffix}") if self._split else self.base

    def open_next(self) -> bool:
        """Close the current file (if any) and start the next one; False after a fault."""
        if self.error:
            return False
        self.close()
        if self.error:
            return False
        path = self.path_of(len(self.files))
        blocking = next((d for d in (path.parent, *path.parent.parents) if d.exists() or d.is_symlink()), None)
        if blocking is not None and not blocking.is_dir():  # mkdir would say only "File exists"
            return self._fail(f"cannot create {path}: {blocking} exists and is not a directory")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            # Created exclusively (O_EXCL | O_NOFOLLOW): an existing file or any symbolic link is refused by the
            # open itself, so there is no check-then-open race and a link never redirects the log.
            self.writer = McapLogWriter(path, compression=self.settings.compression,
                                        chunk_size=self.settings.chunk_size, exclusive=True)
        except (OSError, DrillTwinError) as exc:
            return self._fail(f"cannot create {path}: {_why(exc)}")
        self.files.append(str(path))
        self._first_ns = None
        self._reset_size()
        for channel in self._channels:
            if not self._register(channel):
                return False
        return True

    def add(self, channel: Channel) -> bool:
        """Register a new topic in the current file and every later one (MessageDefinitionError: no schema)."""
        if self.writer is None or not self._register(channel):
            return False
        self._channels.append(channel)
        return True

    def write(self, channel: Channel, cdr: bytes, log_ns: int, publish_ns: int) -> None:
        """Append one message, first switching to the next file if a limit would be passed."""
        if self.writer is None:
            channel.dropped += 1
            return
        size = len(cdr) + _RECORD_OVERHEAD
        if self._first_ns is not None and (log_ns - self._first_ns >= self._max_ns
                                           or self._projected_size(size) > self._max_bytes):
            if not self.open_next():
                channel.dropped += 1
                return
        if self._first_ns is None:
            self._first_ns = log_ns
        try:
            self.writer.write(channel.ids[len(self.files) - 1], cdr, log_ns, publish_ns)
        except (OSError, McapError, DrillTwinError) as exc:
            channel.dropped += 1
            self._fail(f"cannot write {self.files[-1]}: {_why(exc)}")
            return
        channel.written += 1
        self._pending += size

    def flush(self) -> None:
        """End the open chunk and hand it to the OS (bounds what a SIGKILL loses)."""
        if self.writer is None:
            return
        try:
            self.writer.flush()
            self._flushed_size = os.path.getsize(self.files[-1])
            self._pending, self._chunks = 0, self._chunks + 1 + self._pending // self.settings.chunk_size
        except (OSError, McapError, DrillTwinError) as exc:
            self._fail(f"cannot write {self.files[-1]}: {_why(exc)}")

    def close(self) -> None:
        """Finish the current file (summary, indexes, statistics)."""
        writer, self.writer = self.writer, None
        if writer is None:
            return
        try:
            writer.close()
        except (OSError, McapError, DrillTwinError) as exc:
            self._fail(f"cannot finish {writer.path}: {_why(exc)}")

    def _reset_size(self) -> None:
        """Start the size bookkeeping of a new file (see :meth:`_projected_size`)."""
        self._flushed_size = self._pending = self._chunks = 0
        self._reserve = _SUMMARY_BYTES
        self._types: set[str] = set()

    def _projected_size(self, size: int) -> float:
        """Bytes the current file would have, once closed, with one more message of ``size`` bytes: the flushed
        size, plus the data since the last flush uncompressed, plus the summary (schemas and channels again, one
        index per chunk)."""
        chunks = self._chunks + 1 + (self._pending + size) // self.settings.chunk_size
        return self._flushed_size + self._pending + size + self._reserve + _CHUNK_INDEX_BYTES * chunks

    def _register(self, channel: Channel) -> bool:
        assert self.writer is not None
        try:
            channel.ids[len(self.files) - 1] = self.writer.add_channel(channel.topic, channel.type_name,
                                                                       channel.qos_yaml, channel.type_hash or None)
            records = len(channel.topic) + len(channel.qos_yaml) + len(channel.type_hash) + 80
            if channel.type_name not in self._types:
                self._types.add(channel.type_name)
                records += len(message_definition(channel.type_name).data) + len(channel.type_name) + 20
            self._pending += records  # in the first chunk
            self._reserve += records  # and again in the summary
            return True
        except MessageDefinitionError:
            raise
        except (OSError, McapError, DrillTwinError) as exc:
            return self._fail(f"cannot register {channel.topic} in {self.files[-1]}: {exc}")

    def _fail(self, reason: str) -> bool:
        if not self.error:
            self.error = reason
            writer, self.writer = self.writer, None
            if writer is not None:
                try:  # the summary may still fit; if not, the flushed chunks stay (drill-twin recover)
                    writer.close()
                except Exception:  # noqa: BLE001 - the file is already broken; the error has been reported
                    pass
            self._on_error(reason)
        return False


def file_counts(files: Iterable[str], topics: Iterable[str]) -> dict[str, int]:
    """Messages per topic that the recording's files hold (complete or not), as ``drill-twin recover`` counts them."""
    from ..mcap_io.recover import recoverable_counts

    found = {t: 0 for t in topics}
    for path in files:
        try:
            for topic, n in recoverable_counts(path).items():
                found[topic] = found.get(topic, 0) + n
        except DrillTwinError:  # nothing readable in that file
            pass
    return found


__all__ = ["Channel", "RecordingReport", "SplitOutput", "file_counts"]
