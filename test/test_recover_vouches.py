"""`drill-twin recover` never emits what it cannot vouch for (issue 21, S2), through the installed CLI, plus a fuzz test.

The small log: a 2-s `drill-twin simulate` log re-chunked by recover itself into uncompressed 8-kB chunks (so that a flipped bit
alters a message instead of breaking a decompressor). Every damage below is one that replay and resimulate refuse;
what recover then keeps must be byte-identical to the original, or be named as dropped / unverified.
"""
from __future__ import annotations

import io
import random
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import SeekingReader

from drill_twin.mcap_io import McapFileError, open_log, recover
from drill_twin.mcap_io.integrity import check_intact

CLI = Path(sys.executable).parent / "drill-twin"


def drill_twin(*args, cwd, timeout=180):
    return subprocess.run([str(CLI), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def messages(path):
    with open_log(path) as log:
        return [(m.topic, m.log_time_ns, m.cdr) for m in log.messages()]


def chunks(path):
    with open(path, "rb") as f:
        return sorted((c.chunk_start_offset, c.chunk_length) for c in SeekingReader(f).get_summary().chunk_indexes)


def chunk_messages(data: bytes, offset: int) -> set:
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    length = struct.unpack_from("<Q", data, offset + 1)[0]
    chunk = Chunk.read(ReadDataStream(io.BytesIO(data[offset + 9:offset + 9 + length])))
    return {(r.log_time, r.data) for r in breakup_chunk(chunk, validate_crc=False) if isinstance(r, Message)}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recover")
    path = folder / "small.mcap"
    out = drill_twin("simulate", "--duration", "2", "--out", "sim.mcap", cwd=folder)
    assert out.returncode == 0, out.stderr
    report = recover(folder / "sim.mcap", path, compression="none", chunk_size=8192)
    assert report.complete and report.data_crc == "ok" and report.summary_crc == "ok"
    assert len(chunks(path)) > 10
    return path, messages(path)


def test_an_edited_metadata_value_is_not_laundered(small, tmp_path):
    path, original = small
    data = path.read_bytes()
    at = data.index(b"wob_n: 60000.0")
    (tmp_path / "edit.mcap").write_bytes(data.replace(b"wob_n: 60000.0", b"wob_n: 30000.0", 1))
    refused = drill_twin("resimulate", "edit.mcap", cwd=tmp_path)
    assert refused.returncode == 2 and "data section CRC mismatch" in refused.stderr, refused.stderr
    out = drill_twin("recover", "edit.mcap", "fixed.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "input was complete" not in out.stdout
    lines = [x for x in out.stderr.splitlines() if "metadata record not kept" in x]
    assert lines and all("the data-section CRC does not match while every chunk is intact" in x for x in lines)
    offsets = [int(x.rsplit("byte offset ", 1)[1]) for x in lines]
    assert all(data[o] == 0x0C for o in offsets)  # each named at its real offset (a metadata opcode), not 0
    assert any(o < at < o + 9 + struct.unpack_from("<Q", data, o + 1)[0] for o in offsets)  # the edited one
    with open_log(tmp_path / "fixed.mcap") as log:
        assert log.drill_twin_metadata() is None  # the altered config is not in the output
        assert "rebuilt by `drill-twin recover`" in log.recovery_note()
    assert messages(tmp_path / "fixed.mcap") == original  # every chunk was vouched for by its CRC
    resim = drill_twin("resimulate", "fixed.mcap", cwd=tmp_path)  # from the CRC-checked twin/config message
    assert "note:" in resim.stderr and "rebuilt by `drill-twin recover`" in resim.stderr
    assert "30000" not in resim.stdout + resim.stderr


def _zero_crc_and_flip(data: bytes, offset: int) -> bytes:
    b = bytearray(data)
    b[offset + 9 + 24:offset + 9 + 28] = b"\0\0\0\0"  # uncompressed_crc = 0: "not verifiable"
    records_at = offset + 9 + 36 + struct.unpack_from("<I", b, offset + 9 + 32)[0] + 8
    b[records_at + 200] ^= 0x10  # one bit of a message inside the uncompressed records
    return bytes(b)


def test_a_zero_crc_chunk_with_a_flipped_bit_is_dropped(small, tmp_path):
    path, original = small
    data = path.read_bytes()
    offset = chunks(path)[3][0]
    (tmp_path / "flip.mcap").write_bytes(_zero_crc_and_flip(data, offset))
    assert drill_twin("resimulate", "flip.mcap", cwd=tmp_path).returncode == 2
    out = drill_twin("recover", "flip.mcap", "fixed.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"chunk CRC is 0: not verifiable, and the data-section CRC does not match (--keep-unverified keeps it) " \
           f"at byte offset {offset}" in out.stderr
    lost = chunk_messages(data, offset)
    kept = messages(tmp_path / "fixed.mcap")
    assert len(kept) == len(original) - len(lost) and set(kept) <= set(original)  # nothing altered got through
    unverified = drill_twin("recover", "flip.mcap", "kept.mcap", "--keep-unverified", cwd=tmp_path)
    assert unverified.returncode == 0, unverified.stderr
    assert f"(kept: --keep-unverified) at byte offset {offset}" in unverified.stderr
    with open_log(tmp_path / "kept.mcap") as log:
        assert "kept without a CRC covering them" in log.recovery_note()
        assert f"unverified: chunk CRC is 0: not verifiable" in log.metadata()[-1][1]["details"]


def test_corrupt_metadata_of_a_killed_recording_is_dropped_at_its_offset(small, tmp_path):
    path, original = small
    data = path.read_bytes()
    at = data.index(b"command_timeout_s")
    killed = bytearray(data[:chunks(path)[8][0]])  # the writer was killed: no DataEnd, no summary, no footer
    killed[at + 1:at + 3] = b"\xc2\xb9"
    killed[at + 5] = 0x07
    (tmp_path / "killed.mcap").write_bytes(bytes(killed))
    out = drill_twin("recover", "killed.mcap", "fixed.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    line = [x for x in out.stderr.splitlines() if "metadata record is malformed" in x]
    assert len(line) == 1 and "holds control characters" in line[0]
    assert data[int(line[0].rsplit("byte offset ", 1)[1])] == 0x0C
    with open_log(tmp_path / "fixed.mcap") as log:
        assert all("\x07" not in v for _, m in log.metadata() for v in m.values())
    assert set(messages(tmp_path / "fixed.mcap")) <= set(original)


@pytest.mark.parametrize("compression", ["none", "zstd"])  # zstd: what simulate and the recorder write
def test_a_damaged_length_field_resynchronises_on_the_next_chunk(small, tmp_path, compression):
    path, original = small
    if compression != "none":
        path = tmp_path / f"small_{compression}.mcap"
        assert recover(small[0], path, compression=compression, chunk_size=8192).complete
    data = path.read_bytes()
    cs = chunks(path)
    killed = bytearray(data[:cs[12][0]])  # killed after 12 chunks
    struct.pack_into("<Q", killed, cs[2][0] + 1, 2 ** 40)  # chunk 2's length field
    (tmp_path / "len.mcap").write_bytes(bytes(killed))
    out = drill_twin("recover", "len.mcap", "fixed.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"resynchronised on the intact chunk at byte {cs[3][0]} at byte offset {cs[2][0]}" in out.stderr
    assert "the file ends without a footer (the writer was killed)" in out.stdout
    expected = set().union(*(chunk_messages(data, o) for o, _ in cs[:12] if o != cs[2][0]))
    kept = messages(tmp_path / "fixed.mcap")
    assert {(t, d) for _, t, d in kept} == expected and set(kept) <= set(original)


def test_fuzz_truncations_and_corruptions(small, tmp_path):
    """Random cuts and byte damage: the integrity check that replay and resimulate run first either refuses or
    passes a file whose messages are exactly the original's; recover keeps only original messages."""
    path, original = small
    data, orig = path.read_bytes(), set(original)
    with open_log(path) as log:
        meta = log.drill_twin_metadata()
    rng = random.Random(21)
    broken, fixed = tmp_path / "fuzz.mcap", tmp_path / "fuzz.fixed.mcap"
    outcomes = {"refused": 0, "passed": 0, "recovered": 0, "nothing": 0}
    for case in range(50):
        b = bytearray(data)
        for _ in range(rng.choice((1, 1, 2, 3))):
            at = rng.randrange(8, len(b))
            if rng.random() < 0.5:
                b[at] ^= 1 << rng.randrange(8)
            else:
                b[at:at + 4] = rng.randbytes(4)
        if rng.random() < 0.4:
            b = b[:rng.randrange(8, len(b))]
        broken.write_bytes(bytes(b))
        try:
            check_intact(broken)
        except McapFileError:
            outcomes["refused"] += 1
        else:
            assert messages(broken) == original, case
            outcomes["passed"] += 1
        fixed.unlink(missing_ok=True)
        report = recover(broken, fixed)
        if report.messages_kept == 0:
            assert not fixed.exists()
            outcomes["nothing"] += 1
            continue
        outcomes["recovered"] += 1
        check_intact(fixed)
        assert set(messages(fixed)) <= orig, (case, report.dropped)
        with open_log(fixed) as log:
            kept_meta = log.drill_twin_metadata()
        assert kept_meta in (None, meta) or report.unverified, case  # an altered record is named unverified
    print(outcomes)
    assert outcomes["refused"] > 25 and outcomes["recovered"] > 25


def _data_end(data: bytes) -> int:
    """The DataEnd record's offset: just before the summary section the footer points to."""
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    at = summary_start - 13
    assert data[at] == 0x0F and struct.unpack_from("<Q", data, at + 1)[0] == 4
    return at


def test_a_log_without_crcs_is_read_with_a_note_and_its_damaged_config_is_one_line(small, tmp_path):
    """A log whose data section carries no CRC (as rosbag2 writes them): resimulate and replay say what is not
    verifiable; a control character in its configuration record, which no CRC then catches, is a one-line error."""
    path, _ = small
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, _data_end(data) + 9, 0)  # no data-section CRC
    (tmp_path / "nocrc.mcap").write_bytes(bytes(data))
    out = drill_twin("resimulate", "nocrc.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    notes = [x for x in out.stderr.splitlines() if "carries no CRC" in x]
    assert len(notes) == 1 and "the records outside the chunks (metadata, channels) cannot be detected" in notes[0]
    i = data.index(b"command_timeout_")
    data[i:i + 16] = b"c\xc2\xb98|\x07d_timeout_"  # the same length: every framing stays valid
    (tmp_path / "bad.mcap").write_bytes(bytes(data))
    out = drill_twin("resimulate", "bad.mcap", cwd=tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    errors = [x for x in out.stderr.splitlines() if "error" in x]
    assert len(errors) == 1 and "bad.mcap (recorded configuration)" in errors[0] and "valid YAML" in errors[0]


def test_a_damaged_chunk_without_its_own_crc_is_named_as_one(small, tmp_path):
    """Damage inside a chunk whose CRC field is 0 is caught by the data-section CRC; the refusal says that it may
    be inside such a chunk, not only outside the chunks."""
    path, _ = small
    data = bytearray(path.read_bytes())
    offset, _ = chunks(path)[3]
    struct.pack_into("<I", data, offset + 9 + 24, 0)  # chunk 3's uncompressed_crc field
    data[offset + 200] ^= 0x01
    (tmp_path / "z.mcap").write_bytes(bytes(data))
    out = drill_twin("resimulate", "z.mcap", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert "data section CRC mismatch (a record outside the chunks, or one of the 1 chunks without a CRC of their " \
           "own, is damaged)" in out.stderr
