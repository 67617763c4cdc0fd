"""Rebuild a readable, indexed MCAP file from a damaged one, keeping only what a CRC or a check vouches for.

The input's data section is walked record by record (:func:`.walk.survey`), every CRC that exists is checked, and each
record is judged before anything is written:

- a **chunk** is kept when its own CRC matches; a chunk whose CRC field is 0 (rosbag2 writes 0 by default) is
  *not verifiable* and is kept only when the data-section CRC matches (it covers the chunk's bytes) or when
  ``keep_unverified`` is asked for; a chunk that fails its CRC or does not decode is dropped;
- a **record outside the chunks** (metadata, schemas, channels, attachments) has no CRC of its own: it is kept when
  the data-section CRC matches; when that CRC does not match although every chunk is intact, the damage can only
  be in those records, so none of them is kept; when there is no data-section CRC to check (a writer killed before
  closing the file, or one that writes none) each is kept only if it is well-formed (:func:`_malformed`), and is
  listed as *not CRC-verified*;
- a record whose length or opcode is damaged does not end the walk: it resynchronises on the next chunk that
  decodes and matches its CRC (the summary's chunk index, when readable, gives the candidates first), and the
  bytes skipped are reported as damage, not as a killed writer;
- the summary is used only when its CRC matches (or it has none): for the chunk index, and for schemas and channels
  that no kept chunk carries.

The output carries a ``drill_twin_recovery`` metadata record (source, what was kept, dropped and unverified), which
``drill-twin replay`` and ``resimulate`` print. It is reserved and written like every output of the commands
(:mod:`drill_twin.outputs`): never over an existing file unless ``force``, never onto anything but a regular file,
never onto the input, and renamed into place only when complete.
"""
from __future__ import annotations

import io
import mmap
import os
import time
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

from .. import __version__
from ..core.errors import ParameterError
from .errors import McapFileError, TruncatedMcapError
from .framing import check_mcap_start
from .integrity import Problem
from .walk import OP, Item, Survey, survey
from .writer import DEFAULT_CHUNK_SIZE, RECOVERY_METADATA, compression_type



@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` kept and dropped, and why.

    Attributes:
        broken_path, fixed_path: input and output files (the output is not written when nothing was kept).
        messages_kept: messages copied to ``fixed_path``; messages_by_topic: the same, per topic.
        schemas, channels, metadata_records, attachments: other records copied.
        dropped_chunks: chunks left out (byte offset and reason: a CRC mismatch, undecodable, not verifiable).
        dropped_records: records outside the chunks left out, and damaged bytes skipped (offset and reason).
        unverified: what was kept without a CRC covering it (offset and why it was still kept).
        data_crc, summary_crc: "ok", "absent" (0 in the file), "mismatch", or "missing" (never reached).
        intact_bytes: length of the input prefix that could be walked (the whole file when it is complete).
        total_bytes: input size.
        complete: the input had its footer and nothing was dropped or left unverified.
        stop_reason: "footer" for a file read to its end, else why reading stopped.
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
    dropped_records: tuple[Problem, ...] = ()
    unverified: tuple[Problem, ...] = ()
    data_crc: str = "missing"
    summary_crc: str = "missing"
    intact_bytes: int = 0
    total_bytes: int = 0
    complete: bool = False
    stop_reason: str = ""

    @property
    def dropped(self) -> tuple[Problem, ...]:
        """Everything left out, in file order."""
        return tuple(sorted(self.dropped_chunks + self.dropped_records, key=lambda p: p.offset))

    def summary_line(self) -> str:
        """One line for the command line."""
        parts = []
        if self.dropped_chunks:
            parts.append(f"dropped {len(self.dropped_chunks)} chunk(s)")
        if self.dropped_records:
            parts.append(f"dropped {len(self.dropped_records)} other record(s) or damaged span(s)")
        if self.unverified:
            parts.append(f"kept {len(self.unverified)} record(s) that no CRC covers")
        if self.stop_reason != "footer":
            parts.append(f"dropped the last {self.total_bytes - self.intact_bytes} bytes: {self.stop_reason}")
        tail = "; ".join(parts) if parts else "input was complete and every CRC matched"
        return (f"kept {self.messages_kept} messages on {len(self.messages_by_topic)} topics "
                f"({self.channels} channels, {self.metadata_records} metadata records) in {self.fixed_path}; {tail}")


def recover(broken_path: str | os.PathLike[str], fixed_path: str | os.PathLike[str], *,
            compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE, force: bool = False,
            keep_unverified: bool = False) -> RecoverReport:
    """Copy every record of ``broken_path`` that a CRC or a check vouches for into a new MCAP file ``fixed_path``.

    ``keep_unverified`` also keeps chunks whose CRC field is 0 when no data-section CRC covers them (listed in the
    report and in the output's recovery record). When no message could be kept, ``fixed_path`` is not written.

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
        with open(broken, "rb") as src:
            data = mmap.mmap(src.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            found = survey(data)
            plan = _judge(found, keep_unverified)
            with open(tmp, "wb") as dst:
                copier = _Copier(Writer(dst, chunk_size=chunk_size, compression=kind, enable_data_crcs=True))
                copier.ensure_started(found.profile)
                _copy(data, plan, found, copier)
                report = _report(broken, fixed, total, found, plan, copier)
                copier.writer.add_metadata(RECOVERY_METADATA, _recovery_record(report))
                copier.writer.finish()
        finally:
            data.close()
        if report.messages_kept:
            outputs.commit()
        else:
            outputs.discard()
    except OSError as exc:
        outputs.discard()
        raise McapFileError(fixed, f"cannot write the recovered file: {exc.strerror or exc}") from None
    except BaseException:
        outputs.discard()
        raise
    return report


def recoverable_counts(path: str | os.PathLike[str]) -> dict[str, int]:
    """Messages per topic that :func:`recover` would keep from ``path`` (nothing is written)."""
    path = os.fspath(path)
    check_mcap_start(path)
    with open(path, "rb") as src:
        data = mmap.mmap(src.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        found = survey(data)
        copier = _Copier(_NullWriter())
        _copy(data, _judge(found, keep_unverified=False), found, copier)
    finally:
        data.close()
    return copier.by_topic


class _NullWriter:
    """The part of mcap's Writer that :class:`_Copier` uses, writing nothing (for counting)."""

    def __init__(self) -> None:
        self._ids = 0

    def _next_id(self, *_args: object) -> int:
        self._ids += 1
        return self._ids

    register_schema = register_channel = _next_id

    def add_message(self, *_args: object) -> None:
        pass

    add_metadata = add_attachment = add_message


# -- the verdicts ---------------------------------------------------------------------------------------------
@dataclass
class _Plan:
    keep: list[Item] = field(default_factory=list)
    dropped_chunks: list[Problem] = field(default_factory=list)
    dropped_records: list[Problem] = field(default_factory=list)
    unverified: list[Problem] = field(default_factory=list)


def _judge(s: Survey, keep_unverified: bool) -> _Plan:
    plan = _Plan(dropped_records=list(s.skipped))
    chunks = [i for i in s.items if i.opcode == OP["chunk"]]
    # Every chunk verified by its own CRC: a data-section CRC mismatch can then only be in the other records.
    all_chunks_ok = all(c.crc == "ok" for c in chunks) and not s.skipped
    for item in s.items:
        if item.opcode == OP["chunk"]:
            if item.crc == "ok" or (item.crc == "zero" and s.data_crc == "ok"):
                plan.keep.append(item)
            elif item.crc == "zero":
                data = {"absent": "there is no data-section CRC", "mismatch": "the data-section CRC does not match"
                        }.get(s.data_crc, f"the data-section CRC is {s.data_crc}")
                why = f"chunk CRC is 0: not verifiable, and {data}"
                if keep_unverified:
                    plan.keep.append(item)
                    plan.unverified.append(Problem(item.offset, why + " (kept: --keep-unverified)"))
                else:
                    plan.dropped_chunks.append(Problem(item.offset, why + " (--keep-unverified keeps it)"))
            else:
                plan.dropped_chunks.append(Problem(item.offset, item.crc))
            continue
        name = _record_name(item.opcode)
        if item.malformed:
            plan.dropped_records.append(Problem(item.offset, f"{name} is malformed: {item.malformed}"))
        elif s.data_crc == "ok":
            plan.keep.append(item)
        elif s.data_crc == "mismatch" and all_chunks_ok:
            plan.dropped_records.append(Problem(item.offset, f"{name} not kept: the data-section CRC does not match "
                                                             "while every chunk is intact, so the damage is in the "
                                                             "records outside the chunks"))
        else:
            plan.keep.append(item)
            plan.unverified.append(Problem(item.offset, f"{name} kept unverified: well-formed, but no CRC covers it "
                                                        f"(data-section CRC {s.data_crc})"))
    return plan


def _record_name(opcode: int) -> str:
    return next(f"{k} record" for k, v in OP.items() if v == opcode)


# -- pass 2: copy -------------------------------------------------------------------------------------------------
def _copy(data: mmap.mmap, plan: _Plan, s: Survey, copier: "_Copier") -> None:
    for item in plan.keep:
        raw = data[item.offset:item.offset + 9 + item.length]
        copier.offset = item.offset
        if item.opcode == OP["chunk"]:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[9:])))
            for record in breakup_chunk(chunk, validate_crc=True):
                copier.add(record, s.summary_records)
        else:
            copier.add(next(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records),
                       s.summary_records)


def _report(broken: str, fixed: str, total: int, s: Survey, plan: _Plan, copier: "_Copier") -> RecoverReport:
    return RecoverReport(
        broken_path=broken, fixed_path=fixed, messages_kept=sum(copier.by_topic.values()),
        messages_by_topic=dict(copier.by_topic), schemas=len(copier.schema_ids), channels=len(copier.channel_ids),
        metadata_records=copier.metadata, attachments=copier.attachments,
        dropped_chunks=tuple(plan.dropped_chunks), dropped_records=tuple(plan.dropped_records + copier.orphans),
        unverified=tuple(plan.unverified), data_crc=s.data_crc, summary_crc=s.summary_crc, intact_bytes=s.intact,
        total_bytes=total, stop_reason=s.stop_reason,
        complete=(s.stop_reason == "footer" and not plan.dropped_chunks and not plan.dropped_records
                  and not plan.unverified and not copier.orphans))


def _recovery_record(r: RecoverReport) -> dict[str, str]:
    lines = [f"dropped: {p}" for p in r.dropped] + [f"unverified: {p}" for p in r.unverified]
    return {"recovered_from": os.path.abspath(r.broken_path), "input_bytes": str(r.total_bytes),
            "recovered_by": f"drill_twin {__version__}", "recovered_at": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                                      time.gmtime()),
            "messages_kept": str(r.messages_kept), "dropped": str(len(r.dropped)),
            "unverified": str(len(r.unverified)), "data_crc": r.data_crc, "summary_crc": r.summary_crc,
            "stop_reason": r.stop_reason, "details": "\n".join(lines[:200])}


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
        self.orphans: list[Problem] = []  # messages whose channel was not kept
        self.offset = 0  # input offset of the record being copied
        self._orphan_channels: set[int] = set()

    def ensure_started(self, profile: str = "ros2") -> None:
        """Write the output's magic and header once."""
        if not self.started:
            self.writer.start(profile=profile, library=f"drill_twin/{__version__} recover")
            self.started = True

    def _from_summary(self, channel_id: int, summary: list[object]) -> None:
        """Register a channel (and its schema) that only the CRC-checked summary carries."""
        channel = next((r for r in summary if isinstance(r, Channel) and r.id == channel_id), None)
        if channel is None:
            return
        schema = next((r for r in summary if isinstance(r, Schema) and r.id == channel.schema_id), None)
        if schema is not None:
            self.add(schema, summary)
        self.add(channel, summary)

    def add(self, record: object, summary: list[object]) -> None:
        if isinstance(record, Schema) and record.id not in self.schema_ids:
            self.schema_ids[record.id] = self.writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in self.channel_ids:
            if record.schema_id and record.schema_id not in self.schema_ids:
                schema = next((r for r in summary if isinstance(r, Schema) and r.id == record.schema_id), None)
                if schema is not None:
                    self.add(schema, summary)
            schema_id = self.schema_ids.get(record.schema_id, 0)
            new_id = self.writer.register_channel(record.topic, record.message_encoding, schema_id,
                                                  dict(record.metadata))
            self.channel_ids[record.id] = new_id
            self.topics[new_id] = record.topic
        elif isinstance(record, Message):
            if record.channel_id not in self.channel_ids:
                self._from_summary(record.channel_id, summary)
            if record.channel_id not in self.channel_ids:
                if record.channel_id not in self._orphan_channels:
                    self._orphan_channels.add(record.channel_id)
                    self.orphans.append(Problem(self.offset, f"messages of channel {record.channel_id} not kept: no intact "
                                                   "record of that channel"))
                return
            new_id = self.channel_ids[record.channel_id]
            self.writer.add_message(new_id, record.log_time, record.data, record.publish_time, record.sequence)
            topic = self.topics[new_id]
            self.by_topic[topic] = self.by_topic.get(topic, 0) + 1
        elif isinstance(record, Metadata):
            if record.name == RECOVERY_METADATA:
                return  # a recovery of a recovered file describes only itself
            self.writer.add_metadata(record.name, dict(record.metadata))
            self.metadata += 1
        elif isinstance(record, Attachment):
            self.writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                       record.data)
            self.attachments += 1


__all__ = ["RecoverReport", "recover", "recoverable_counts"]
