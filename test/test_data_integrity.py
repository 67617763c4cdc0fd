"""Issue 12 below the command line: output reservation (drill_twin.outputs), MCAP CRC checks (mcap_io.integrity),
the player's time-range guard, and offline runs whose memory does not grow with the duration."""
from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from drill_twin import offline
from drill_twin.core.errors import ParameterError
from drill_twin.core.params import TORSIONAL_MODEL, Config
from drill_twin.core.settings import replace_dotted
from drill_twin.mcap_io import CorruptMcapError, McapLogWriter, open_log
from drill_twin.mcap_io.integrity import verify
from drill_twin.outputs import Outputs


# -- outputs -------------------------------------------------------------------------------------------------------

def test_output_is_written_under_a_temporary_name_and_renamed(tmp_path):
    dest = tmp_path / "sub" / "out.csv"
    with Outputs() as outs:
        tmp = outs.file("--csv", dest)
        assert tmp.parent == dest.parent and tmp.suffix == ".csv" and tmp.exists() and not dest.exists()
        tmp.write_text("data\n")
    assert dest.read_text() == "data\n" and sorted(p.name for p in dest.parent.iterdir()) == ["out.csv"]


def test_failed_run_leaves_nothing_not_even_the_directory(tmp_path):
    with pytest.raises(RuntimeError):
        with Outputs() as outs:
            outs.file("--out", tmp_path / "a" / "b" / "x.mcap").write_bytes(b"half")
            raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []


def test_existing_input_device_and_duplicate_are_refused(tmp_path):
    existing, cfg = tmp_path / "old.csv", tmp_path / "cfg.yaml"
    existing.write_text("keep")
    cfg.write_text("a: 1")
    with pytest.raises(ParameterError, match="--force"):
        Outputs().file("--csv", existing)
    with pytest.raises(ParameterError, match="input"):
        Outputs(force=True, inputs=[cfg]).file("--out", tmp_path / "." / "cfg.yaml")
    for special in ("/dev/full", "/dev/null", tmp_path):
        with pytest.raises(ParameterError, match="not a regular file"):
            Outputs(force=True).file("--out", special)
    outs = Outputs()
    outs.file("--out", tmp_path / "x")
    with pytest.raises(ParameterError, match="other than that of --out"):
        outs.file("--csv", tmp_path / "x")
    outs.discard()
    assert existing.read_text() == "keep" and cfg.read_text() == "a: 1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.yaml", "old.csv"]


def test_force_replaces_and_a_file_that_appears_meanwhile_is_kept(tmp_path):
    dest = tmp_path / "x.csv"
    dest.write_text("old")
    with Outputs(force=True) as outs:
        outs.file("--csv", dest).write_text("new")
    assert dest.read_text() == "new"
    late = tmp_path / "late.csv"
    with pytest.raises(ParameterError, match="appeared"):
        with Outputs() as outs:
            outs.file("--csv", late).write_text("ours")
            late.write_text("someone else's")
    assert late.read_text() == "someone else's" and sorted(p.name for p in tmp_path.iterdir()) == ["late.csv",
                                                                                                    "x.csv"]


def test_unwritable_directory_is_refused_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ParameterError, match="not a directory"):
        Outputs().file("--out", blocker / "x.mcap")
    with pytest.raises(ParameterError, match="figure"):
        Outputs().figure("--plot", tmp_path / "map.xyz")


# -- MCAP integrity --------------------------------------------------------------------------------------------------

def _log(path: Path, n: int = 300, chunk_size: int = 2000) -> None:
    with McapLogWriter(path, compression="zstd", chunk_size=chunk_size) as log:
        log.add_drill_twin_metadata("a: 1\n")
        for i in range(n):
            log.write(log.add_channel("/t", "std_msgs/msg/String"), b"\x00\x01\x00\x00" + f"{i:06d}".encode(),
                      log_time_ns=1_000_000 * (i + 1))


def _chunks(path: Path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x55
    path.write_bytes(bytes(data))


def test_every_crc_is_checked_and_the_offset_named(tmp_path):
    path = tmp_path / "x.mcap"
    _log(path)
    report = verify(path)
    assert report.ok and report.chunks == len(_chunks(path)) > 3
    assert report.data_crc == "ok" and report.summary_crc == "ok"
    chunk = _chunks(path)[2]
    _flip(path, chunk.chunk_start_offset + chunk.chunk_length // 2)
    report = verify(path)
    assert [p.offset for p in report.bad_chunks] == [chunk.chunk_start_offset]
    with open_log(path) as log, pytest.raises(CorruptMcapError, match=f"byte offset {chunk.chunk_start_offset}"):
        log.check_intact()
    with open_log(path) as log, pytest.raises(CorruptMcapError, match="chunk"):
        list(log.messages())  # a damaged chunk is never yielded as messages


def test_damage_outside_the_chunks_is_caught_by_the_data_and_summary_crcs(tmp_path):
    path = tmp_path / "x.mcap"
    _log(path)
    first = _chunks(path)[0]
    _flip(path, first.chunk_start_offset + first.chunk_length + 20)  # inside the message index after chunk 0
    report = verify(path)
    assert not report.bad_chunks and report.data_crc == "mismatch" and not report.ok
    _log(path)
    size = path.stat().st_size
    _flip(path, size - 8 - 29 - 40)  # in the summary section
    assert verify(path).summary_crc == "mismatch"


def test_player_never_publishes_a_message_outside_the_file_time_range(tmp_path):
    """A chunk without CRC (other writers) whose log time got damaged: the stamp is outside the statistics."""
    path = tmp_path / "nocrc.mcap"
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE, enable_crcs=False)
        w.start("ros2", "test")
        schema = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channel = w.register_channel("/t", "cdr", schema)
        for i in range(20):
            w.add_message(channel, 1_000_000 * (i + 1), f"MSG{i:03d}".encode(), 1_000_000 * (i + 1))
        w.finish()
    data = bytearray(path.read_bytes())
    at = data.index(b"MSG007") - 16  # log_time (u64) then publish_time (u64) precede the payload
    data[at:at + 8] = struct.pack("<Q", 1_000_000 * 10**7)  # ten thousand seconds later
    path.write_bytes(bytes(data))
    assert verify(path).ok  # nothing to check: no CRCs at all

    from drill_twin.ros.player import Player, PlayerSettings

    class Node:
        published: list = []

        def get_logger(self):
            return self

        def warn(self, text):
            self.warned = text

        error = info = warn

        def create_publisher(self, *_):
            node = self

            class Pub:
                def publish(self, cdr):
                    node.published.append(bytes(cdr))
            return Pub()

    node = Node()
    player = Player(node, PlayerSettings(file=str(path), rate=1000.0, delay_s=0.0))
    player.run()
    assert len(node.published) == 19 and b"MSG007" not in b"".join(node.published)
    assert player.out_of_range == 1 and "time range" in node.warned


# -- offline memory --------------------------------------------------------------------------------------------------

def _cfg() -> Config:
    return replace_dotted(Config(), {"well.survey": "", "pipe.torque_loss_n_m": 5000.0, **TORSIONAL_MODEL,
                                     "sim.initial_state": "rest"})  # drilling from t = 0: window metrics exist


def test_summary_is_the_same_whether_samples_are_kept_or_not(monkeypatch):
    full = offline.run_offline(_cfg(), 3.0, keep=True)
    none = offline.run_offline(_cfg(), 3.0, keep=False)
    assert len(full.t) == full.n_samples == none.n_samples == 300 and len(none.t) == 0
    assert full.summary() == none.summary()
    w = full.column("w_rad_s")
    assert none.summary()["bit_speed_mean_rad_s"] == pytest.approx(w.mean(), rel=1e-12)
    assert none.summary()["bit_speed_max_rad_s"] == w.max() and none.t_end_s == pytest.approx(3.0)
    monkeypatch.setattr(offline, "KEEP_BYTES", 8 * 23 * 70)  # room for 70 rows: keep every 5th of 300
    thin = offline.run_offline(_cfg(), 3.0)
    assert thin.stride == 5 and len(thin.t) == 60 and np.array_equal(thin.t, full.t[::5])
    assert thin.summary() == full.summary()


@pytest.mark.parametrize("duration, match", [(float("nan"), "finite"), (float("inf"), "finite"), (1e9, "1e\\+06"),
                                             (1e-9, "output period"), (0.0, "finite"), (-1.0, "finite")])
def test_duration_outside_the_range_is_refused_before_allocating(duration, match):
    with pytest.raises(ParameterError, match=match):
        offline.run_offline(_cfg(), duration)


def test_outputs_module_needs_no_rclpy():
    import subprocess
    import sys

    code = "import sys; sys.modules['rclpy'] = None; import drill_twin.outputs, drill_twin.mcap_io.integrity"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={**os.environ})
    assert out.returncode == 0, out.stderr
