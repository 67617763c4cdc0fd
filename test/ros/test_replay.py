"""Replay: a recorded log republished byte for byte with its timing (rate 1 and 2), remap, /clock, loop, offset,
QoS from the channel metadata, the rosbag2-written corpus, and the errors of the CLI and the node."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 10 + 2 * (os.getpid() % 5)  # 10..19 (and +1): per process

import argparse  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from drill_twin.commands import replay  # noqa: E402
from drill_twin.mcap_io import TruncatedMcapError, open_log  # noqa: E402
from drill_twin.ros.player import Player, PlayerSettings, qos_from_offers  # noqa: E402
from drill_twin.ros.player_node import PlayerNode  # noqa: E402
from drill_twin.ros.recorder import message_class  # noqa: E402
from drill_twin.ros.recorder_node import RecorderNode  # noqa: E402

from recorder_helpers import (LATCHED, PYTHON, REPO, Ros, contract_message, corpus_dir, subprocess_env,  # noqa: E402
                              wait_until)

TOPIC_A, TOPIC_B, TOPIC_L = "/rec/a", "/rec/b", "/rec/latched"
GAPS_S = (0.030, 0.060, 0.090)  # irregular spacing of the recorded messages
N_MESSAGES = 45


@pytest.fixture(scope="module")
def ros():
    h = Ros(DOMAIN_ID)
    yield h
    h.shutdown()


@pytest.fixture(scope="module")
def log_path(ros, tmp_path_factory) -> Path:
    """Record /rec/a (PointStamped) and /rec/b (String) alternately with gaps of 30, 60 and 90 ms, and a latched
    String, with the recorder node."""
    path = tmp_path_factory.mktemp("replay") / "recorded.mcap"
    pubs = {TOPIC_A: ros.probe.create_publisher(PointStamped, TOPIC_A, 10),
            TOPIC_B: ros.probe.create_publisher(String, TOPIC_B, 10)}
    latched = ros.probe.create_publisher(String, TOPIC_L, LATCHED)
    latched.publish(String(data="latched configuration"))
    rec = ros.add(RecorderNode(context=ros.context, namespace="/rec",
                               parameter_overrides=[Parameter("output", value=str(path))]))
    try:
        assert wait_until(lambda: {TOPIC_A, TOPIC_B, TOPIC_L} <= set(rec.recorder.channels), 6.0)
        assert wait_until(lambda: all(p.get_subscription_count() for p in pubs.values()), 3.0)
        t = time.monotonic()
        for i in range(N_MESSAGES):
            topic = (TOPIC_A, TOPIC_B)[i % 2]
            pubs[topic].publish(contract_message(PointStamped if topic == TOPIC_A else String, i))
            t += GAPS_S[i % 3]
            time.sleep(max(0.0, t - time.monotonic()))
        assert wait_until(lambda: sum(rec.recorder.counts().values()) == N_MESSAGES + 1, 3.0), rec.recorder.counts()
    finally:
        rec.finish()
        ros.remove(rec)
    return path


def logged(path: Path, topics=None) -> list:
    with open_log(path) as log:
        return list(log.messages(topics))


class Receiver:
    """Raw subscriptions recording (topic, bytes, DDS reception time [ns], source time [ns]) of every message."""

    def __init__(self, ros: Ros, topics: dict[str, type], qos: QoSProfile | None = None) -> None:
        self.ros = ros
        self.items: list[tuple[str, bytes, int, int]] = []
        self._lock = threading.Lock()
        qos = qos or QoSProfile(depth=1000)
        self.subs = [ros.probe.create_subscription(t, name, self._cb(name), qos, raw=True)
                     for name, t in topics.items()]

    def _cb(self, topic: str):
        def cb(raw: bytes, info) -> None:
            with self._lock:
                self.items.append((topic, raw, info["received_timestamp"], info["source_timestamp"]))
        return cb

    def in_order(self) -> list[tuple[str, bytes, int, int]]:
        with self._lock:
            return sorted(self.items, key=lambda item: item[2])

    def close(self) -> None:
        for sub in self.subs:
            self.ros.destroy_subscription(sub)


def play(ros: Ros, receiver_topics: dict[str, type] | None, expect: int | None, **settings):
    """Play with a PlayerNode in the harness executor; wait for ``expect`` messages at the receiver."""
    receiver = Receiver(ros, receiver_topics) if receiver_topics else None
    node = ros.add(PlayerNode(PlayerSettings(delay_s=0.3, **settings), context=ros.context))
    try:
        node.player.start()
        assert node.player.done.wait(30.0)
        if receiver is not None and expect is not None:
            wait_until(lambda: len(receiver.items) >= expect, 3.0)
        time.sleep(0.05)
    finally:
        node.player.stop()
        ros.remove(node)
        if receiver is not None:
            receiver.close()
    return node.player, receiver


def intervals(times_ns: list[int]) -> list[float]:
    return [(b - a) / 1e9 for a, b in zip(times_ns, times_ns[1:])]


# -- timing and content ----------------------------------------------------------------------------------------------

def check_timing(log_path, rate, ros, tmp_path):
    """Play with ``drill-twin replay`` in its own process (as deployed: no other Python thread competes with the
    playback thread for the GIL) and receive here, with the DDS reception stamps."""
    original = logged(log_path, [TOPIC_A, TOPIC_B])
    receiver = Receiver(ros, {TOPIC_A: PointStamped, TOPIC_B: String})
    env = subprocess_env(DOMAIN_ID)
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    try:
        proc = subprocess.run([PYTHON, "-m", "drill_twin.cli", "replay", str(log_path), "--rate", str(rate),
                               "--wait-for-subscribers", "--delay", "0.3", "--topics", TOPIC_A, TOPIC_B], env=env, cwd=REPO,
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        wait_until(lambda: len(receiver.items) >= len(original), 3.0)
        got = receiver.in_order()
    finally:
        receiver.close()
    # Same bytes, same order. Between processes Fast DDS pads a payload to a multiple of 4 bytes with zeros (the
    # log was recorded in-process, unpadded): compare up to that padding.
    assert [(t, raw) for t, raw, *_ in got] == [(m.topic, m.cdr + bytes(-len(m.cdr) % 4)) for m in original]
    want = [d / rate for d in intervals([m.log_time_ns for m in original])]
    sent = relative_errors(intervals([src for *_, src in got]), want)  # source stamps: when the player sent
    received = relative_errors(intervals([rx for _, _, rx, _ in got]), want)  # plus delivery jitter here
    print(f"rate {rate:g}, {len(want)} intervals of {min(want) * 1e3:.1f}-{max(want) * 1e3:.1f} ms, error median/max: "
          f"sent {statistics.median(sent):.1%}/{max(sent):.1%}, received {statistics.median(received):.1%}/"
          f"{max(received):.1%}; {proc.stdout.strip()}")
    # The player sends at absolute deadlines (log offset / rate from the first message): a message delayed by the
    # scheduler of a loaded machine does not delay the next one. So every send is checked against its deadline, in
    # ms, not per interval (4 ms late on a 14-ms interval is 26 %: the interval errors printed above have a median of
    # 0.1 % on a quiet machine, 15 % in a clean-clone run with the cores oversubscribed three times, where the
    # worst send was still 19.5 ms late), the typical send by its median and the worst by a bound.
    # (the received spacing adds this process's own scheduling, which is not the player's: printed above, and its
    # rate checked below; its median was 7 % with a busy loop per core)
    t_log0, t_src0 = original[0].log_time_ns, got[0][3]
    late = [abs((src - t_src0) - (m.log_time_ns - t_log0) / rate) / 1e9 for m, (*_, src) in zip(original, got)]
    worst = max(range(len(late)), key=late.__getitem__)
    assert statistics.median(late) < 0.010, f"the median send is {statistics.median(late) * 1e3:.1f} ms off"
    assert late[worst] < 0.025, f"message {worst} sent {late[worst] * 1e3:.1f} ms off its deadline"
    # Received here at the same rate: each reception's offset from its deadline, compared between the first and the
    # last quarter by their medians. Not the first-to-last span: one delivery delayed by this process's scheduling
    # (27 ms, once, in a clean-clone CI run) moves an endpoint, not the rate, and a median ignores it.
    offset = [(rx - got[0][2]) / 1e9 - (m.log_time_ns - t_log0) / rate / 1e9 for m, (_, _, rx, _) in zip(original, got)]
    quarter = max(len(offset) // 4, 1)
    drift = statistics.median(offset[-quarter:]) - statistics.median(offset[:quarter])
    assert abs(drift) < 0.02 * sum(want), f"received {drift * 1e3:+.1f} ms off the log's spacing over {sum(want):.2f} s"


def relative_errors(have: list[float], want: list[float]) -> list[float]:
    return [abs(h - w) / w for h, w in zip(have, want)]


def test_same_bytes_in_order_with_the_original_spacing(ros, log_path, tmp_path):
    check_timing(log_path, 1.0, ros, tmp_path)


def test_rate_two_halves_the_spacing(ros, log_path, tmp_path):
    check_timing(log_path, 2.0, ros, tmp_path)


def test_in_process_player_sends_the_same_bytes_in_order(ros, log_path):
    original = logged(log_path, [TOPIC_A, TOPIC_B])
    player, rx = play(ros, {TOPIC_A: PointStamped, TOPIC_B: String}, len(original), file=str(log_path), rate=4.0,
                      topics=(TOPIC_A, TOPIC_B))
    assert [(t, raw) for t, raw, *_ in rx.in_order()] == [(m.topic, m.cdr) for m in original]
    assert player.published == {TOPIC_A: len(logged(log_path, [TOPIC_A])), TOPIC_B: len(logged(log_path, [TOPIC_B]))}


def test_remap(ros, log_path):
    n_a = len(logged(log_path, [TOPIC_A]))
    receiver = Receiver(ros, {"/renamed/a": PointStamped, TOPIC_A: PointStamped})
    try:
        player, _ = play(ros, None, None, file=str(log_path), rate=4.0, remap=(f"{TOPIC_A}:=/renamed/a",))
        wait_until(lambda: len(receiver.items) >= n_a, 3.0)
    finally:
        receiver.close()
    assert [t for t, *_ in receiver.items] == ["/renamed/a"] * n_a
    assert player.published[TOPIC_A] == n_a


def test_clock_follows_the_log_and_sim_time_listeners_follow_it(ros, log_path):
    first, last = logged(log_path)[0].log_time_ns, logged(log_path)[-1].log_time_ns
    clocks: list[int] = []
    sub = ros.probe.create_subscription(Clock, "/clock", lambda m: clocks.append(
        m.clock.sec * 1_000_000_000 + m.clock.nanosec), 100)
    listener = ros.add(Node("sim_time_listener", context=ros.context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)]))
    try:
        play(ros, None, None, file=str(log_path), rate=2.0, clock=True, clock_rate_hz=100.0)
        wait_until(lambda: clocks and clocks[-1] >= last - 20e6, 2.0)
        now = listener.get_clock().now().nanoseconds
    finally:
        ros.destroy_subscription(sub)
        ros.remove(listener)
    assert clocks == sorted(clocks) and clocks[0] == first
    assert last - 20e6 <= clocks[-1] <= last  # player time reached the end of the log
    duration_s = (last - first) / 1e9
    assert len(clocks) == pytest.approx(duration_s / 2.0 * 100.0, rel=0.25)  # 100 Hz of wall time at rate 2
    assert first <= now <= last  # a use_sim_time node runs on the log's time


def test_loop_and_start_offset(ros, log_path):
    messages = logged(log_path)
    player, _ = play(ros, None, None, file=str(log_path), rate=20.0, loop=False,
                     start_offset_s=(messages[-1].log_time_ns - messages[0].log_time_ns) / 2e9)
    half = sum(1 for m in messages if m.log_time_ns >= (messages[0].log_time_ns + messages[-1].log_time_ns) // 2)
    assert sum(player.published.values()) == pytest.approx(half, abs=1)
    node = ros.add(PlayerNode(PlayerSettings(file=str(log_path), rate=20.0, loop=True, delay_s=0.0),
                              context=ros.context))
    try:
        node.player.start()
        assert wait_until(lambda: node.player.loops >= 2, 5.0)
    finally:
        node.player.stop()
        ros.remove(node)
    assert sum(node.player.published.values()) >= 2 * len(messages)


def test_publisher_qos_comes_from_offered_qos_profiles(ros, log_path):
    """The latched topic is replayed transient-local: a subscriber that joins after playback still gets it."""
    play(ros, None, None, file=str(log_path), rate=10.0, topics=(TOPIC_L,))
    node = ros.add(PlayerNode(PlayerSettings(file=str(log_path), rate=10.0, topics=(TOPIC_L,), delay_s=0.0),
                              context=ros.context))
    late = None
    try:
        node.player.start()
        assert node.player.done.wait(5.0)
        late = Receiver(ros, {TOPIC_L: String}, QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        assert wait_until(lambda: late.items, 3.0), "latched message not delivered to a late joiner"
    finally:
        if late is not None:
            late.close()
        node.player.stop()
        ros.remove(node)


def test_qos_from_offers_parses_both_enum_forms():
    old = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 2147483647\n"
           "    nsec: 4294967295\n  liveliness: 1\n  avoid_ros_namespace_conventions: false")
    q = qos_from_offers(old)
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 10)
    new = "- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile"
    q = qos_from_offers(new)
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, 5)
    assert qos_from_offers(new, 100).depth == 100  # volatile: at least queue_depth
    assert qos_from_offers(old, 100).depth == 10  # transient-local: the recorded depth (late joiners get that)
    mixed = old + "\n" + new
    assert qos_from_offers(mixed).reliability == ReliabilityPolicy.BEST_EFFORT
    for junk in ("", "[]", "{not: [yaml", "- 1\n- 2"):
        q = qos_from_offers(junk)
        assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10)


# -- the rosbag2-written corpus --------------------------------------------------------------------------------------

def installed(type_name: str) -> bool:
    try:
        message_class(type_name)
        return True
    except LookupError:
        return False


@pytest.mark.parametrize("name", ["cdr_test_0.mcap", "talker.mcap", "test_bag_for_seek_0.mcap",
                                  "topics_and_services.mcap"])
def test_corpus_file_plays(ros, name, capfd):
    path = corpus_dir() / name
    assert path.is_file(), f"corpus file missing: {path}"
    with open_log(path) as log:
        channels = list(log.channels.values())
    expected = sum(c.message_count for c in channels if installed(c.type_name))
    unknown = {c.type_name for c in channels if not installed(c.type_name)}
    player, _ = play(ros, None, None, file=str(path), rate=20.0)
    assert not player.error and player.loops == 1
    assert sum(player.published.values()) == expected
    assert set(player.skipped_types) == unknown
    err = capfd.readouterr().err
    for type_name in unknown:
        assert err.count(f"skipping the topics of type {type_name}:") == 1, err


def test_corpus_has_every_file():
    assert {p.name for p in corpus_dir().glob("*.mcap")} >= {"cdr_test_0.mcap", "talker.mcap",
                                                             "test_bag_for_seek_0.mcap", "topics_and_services.mcap"}


def test_corpus_bytes_reach_a_subscriber(ros):
    path = corpus_dir() / "talker.mcap"
    original = logged(path, ["/topic"])
    _, rx = play(ros, {"/topic": String}, len(original), file=str(path), rate=20.0, topics=("/topic",))
    assert [raw for _, raw, *_ in rx.in_order()] == [m.cdr for m in original]


# -- errors ----------------------------------------------------------------------------------------------------------

def bad_files(tmp_path: Path, log_path: Path) -> dict[str, tuple[Path, str]]:
    text = tmp_path / "notes.mcap"
    text.write_text("not a log\n")
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(log_path.read_bytes()[:2000])
    return {"missing": (tmp_path / "absent.mcap", "no such file"), "not_mcap": (text, "not an MCAP file"),
            "truncated": (truncated, "drill-twin recover")}


def replay_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="drill-twin")
    replay.register(parser.add_subparsers(dest="command"))
    return parser.parse_args(["replay", *argv])


@pytest.mark.parametrize("case", ["missing", "not_mcap", "truncated"])
def test_cli_run_gives_one_line_and_exit_code_2(case, tmp_path, log_path, capsys):
    path, words = bad_files(tmp_path, log_path)[case]
    assert replay.run(replay_args(str(path))) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drill-twin replay: error:") and words in err
    assert "Traceback" not in err


def test_cli_rejects_bad_options(log_path, capsys):
    assert replay.run(replay_args(str(log_path), "--rate", "0")) == 2
    assert "rate" in capsys.readouterr().err


def test_player_raises_the_typed_error(ros, tmp_path, log_path):
    path, _ = bad_files(tmp_path, log_path)["truncated"]
    with pytest.raises(TruncatedMcapError):
        Player(ros.probe, PlayerSettings(file=str(path)))


def test_player_node_exits_2_without_traceback(tmp_path, log_path):
    path, _ = bad_files(tmp_path, log_path)["truncated"]
    env = subprocess_env(DOMAIN_ID)
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    proc = subprocess.run([PYTHON, "-m", "drill_twin.ros.player_node", "--ros-args", "-p", f"file:={path}"],
                          env=env, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "[FATAL]" in lines[0] and "drill-twin recover" in lines[0], proc.stderr


def test_cli_plays_a_log(tmp_path, log_path, capsys):
    """The verb end to end (own Context, own domain from ROS_DOMAIN_ID), fast."""
    copy = tmp_path / "copy.mcap"
    shutil.copy(log_path, copy)
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID + 1)
    try:
        assert replay.run(replay_args(str(copy), "--rate", "20", "--delay", "0")) == 0
    finally:
        del os.environ["ROS_DOMAIN_ID"]
    assert capsys.readouterr().out.startswith(f"played {N_MESSAGES + 1} messages on 3 topics")


# -- waiting for subscribers -----------------------------------------------------------------------------------------

class _Lines:
    """A logger stand-in that keeps (level, text) of every line."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def __getattr__(self, level: str):
        return lambda text, **_: self.lines.append((level, text))


def test_wait_for_subscribers_waits_only_for_topics_with_messages_and_times_out(ros, tmp_path):
    """A log with a channel but no message on it (a cmd/* that nobody published) and a topic nobody subscribes to
    (/diagnostics): the wait names the two topics with messages, ends when the one the test subscribes to is
    matched plus the timeout for the other, warns naming it, and plays."""
    from drill_twin.mcap_io import McapLogWriter

    path = tmp_path / "sparse.mcap"
    a, empty, diag = "/w/a", "/w/cmd/empty", "/w/diagnostics"
    with McapLogWriter(path) as out:
        out.add_channel(empty, "std_msgs/msg/String")
        for i in range(3):
            out.write_message(a, String(data=f"a{i}"), 1_000_000_000 + i * 10_000_000)
            out.write_message(diag, String(data=f"d{i}"), 1_000_000_000 + i * 10_000_000 + 1)
    receiver = Receiver(ros, {a: String})
    node = ros.add(PlayerNode(PlayerSettings(file=str(path), wait_for_subscribers=True, wait_timeout_s=1.5,
                                             delay_s=0.1), context=ros.context))
    lines = node.player._logger = _Lines()  # the player logs through this from now on
    try:
        assert node.player.without_subscriber() in ([a, diag], [diag])  # never the channel without messages
        t0 = time.monotonic()
        node.player.start()
        assert node.player.done.wait(30.0)
        waited = time.monotonic() - t0
        assert wait_until(lambda: len(receiver.items) == 3, 3.0), receiver.items
    finally:
        node.player.stop()
        ros.remove(node)
        receiver.close()
    print(f"waited {waited:.2f} s: {lines.lines}")
    first = next(text for level, text in lines.lines if "waiting up to 1.5 s" in text)
    assert diag in first and empty not in first, first
    warn = [text for level, text in lines.lines if level == "warn"]
    assert len(warn) == 1 and diag in warn[0] and a not in warn[0] and "playing anyway" in warn[0], lines.lines
    assert 1.5 <= waited < 1.5 + 10.0
    assert node.player.published == {a: 3, diag: 3, empty: 0}


def test_replay_cli_takes_the_wait_timeout(tmp_path):
    args = argparse.Namespace(file="x.mcap", rate=1.0, loop=False, topics=[], remap=[], clock=None, start_offset=0.0,
                              queue_depth=100, wait_for_subscribers=True, wait_timeout=2.5, delay=0.5)
    settings = replay.settings_from_args(args)
    assert settings.wait_for_subscribers and settings.wait_timeout_s == 2.5
    args.wait_timeout = -1.0
    with pytest.raises(ValueError, match="wait_timeout_s"):
        replay.settings_from_args(args)
