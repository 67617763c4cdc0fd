"""The first pass of recovery: walk an MCAP file's data section record by record and judge each one.

Every chunk is decoded and its CRC checked (``"ok"``, ``"zero"`` = not verifiable, or the reason it is bad), every
record outside the chunks is framed and checked for well-formedness (:mod:`.wellformed`), the data-section CRC is
recomputed and compared, and the summary's CRC is checked before its chunk index is used. A record whose length
or opcode is damaged does not end the walk: it resynchronises on the next chunk that decodes and matches its CRC.
Nothing is written here; :mod:`.recover` decides and copies.
"""
from __future__ import annotations

import io
import mmap
import struct
import zlib
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Header, Schema
from mcap.stream_reader import StreamReader

from .framing import FOOTER_RECORD_SIZE, MCAP_MAGIC
from .integrity import Problem, check_chunk
from .wellformed import malformed

_HEAD = struct.Struct("<BQ")
#: MCAP opcodes of the records the walk looks at.
OP = {"header": 0x01, "footer": 0x02, "schema": 0x03, "channel": 0x04, "message": 0x05, "chunk": 0x06,
      "attachment": 0x09, "metadata": 0x0C, "data_end": 0x0F}
_KNOWN_OPCODES = frozenset(range(0x01, 0x10))
_CONTENT = {OP["schema"], OP["channel"], OP["message"], OP["metadata"], OP["attachment"]}
_COMPRESSIONS = (b"", b"zstd", b"lz4")


@dataclass
class Item:
    """A record of the input's data section: where it is, what it is, and the verdict."""

    offset: int
    opcode: int
    length: int
    crc: str = ""  # chunks: "ok", "zero" (not verifiable), or the reason it is bad
    malformed: str = ""  # records outside chunks: why it is not well-formed ("" = well-formed)


@dataclass
class Survey:
    items: list[Item] = field(default_factory=list)
    skipped: list[Problem] = field(default_factory=list)  # damaged spans the walk resynchronised past
    data_crc: str = "missing"
    summary_crc: str = "missing"
    stop_reason: str = ""
    intact: int = 0
    profile: str = "ros2"
    summary_records: list[object] = field(default_factory=list)  # schemas and channels of a trusted summary


def survey(data: mmap.mmap) -> Survey:
    """Walk the data section from the magic; check every chunk, frame every record, compare the data CRC."""
    s, size = Survey(), len(data)
    index = _read_summary(data, s)
    offset, crc, crc_valid = len(MCAP_MAGIC), zlib.crc32(data[:len(MCAP_MAGIC)]), True
    while True:
        s.intact = offset
        if offset + 9 > size:
            s.stop_reason = ("the file ends inside a record (the writer was killed while writing it)" if offset < size
                             else "the file ends without a footer (the writer was killed)")
            return s
        opcode, length = _HEAD.unpack_from(data, offset)
        if opcode not in _KNOWN_OPCODES or offset + 9 + length > size:
            nxt = _resync(data, offset + 1, index)
            if nxt is None:
                s.stop_reason = (f"the record at byte {offset} runs past the end of the file and no intact chunk "
                                 "follows (the writer was killed while writing it, or its length field is damaged)")
                return s
            s.skipped.append(Problem(offset, f"{nxt - offset} bytes that do not frame as a record (damaged "
                                             f"opcode {opcode:#04x} or length {length}); resynchronised on the "
                                             f"intact chunk at byte {nxt}"))
            offset, crc_valid = nxt, False
            continue
        if opcode == OP["data_end"]:
            expected = struct.unpack_from("<I", data, offset + 9)[0] if length >= 4 else 0
            s.data_crc = "absent" if not expected else ("mismatch" if not crc_valid or expected != crc else "ok")
            s.intact, s.stop_reason = size, "footer" if s.summary_crc != "missing" else "no footer after DataEnd"
            return s
        if opcode == OP["footer"]:
            s.intact, s.stop_reason = size, "footer"
            return s
        body = data[offset + 9:offset + 9 + length]
        crc = zlib.crc32(body, zlib.crc32(data[offset:offset + 9], crc))
        if opcode == OP["chunk"]:
            s.items.append(Item(offset, opcode, length, crc=_chunk_verdict(body)))
        elif opcode in _CONTENT:
            s.items.append(Item(offset, opcode, length, malformed=malformed(data[offset:offset + 9 + length])))
        elif opcode == OP["header"]:
            s.profile = _header_profile(data[offset:offset + 9 + length], s.profile)
        offset += 9 + length  # message indexes and other index records are rebuilt by the writer


def _chunk_verdict(body: bytes) -> str:
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    except Exception as exc:  # noqa: BLE001 - damaged bytes can make the decoder raise anything
        return f"chunk header cannot be decoded ({type(exc).__name__}: {exc})"
    reason = check_chunk(chunk)
    if reason:
        return reason
    return "ok" if chunk.uncompressed_crc else "zero"


def _plausible_chunk(data: mmap.mmap, p: int) -> bool:
    """Whether a verified chunk record starts at ``p`` (cheap header checks first, then its CRC)."""
    size = len(data)
    if p + 9 + 36 > size or data[p] != OP["chunk"]:
        return False
    length = _HEAD.unpack_from(data, p)[1]
    if p + 9 + length > size:
        return False
    start, end, _usize, _crc, clen = struct.unpack_from("<QQQII", data, p + 9)
    if start > end or clen > 16 or data[p + 41:p + 41 + clen] not in _COMPRESSIONS:
        return False
    return _chunk_verdict(data[p + 9:p + 9 + length]) == "ok"


def _resync(data: mmap.mmap, start: int, index: list[int]) -> int | None:
    """The offset of the next intact chunk at or after ``start`` (chunk index first, then a byte scan), or None."""
    for p in index:
        if p >= start and _plausible_chunk(data, p):
            return p
    p = data.find(bytes([OP["chunk"]]), start)
    while p != -1:
        if _plausible_chunk(data, p):
            return p
        p = data.find(bytes([OP["chunk"]]), p + 1)
    return None


def _read_summary(data: mmap.mmap, s: Survey) -> list[int]:
    """Check the footer's summary CRC; return the chunk offsets of a usable summary and keep its schemas/channels."""
    size, footer_at = len(data), len(data) - len(MCAP_MAGIC) - FOOTER_RECORD_SIZE
    if footer_at < len(MCAP_MAGIC) or data[size - len(MCAP_MAGIC):] != MCAP_MAGIC or data[footer_at] != 0x02:
        return []
    summary_start, _, crc = struct.unpack_from("<QQI", data, footer_at + 9)
    if summary_start and not len(MCAP_MAGIC) <= summary_start <= footer_at:
        s.summary_crc = "mismatch"
        return []
    covered = (data[summary_start:footer_at] if summary_start else b"") + data[footer_at:footer_at + 25]
    s.summary_crc = "absent" if not crc else ("ok" if zlib.crc32(covered) == crc else "mismatch")
    if s.summary_crc == "mismatch" or not summary_start:
        return []
    offsets: list[int] = []
    try:
        for record in StreamReader(io.BytesIO(data[summary_start:footer_at]), skip_magic=True).records:
            if isinstance(record, (Schema, Channel)) and s.summary_crc == "ok":
                s.summary_records.append(record)
            elif hasattr(record, "chunk_start_offset"):
                offsets.append(record.chunk_start_offset)
    except Exception:  # noqa: BLE001 - an unverified summary that does not decode: walk without it
        return []
    return sorted(offsets)


def _header_profile(raw: bytes, default: str) -> str:
    try:
        record = next(StreamReader(io.BytesIO(raw), skip_magic=True).records)
    except Exception:  # noqa: BLE001
        return default
    return record.profile if isinstance(record, Header) and record.profile.isprintable() else default


__all__ = ["OP", "Item", "Survey", "survey"]
