"""drill_twin.mcap_io: rosbag2-exact schemas and metadata, independent readers, compression, truncation, recovery.

Ground truth: the MCAP files written by rosbag2 itself in /work/shared/mcap_corpus (or $DRILL_TWIN_MCAP_CORPUS),
rclpy's own publishers (type hash, QoS), and two independent readers (rosbags, mcap + mcap_ros2).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import pytest  # noqa: E402
import yaml  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from drill_twin import __version__  # noqa: E402
from drill_twin.commands import recover as recover_command  # noqa: E402
from drill_twin.core.errors import DrillTwinError, ParameterError  # noqa: E402
from drill_twin.mcap_io import (DURATION_INFINITE_NS, CorruptMcapError, McapFileError, McapLogWriter,  # noqa: E402
                                McapNotFoundError, McapWriterClosedError, MessageDefinitionError, NotMcapError,
                                QosProfile, TruncatedMcapError, format_type_hash, message_definition,
                                offered_qos_profiles_yaml, open_log, read_drill_twin_metadata, recover,
                                reliable_qos_yaml, transient_local_qos_yaml, type_hash)
from drill_twin.mcap_io.definitions import DELIMITER, compose_definition  # noqa: E402

import rclpy  # noqa: E402 - the ROS tests need the venv's rclpy; a missing one is a failure, not a skip
import rclpy.serialization  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

# MCAP files written by rosbag2 itself (its test resources, Apache-2.0): $DRILL_TWIN_MCAP_CORPUS, else a copy in
# test/data/mcap_corpus, else the shared one of the development machines.
CORPUS = next((Path(p) for p in (os.environ.get("DRILL_TWIN_MCAP_CORPUS"),
                                 Path(__file__).resolve().parents[1] / "data" / "mcap_corpus",
                                 Path(__file__).resolve().parents[3] / "shared" / "mcap_corpus",
                                 "/work/shared/mcap_corpus") if p and Path(p).is_dir()), Path("/nonexistent"))
CORPUS_FILES = sorted(CORPUS.glob("*.mcap"))
DOMAIN_ID = 100 + os.getpid() % 100
T0_NS = 1_700_000_000_000_000_000
TYPES = {"/bit/point": PointStamped, "/bit/joints": JointState, "/diagnostics": DiagnosticArray,
         "/note": String, "/clock": Clock}
def needs_corpus(test):
    """The corpus is part of the test set (../shared/mcap_corpus beside the checkout): its absence fails."""
    return test


def test_rosbag2_corpus_is_present():
    assert len(CORPUS_FILES) >= 3, f"no rosbag2 MCAP corpus found (looked for {CORPUS})"


# -- helpers -------------------------------------------------------------------------------------------------------

def corpus_summary(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        return reader.get_header(), reader.get_summary()


ROSBAG2_FILES = [p for p in CORPUS_FILES if corpus_summary(p)[0].library.startswith("libmcap")]


def sections(schema_data: bytes) -> tuple[bytes, dict[str, bytes]]:
    """Split a ros2msg schema into the root text and {dependency name: text}, in file order."""
    root, *rest = schema_data.split(b"\n" + DELIMITER + b"MSG: ")
    deps = {}
    for part in rest:
        name, _, text = part.partition(b"\n")
        deps[name.decode()] = text
    return root, deps


def make_messages(i: int) -> dict[str, object]:
    """One message per topic, every array filled (rosbags rejects rclpy's padding after empty arrays)."""
    point = PointStamped()
    point.header.stamp.sec, point.header.stamp.nanosec, point.header.frame_id = i, 500, "bit"
    point.point.x, point.point.y, point.point.z = 0.1 * i, -2.5, 1e-3 * i
    joints = JointState(name=["rotary", "lateral_x"], position=[float(i), 0.25], velocity=[3.0, -1.5 * i],
                        effort=[1200.0 + i, 7.5])
    joints.header.frame_id = "drill_string"
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name="twin: stick-slip", message=f"severity {i}",
                              hardware_id="twin", values=[KeyValue(key="ssi", value=str(0.5 * i))])
    diag = DiagnosticArray(status=[status])
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 10 + i, 1000 * i
    return {"/bit/point": point, "/bit/joints": joints, "/diagnostics": diag, "/note": String(data=f"note {i}"),
            "/clock": clock}


def as_plain(msg: object) -> object:
    """A comparable view of an rclpy, rosbags or mcap_ros2 message: nested dicts and lists of plain values."""
    if isinstance(msg, (str, int, float, bool)):
        return msg
    if isinstance(msg, bytes):  # rclpy gives `byte` fields as bytes, the readers as int
        return msg[0] if len(msg) == 1 else list(msg)
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("ndarray", "array"):
        return [as_plain(x) for x in msg]
    if hasattr(msg, "get_fields_and_field_types"):  # rclpy
        names = list(msg.get_fields_and_field_types())
    elif hasattr(msg, "__dataclass_fields__"):  # rosbags
        names = [n for n in msg.__dataclass_fields__ if n.islower() and not n.startswith("_")]  # no constants
    else:  # mcap_ros2
        names = list(msg.__slots__)
    return {n: as_plain(getattr(msg, n)) for n in names}


def write_log(path: Path, n: int = 6, **kwargs) -> list[tuple[str, int, object]]:
    """Write n rounds of every topic; return (topic, log_time_ns, message) in write order."""
    written = []
    with McapLogWriter(path, **kwargs) as log:
        log.add_drill_twin_metadata("well:\n  md_m: 3000.0\n", {"command": "simulate"})
        for i in range(n):
            for k, (topic, msg) in enumerate(make_messages(i).items()):
                stamp = T0_NS + i * 5_000_000 + k
                log.write_message(topic, msg, stamp, publish_time_ns=stamp - 100)
                written.append((topic, stamp, msg))
    return written


@pytest.fixture(scope="module")
def log_path(tmp_path_factory) -> tuple[Path, list]:
    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    return path, write_log(path)


@pytest.fixture(scope="module")
def publisher_infos() -> dict[str, object]:
    """What rclpy reports for real publishers: topic -> TopicEndpointInfo (topics unique to this process)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    node = rclpy.create_node("mcap_io_test", context=ctx)
    prefix = f"/mcap_io_test_{os.getpid()}"
    try:
        for topic, msg_type in TYPES.items():
            node.create_publisher(msg_type, prefix + topic, 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_publisher(String, prefix + "/latched", latched)
        infos = {t: node.get_publishers_info_by_topic(prefix + t) for t in [*TYPES, "/latched"]}
        assert all(len(i) == 1 for i in infos.values())
        return {t: i[0] for t, i in infos.items()}
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


# -- schemas ---------------------------------------------------------------------------------------------------------

@needs_corpus
@pytest.mark.parametrize("path", ROSBAG2_FILES, ids=lambda p: p.name)
def test_composition_rules_reproduce_every_rosbag2_schema(path):
    """Fed with the per-type texts a schema contains, our composition gives the stored bytes exactly.

    This covers types not installed here (test_msgs: three sorted siblings; ParameterEvent: a dependency's own
    dependency after it). Only files from rosbag2's C++ writer (libmcap) count: talker.mcap was converted by the
    Go `mcap` tool, which repeats dependencies and drops the blank line before each delimiter.
    """
    _, summary = corpus_summary(path)
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        root, deps = sections(schema.data)
        texts = {schema.name: root, **deps}
        rebuilt = compose_definition(schema.name, texts.get)
        assert rebuilt == schema.data, schema.name


@needs_corpus
def test_installed_definitions_equal_rosbag2_schemas():
    """For every corpus type installed here, message_definition() gives rosbag2's bytes.

    Where an installed .msg file is newer than the one the corpus was recorded with, the test substitutes the
    corpus text and says which: only builtin_interfaces/Time, whose comment grew in Jazzy.
    """
    checked, substituted = [], set()
    for path in CORPUS_FILES:
        header, summary = corpus_summary(path)
        for schema in summary.schemas.values():
            try:
                ours = message_definition(schema.name)
            except MessageDefinitionError:
                continue  # test_msgs, rosbag2_interfaces, example_interfaces: not installed here
            if not header.library.startswith("libmcap"):
                if not sections(schema.data)[1]:  # a type without dependencies is the same in any writer
                    assert ours.data == schema.data, schema.name
                    checked.append(schema.name)
                continue
            root, deps = sections(schema.data)
            assert list(sections(ours.data)[1]) == list(deps), f"dependency order of {schema.name}"
            installed = {schema.name: sections(ours.data)[0], **sections(ours.data)[1]}
            corpus = {schema.name: root, **deps}
            substituted |= {name for name in corpus if installed[name] != corpus[name]}
            mixed = {name: corpus[name] if name in substituted else installed[name] for name in corpus}
            assert compose_definition(schema.name, mixed.get) == schema.data, schema.name
            checked.append(schema.name)
    assert {"std_msgs/msg/String", "rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"} <= set(checked)
    assert substituted <= {"builtin_interfaces/Time"}


def test_point_stamped_dependency_order_and_format():
    data = message_definition("geometry_msgs/msg/PointStamped").data
    root, deps = sections(data)
    assert list(deps) == ["geometry_msgs/Point", "std_msgs/Header", "builtin_interfaces/Time"]
    share = Path(sys.prefix) / "share"
    assert root == (share / "geometry_msgs/msg/PointStamped.msg").read_bytes()
    assert deps["builtin_interfaces/Time"] == (share / "builtin_interfaces/msg/Time.msg").read_bytes()
    assert data.count(b"\n\n" + DELIMITER) == 3  # each text keeps its trailing newline, then "\n" + delimiter


@pytest.mark.parametrize("type_name, expected", [
    ("sensor_msgs/msg/JointState", ["std_msgs/Header", "builtin_interfaces/Time"]),
    ("diagnostic_msgs/msg/DiagnosticArray", ["diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue",
                                             "std_msgs/Header", "builtin_interfaces/Time"]),
    ("rosgraph_msgs/msg/Clock", ["builtin_interfaces/Time"]),
    ("std_msgs/msg/String", []),
])
def test_dependency_order_depth_first(type_name, expected):
    definition = message_definition(type_name)
    assert (definition.name, definition.encoding) == (type_name, "ros2msg")
    assert list(sections(definition.data)[1]) == expected


def test_idl_fallback_and_missing_types(tmp_path, monkeypatch):
    share = tmp_path / "share" / "tst_msgs" / "msg"
    share.mkdir(parents=True)
    (share / "A.msg").write_text("B b\nwstring w\n")  # rosbag2 treats wstring as a type: no .msg -> IDL
    (share / "A.idl").write_text('#include "tst_msgs/msg/B.idl"\nmodule tst_msgs {};\n')
    (share / "B.idl").write_text("module tst_msgs { struct B { long x; }; };\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    definition = message_definition("tst_msgs/msg/A")
    assert definition.encoding == "ros2idl"
    assert definition.data == (DELIMITER + b"IDL: tst_msgs/msg/A\n" + (share / "A.idl").read_bytes() + b"\n"
                               + DELIMITER + b"IDL: tst_msgs/msg/B\n" + (share / "B.idl").read_bytes())
    with pytest.raises(MessageDefinitionError, match="not installed"):
        message_definition("tst_msgs/msg/Missing")
    with pytest.raises(MessageDefinitionError, match="expected 'pkg/msg/Type'"):
        message_definition("not a type")


# -- channel metadata ------------------------------------------------------------------------------------------------

@needs_corpus
def test_qos_yaml_layout_equals_rosbag2():
    """Same bytes as rosbag2's yaml-cpp output once Jazzy's enum strings are mapped back to the older integers."""
    to_int = {"keep_last": "1", "unknown": "3", "reliable": "1", "volatile": "2", "transient_local": "1",
              "automatic": "1"}

    def as_v8(text: str) -> str:
        return "\n".join(f"{line.split(': ')[0]}: {to_int[line.split(': ')[1]]}"
                         if line.split(": ")[-1] in to_int and ": " in line else line for line in text.split("\n"))

    _, summary = corpus_summary(CORPUS / "topics_and_services.mcap")
    stored = {c.topic: c.metadata["offered_qos_profiles"] for c in summary.channels.values()}
    inf = DURATION_INFINITE_NS
    events = QosProfile(history="unknown", depth=0, durability="volatile", deadline_ns=inf, lifespan_ns=inf,
                        liveliness="automatic", liveliness_lease_duration_ns=inf)
    assert as_v8(offered_qos_profiles_yaml([events] * 3)) == stored["/parameter_events"]
    rosout = QosProfile(history="unknown", depth=0, durability="transient_local", deadline_ns=inf,
                        lifespan_ns=10 * 10**9, liveliness="automatic", liveliness_lease_duration_ns=inf)
    assert as_v8(offered_qos_profiles_yaml(rosout)) == stored["/rosout"]


def test_qos_defaults_and_rclpy_profiles(publisher_infos):
    assert reliable_qos_yaml(10) == offered_qos_profiles_yaml(QoSProfile(depth=10))
    latched = transient_local_qos_yaml(1)
    assert latched == offered_qos_profiles_yaml(QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert yaml.safe_load(latched) == [{
        "history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local",
        "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0}, "liveliness": "system_default",
        "liveliness_lease_duration": {"sec": 0, "nsec": 0}, "avoid_ros_namespace_conventions": False}]
    # What a recorder gets from discovery: history is not transmitted, durations are rmw's infinity.
    offered = yaml.safe_load(offered_qos_profiles_yaml([publisher_infos["/latched"].qos_profile]))
    assert offered[0]["history"] == "unknown" and offered[0]["durability"] == "transient_local"
    assert offered[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert offered_qos_profiles_yaml([]) == "[]"
    with pytest.raises(ParameterError):
        QosProfile(reliability="sometimes")


def test_type_hash_matches_rclpy_publishers(publisher_infos):
    for topic, msg_type in TYPES.items():
        reported = publisher_infos[topic].topic_type_hash
        type_name = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
        assert type_hash(type_name) == str(reported) == format_type_hash(reported)
        assert type_hash(type_name).startswith("RIHS01_") and len(type_hash(type_name)) == 7 + 64


def test_channel_metadata_in_written_file(log_path, publisher_infos):
    path, _ = log_path
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert len(summary.schemas) == len(TYPES)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "ros2msg" and schema.data == message_definition(schema.name).data
        assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["reliability"] == "reliable"
        assert channel.metadata["topic_type_hash"] == str(publisher_infos[channel.topic].topic_type_hash)


# -- reading back with independent readers -------------------------------------------------------------------------

def test_rosbags_reads_identical_values(log_path):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    path, written = log_path
    with Reader(path) as bag:
        assert {c.topic: c.msgcount for c in bag.connections} == {t: len(written) // len(TYPES) for t in TYPES}
        assert all(c.ext.offered_qos_profiles[0].depth == 10 for c in bag.connections)
    with AnyReader([path]) as reader:  # types come from the schemas in the file
        got = [(c.topic, t, as_plain(reader.deserialize(raw, c.msgtype))) for c, t, raw in reader.messages()]
    assert got == [(topic, stamp, as_plain(msg)) for topic, stamp, msg in written]


def test_mcap_ros2_decodes_identical_values_with_crcs(log_path):
    import mcap_ros2.decoder

    path, written = log_path
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_ros2.decoder.DecoderFactory()], validate_crcs=True)
        got = [(c.topic, m.log_time, m.publish_time, as_plain(d)) for _, c, m, d in reader.iter_decoded_messages()]
    assert got == [(topic, stamp, stamp - 100, as_plain(msg)) for topic, stamp, msg in written]


def test_own_reader_and_metadata(log_path):
    path, written = log_path
    with open_log(path, validate_crcs=True) as log:
        assert log.topics == {t: f"{m.__module__.split('.')[0]}/msg/{m.__name__}" for t, m in TYPES.items()}
        assert log.message_count == len(written)
        assert log.time_range_ns == (written[0][1], written[-1][1])
        got = list(log.messages())
        assert [(m.topic, m.log_time_ns, m.publish_time_ns) for m in got] == [(t, s, s - 100) for t, s, _ in written]
        assert [m.topic for m in log.messages(["/clock"], start_ns=written[10][1])] == ["/clock"] * 4
        assert [name for name, _ in log.metadata()] == ["drill_twin"]  # never a "rosbag2" record
    meta = read_drill_twin_metadata(path)
    assert meta == {"command": "simulate", "config_yaml": "well:\n  md_m: 3000.0\n", "drill_twin_version": __version__}
    assert yaml.safe_load(meta["config_yaml"]) == {"well": {"md_m": 3000.0}}


@needs_corpus
@pytest.mark.parametrize("path", CORPUS_FILES, ids=lambda p: p.name)
def test_own_reader_reads_rosbag2_corpus(path):
    with open_log(path) as log:
        messages = list(log.messages())
        assert len(messages) == log.message_count > 0
        assert [m.log_time_ns for m in messages] == sorted(m.log_time_ns for m in messages)
        assert all(m.type_name for m in messages)  # listed even when the type is not installed here


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_compression_readable(tmp_path, compression):
    path = tmp_path / f"{compression}.mcap"
    written = write_log(path, n=40, compression=compression, chunk_size=4096)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert {c.compression for c in summary.chunk_indexes} == {"" if compression == "none" else compression}
        assert len(summary.chunk_indexes) > 1
        assert sum(1 for _ in reader.iter_messages()) == len(written)
    with open_log(path, validate_crcs=True) as log:
        # Compare values: rclpy's serializer leaves CDR padding bytes uninitialized, so bytes differ run to run.
        got = [as_plain(rclpy.serialization.deserialize_message(m.cdr, TYPES[m.topic])) for m in log.messages()]
        assert got == [as_plain(m) for _, _, m in written]


def test_writer_misuse_is_reported(tmp_path):
    with pytest.raises(ParameterError, match="compression"):
        McapLogWriter(tmp_path / "a.mcap", compression="gzip")
    with pytest.raises(ParameterError, match="chunk_size"):
        McapLogWriter(tmp_path / "a.mcap", chunk_size=0)
    with pytest.raises(McapFileError, match="cannot create"):
        McapLogWriter(tmp_path / "no" / "dir.mcap")
    log = McapLogWriter(tmp_path / "b.mcap")
    cid = log.add_channel("/s", "std_msgs/msg/String")
    assert log.add_channel("/s", "std_msgs/msg/String") == cid
    with pytest.raises(ParameterError, match="as first registered"):
        log.add_channel("/s", "rosgraph_msgs/msg/Clock")
    with pytest.raises(MessageDefinitionError):
        log.add_channel("/x", "nope_msgs/msg/Nothing")
    with pytest.raises(ParameterError, match="registered"):
        log.write("/unknown", b"\x00\x01\x00\x00", T0_NS)
    with pytest.raises(ParameterError, match="nanoseconds"):
        log.write(cid, b"\x00\x01\x00\x00", -1)
    with pytest.raises(ParameterError, match="rosbag2"):
        log.add_metadata("rosbag2", {"serialized_metadata": ""})
    log.close()
    log.close()
    with pytest.raises(McapWriterClosedError):
        log.write(cid, b"\x00\x01\x00\x00", T0_NS)


# -- damaged files and recovery ------------------------------------------------------------------------------------

def test_missing_foreign_and_empty_files_give_clear_errors(tmp_path):
    with pytest.raises(McapNotFoundError, match="no such file"):
        open_log(tmp_path / "absent.mcap")
    with pytest.raises(McapNotFoundError, match="not a regular file"):
        open_log(tmp_path)
    (tmp_path / "notes.mcap").write_text("this is not MCAP\n")
    with pytest.raises(NotMcapError, match="not an MCAP file"):
        open_log(tmp_path / "notes.mcap")
    with pytest.raises(NotMcapError):
        recover(tmp_path / "notes.mcap", tmp_path / "out.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(TruncatedMcapError):
        open_log(tmp_path / "empty.mcap")
    assert issubclass(McapFileError, DrillTwinError)


def test_corrupt_chunk_is_reported_after_the_intact_messages(tmp_path):
    path = tmp_path / "full.mcap"
    sizes = _flushed_log(path, rounds=3)
    data = bytearray(path.read_bytes())
    data[sizes[1] + 60:sizes[1] + 70] = b"\xff" * 10  # inside the third chunk's compressed data
    path.write_bytes(bytes(data))
    got = []
    with open_log(path, validate_crcs=True) as log, pytest.raises(CorruptMcapError, match="chunk"):
        for message in log.messages():
            got.append(message)
    assert len(got) == 20


def _flushed_log(path: Path, rounds: int, per_round: int = 10) -> list[int]:
    """Write `rounds` flushed batches of String messages; return the file size after each flush."""
    sizes = []
    with McapLogWriter(path, chunk_size=1 << 20) as log:
        log.add_drill_twin_metadata("a: 1\n")
        cid = log.add_channel("/note", "std_msgs/msg/String")
        for r in range(rounds):
            for i in range(per_round):
                log.write(cid, rclpy.serialization.serialize_message(String(data=f"{r}.{i}")), T0_NS + 10 * r + i)
            log.flush()
            sizes.append(path.stat().st_size)
    return sizes


def test_truncated_file_error_and_recovery(tmp_path):
    path = tmp_path / "full.mcap"
    sizes = _flushed_log(path, rounds=5)
    data = path.read_bytes()
    cases = {"footer cut": (len(data) - 10, 50), "mid chunk 4": (sizes[3] + (sizes[4] - sizes[3]) // 2, 40),
             "after chunk 2": (sizes[1], 20)}
    for name, (cut, expected) in cases.items():
        broken, fixed = tmp_path / f"{name}.mcap", tmp_path / f"{name}.fixed.mcap"
        broken.write_bytes(data[:cut])
        with pytest.raises(TruncatedMcapError, match="drill-twin recover") as info:
            open_log(broken)
        assert "Traceback" not in str(info.value) and "\n" not in str(info.value)
        report = recover(broken, fixed)
        assert report.messages_kept == expected and not report.complete, name
        with open_log(fixed, validate_crcs=True) as log:
            assert [m.cdr for m in log.messages()][-1].endswith(f"{expected // 10 - 1}.9\x00".encode()), name
        assert read_drill_twin_metadata(fixed)["config_yaml"] == "a: 1\n"
    complete = recover(path, tmp_path / "copy.mcap")
    assert complete.complete and complete.messages_kept == 50 and complete.intact_bytes == len(data)


def test_every_cut_point_gives_a_clear_error_and_a_monotonic_recovery(tmp_path):
    """Cut a flushed log at many offsets: opening always fails cleanly, recovery keeps whole flushed batches."""
    path = tmp_path / "full.mcap"
    sizes = _flushed_log(path, rounds=4)
    data = path.read_bytes()
    broken, fixed = tmp_path / "cut.mcap", tmp_path / "cut.fixed.mcap"
    kept_before = 0
    for cut in [*range(0, len(data), 11), len(data) - 1]:
        broken.write_bytes(data[:cut])
        with pytest.raises(McapFileError):
            open_log(broken)
        if cut < 8:
            with pytest.raises(McapFileError, match="nothing to recover"):
                recover(broken, fixed)
            continue
        fixed.unlink(missing_ok=True)
        kept = recover(broken, fixed).messages_kept
        assert kept % 10 == 0 and kept >= kept_before and kept >= 10 * sum(size <= cut for size in sizes), cut
        if kept == 0:  # nothing kept: no output file at all
            assert not fixed.exists(), cut
            continue
        with open_log(fixed) as log:
            assert sum(1 for _ in log.messages()) == kept
        kept_before = kept
    assert kept_before == 40


def test_reading_and_recovering_need_no_rclpy(log_path, tmp_path):
    path, written = log_path
    script = (f"import sys; sys.modules['rclpy'] = None\n"
              f"from drill_twin.mcap_io import open_log, recover\n"
              f"print(sum(1 for _ in open_log({str(path)!r}).messages()), "
              f"recover({str(path)!r}, {str(tmp_path / 'copy.mcap')!r}).messages_kept)")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=_env(), timeout=60)
    assert out.stdout.split() == [str(len(written))] * 2, out.stderr


def _env() -> dict[str, str]:
    root = str(Path(__file__).resolve().parents[2])
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}


def test_recover_command(tmp_path, capsys):
    import argparse

    path = tmp_path / "full.mcap"
    _flushed_log(path, rounds=2)
    path.write_bytes(path.read_bytes()[:-20])
    parser = argparse.ArgumentParser(prog="drill-twin")
    recover_command.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["recover", str(path), str(tmp_path / "fixed.mcap")])
    assert args.func(args) == 0
    assert "kept 20 messages" in capsys.readouterr().out
    args = parser.parse_args(["recover", str(tmp_path / "absent.mcap"), str(tmp_path / "x.mcap")])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("drill-twin recover: error:") and err.count("\n") == 1 and "no such file" in err


WRITER_SCRIPT = textwrap.dedent("""
    import sys, time
    sys.modules["rclpy"] = None  # recording raw CDR needs no rclpy
    from drill_twin.mcap_io import McapLogWriter
    def cdr(text):
        data = text.encode() + b"\\0"
        return b"\\x00\\x01\\x00\\x00" + len(data).to_bytes(4, "little") + data
    log = McapLogWriter(sys.argv[1], chunk_size=1 << 24)
    log.add_drill_twin_metadata("crash: test\\n")
    cid = log.add_channel("/note", "std_msgs/msg/String")
    n = 0
    for batch in range(3):
        for i in range(100):
            log.write(cid, cdr(f"m{n}"), 1_700_000_000_000_000_000 + n)
            n += 1
        log.flush()
    for i in range(57):  # written, not flushed: these stay in the open chunk in memory
        log.write(cid, cdr(f"m{n}"), 1_700_000_000_000_000_000 + n)
        n += 1
    print(f"flushed 300", flush=True)
    time.sleep(60)
""")


def test_sigkill_after_flush_loses_only_unflushed(tmp_path):
    path, fixed = tmp_path / "crash.mcap", tmp_path / "crash.fixed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", WRITER_SCRIPT, str(path)], stdout=subprocess.PIPE, text=True,
                            env=_env())
    try:
        assert proc.stdout.readline().strip() == "flushed 300"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(TruncatedMcapError):
        open_log(path)
    report = recover(path, fixed)
    assert report.messages_kept == 300
    with open_log(fixed) as log:
        assert [m.cdr[8:-1].decode() for m in log.messages()] == [f"m{n}" for n in range(300)]
        assert log.drill_twin_metadata()["config_yaml"] == "crash: test\n"
