"""Integrity of MCAP files: every CRC the format has, checked before a log is trusted.

MCAP carries three CRC-32s (all optional, 0 = absent): one per chunk over its uncompressed records, one over the
whole data section (in the DataEnd record), and one over the summary section (in the footer). The mcap library
checks the first when asked (``validate_crcs=True``); :func:`verify` checks all three, chunk by chunk, so that a
damaged chunk is reported by its byte offset, and the chunks around it can still be used (:func:`good_chunks`,
for recovery). Chunks are decoded with the mcap library's own record classes; nothing here parses a chunk's
payload by hand.
"""
from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import IO, Iterator

from mcap.data_stream import ReadDataStream
from mcap.records import Chunk, ChunkIndex
from mcap.stream_reader import breakup_chunk

from .errors import CorruptMcapError
from .framing import check_complete

MAGIC_SIZE = 8
_HEAD = struct.Struct("<BQ")  # opcode, record length
_OP_CHUNK, _OP_FOOTER, _OP_DATA_END = 0x06, 0x02, 0x0F
_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4


@dataclass(frozen=True)
class Problem:
    """Something wrong at ``offset`` (bytes from the start of the file)."""

    offset: int
    text: str

    def __str__(self) -> str:
        return f"{self.text} at byte offset {self.offset}"


@dataclass
class IntegrityReport:
    """What :func:`verify` found.

    Attributes:
        chunks: chunks checked; bad_chunks: those whose CRC or decoding failed (offset and reason).
        data_crc, summary_crc: "ok", "absent" (0 in the file) or "mismatch".
        problems: every problem, in file order (bad chunks, a broken record, CRC mismatches).
        unverified_chunks: the offsets of the chunks whose CRC field is 0 (rosbag2 writes 0 by default).
    """

    path: str
    chunks: int = 0
    bad_chunks: list[Problem] = field(default_factory=list)
    data_crc: str = "absent"
    summary_crc: str = "absent"
    problems: list[Problem] = field(default_factory=list)
    unverified_chunks: list[int] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def unverified_note(self) -> str:
        """One line naming what no CRC covers, or "" when the data-section CRC covers it all. Without one, the
        chunks whose own CRC is 0 and the records outside the chunks (the metadata with the configuration,
        schemas, channels) are read unchecked: a damage there cannot be detected."""
        if self.data_crc == "ok":
            return ""
        parts = ["the data section carries no CRC"]
        if self.unverified_chunks:
            parts.append(f"{len(self.unverified_chunks)} of {self.chunks} chunks carry none either")
        return (", ".join(parts) + " (rosbag2 writes none by default): damage to "
                + ("those chunks or " if self.unverified_chunks else "")
                + "the records outside the chunks (metadata, channels) cannot be detected")

    def error(self) -> CorruptMcapError:
        """The first problem as an exception (one line: file, offset, what)."""
        more = f"; {len(self.problems) - 1} more problem(s)" if len(self.problems) > 1 else ""
        return CorruptMcapError(self.path, f"corrupt: {self.problems[0]}{more}",
                                "nothing was read from it; `drill-twin recover` keeps the intact chunks")


def check_chunk(chunk: Chunk) -> str:
    """"" if the chunk decompresses, matches its CRC and its records decode; else the reason."""
    try:
        breakup_chunk(chunk, validate_crc=True)
    except Exception as exc:  # noqa: BLE001 - any decoding failure of damaged bytes is the answer here
        return f"chunk cannot be decoded ({type(exc).__name__}: {exc})"
    return ""


def read_chunk(f: IO[bytes], offset: int, length: int, size: int) -> Chunk:
    """The chunk record at ``offset`` (its opcode byte) of ``length`` bytes of body; raises on anything odd."""
    if offset + 9 + length > size:
        raise ValueError(f"a chunk of {length} bytes would run past the end of the file ({size} bytes)")
    f.seek(offset)
    opcode, body_length = _HEAD.unpack(f.read(9))
    if opcode != _OP_CHUNK or body_length != length:
        raise ValueError(f"no chunk record there (opcode {opcode:#04x}, length {body_length})")
    return Chunk.read(ReadDataStream(io.BytesIO(f.read(length))))


def verify(path: str | os.PathLike[str]) -> IntegrityReport:
    """Check every CRC of a complete MCAP file (see the module docstring); never raises for damage it finds.

    Raises only for what :func:`~.framing.check_complete` raises (missing, not MCAP, truncated).
    """
    path = os.fspath(path)
    check_complete(path)
    report = IntegrityReport(path)
    with open(path, "rb") as f:
        size = f.seek(0, io.SEEK_END)
        footer_at = size - MAGIC_SIZE - _FOOTER_SIZE
        f.seek(footer_at)
        _, _, summary_start, _, summary_crc = struct.unpack("<BQQQI", f.read(_FOOTER_SIZE))
        _check_summary(f, report, summary_start, summary_crc, footer_at)
        _scan_data(f, report, summary_start or footer_at)
    report.problems.sort(key=lambda p: p.offset)
    return report


def check_intact(path: str | os.PathLike[str]) -> IntegrityReport:
    """:func:`verify`, raising :class:`CorruptMcapError` (file and offset) at the first problem."""
    report = verify(path)
    if not report.ok:
        raise report.error()
    return report


def good_chunks(f: IO[bytes], chunk_indexes: list[ChunkIndex], size: int) -> Iterator[tuple[int, Chunk | None, str]]:
    """(offset, chunk, "") for each indexed chunk that is intact, (offset, None, reason) for each one that is not."""
    for index in sorted(chunk_indexes, key=lambda i: i.chunk_start_offset):
        offset = index.chunk_start_offset
        try:
            chunk = read_chunk(f, offset, index.chunk_length - 9, size)
        except Exception as exc:  # noqa: BLE001 - damaged bytes can make the decoder raise anything
            yield offset, None, f"chunk cannot be read ({type(exc).__name__}: {exc})"
            continue
        reason = check_chunk(chunk)
        yield (offset, None, reason) if reason else (offset, chunk, "")


def _check_summary(f: IO[bytes], report: IntegrityReport, summary_start: int, crc: int, footer_at: int) -> None:
    if crc == 0:
        return
    if summary_start:
        if not MAGIC_SIZE <= summary_start <= footer_at:
            report.summary_crc = "mismatch"
            report.problems.append(Problem(footer_at, f"the footer points outside the file (summary at "
                                                      f"{summary_start})"))
            return
        f.seek(summary_start)
        data = f.read(footer_at - summary_start)
    else:
        data = b""
    f.seek(footer_at)
    data += f.read(1 + 8 + 8 + 8)
    report.summary_crc = "ok" if zlib.crc32(data) == crc else "mismatch"
    if report.summary_crc == "mismatch":
        report.problems.append(Problem(summary_start or footer_at, "summary section CRC mismatch"))


def _scan_data(f: IO[bytes], report: IntegrityReport, end: int) -> None:
    """Walk the data section record by record: chunks checked, the data-section CRC accumulated and compared."""
    f.seek(0)
    crc = zlib.crc32(f.read(MAGIC_SIZE))
    offset = MAGIC_SIZE
    while offset + 9 <= end:
        head = f.read(9)
        opcode, length = _HEAD.unpack(head)
        if opcode == _OP_DATA_END:
            body = f.read(min(length, 64))
            if len(body) >= 4:
                expected = struct.unpack("<I", body[:4])[0]
                if expected:
                    report.data_crc = "ok" if expected == crc else "mismatch"
                    if expected != crc and not report.bad_chunks:  # else it only repeats the bad chunk
                        where = (f"a record outside the chunks, or one of the {len(report.unverified_chunks)} "
                                 "chunks without a CRC of their own, is damaged" if report.unverified_chunks
                                 else "a record outside the chunks is damaged")
                        report.problems.append(Problem(offset, f"data section CRC mismatch ({where})"))
            return
        if offset + 9 + length > end:
            report.problems.append(Problem(offset, f"a record (opcode {opcode:#04x}) whose length {length} runs "
                                                   "past the data section"))
            return
        body = f.read(length)
        crc = zlib.crc32(body, zlib.crc32(head, crc))
        if opcode == _OP_CHUNK:
            report.chunks += 1
            try:
                chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                if chunk.uncompressed_crc == 0:
                    report.unverified_chunks.append(offset)
                reason = check_chunk(chunk)
            except Exception as exc:  # noqa: BLE001
                reason = f"chunk header cannot be decoded ({type(exc).__name__}: {exc})"
            if reason:
                problem = Problem(offset, reason)
                report.bad_chunks.append(problem)
                report.problems.append(problem)
        offset += 9 + length
    report.problems.append(Problem(offset, "the data section ends without a DataEnd record"))


__all__ = ["IntegrityReport", "Problem", "check_chunk", "check_intact", "good_chunks", "read_chunk", "verify"]
