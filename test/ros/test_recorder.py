"""recorder_node: a recorded session read back by rosbags and mcap, QoS adaptation, discovery, splitting, faults,
SIGKILL + recovery, and (if it runs) the twin's sim_node recorded with setpoint changes."""
from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before rclpy is initialised anywhere
DOMAIN_ID = 1 + os.getpid() % 9  # 1..9: per process, so concurrent runs on one machine do not meet

import itertools  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import yaml  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402

from drill_twin.mcap_io import TruncatedMcapError, format_type_hash, message_definition, open_log, recover  # noqa
from drill_twin.ros.recorder import RecorderSettings, adapt_qos, resolve_output, validate  # noqa: E402
from drill_twin.ros.recorder_node import RecorderNode  # noqa: E402

from recorder_helpers import (LATCHED, PYTHON, REPO, PacedPublisher, Ros, contract_message, plain,  # noqa: E402
                              read_with_mcap, read_with_rosbags, subprocess_env, wait_until)

NS = "/rig"
PACED = {"/rig/bha/lateral_position": PointStamped, "/rig/drive/joint_states": JointState,
         "/diagnostics": DiagnosticArray, "/rig/cmd/wob": Float64}
CONFIG = "/rig/twin/config"
LATE = "/rig/late/topic"
OUTSIDE = "/other/not_recorded"
RATE_HZ = 100.0
# Publisher history for recorder subprocesses: after a SIGKILL on this host, delivery to a freshly started process
# was seen to stall for 1.5-2.7 s although both sides had matched; keep-last 10 then loses the first messages on
# the publisher's side. A deeper history lets reliable retransmission deliver them (the recorder keeps up).
SUBPROCESS_QOS = 1000


def params(**values) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


@pytest.fixture(scope="module")
def ros():
    h = Ros(DOMAIN_ID)
    yield h
    h.shutdown()


@dataclass
class Session:
    path: Path
    report: object
    published: dict[str, int]
    sent: dict[str, list[int]]
    latch_sent_ns: int
    discovery_s: float
    hashes: dict[str, str]


@pytest.fixture(scope="module")
def session(ros, tmp_path_factory) -> Session:
    """Latched config published first, then the recorder, then 2 s of 100 Hz traffic, a topic that appears late,
    a topic outside the namespace, a second config; the recorder is stopped once it has everything."""
    path = tmp_path_factory.mktemp("session") / "session.mcap"
    config_pub = ros.probe.create_publisher(String, CONFIG, LATCHED)
    config_pub.publish(contract_message(String, 0))
    latch_sent_ns = time.time_ns()
    time.sleep(0.5)  # long gone when the recorder starts: only transient-local durability can deliver it
    outside = ros.probe.create_publisher(Float64, OUTSIDE, 10)
    paced = PacedPublisher(ros.probe, PACED, RATE_HZ)
    rec = ros.add(RecorderNode(context=ros.context, namespace=NS, parameter_overrides=params(output=str(path))))
    try:
        assert wait_until(lambda: set(PACED) | {CONFIG} <= set(rec.recorder.channels), 6.0), rec.recorder.channels
        assert wait_until(lambda: rec.recorder.counts().get(CONFIG) == 1, 3.0), "latched config not captured"
        assert paced.wait_matched()
        paced.start(duration_s=2.0)
        time.sleep(0.3)
        late = ros.probe.create_publisher(Float64, LATE, 10)
        t_late = time.monotonic()
        assert wait_until(lambda: LATE in rec.recorder.channels, 5.0), "late topic never discovered"
        discovery_s = time.monotonic() - t_late
        wait_until(lambda: late.get_subscription_count() > 0, 3.0)
        for i in range(20):
            late.publish(contract_message(Float64, i))
            outside.publish(Float64(data=float(i)))
            time.sleep(0.01)
        config_pub.publish(contract_message(String, 1))
        paced.join()
        published = {**paced.counts(), CONFIG: 2, LATE: 20}
        assert wait_until(lambda: rec.recorder.counts() == published, 5.0), (rec.recorder.counts(), published)
        hashes = {t: format_type_hash(ros.probe.get_publishers_info_by_topic(t)[0].topic_type_hash)
                  for t in published}
    finally:
        report = rec.finish()
        ros.remove(rec)
    return Session(path, report, published, paced.sent, latch_sent_ns, discovery_s, hashes)


# -- the recorded session ------------------------------------------------------------------------------------------

def test_every_topic_has_the_published_count(session):
    with open_log(session.path, validate_crcs=True) as log:
        assert {c.topic: c.message_count for c in log.channels.values()} == session.published
    assert session.report.written == session.published and not session.report.error
    assert session.report.summary_line().startswith(f"recorded {sum(session.published.values())} messages on "
                                                    f"{len(session.published)} topics into {session.path}")


def test_rosbags_and_mcap_read_the_file_identically(session):
    by_mcap = read_with_mcap(session.path)  # CRCs validated
    by_rosbags = read_with_rosbags(session.path)
    assert [(t, lt, raw) for t, lt, _, raw, _ in by_mcap] == [(t, lt, raw) for t, lt, raw, _ in by_rosbags]
    assert [plain(d) for *_, d in by_mcap] == [plain(d) for *_, d in by_rosbags]
    for topic, count in session.published.items():
        values = [plain(d) for t, *_, d in by_mcap if t == topic]
        assert len(values) == count
        if topic in PACED:  # in publishing order, value for value
            assert values == [plain(contract_message(PACED[topic], k)) for k in range(count)]
    config = [d.data for t, *_, d in by_mcap if t == CONFIG]
    assert config == [contract_message(String, 0).data, contract_message(String, 1).data]


def test_latched_config_published_before_the_recorder_is_captured(session):
    with open_log(session.path) as log:
        channel = next(c for c in log.channels.values() if c.topic == CONFIG)
        first = next(log.messages([CONFIG]))
    assert yaml.safe_load(channel.offered_qos_profiles)[0]["durability"] == "transient_local"
    assert abs(first.publish_time_ns - session.latch_sent_ns) < 50e6  # source timestamp: when it was latched
    assert first.log_time_ns - first.publish_time_ns > 0.3e9  # received when the recorder subscribed, later


def test_schema_of_point_stamped_is_rosbag2s_byte_for_byte(session):
    with open(session.path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    schema = schemas["geometry_msgs/msg/PointStamped"]
    assert schema.encoding == "ros2msg"
    assert schema.data == message_definition("geometry_msgs/msg/PointStamped").data
    sep = b"\n" + b"=" * 80 + b"\nMSG: "
    assert [part.split(b"\n", 1)[0] for part in schema.data.split(sep)[1:]] == [
        b"geometry_msgs/Point", b"std_msgs/Header", b"builtin_interfaces/Time"]
    assert all(schemas[n].data == message_definition(n).data for n in schemas)


def test_channel_metadata_comes_from_the_publishers(session):
    with open(session.path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata_names = [m.name for m in reader.iter_metadata()]
    assert "rosbag2" not in metadata_names
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"] == session.hashes[channel.topic]
        offers = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert len(offers) == 1 and offers[0]["reliability"] == "reliable"
        assert offers[0]["durability"] == ("transient_local" if channel.topic == CONFIG else "volatile")


def test_log_time_is_reception_and_publish_time_the_source_stamp(session):
    for topic, log_ns, pub_ns, _, _ in read_with_mcap(session.path):
        if topic not in PACED:
            continue
        assert 0 <= log_ns - pub_ns < 100e6  # received within 100 ms of sending, same host clock
    pub_times = [p for t, _, p, _, _ in read_with_mcap(session.path) if t == "/rig/cmd/wob"]
    sent = session.sent["/rig/cmd/wob"]
    assert max(abs(p - s) for p, s in zip(pub_times, sent)) < 20e6  # source stamp ~ our own clock at publish


def test_topics_appearing_later_are_discovered_and_namespace_rules(session):
    print(f"late topic recorded {session.discovery_s:.2f} s after its publisher appeared")
    assert session.discovery_s < 3.0  # 1 s graph polling plus discovery propagation
    with open_log(session.path) as log:
        topics = set(log.topics)
    assert LATE in topics and "/diagnostics" in topics
    assert OUTSIDE not in topics and "/rosout" not in topics  # outside the recorder's namespace /rig


# -- selection and QoS rules (no traffic) ----------------------------------------------------------------------------

def test_selection_rules(ros, tmp_path):
    rec = RecorderNode(context=ros.context, namespace="/rig", parameter_overrides=params(
        output=str(tmp_path) + "/", topics=["cmd/wob", "/other/listed", "/rig/_hidden_listed"],
        topic_regex="^/sensors/", exclude_regex="wob$"))
    try:
        r = rec.recorder
        assert r.wanted("/other/listed") and r.wanted("/rig/_hidden_listed") and r.wanted("/sensors/x")
        assert not r.wanted("/rig/cmd/wob")  # listed, but exclude_regex wins
        assert not r.wanted("/rig/bha/lateral_position")  # explicit list + regex: nothing else
        assert Path(r.output.files[0]).name.startswith("drill_twin_")
    finally:
        rec.destroy_node()
    default = RecorderNode(context=ros.context, namespace="/rig", parameter_overrides=params(output=str(tmp_path)))
    try:
        r = default.recorder
        assert r.wanted("/rig/a/b") and r.wanted("/clock") and r.wanted("/diagnostics")
        assert not r.wanted("/rigx/a") and not r.wanted("/rosout") and not r.wanted("/rig/_private/x")
    finally:
        default.destroy_node()
    with pytest.raises(ValueError, match="topic_regex"):
        validate(RecorderSettings(topic_regex="(unclosed"))
    assert resolve_output("/x/run.mcap") == Path("/x/run.mcap")


def test_qos_adaptation_follows_rosbag2():
    from rclpy.qos import DurabilityPolicy as D, QoSProfile, ReliabilityPolicy as R

    rel_tl = QoSProfile(depth=1, reliability=R.RELIABLE, durability=D.TRANSIENT_LOCAL)
    be_vol = QoSProfile(depth=1, reliability=R.BEST_EFFORT, durability=D.VOLATILE)
    q = adapt_qos([rel_tl, rel_tl], 500)
    assert (q.reliability, q.durability, q.depth) == (R.RELIABLE, D.TRANSIENT_LOCAL, 500)
    q = adapt_qos([rel_tl, be_vol], 500)
    assert (q.reliability, q.durability) == (R.BEST_EFFORT, D.VOLATILE)


def test_log_time_follows_sim_time(ros, tmp_path):
    from rosgraph_msgs.msg import Clock

    path = tmp_path / "sim.mcap"
    clock = ros.probe.create_publisher(Clock, "/clock", 10)
    data = ros.probe.create_publisher(Float64, "/sim/x", 10)
    rec = ros.add(RecorderNode(context=ros.context, namespace="/sim", parameter_overrides=params(
        output=str(path), use_sim_time=True)))
    try:
        assert wait_until(lambda: {"/clock", "/sim/x"} <= set(rec.recorder.channels), 6.0)
        wait_until(lambda: data.get_subscription_count() and clock.get_subscription_count(), 3.0)
        for k in range(5):
            stamp = Clock()
            stamp.clock.sec = 1000 + k
            clock.publish(stamp)
            assert wait_until(lambda: rec.get_clock().now().nanoseconds == (1000 + k) * 10**9, 2.0)
            data.publish(Float64(data=float(k)))
            assert wait_until(lambda: rec.recorder.counts().get("/sim/x") == k + 1, 2.0)
    finally:
        rec.finish()
        ros.remove(rec)
        ros.destroy_publisher(clock)
    got = [(lt, pt) for t, lt, pt, _, _ in read_with_mcap(path) if t == "/sim/x"]
    assert [lt for lt, _ in got] == [(1000 + k) * 10**9 for k in range(5)]  # log time: the node's sim clock
    assert all(abs(pt - time.time_ns()) < 60e9 for _, pt in got)  # publish time: the sender's wall clock


def test_sigterm_finishes_the_file_and_logs_the_counts(ros, tmp_path):
    path = tmp_path / "term.mcap"
    ns = unique_namespace("term")  # a killed recorder stays in the graph until its lease ends
    topics = {f"{ns}/drive/joint_states": JointState, f"{ns}/bha/lateral_position": PointStamped}
    proc = start_recorder(tmp_path, ns, output=path)
    paced = PacedPublisher(ros.probe, topics, RATE_HZ, qos=SUBPROCESS_QOS)
    try:
        assert paced.wait_matched(15.0), "recorder subprocess did not subscribe"
        paced.start(duration_s=1.0)
        paced.join()
        time.sleep(0.3)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    with open_log(path, validate_crcs=True) as log:
        counts = {c.topic: c.message_count for c in log.channels.values()}
    assert {t: counts[t] for t in topics} == paced.counts()
    assert f"recorded {sum(counts.values())} messages on {len(counts)} topics into {path}" in err


# -- splitting -----------------------------------------------------------------------------------------------------

def test_split_by_duration_and_by_size(ros, tmp_path):
    topics = {"/split/bha/lateral_position": PointStamped, "/split/drive/joint_states": JointState}
    by_time = ros.add(RecorderNode(context=ros.context, namespace="/split", parameter_overrides=params(
        output=str(tmp_path / "dur.mcap"), max_duration_s=0.5)))
    by_size = ros.add(RecorderNode(context=ros.context, namespace="/split", parameter_overrides=params(
        output=str(tmp_path / "size.mcap"), max_file_size_mb=0.02, compression="none", chunk_size=4096,
        flush_interval_s=0.1)))
    paced = PacedPublisher(ros.probe, topics, RATE_HZ)
    try:
        for rec in (by_time, by_size):
            assert wait_until(lambda: set(topics) <= set(rec.recorder.channels), 6.0)
        assert paced.wait_matched()
        paced.start(duration_s=2.0)
        paced.join()
        for rec in (by_time, by_size):
            assert wait_until(lambda: {t: rec.recorder.counts()[t] for t in topics} == paced.counts(), 5.0)
    finally:
        reports = [by_time.finish(), by_size.finish()]
        ros.remove(by_time)
        ros.remove(by_size)
    for report, stem in zip(reports, ("dur", "size")):
        assert [Path(f).name for f in report.files] == [f"{stem}_{i}.mcap" for i in range(len(report.files))]
        assert len(report.files) >= 3, report.files
        total = {t: 0 for t in topics}
        for f in report.files:
            with open_log(f, validate_crcs=True) as log:
                assert set(topics) <= set(log.topics)  # every file registers every channel
                for c in log.channels.values():
                    if c.topic in topics:
                        total[c.topic] += c.message_count
                first, last = log.time_range_ns
            assert len(read_with_rosbags(Path(f))) == sum(c.message_count for c in log.channels.values())
            if stem == "dur":
                assert last - first < 0.5e9
            else:
                assert 0.5 * 0.02e6 < os.path.getsize(f) <= 0.02e6 or f == report.files[-1], os.path.getsize(f)
        assert total == paced.counts()


# -- faults --------------------------------------------------------------------------------------------------------

def unwritable_dir(tmp_path: Path) -> Path:
    """A directory this process cannot create files in (chmod, or sysfs when running as root)."""
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    for candidate in (locked, Path("/sys")):
        try:
            (candidate / "drill_twin_probe.mcap").open("wb").close()
        except PermissionError:
            return candidate
        except OSError:
            continue
        (candidate / "drill_twin_probe.mcap").unlink()
    pytest.skip("no directory without write permission on this machine")


def test_permission_error_is_logged_and_the_node_stays_up(ros, tmp_path, capfd):
    target = unwritable_dir(tmp_path) / "run.mcap"
    rec = ros.add(RecorderNode(context=ros.context, namespace="/perm", parameter_overrides=params(output=str(target))))
    try:
        assert "Permission denied" in rec.recorder.output.error
        rec.recorder.discover()  # still usable, records nothing
        time.sleep(0.2)
        assert rec.context.ok()
    finally:
        report = rec.finish()
        ros.remove(rec)
    assert report.files == () and "Permission denied" in report.error
    err = capfd.readouterr().err
    assert "[ERROR]" in err and f"cannot create {target}" in err


def test_an_output_under_a_regular_file_names_the_file_that_is_in_the_way(ros, tmp_path, capfd):
    (tmp_path / "notadir").write_text("a file")
    target = tmp_path / "notadir" / "x.mcap"
    rec = ros.add(RecorderNode(context=ros.context, namespace="/notadir",
                               parameter_overrides=params(output=str(target))))
    try:
        assert rec.recorder.output.error == f"cannot create {target}: {tmp_path / 'notadir'} exists and is not a " \
                                            "directory"
    finally:
        rec.finish()
        ros.remove(rec)
    assert (tmp_path / "notadir").read_text() == "a file"


_namespaces = itertools.count()


def unique_namespace(base: str) -> str:
    return f"/{base}_{os.getpid()}_{next(_namespaces)}"


def start_recorder(tmp_path: Path, namespace: str, prefix: list[str] | None = None, **values) -> subprocess.Popen:
    args = [PYTHON, "-m", "drill_twin.ros.recorder_node", "--ros-args", "-r", f"__ns:={namespace}"]
    for k, v in values.items():
        args += ["-p", f"{k}:={v}"]
    env = subprocess_env(DOMAIN_ID)
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    return subprocess.Popen((prefix or []) + args, env=env, cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_disk_full_keeps_what_was_written(ros, tmp_path):
    """A file-size limit (EFBIG, like ENOSPC) hits mid-run: ERROR (log and /diagnostics), the node exits 1 by
    itself, the file holds what was flushed, and the summary line counts exactly what a reader finds there."""
    path = tmp_path / "full.mcap"
    ns = unique_namespace("full")  # a killed recorder stays in the graph until its lease ends
    topics = {f"{ns}/drive/joint_states": JointState, f"{ns}/bha/lateral_position": PointStamped}
    proc = start_recorder(tmp_path, ns, ["prlimit", "--fsize=40000"], output=path, compression="none",
                          flush_interval_s=0.2)
    paced = PacedPublisher(ros.probe, topics, RATE_HZ, qos=SUBPROCESS_QOS)
    diagnostics: list = []
    sub = ros.probe.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
    try:
        assert paced.wait_matched(15.0), "recorder subprocess did not subscribe"
        paced.start()  # until the limit is hit: how many messages reach 40 kB depends on what the recorder got
        errors = wait_until(lambda: [s for m in diagnostics for s in m.status
                                     if s.level == s.ERROR and "File too large" in s.message], 15.0)
        paced.stop()
        assert errors and errors[0].name.endswith("drill_twin_recorder: recording"), "no ERROR on /diagnostics"
        out, err = proc.communicate(timeout=15)  # it ends by itself: no SIGINT needed
    finally:
        ros.destroy_subscription(sub)
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=15)
    assert proc.returncode == 1, err  # a recording that failed is a failed process, for a supervisor
    assert "[ERROR]" in err and f"cannot write {path}: File too large" in err
    assert "dropped after the error" in err
    recorded = int(re.search(r"recorded (\d+) messages", err).group(1))
    fixed = tmp_path / "fixed.mcap"
    report = recover(path, fixed)
    assert 0 < report.messages_kept < sum(paced.counts().values())
    assert recorded == report.messages_kept  # the summary counts what was saved, not what was handed over
    assert len(read_with_rosbags(fixed)) == report.messages_kept


@pytest.mark.parametrize("case", ["exists", "dangling_link", "link_to_file"])
def test_an_output_that_is_not_new_is_refused_and_exits_1(tmp_path, case):
    """An existing file, or a symbolic link (dangling or not) at the output path: exit 1, one ERROR naming the
    file, nothing created, nothing changed (the open is exclusive and never follows a link)."""
    path, target = tmp_path / "out.mcap", tmp_path / "elsewhere" / "target.mcap"
    target.parent.mkdir()
    if case == "exists":
        path.write_bytes(b"precious")
    else:
        if case == "link_to_file":
            target.write_bytes(b"precious")
        path.symlink_to(target)
    before = {p: (p.is_symlink(), p.read_bytes() if p.exists() else None) for p in (path, target)}
    proc = start_recorder(tmp_path, unique_namespace("refuse"), output=path)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    errors = [line for line in err.splitlines() if "[ERROR]" in line]
    assert errors and f"cannot create {path}" in errors[0], err
    assert ("exists (a log is never overwritten)" in errors[0]) or ("symbolic link" in errors[0]), errors[0]
    assert "Traceback" not in err
    after = {p: (p.is_symlink(), p.read_bytes() if p.exists() else None) for p in (path, target)}
    assert after == before and sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["out.mcap", "elsewhere", "ros_log"])


def test_sigkill_loses_at_most_the_flush_interval(ros, tmp_path):
    path = tmp_path / "killed.mcap"
    ns = unique_namespace("crash")  # a killed recorder stays in the graph until its lease ends
    topics = {f"{ns}/drive/joint_states": JointState, f"{ns}/bha/lateral_position": PointStamped}
    proc = start_recorder(tmp_path, ns, output=path, flush_interval_s=1.0)
    paced = PacedPublisher(ros.probe, topics, RATE_HZ, qos=SUBPROCESS_QOS)
    try:
        assert paced.wait_matched(15.0), "recorder subprocess did not subscribe"
        paced.start()
        time.sleep(3.4)
        proc.kill()
        killed_ns = time.time_ns()
        proc.wait(5)
    finally:
        paced.stop()
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=5)
    with pytest.raises(TruncatedMcapError, match="drill-twin recover"):
        open_log(path)
    fixed = tmp_path / "recovered.mcap"
    report = recover(path, fixed)
    kept = {t: [p for tt, _, p, _, _ in read_with_mcap(fixed) if tt == t] for t in topics}
    positions = [round(m.point.z / 0.25) for t, *_, m in read_with_mcap(fixed) if t.endswith("lateral_position")]
    assert positions == list(range(len(positions)))  # what was kept is the beginning, without a gap
    for topic in topics:
        sent = [s for s in paced.sent[topic] if s <= killed_ns]
        assert kept[topic] and len(kept[topic]) == report.messages_by_topic[topic]
        lost = sent[len(kept[topic]):]
        window_s = (killed_ns - lost[0]) / 1e9 if lost else 0.0
        print(f"SIGKILL: {topic} lost {len(lost)} of {len(sent)} messages, the last {window_s:.3f} s")
        assert window_s <= 1.0 + 0.05, f"{topic}: lost {len(lost)} messages, the last {window_s:.3f} s"
        assert len(lost) <= RATE_HZ * 1.0 + 5


# -- the twin itself -----------------------------------------------------------------------------------------------

def test_records_the_sim_node_with_setpoint_changes(ros, tmp_path):
    from drill_twin.ros import conversions as C
    from drill_twin.ros.sim_node import SimNode
    from ros_helpers import twin_config

    sim = ros.add(SimNode(twin_config(), context=ros.context, namespace="/twin"))
    path = tmp_path / "twin.mcap"
    rec = ros.add(RecorderNode(context=ros.context, namespace="/twin", parameter_overrides=params(output=str(path))))
    expected = {f"/twin/{t}" for t, _ in C.TOPICS} | {"/diagnostics"}
    probes = {}
    try:
        assert wait_until(lambda: expected <= set(rec.recorder.channels), 6.0), rec.recorder.channels
        for topic, msg_type in C.STATE_TOPICS:
            probes[f"/twin/{topic}"] = []
            ros.probe.create_subscription(msg_type, f"/twin/{topic}",
                                          lambda m, t=f"/twin/{topic}": probes[t].append(m), 1000)
        # The twin's first tick can be a numba compile (cold cache: 13 s here, more on a loaded machine): the
        # setpoint sequence starts once every state topic flows.
        assert wait_until(lambda: all(probes.values()), 60.0), {t: len(m) for t, m in probes.items()}
        cmd = ros.probe.create_publisher(Float64, "/twin/cmd/rotary_speed", 10)
        assert wait_until(lambda: cmd.get_subscription_count() >= 2, 10.0)  # the twin and the recorder
        for speed in (8.0, 12.0, 15.0):
            time.sleep(0.8)
            cmd.publish(Float64(data=speed))
            assert wait_until(lambda: sim.engine.targets[0] == speed, 5.0), (speed, sim.engine.targets)
        time.sleep(0.8)
    finally:
        ros.remove(sim)
        time.sleep(0.5)
        report = rec.finish()
        ros.remove(rec)
    assert not report.error
    recorded = {}
    for topic, _, _, _, msg in read_with_mcap(path):
        if hasattr(msg, "header"):
            recorded.setdefault(topic, []).append((msg.header.stamp.sec, msg.header.stamp.nanosec))
    for topic, msgs in probes.items():
        got = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in msgs]
        assert len(got) > 100, topic
        window = [s for s in got if s >= recorded[topic][0]]  # what the probe saw once the recorder had started
        # Every one of them is in the recording (the probe, in this process, can itself lose messages under load:
        # a sequence comparison blamed the recorder for the probe's losses in a loaded clean-clone run)
        missing = sorted(set(window) - set(recorded[topic]))
        assert not missing, f"{topic}: recorder lost {len(missing)} of {len(window)} messages the probe got"
        assert recorded[topic] == sorted(recorded[topic]), f"{topic}: recording out of order"
    with open_log(path) as log:
        assert "/twin/cmd/rotary_speed" in log.topics and "/twin/twin/config" in log.topics
        assert sum(1 for _ in log.messages(["/twin/cmd/rotary_speed"])) >= 2  # discovered after the first one
