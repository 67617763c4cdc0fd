"""Rebuild a readable, indexed MCAP file from a damaged one: a writer killed mid-file, or bit rot in a chunk.

Two ways to find the intact records, both with every chunk's CRC checked (:mod:`.integrity`):

- the file has its footer and an intact summary (its CRC matches): the chunk index locates every chunk, so a
  damaged chunk is dropped and *every other chunk is kept*, wherever the damage is; schemas, channels, metadata and
  attachments come from the summary's indexes;
- otherwise (a writer killed before ``close()`` leaves no summary) the records are walked from the start: a damaged
  chunk whose length field is intact is skipped, and the walk ends at the first record that runs past the end of
  the file or cannot be framed.

Nothing is guessed: a damaged chunk is dropped whole, and listed. The output is reserved and written like every
output of the commands (:mod:`drill_twin.outputs`): never over an existing file unless ``force``, never onto
anything but a regular file, never onto the input, and renamed into place only when complete.
"""
from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from typing import IO

from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

from .. import __version__
from ..core.errors import ParameterError
from .errors import McapFileError, TruncatedMcapError
from .integrity import Problem, check_chunk, good_chunks, verify
from .reader import MCAP_MAGIC, check_mcap_start
from .writer import DEFAULT_CHUNK_SIZE, compression_type

_HEAD = struct.Struct("<BQ")
_OP_CHUNK, _OP_DATA_END, _OP_FOOTER = 0x06, 0x0F, 0x02


@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` kept.

    Attributes:
        broken_path, fixed_path: input and output files (the output is not written when nothing was kept).
        messages_kept: messages copied to ``fixed_path``; messages_by_topic: the same, per topic.
        schemas, channels, metadata_records, attachments: other records copied.
        dropped_chunks: damaged chunks left out (byte offset and reason).
        intact_bytes: length of the input prefix that could be walked (the whole file when indexed).
        total_bytes: input size.
        complete: the input had its footer and nothing was dropped.
        stop_reason: "footer" for a file read to its end, else why reading stopped.
        indexed: the chunk index of the input's summary was used.
    """

    broken_path: str
    fixed_path: str
    messages_kept: int
    messages_by_topic: dict[str, int] = field(default_factory=dict)
    schemas: int = 0
    channels: int = 0
    metadata_records: int = 0
    attachments: int = 0
    dropped_chunks: tuple[Problem, ...] = ()
    intact_bytes: int = 0
    total_bytes: int = 0
    complete: bool = False
    stop_reason: str = ""
    indexed: bool = False

    def summary_line(self) -> str:
        """One line for the command line."""
        lost = self.total_bytes - self.intact_bytes
        parts = []
        if self.dropped_chunks:
            parts.append(f"dropped {len(self.dropped_chunks)} damaged chunk(s)")
        if self.stop_reason != "footer":
            parts.append(f"dropped the last {lost} bytes: {self.stop_reason}")
        tail = "; ".join(parts) if parts else "input was complete"
        return (f"kept {self.messages_kept} messages on {len(self.messages_by_topic)} topics "
                f"({self.channels} channels, {self.metadata_records} metadata records) in {self.fixed_path}; {tail}")


def recover(broken_path: str | os.PathLike[str], fixed_path: str | os.PathLike[str], *,
            compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE, force: bool = False) -> RecoverReport:
    """Copy every intact record of ``broken_path`` into a new, complete MCAP file ``fixed_path``.

    Works on any MCAP file (a complete, intact one is copied whole). When no message could be kept, ``fixed_path``
    is not written (``report.messages_kept == 0``).

    Raises:
        McapNotFoundError, NotMcapError: the input is missing or not MCAP at all.
        McapFileError: nothing to recover (shorter than the magic), or the output cannot be written.
        ParameterError: ``fixed_path`` exists (without ``force``), is not a regular file, is the input itself, or
            its directory is not writable; a bad compression / chunk size.
    """
    from ..outputs import Outputs

    broken, fixed = os.fspath(broken_path), os.fspath(fixed_path)
    try:
        total = check_mcap_start(broken)
    except TruncatedMcapError:
        raise McapFileError(broken, "nothing to recover: the file ends inside the MCAP magic bytes") from None
    if not isinstance(chunk_size, int) or isinstance(chunk_size, bool) or chunk_size <= 0:
        raise ParameterError("chunk_size", chunk_size, "an integer number of bytes > 0")
    kind = compression_type(compression)
    outputs = Outputs(force, inputs=[broken])
    tmp = outputs.file("FIXED", fixed)
    try:
        with open(broken, "rb") as src, open(tmp, "wb") as dst:
            copier = _Copier(Writer(dst, chunk_size=chunk_size, compression=kind, enable_data_crcs=True))
            indexed = _copy_indexed(broken, src, copier, total)
            stop_reason, intact = ("footer", total) if indexed else _copy_linear(src, copier, total)
            copier.ensure_started()
            copier.writer.finish()
        kept = sum(copier.by_topic.values())
        if kept:
            outputs.commit()
        else:
            outputs.discard()
    except OSError as exc:
        outputs.discard()
        raise McapFileError(fixed, f"cannot write the recovered file: {exc.strerror or exc}") from None
    except BaseException:
        outputs.discard()
        raise
    return RecoverReport(
        broken_path=broken, fixed_path=fixed, messages_kept=kept, messages_by_topic=dict(copier.by_topic),
        schemas=len(copier.schema_ids), channels=len(copier.channel_ids), metadata_records=copier.metadata,
        attachments=copier.attachments, dropped_chunks=tuple(copier.dropped), intact_bytes=intact,
        total_bytes=total, complete=stop_reason == "footer" and not copier.dropped, stop_reason=stop_reason,
        indexed=indexed)


def _copy_indexed(path: str, src: IO[bytes], copier: "_Copier", size: int) -> bool:
    """Copy through the summary's indexes if the file has an intact summary with a chunk index; else False."""
    try:
        report = verify(path)
    except McapFileError:  # no footer: walk the records instead
        return False
    if report.summary_crc == "mismatch":
        return False
    try:
        reader = SeekingReader(src)
        summary = reader.get_summary()
        header = reader.get_header()
    except Exception:  # noqa: BLE001 - a damaged summary of a file without summary CRC
        return False
    if summary is None or not summary.chunk_indexes:
        return False
    copier.ensure_started(header.profile)
    for schema in sorted(summary.schemas.values(), key=lambda s: s.id):
        copier.add(schema)
    for channel in sorted(summary.channels.values(), key=lambda c: c.id):
        copier.add(channel)
    for kind in (reader.iter_metadata, reader.iter_attachments):
        try:
            for record in kind():
                copier.add(record)
        except Exception as exc:  # noqa: BLE001 - a damaged metadata/attachment record: keep the rest
            copier.dropped.append(Problem(0, f"a metadata or attachment record cannot be read ({exc})"))
    for offset, chunk, reason in good_chunks(src, summary.chunk_indexes, size):
        if chunk is None:
            copier.dropped.append(Problem(offset, reason))
            continue
        for record in breakup_chunk(chunk, validate_crc=True):
            copier.add(record)
    return True


def _copy_linear(src: IO[bytes], copier: "_Copier", size: int) -> tuple[str, int]:
    """Walk the records from the start; return (stop reason, bytes walked)."""
    src.seek(0)
    if src.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        return "no MCAP magic", 0
    offset = len(MCAP_MAGIC)
    while True:
        head = src.read(9)
        if len(head) < 9:
            if head:
                return "the file ends inside a record (the writer was killed while writing it)", offset
            return "the file ends without a footer (the writer was killed)", offset
        opcode, length = _HEAD.unpack(head)
        if offset + 9 + length > size:
            return "the file ends inside a record (the writer was killed while writing it)", offset
        body = src.read(length)
        if opcode in (_OP_DATA_END, _OP_FOOTER):  # every message is here; the index after it was not usable
            return "the summary or footer after the data section is missing or damaged (rebuilt)", offset
        _copy_record(opcode, head, body, offset, copier)
        offset += 9 + length


def _copy_record(opcode: int, head: bytes, body: bytes, offset: int, copier: "_Copier") -> None:
    if opcode == _OP_CHUNK:
        try:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
            reason = check_chunk(chunk)
        except Exception as exc:  # noqa: BLE001
            chunk, reason = None, f"chunk header cannot be decoded ({type(exc).__name__}: {exc})"
        if reason:
            copier.dropped.append(Problem(offset, reason))
            return
        for record in breakup_chunk(chunk, validate_crc=True):
            copier.add(record)
        return
    try:
        record = next(StreamReader(io.BytesIO(head + body), skip_magic=True, emit_chunks=True).records)
    except Exception as exc:  # noqa: BLE001 - a damaged record outside chunks: skip it, say so
        copier.dropped.append(Problem(offset, f"record (opcode {opcode:#04x}) cannot be decoded ({exc})"))
        return
    copier.add(record)


class _Copier:
    """Re-registers schemas and channels under new ids and copies the other records, in file order."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.started = False
        self.schema_ids: dict[int, int] = {}  # old -> new
        self.channel_ids: dict[int, int] = {}
        self.topics: dict[int, str] = {}  # new channel id -> topic
        self.by_topic: dict[str, int] = {}
        self.metadata = 0
        self.attachments = 0
        self.dropped: list[Problem] = []

    def ensure_started(self, profile: str = "ros2") -> None:
        """Write the output's magic and header once (the input's profile if it had a header record)."""
        if not self.started:
            self.writer.start(profile=profile, library=f"drill_twin/{__version__} recover")
            self.started = True

    def add(self, record: object) -> None:
        if isinstance(record, Header):
            self.ensure_started(record.profile)
            return
        self.ensure_started()
        if isinstance(record, Schema) and record.id not in self.schema_ids:
            self.schema_ids[record.id] = self.writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in self.channel_ids:
            schema_id = self.schema_ids.get(record.schema_id, 0)
            new_id = self.writer.register_channel(record.topic, record.message_encoding, schema_id,
                                                  dict(record.metadata))
            self.channel_ids[record.id] = new_id
            self.topics[new_id] = record.topic
        elif isinstance(record, Message) and record.channel_id in self.channel_ids:
            new_id = self.channel_ids[record.channel_id]
            self.writer.add_message(new_id, record.log_time, record.data, record.publish_time, record.sequence)
            topic = self.topics[new_id]
            self.by_topic[topic] = self.by_topic.get(topic, 0) + 1
        elif isinstance(record, Metadata):
            self.writer.add_metadata(record.name, dict(record.metadata))
            self.metadata += 1
        elif isinstance(record, Attachment):
            self.writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                       record.data)
            self.attachments += 1
