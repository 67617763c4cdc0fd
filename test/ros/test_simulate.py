"""`drill-twin simulate`: the topic contract into MCAP, read back by rosbags and mcap; resimulation; CLI errors."""
from __future__ import annotations

import math
import os
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import pytest  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402

from drill_twin.cli import main  # noqa: E402
from drill_twin.config_io import load_config  # noqa: E402
from drill_twin.mcap_io import read_drill_twin_metadata  # noqa: E402
from drill_twin.resimulate import resimulate  # noqa: E402

#: The torsional twin (the WOB imposed, a fixed T_z): the contract of the torsional topics (the drilling ones:
#: test_drilling_topics.py)
SETS = ["--set", "well.survey=", "--set", "pipe.torque_loss_n_m=12000", "--set", "drive.rotary_speed_rpm=90",
        "--set", "sim.initial_state=rest", "--set", "hoist.mode=wob", "--set", "bit.model=seed"]
CONTRACT = {"/bha/lateral_position", "/bha/velocity", "/bit/angular_velocity", "/contact/wrench",
            "/drive/joint_states", "/vibration/state", "/string/joint_states", "/twin/config"}


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "run.mcap"
    assert main(["simulate", *SETS, "--duration", "3", "--out", str(out), "--no-progress"]) == 0
    return out


def _values(msg) -> list[float]:
    """The numeric payload of a contract message, whichever library decoded it."""
    if hasattr(msg, "point"):
        return [msg.point.x, msg.point.y, msg.point.z]
    if hasattr(msg, "twist"):
        return [msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z]
    if hasattr(msg, "vector"):
        return [msg.vector.z]
    if hasattr(msg, "wrench"):
        return [msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z]
    if hasattr(msg, "effort"):
        return list(msg.position) + list(msg.velocity) + list(msg.effort)
    if hasattr(msg, "status"):
        return [float(msg.status[0].level[0] if isinstance(msg.status[0].level, bytes) else msg.status[0].level)]
    if hasattr(msg, "data") and isinstance(msg.data, float):
        return [msg.data]
    return []


def test_rosbags_and_mcap_read_identical_counts_and_values(log):
    with AnyReader([log]) as reader:
        by_rosbags = {}
        for conn, t, raw in reader.messages():
            by_rosbags.setdefault(conn.topic, []).append((t, _values(reader.deserialize(raw, conn.msgtype))))
    by_mcap = {}
    with open(log, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        assert r.get_header().profile == "ros2"
        for schema, channel, message, decoded in r.iter_decoded_messages(log_time_order=True):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert "offered_qos_profiles" in channel.metadata and channel.metadata["topic_type_hash"].startswith(
                "RIHS01_")
            by_mcap.setdefault(channel.topic, []).append((message.log_time, _values(decoded)))
    assert CONTRACT <= set(by_mcap)
    assert {k: len(v) for k, v in by_rosbags.items()} == {k: len(v) for k, v in by_mcap.items()}
    assert len(by_mcap["/bha/lateral_position"]) == 300
    for topic in by_mcap:
        assert by_rosbags[topic] == by_mcap[topic], topic
    for topic, rows in by_mcap.items():
        assert all(math.isfinite(v) for _, vals in rows for v in vals), topic
    stamps = [t for t, _ in by_mcap["/bit/angular_velocity"]]
    assert stamps[0] == 10_000_000 and all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:]))


def test_string_profile_at_its_own_rate(log):
    with AnyReader([log]) as reader:
        conns = [c for c in reader.connections if c.topic == "/string/joint_states"]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    assert len(msgs) == 30  # 10 Hz over 3 s (every 10th state sample)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
    assert all(b - a == 100_000_000 for a, b in zip(stamps, stamps[1:]))
    first, n = msgs[0], load_config().string.elements
    assert list(first.name[:2]) == ["pipe_000", "pipe_001"] and len(first.name) == n
    assert len(first.position) == len(first.velocity) == len(first.effort) == n
    # 0.1 s after the start from rest the speed wave has only reached the upper ~300 m (c = 3176 m/s)
    assert first.velocity[0] > 0.5 and abs(first.velocity[-1]) < 0.01 * first.velocity[0]
    # the fixed T_z (12 kN*m, no survey) is spread evenly: every element's friction is at most 12000/N * 0.35/0.3
    assert max(abs(e) for m in msgs for e in m.effort) <= 12000.0 / n * 0.35 / 0.3 + 1e-9


def test_metadata_record_and_zero_deviation_resimulation(log):
    meta = read_drill_twin_metadata(log)
    assert "pipe:" in meta["config_yaml"] and meta["drill_twin_version"] and meta["origin"] == "offline"
    dev = resimulate(log)
    assert dev.n_samples == 300 and dev.max_relative == 0.0 and dev.origin == "offline" and not dev.warnings
    assert dev.scale["string_speed_rad_s"] > 1.0  # the element speeds were compared too
    assert main(["resimulate", str(log), "--tolerance", "0"]) == 0


def test_unknown_key_and_out_of_range_exit_2(capsys):
    assert main(["simulate", "--set", "bit.wobb_n=3", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bit.wobb_n" in err
    assert main(["simulate", "--set", "well.inclination_deg=95", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "well.inclination_deg" in err and "[0, 90]" in err
