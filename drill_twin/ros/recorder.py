"""Recording logic of ``recorder_node``: topic selection, discovery, QoS adaptation, raw CDR to MCAP, splitting.

ROS-facing but independent of the node class: :class:`Recorder` takes any rclpy node, subscribes with
``raw=True`` and writes through :class:`drill_twin.mcap_io.McapLogWriter` (schemas, ``offered_qos_profiles`` and
``topic_type_hash`` as rosbag2 Jazzy writes them; no ``rosbag2`` metadata record). The node calls
:meth:`Recorder.discover` and :meth:`Recorder.flush` on timers and :meth:`Recorder.close` at exit.

Rules (docs/ROS.md):

- Selection: explicit ``topics`` (relative names follow the node namespace), plus ``topic_regex`` matches; with
  neither, every topic in the node's namespace plus ``/clock`` and ``/diagnostics``. ``exclude_regex`` always wins.
  Regexes use ``re.search``. Hidden topics (a ``_``-prefixed name token) only if listed explicitly.
- A topic is subscribed once it has publishers, with QoS adapted to them as rosbag2 does: reliable only if every
  publisher is reliable, transient-local only if every publisher is (so latched topics are captured), keep-last
  ``queue_depth``.
- Times: ``log_time`` = receive time on the node clock: the DDS reception stamp (system time), or ``clock.now()``
  under ``use_sim_time``. ``publish_time`` = the publisher's source timestamp from the MessageInfo.
- Splitting (``max_file_size_mb``, ``max_duration_s``): ``BASE_0.mcap``, ``BASE_1.mcap``, … as rosbag2 names them;
  every file gets every known channel and is complete on its own.
- Faults: a file that cannot be created or written logs one ERROR, recording stops, the node stays up; what was
  flushed stays in the file. So that a supervisor sees it, the recorder then publishes an ERROR
  ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` (at once and at every discovery poll) and
  :attr:`Recorder.failed` is set: ``recorder_node`` and ``drill-twin run --record`` exit non-zero.
"""
from __future__ import annotations

import dataclasses
import importlib
import os
import re
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable

from mcap.exceptions import McapError
from rclpy.exceptions import InvalidHandle
from rclpy.expand_topic_name import expand_topic_name
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.errors import DrillTwinError, ParameterError
from ..core.settings import check_value, iter_settings, replace_dotted, setting
from ..mcap_io import (DEFAULT_CHUNK_SIZE, McapLogWriter, MessageDefinitionError, format_type_hash,
                       message_definition, offered_qos_profiles_yaml)
from ..mcap_io.definitions import full_type_name

#: Topics recorded by default besides those in the recorder's namespace.
GLOBAL_TOPICS = ("/clock", "/diagnostics")
#: Bytes an MCAP message record and its index entry add to the CDR (opcode, length, channel, sequence, times).
_RECORD_OVERHEAD = 31 + 16
#: Summary bytes of a file (statistics, offsets, footer, magic) and of each chunk (its index), estimated high.
_SUMMARY_BYTES, _CHUNK_INDEX_BYTES = 512, 100
_MB = 1_000_000
#: Messages taken directly from a subscription after each executor callback (see Recorder._callback).
_DRAIN_LIMIT = 200


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder's parameters (all read-only while it runs)."""

    output: str = setting(".", "", doc="a .mcap file, or a directory (existing, or ending in '/') that gets "
                          "drill_twin_<UTC timestamp>.mcap", live=False)
    topics: tuple[str, ...] = setting(("",), "", doc="explicit topics to record (relative names follow the "
                                      "namespace); [''] = every topic of the recorder's namespace plus /clock and "
                                      "/diagnostics", live=False)
    topic_regex: str = setting("", "", doc="also record the topics matching this regex (re.search); alone, only "
                               "those", live=False)
    exclude_regex: str = setting("", "", doc="never record the topics matching this regex (re.search)", live=False)
    compression: str = setting("zstd", "", doc="chunk compression", choices=("none", "lz4", "zstd"), live=False)
    chunk_size: int = setting(DEFAULT_CHUNK_SIZE, "B", 1024, 2**30, "uncompressed bytes per MCAP chunk", live=False)
    flush_interval_s: float = setting(1.0, "s", 0.01, 3600.0, "write the open chunk to the file this often: the "
                                      "most a SIGKILL can lose", live=False)
    max_file_size_mb: float = setting(0.0, "MB", 0.0, 1e9, "split into _0, _1, ... files before a file exceeds "
                                      "this size (1 MB = 1e6 bytes); 0 = never", live=False)
    max_duration_s: float = setting(0.0, "s", 0.0, 1e9, "split into _0, _1, ... files when a file spans this "
                                    "much log time; 0 = never", live=False)
    discovery_interval_s: float = setting(1.0, "s", 0.05, 60.0, "poll the graph for new topics this often",
                                          live=False)
    queue_depth: int = setting(1000, "-", 1, 1_000_000, "keep-last depth of each subscription: messages buffered "
                               "while the recorder is busy", live=False)

    def explicit_topics(self) -> tuple[str, ...]:
        """The non-empty entries of ``topics``."""
        return tuple(t.strip() for t in self.topics if t.strip())


def validate(settings: RecorderSettings) -> RecorderSettings:
    """Check what the per-field ranges cannot: the regexes compile, the topic list holds names."""
    for name in ("topic_regex", "exclude_regex"):
        try:
            re.compile(getattr(settings, name))
        except re.error as exc:
            raise ParameterError(name, getattr(settings, name), "a Python regular expression", str(exc)) from None
    if not all(isinstance(t, str) for t in settings.topics):
        raise ParameterError("topics", settings.topics, "a list of topic names")
    if not settings.output.strip():
        raise ParameterError("output", settings.output, "a file or directory path")
    return settings


def read_flat_settings(node: Any, defaults: Any, names: Iterable[str]) -> Any:
    """The flat settings dataclass ``defaults`` with the node's parameter values (string lists become tuples).

    Scalars go through :func:`~drill_twin.core.settings.replace_dotted` (coercion, ranges); tuple fields, which
    the settings machinery has no range for, are taken as tuples of strings.
    """
    scalars: dict[str, Any] = {}
    lists: dict[str, tuple[str, ...]] = {}
    for name in names:
        value = node.get_parameter(name).value
        if isinstance(getattr(defaults, name), tuple):
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                raise ParameterError(name, value, "a list of strings")
            lists[name] = tuple(value)
        else:
            scalars[name] = value
    return dataclasses.replace(replace_dotted(defaults, scalars), **lists)


def check_flat_settings(settings: Any) -> Any:
    """Range-check every scalar setting of a flat settings dataclass (string lists are free); return it."""
    for name, value, spec, _ in iter_settings(settings):
        if not isinstance(value, tuple):
            check_value(name, value, spec)
    return settings


def message_class(type_name: str) -> type:
    """The rclpy class of ``pkg/msg/Type`` (or old-style ``pkg/Type``, or a ``pkg/srv/X_Event``).

    Raises:
        LookupError: the type's Python package is not installed (or has no such type).
    """
    try:
        pkg, kind, name = full_type_name(type_name).split("/")
    except (ValueError, DrillTwinError):
        raise LookupError(f"{type_name!r} is not a ROS interface type name") from None
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        if kind == "srv" and name.endswith("_Event"):
            return getattr(module, name[:-len("_Event")]).Event
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise LookupError(f"type {type_name!r} is not installed ({exc})") from None


def adapt_qos(offers: Iterable[Any], depth: int) -> QoSProfile:
    """The subscription QoS for the offered publisher profiles, as rosbag2 adapts it.

    Reliable only if every publisher is reliable, transient-local only if every publisher is; keep-last ``depth``.
    """
    offers = list(offers)
    reliable = bool(offers) and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def resolve_output(output: str, now: datetime | None = None) -> Path:
    """The base file path of a recording.

    A path ending in ``.mcap`` (and not an existing directory) is the file itself; anything else is a directory
    (created if needed) that gets ``drill_twin_<UTC timestamp>.mcap``, made unique with ``-1``, ``-2``, ….
    """
    path = Path(os.path.expanduser(output))
    if path.suffix == ".mcap" and not path.is_dir():
        return path
    stamp = (now or datetime.now(timezone.utc)).strftime("%Y%m%dT%H%M%SZ")
    candidate, k = path / f"drill_twin_{stamp}.mcap", 1
    while candidate.exists() or candidate.with_name(f"{candidate.stem}_0.mcap").exists():
        candidate, k = path / f"drill_twin_{stamp}-{k}.mcap", k + 1
    return candidate


@dataclass
class Channel:
    """A recorded topic: what each output file registers, and the counters."""

    topic: str
    type_name: str
    qos_yaml: str
    type_hash: str
    written: int = 0
    dropped: int = 0
    ids: dict[int, int] = field(default_factory=dict)  # file index -> channel id in that file
    subscribed_at: float = 0.0  # time.monotonic() of the subscription; 0 once the first message was logged


@dataclass(frozen=True)
class RecordingReport:
    """What a recording produced: per-topic counts (written, dropped after a fault) and the files."""

    files: tuple[str, ...]
    written: dict[str, int]
    dropped: dict[str, int]
    error: str = ""

    def summary_line(self) -> str:
        total, dropped = sum(self.written.values()), sum(self.dropped.values())
        files = ", ".join(self.files) or "no file"
        tail = f"; {dropped} dropped after the error: {self.error}" if self.error else ""
        return f"recorded {total} messages on {len(self.written)} topics into {files}{tail}"


class SplitOutput:
    """The MCAP file(s) of one recording: opens ``BASE`` or ``BASE_0``, ``BASE_1``, …; tracks faults.

    Args:
        base: the resolved output path (``.mcap``).
        settings: compression, chunk size, splitting limits.
        on_error: called once with a one-line description when a file cannot be created or written.
    """

    def __init__(self, base: Path, settings: RecorderSettings, on_error: Callable[[str], None]) -> None:
        self.base = base
        self.settings = settings
        self._split = settings.max_file_size_mb > 0 or settings.max_duration_s > 0
        self._max_bytes = settings.max_file_size_mb * _MB if settings.max_file_size_mb > 0 else float("inf")
        self._max_ns = settings.max_duration_s * 1e9 if settings.max_duration_s > 0 else float("inf")
        self._on_error = on_error
        self.files: list[str] = []
        self.error = ""
        self.writer: McapLogWriter | None = None
        self._channels: list[Channel] = []
        self._first_ns: int | None = None
        self._reset_size()

    def path_of(self, index: int) -> Path:
        return self.base.with_name(f"{self.base.stem}_{index}{self.base.suffix}") if self._split else self.base

    def open_next(self) -> bool:
        """Close the current file (if any) and start the next one; False after a fault."""
        if self.error:
            return False
        self.close()
        if self.error:
            return False
        path = self.path_of(len(self.files))
        try:
            if path.is_file():
                raise OSError(f"{path} exists (a recorder never overwrites a log)")
            path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = McapLogWriter(path, compression=self.settings.compression,
                                        chunk_size=self.settings.chunk_size)
        except (OSError, DrillTwinError) as exc:
            return self._fail(f"cannot create {path}: {getattr(exc, 'strerror', None) or exc}")
        self.files.append(str(path))
        self._first_ns = None
        self._reset_size()
        for channel in self._channels:
            if not self._register(channel):
                return False
        return True

    def add(self, channel: Channel) -> bool:
        """Register a new topic in the current file and every later one (MessageDefinitionError: no schema)."""
        if self.writer is None or not self._register(channel):
            return False
        self._channels.append(channel)
        return True

    def write(self, channel: Channel, cdr: bytes, log_ns: int, publish_ns: int) -> None:
        """Append one message, first switching to the next file if a limit would be passed."""
        if self.writer is None:
            channel.dropped += 1
            return
        size = len(cdr) + _RECORD_OVERHEAD
        if self._first_ns is not None and (log_ns - self._first_ns >= self._max_ns
                                           or self._projected_size(size) > self._max_bytes):
            if not self.open_next():
                channel.dropped += 1
                return
        if self._first_ns is None:
            self._first_ns = log_ns
        try:
            self.writer.write(channel.ids[len(self.files) - 1], cdr, log_ns, publish_ns)
        except (OSError, McapError, DrillTwinError) as exc:
            channel.dropped += 1
            self._fail(f"cannot write {self.files[-1]}: {getattr(exc, 'strerror', None) or exc}")
            return
        channel.written += 1
        self._pending += size

    def flush(self) -> None:
        """End the open chunk and hand it to the OS (bounds what a SIGKILL loses)."""
        if self.writer is None:
            return
        try:
            self.writer.flush()
            self._flushed_size = os.path.getsize(self.files[-1])
            self._pending, self._chunks = 0, self._chunks + 1 + self._pending // self.settings.chunk_size
        except (OSError, McapError, DrillTwinError) as exc:
            self._fail(f"cannot write {self.files[-1]}: {getattr(exc, 'strerror', None) or exc}")

    def close(self) -> None:
        """Finish the current file (summary, indexes, statistics)."""
        writer, self.writer = self.writer, None
        if writer is None:
            return
        try:
            writer.close()
        except (OSError, McapError, DrillTwinError) as exc:
            self._fail(f"cannot finish {writer.path}: {getattr(exc, 'strerror', None) or exc}")

    def _reset_size(self) -> None:
        """Start the size bookkeeping of a new file (see :meth:`_projected_size`)."""
        self._flushed_size = self._pending = self._chunks = 0
        self._reserve = _SUMMARY_BYTES
        self._types: set[str] = set()

    def _projected_size(self, size: int) -> float:
        """Bytes the current file would have, once closed, with one more message of ``size`` bytes: the flushed
        size, plus the data since the last flush uncompressed, plus the summary (schemas and channels again, one
        index per chunk)."""
        chunks = self._chunks + 1 + (self._pending + size) // self.settings.chunk_size
        return self._flushed_size + self._pending + size + self._reserve + _CHUNK_INDEX_BYTES * chunks

    def _register(self, channel: Channel) -> bool:
        assert self.writer is not None
        try:
            channel.ids[len(self.files) - 1] = self.writer.add_channel(channel.topic, channel.type_name,
                                                                       channel.qos_yaml, channel.type_hash or None)
            records = len(channel.topic) + len(channel.qos_yaml) + len(channel.type_hash) + 80
            if channel.type_name not in self._types:
                self._types.add(channel.type_name)
                records += len(message_definition(channel.type_name).data) + len(channel.type_name) + 20
            self._pending += records  # in the first chunk
            self._reserve += records  # and again in the summary
            return True
        except MessageDefinitionError:
            raise
        except (OSError, McapError, DrillTwinError) as exc:
            return self._fail(f"cannot register {channel.topic} in {self.files[-1]}: {exc}")

    def _fail(self, reason: str) -> bool:
        if not self.error:
            self.error = reason
            writer, self.writer = self.writer, None
            if writer is not None:
                try:  # the summary may still fit; if not, the flushed chunks stay (drill-twin recover)
                    writer.close()
                except Exception:  # noqa: BLE001 - the file is already broken; the error has been reported
                    pass
            self._on_error(reason)
        return False


class Recorder:
    """Records the selected topics of the graph that ``node`` sees into MCAP.

    Args:
        node: the rclpy node whose subscriptions, clock, namespace and logger are used.
        settings: see :class:`RecorderSettings` (validated here).
    """

    def __init__(self, node: Any, settings: RecorderSettings) -> None:
        self.settings = validate(settings)
        self._node = node
        self._logger = node.get_logger()
        self._clock = node.get_clock()
        ns = node.get_namespace()
        self._prefix = "/" if ns == "/" else ns + "/"
        self._explicit = {expand_topic_name(t, node.get_name(), ns) for t in settings.explicit_topics()}
        self._include = re.compile(settings.topic_regex) if settings.topic_regex else None
        self._exclude = re.compile(settings.exclude_regex) if settings.exclude_regex else None
        self.channels: dict[str, Channel] = {}
        self._subscriptions: dict[str, Any] = {}
        self._ignored: set[str] = set()
        self._drain = True
        self._interval_s = settings.flush_interval_s
        self._next_flush = time.monotonic() + self._interval_s
        self._lock = threading.Lock()  # output rotation vs. callbacks of a multi-threaded executor
        self._diagnostics = None  # publisher, created on the first error only (no extra graph entity otherwise)
        self.output = SplitOutput(resolve_output(settings.output), settings, self._on_error)
        if self.output.open_next():
            self._logger.info(f"recording into {self.output.files[-1]}")

    # -- selection and discovery ---------------------------------------------------------------------------------

    def wanted(self, topic: str) -> bool:
        """Whether ``topic`` (a fully qualified name) is selected by the settings."""
        if self._exclude is not None and self._exclude.search(topic):
            return False
        if topic in self._explicit:
            return True
        if any(part.startswith("_") for part in topic.split("/")):
            return False
        if self._include is not None:
            return bool(self._include.search(topic))
        if self._explicit:
            return False
        return topic.startswith(self._prefix) or topic in GLOBAL_TOPICS

    @property
    def failed(self) -> bool:
        """Whether a file could not be created or written (recording stopped; see the module docstring)."""
        return bool(self.output.error)

    def _on_error(self, reason: str) -> None:
        self._logger.error(reason)
        self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        """Publish the ERROR status on /diagnostics (nothing while recording works)."""
        if not self.output.error:
            return
        try:
            from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

            if self._diagnostics is None:
                self._diagnostics = self._node.create_publisher(DiagnosticArray, "/diagnostics", 10)
            status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=f"{self._node.get_name()}: recording",
                                      message=self.output.error[:1000], hardware_id="",
                                      values=[KeyValue(key="output", value=str(self.settings.output))])
            msg = DiagnosticArray(status=[status])
            msg.header.stamp = self._clock.now().to_msg()
            self._diagnostics.publish(msg)
        except Exception as exc:  # noqa: BLE001 - e.g. the context is shutting down: the ERROR log remains
            self._logger.warn(f"cannot publish the recording error on /diagnostics: {exc}")

    def discover(self) -> list[str]:
        """Subscribe to the selected topics that have publishers and are not recorded yet; return them."""
        if self.output.error:
            self.publish_diagnostics()
            return []
        new = []
        for topic, types in self._node.get_topic_names_and_types():
            if topic in self.channels or topic in self._ignored or not self.wanted(topic):
                continue
            offers = self._node.get_publishers_info_by_topic(topic)
            if not offers:
                continue  # only subscribers so far: QoS unknown, wait for a publisher
            if self._subscribe(topic, types, offers):
                new.append(topic)
        return new

    def _ignore(self, topic: str, reason: str) -> bool:
        self._ignored.add(topic)
        self._logger.warn(f"not recording {topic}: {reason}")
        return False

    def _subscribe(self, topic: str, types: list[str], offers: list[Any]) -> bool:
        if len(types) != 1:
            return self._ignore(topic, f"it has several types {types}")
        try:
            msg_type = message_class(types[0])
        except LookupError as exc:
            return self._ignore(topic, str(exc))
        try:
            type_hash = format_type_hash(offers[0].topic_type_hash)
        except ValueError:
            type_hash = ""
        channel = Channel(topic, types[0], offered_qos_profiles_yaml([o.qos_profile for o in offers]), type_hash)
        try:
            with self._lock:
                if not self.output.add(channel):
                    return False
        except MessageDefinitionError as exc:
            return self._ignore(topic, f"no message definition to write its schema: {exc}")
        qos = adapt_qos((o.qos_profile for o in offers), self.settings.queue_depth)
        channel.subscribed_at = time.monotonic()
        self.channels[topic] = channel
        self._subscriptions[topic] = self._node.create_subscription(msg_type, topic, self._callback(channel), qos,
                                                                    raw=True)
        self._logger.info(f"recording {topic} [{types[0]}] ({qos.reliability.name.lower()}, "
                          f"{qos.durability.name.lower()})")
        return True

    def _callback(self, channel: Channel) -> Callable[[bytes, Any], None]:
        clock, output, lock, topic = self._clock, self.output, self._lock, channel.topic

        def record(cdr: bytes, info: Any) -> None:
            published = info.get("source_timestamp") or 0
            if clock.ros_time_is_active:
                received = clock.now().nanoseconds
            else:
                received = info.get("received_timestamp") or time.time_ns()
            with lock:
                output.write(channel, cdr, received, published or received)
            if channel.subscribed_at:  # make a late start of delivery visible (DDS after a SIGKILL: docs/CLI.md)
                wait, channel.subscribed_at = time.monotonic() - channel.subscribed_at, 0.0
                self._logger.info(f"first message on {topic} {wait:.2f} s after subscribing")

        def on_message(cdr: bytes, info: Any) -> None:
            record(cdr, info)
            # Drain what else is queued on this subscription: rclpy's executor costs ~50 us per message, a take
            # from the handle a few; bounded so that the other topics and the timers still get their turn.
            sub = self._subscriptions.get(topic) if self._drain else None
            try:
                for _ in range(_DRAIN_LIMIT if sub is not None else 0):
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    record(*taken)
            except InvalidHandle:  # destroyed by close() meanwhile
                pass
            except (AttributeError, TypeError) as exc:  # rclpy internals changed: the executor alone then
                self._drain = False
                self._logger.warn(f"taking queued messages directly is not possible ({exc!r}); throughput is lower")
            if time.monotonic() >= self._next_flush:
                self.flush()

        return on_message

    # -- durability and the end --------------------------------------------------------------------------------------

    def flush(self) -> None:
        """Write the open chunk to the file (called on a timer, and by the message path when overdue)."""
        self._next_flush = time.monotonic() + self._interval_s
        with self._lock:
            self.output.flush()

    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {topic: c.written for topic, c in self.channels.items()}

    def close(self) -> RecordingReport:
        """Stop recording: destroy the subscriptions and finish the file; return what was recorded."""
        for sub in self._subscriptions.values():
            self._node.destroy_subscription(sub)
        self._subscriptions.clear()
        with self._lock:
            self.output.close()
        return RecordingReport(tuple(self.output.files), self.counts(),
                               {t: c.dropped for t, c in self.channels.items()}, self.output.error)
