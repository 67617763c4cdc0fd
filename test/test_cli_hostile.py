"""Issue 12 through the installed ``drill-twin`` command: every bad input is one line on stderr and exit 2, never a
traceback, never a file left behind; no output overwrites what it was not asked to; damaged logs are refused.

Each case runs the console script of this venv in a fresh working directory and checks the exit code, the single
stderr line, the absence of a traceback and the directory listing afterwards.
"""
from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

DOMAIN_ID = 200 + os.getpid() % 30  # 200..229: per process, clear of the ROS test modules
CLI = Path(sys.executable).parent / "drill-twin"
SECRET = "root:$y$j9T$SECRETHASH:19000:0:99999:7:::"


def drill_twin(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", sys.prefix)}
    return subprocess.run([str(CLI), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def listing(path: Path) -> dict[str, tuple[int, float]]:
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns) for p in path.rglob("*")}


def assert_one_line_error(out: subprocess.CompletedProcess, rc: int = 2, contains: str = "") -> str:
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == rc, (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    assert len(lines) == 1 and "error:" in lines[0], out.stderr
    assert contains in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A 30-s simulate log (3 chunks), and copies: one byte flipped mid chunk 2, and cut inside chunk 1."""
    from mcap.reader import make_reader

    folder = tmp_path_factory.mktemp("logs")
    out = drill_twin("simulate", "--duration", "30", "--out", "good.mcap", "--no-progress", cwd=folder)
    assert out.returncode == 0, out.stderr
    good = folder / "good.mcap"
    with open(good, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    data = bytearray(good.read_bytes())
    victim = chunks[1]
    data[victim.chunk_start_offset + victim.chunk_length // 2] ^= 0xFF
    (folder / "bad.mcap").write_bytes(bytes(data))
    (folder / "trunc.mcap").write_bytes(good.read_bytes()[:chunks[0].chunk_start_offset + 1000])
    return folder, summary.statistics.message_count, _messages_in(good, victim)


def _messages_in(path: Path, index) -> int:
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    with open(path, "rb") as f:
        f.seek(index.chunk_start_offset + 9)
        chunk = Chunk.read(ReadDataStream(f))
    return sum(isinstance(r, Message) for r in breakup_chunk(chunk))


@pytest.fixture()
def work(tmp_path):
    shutil.copy(Path(__file__).resolve().parents[1] / "config" / "default.yaml", tmp_path / "my.yaml")
    shutil.copy(Path(__file__).resolve().parents[1] / "config" / "wells" / "build_hold_65.csv", tmp_path / "w.csv")
    (tmp_path / "latin1.yaml").write_bytes("bit:\n  wob_n: 1e4  # caf\xe9\n".encode("latin-1"))
    (tmp_path / "shadow").write_text(SECRET + "\ndaemon:*:19000:0:99999:7:::\n")
    return tmp_path


BAD_INPUTS = [
    (["simulate", "--duration", "nan"], "--duration"),
    (["simulate", "--duration", "inf"], "--duration"),
    (["simulate", "--duration", "1e9"], "1e+06"),
    (["simulate", "--duration", "1e-9"], "output period"),
    (["simulate", "--duration", "0", "--out", "a.mcap"], "--duration"),
    (["simulate", "--config", "latin1.yaml", "--duration", "1"], "UTF-8"),
    (["simulate", "--duration", "1", "--csv", "/sys/a.csv"], "--csv"),
    (["simulate", "--duration", "1", "--plots", "/sys/p"], "--plots"),
    (["simulate", "--duration", "1", "--out", "/dev/full"], "not a regular file"),
    (["simulate", "--duration", "1", "--out", "/dev/full", "--force"], "not a regular file"),
    (["simulate", "--duration", "1", "--out", "a.mcap", "--csv", "/sys/a.csv"], "--csv"),
    (["simulate", "--duration", "1", "--out", "a.mcap", "--csv", "a.mcap"], "--csv"),
    (["simulate", "--config", "my.yaml", "--duration", "1", "--out", "my.yaml"], "--out"),
    (["simulate", "--config", "my.yaml", "--duration", "1", "--out", "my.yaml", "--force"], "input"),
    (["simulate", "--duration", "1", "--csv", "my.yaml"], "--force"),
    (["simulate", "--duration", "1", "--set", "well.survey=shadow"], "shadow line 1"),
    (["simulate", "--duration", "1", "--set", "bit.wob_n=-5"], "bit.wob_n"),
    (["torque-drag", "--well", "w.csv", "--wob-n", "5e4", "--bit-torque-n-m", "5e3", "--plot", "x.xyz"], "--plot"),
    (["torque-drag", "--well", "w.csv", "--wob-n", "5e4", "--bit-torque-n-m", "5e3", "--out", "w.csv", "--force"],
     "input"),
    (["torque-drag", "--well", "shadow", "--wob-n", "5e4", "--bit-torque-n-m", "5e3"], "shadow line 1"),
    # checked before the work: a sweep of 100 cells x 600 s would outlast the timeout
    (["sweep", "--x", "rotary_speed_rpm=20:200:20", "--y", "bit.wob_n=10000:100000:10000", "--duration", "600",
      "--out", "/sys/s.csv"], "--out"),
    (["sweep", "--x", "rotary_speed_rpm=20:200:20", "--y", "bit.wob_n=10000:100000:10000", "--duration", "600",
      "--plot", "map.xyz"], "--plot"),
    (["sweep", "--x", "rotary_speed_rpm=20:200:20", "--y", "bit.wob_n=10000:100000:10000", "--duration", "600",
      "--dask", "tcp://127.0.0.1:1", "--dask-timeout", "1"], "--dask"),
    (["sweep", "--x", "rotary_speed_rpm=60", "--y", "bit.wob_n=0:200000:0.001"], "at most"),
    (["sweep", "--x", "rotary_speed_rpm=1:2000:1", "--y", "bit.wob_n=1:2000:1"], "cells"),
    (["sweep", "--x", "rotary_speed_rpm=60", "--y", "bit.wob_n=1e4", "--duration", "nan"], "--duration"),
    (["resimulate", "missing.mcap"], "no such file"),
    (["resimulate", "my.yaml"], "not an MCAP file"),
    (["recover", "my.yaml", "fixed.mcap"], "not an MCAP file"),
]


@pytest.mark.parametrize("args, contains", BAD_INPUTS, ids=[" ".join(a)[:60] for a, _ in BAD_INPUTS])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(work, args, contains):
    before = listing(work)
    line = assert_one_line_error(drill_twin(*args, cwd=work, timeout=90), 2, contains)
    assert SECRET.split(":")[1] not in line and "SECRETHASH" not in line
    assert listing(work) == before  # nothing created, nothing touched (my.yaml, w.csv unchanged)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_existing_output_needs_force_and_is_replaced_whole(work):
    (work / "out.csv").write_text("precious\n")
    assert_one_line_error(drill_twin("simulate", "--duration", "1", "--csv", "out.csv", cwd=work), 2, "--force")
    assert (work / "out.csv").read_text() == "precious\n"
    out = drill_twin("simulate", "--duration", "1", "--csv", "out.csv", "--force", "--out", "o.mcap",
                     "--plots", "figs", cwd=work)
    assert out.returncode == 0, out.stderr
    rows = (work / "out.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,x_m,") and len(rows) == 101  # header + 1 s at 100 Hz
    assert sorted(p.name for p in (work / "figs").iterdir()) == sorted(
        f"build_hold_65_{k}.png" for k in ("bit_speed", "orbit", "phase", "torsion"))
    assert not [p for p in work.rglob("*.partial*")]  # no temporary left
    again = drill_twin("simulate", "--duration", "1", "--plots", "figs", cwd=work)
    assert_one_line_error(again, 2, "--force")


def test_damaged_log_is_refused_by_replay_and_resimulate(logs):
    folder, _, _ = logs
    line = assert_one_line_error(drill_twin("resimulate", "bad.mcap", cwd=folder), 2, "byte offset")
    assert "bad.mcap" in line
    line = assert_one_line_error(drill_twin("replay", "--rate", "50", "bad.mcap", cwd=folder, timeout=60), 2,
                                 "byte offset")
    assert "bad.mcap" in line
    ok = drill_twin("resimulate", "good.mcap", cwd=folder)
    assert ok.returncode == 0 and "PASS" in ok.stdout, ok.stderr


def test_recover_keeps_every_good_chunk_and_never_destroys(logs, tmp_path):
    folder, total, in_bad_chunk = logs
    for name in ("bad.mcap", "trunc.mcap"):
        shutil.copy(folder / name, tmp_path / name)
    out = drill_twin("recover", "bad.mcap", "fixed.mcap", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"kept {total - in_bad_chunk} messages" in out.stdout and 0 < in_bad_chunk < total
    assert "warning:" in out.stderr and "byte offset" in out.stderr and "Traceback" not in out.stderr
    resim = drill_twin("resimulate", "fixed.mcap", cwd=tmp_path)  # the salvaged log is whole and usable
    assert resim.returncode == 0 and "PASS" in resim.stdout, resim.stdout + resim.stderr
    before = listing(tmp_path)
    assert_one_line_error(drill_twin("recover", "bad.mcap", "fixed.mcap", cwd=tmp_path), 2, "--force")
    assert_one_line_error(drill_twin("recover", "bad.mcap", "bad.mcap", "--force", cwd=tmp_path), 2, "input")
    assert_one_line_error(drill_twin("recover", "trunc.mcap", "/dev/full", cwd=tmp_path), 2, "regular file")
    assert_one_line_error(drill_twin("recover", "trunc.mcap", "/dev/full", "--force", cwd=tmp_path), 2,
                          "regular file")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert listing(tmp_path) == before
    nothing = drill_twin("recover", "trunc.mcap", "t.mcap", cwd=tmp_path)  # cut inside the first chunk
    assert_one_line_error(nothing, 1, "no message")
    assert not (tmp_path / "t.mcap").exists()


def test_interrupted_run_leaves_no_partial_file(work):
    """Ctrl-C while simulate streams its MCAP and CSV: exit 130, the temporary files are removed."""
    import signal
    import time

    before = listing(work)
    env = {**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID)}
    proc = subprocess.Popen([str(CLI), "simulate", "--duration", "5000", "--out", "a.mcap", "--csv", "a.csv",
                             "--no-progress"], cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        deadline = time.monotonic() + 300  # an upper bound: a cold numba cache compiles for a minute or more first,
        while not any(p.stat().st_size > 0 for p in work.glob(".a.csv.*")) and time.monotonic() < deadline:
            time.sleep(0.05)  # until the run is streaming into its temporary files (a Ctrl-C inside numba's
        assert any(p.stat().st_size > 0 for p in work.glob(".a.csv.*")), "the run did not start streaming"
        assert list(work.glob(".a.mcap.*")), "the run did not start writing"  # compiler waits)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:  # never leave a 5000-s run behind to load the rest of the suite
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert listing(work) == before
