"""Write rosbag2-compatible MCAP logs from serialized CDR messages (rclpy only for the optional object helpers).

A log written here is a single ``.mcap`` file that ``ros2 bag play x.mcap``, ``rosbags`` and Foxglove read:
header profile ``ros2``, one ``ros2msg`` schema per type (see :mod:`.definitions`), one ``cdr`` channel per topic
with ``offered_qos_profiles`` and ``topic_type_hash`` metadata, chunked and optionally compressed, with a full summary
(schemas, channels, statistics, chunk/metadata indexes) on :meth:`McapLogWriter.close`.

Durability: messages collect in an in-memory chunk. A chunk is written to the file when it grows past
``chunk_size`` bytes, or on :meth:`McapLogWriter.flush`, which also flushes Python's file buffer to the OS. After a
SIGKILL everything written before the last ``flush()`` returned is in the file (the OS keeps it; power loss needs
``flush(fsync=True)``) and :func:`drill_twin.mcap_io.recover` rebuilds an indexed file from it; later messages may
be lost.
"""
from __future__ import annotations

import contextlib
import errno
import logging
import operator
import os
import threading
from typing import IO, Any, Mapping

from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..core.errors import ParameterError
from .definitions import format_type_hash, full_type_name, message_definition, type_hash
from .errors import McapFileError, McapWriterClosedError, MessageDefinitionError
from .qos import reliable_qos_yaml

_log = logging.getLogger(__name__)

#: Name of the metadata record that makes a log re-simulatable.
DRILL_TWIN_METADATA = "drill_twin"
#: Name of the metadata record that ``drill-twin recover`` adds to what it rebuilt (source, kept, dropped).
RECOVERY_METADATA = "drill_twin_recovery"
#: Keys of the drill_twin record.
CONFIG_YAML_KEY = "config_yaml"
VERSION_KEY = "drill_twin_version"
#: ... and how the log was made: ``offline`` for ``drill-twin simulate`` (drill_twin.resimulate tells offline logs
#: from live recordings by it; offline logs written before the key existed have the record without it).
ORIGIN_KEY, OFFLINE_ORIGIN = "origin", "offline"
#: Every key the drill_twin record may hold (``drill-twin recover`` drops a record with any other one).
DRILL_TWIN_KEYS = frozenset({CONFIG_YAML_KEY, VERSION_KEY, ORIGIN_KEY})
#: Chunk size used unless told otherwise: bytes of uncompressed records per chunk (mcap's default).
DEFAULT_CHUNK_SIZE = 1024 * 1024
_COMPRESSION = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}
_LIBRARY = f"drill_twin/{__version__}"
_U64_MAX = 2**64 - 1


def compression_type(name: str) -> CompressionType:
    """Map ``"none"``, ``"lz4"`` or ``"zstd"`` (any case) to mcap's enum."""
    try:
        return _COMPRESSION[str(name).lower()]
    except KeyError:
        raise ParameterError("compression", name, "one of 'none', 'lz4', 'zstd'") from None


class McapLogWriter:
    """A rosbag2-compatible MCAP log being written. Use as a context manager, or call :meth:`close`.

    Args:
        path: the ``.mcap`` file to create (an existing file is replaced).
        compression: chunk compression, ``"none"``, ``"lz4"`` or ``"zstd"``.
        chunk_size: bytes of uncompressed records after which a chunk is closed and written (> 0).
        profile: MCAP header profile; rosbag2 readers expect ``ros2``.
        exclusive: create the file, never open an existing one (O_EXCL: no check-then-open race). A symbolic link
            at ``path`` is never followed, exclusive or not (O_NOFOLLOW).

    A failing write, flush or close (disk full, ...) raises :class:`McapFileError` naming the file.

    Example::

        with McapLogWriter("run.mcap") as log:
            log.add_drill_twin_metadata(config_yaml)
            cid = log.add_channel("/bit/state", "sensor_msgs/msg/JointState")
            log.write(cid, cdr_bytes, log_time_ns=stamp_ns)
    """

    def __init__(self, path: str | os.PathLike[str], *, compression: str = "zstd",
                 chunk_size: int = DEFAULT_CHUNK_SIZE, profile: str = "ros2", exclusive: bool = False) -> None:
        if not isinstance(chunk_size, int) or isinstance(chunk_size, bool) or chunk_size <= 0:
            raise ParameterError("chunk_size", chunk_size, "an integer number of bytes > 0")
        kind = compression_type(compression)
        self.path = os.fspath(path)
        self.compression = str(compression).lower()
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
        if exclusive:
            flags |= os.O_EXCL
        try:
            self._file: IO[bytes] = os.fdopen(os.open(self.path, flags, 0o666), "wb")
        except FileExistsError:
            raise McapFileError(self.path, "exists (a log is never overwritten)") from None
        except OSError as exc:
            what = "is a symbolic link (never followed)" if exc.errno == errno.ELOOP else exc.strerror or str(exc)
            raise McapFileError(self.path, f"cannot create the file: {what}") from None
        try:
            self._writer = Writer(self._file, chunk_size=chunk_size, compression=kind, enable_data_crcs=True)
            self._writer.start(profile=profile, library=_LIBRARY)
        except (McapError, OSError) as exc:  # e.g. lz4/zstandard not installed, disk full
            self._file.close()
            raise McapFileError(self.path, f"cannot start the MCAP writer: {exc}") from None
        self._schemas: dict[str, int] = {}  # type name -> schema id
        self._channels: dict[str, tuple[int, str]] = {}  # topic -> (channel id, type name)
        self._sequence: dict[int, int] = {}  # channel id -> next sequence number
        self._closed = False
        self._lock = threading.Lock()  # a recorder may write from several executor threads
        self.message_count = 0

    # -- channels ------------------------------------------------------------------------------------------------

    def add_channel(self, topic: str, type_name: str, qos_profiles_yaml: str | None = None,
                    type_hash: object = None) -> int:
        """Register a topic (and its type's schema, once per type) and return its channel id.

        Args:
            topic: the topic name as recorded, e.g. ``/drill_twin/bit_state``.
            type_name: ``pkg/msg/Type``; must be installed (its ``.msg`` files make the schema).
            qos_profiles_yaml: ``offered_qos_profiles`` text (see :mod:`.qos`); default
                :func:`~.qos.reliable_qos_yaml` (reliable, keep_last 10, volatile).
            type_hash: ``RIHS01_…`` string or rclpy ``TypeHash``; default: read from the installed ``.json``.

        Registering a topic again with the same type returns the existing id (as rosbag2 does); with another type
        it raises :class:`~drill_twin.core.errors.ParameterError`.
        """
        if not isinstance(topic, str) or not topic:
            raise ParameterError("topic", topic, "a non-empty topic name")
        if full_type_name(type_name) != type_name:
            raise ParameterError(f"type of topic {topic}", type_name, f"the full name {full_type_name(type_name)!r}")
        with self._lock:
            return self._add_channel(topic, type_name, qos_profiles_yaml, type_hash)

    def _add_channel(self, topic: str, type_name: str, qos_profiles_yaml: str | None, type_hash: object) -> int:
        self._check_open()
        if topic in self._channels:
            channel_id, known_type = self._channels[topic]
            if known_type != type_name:
                raise ParameterError(f"type of topic {topic}", type_name, f"{known_type!r}, as first registered")
            return channel_id
        metadata = {
            "offered_qos_profiles": reliable_qos_yaml() if qos_profiles_yaml is None else qos_profiles_yaml,
            "topic_type_hash": self._type_hash(type_name, type_hash),
        }
        channel_id = self._writer.register_channel(topic, "cdr", self._schema_id(type_name), metadata)
        self._channels[topic] = (channel_id, type_name)
        self._sequence[channel_id] = 0
        return channel_id

    def channel_id(self, topic: str) -> int:
        """The channel id of a registered topic."""
        try:
            return self._channels[topic][0]
        except KeyError:
            known = ", ".join(sorted(self._channels)) or "none yet"
            raise ParameterError("topic", topic, f"a topic registered with add_channel() ({known})") from None

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics -> type names."""
        return {topic: type_name for topic, (_, type_name) in self._channels.items()}

    # -- messages and metadata -----------------------------------------------------------------------------------

    def write(self, channel: int | str, cdr: bytes | bytearray | memoryview, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Args:
            channel: a channel id from :meth:`add_channel`, or a registered topic name.
            cdr: the CDR bytes including the 4-byte encapsulation header (what ``raw=True`` subscriptions deliver
                and ``rclpy.serialization.serialize_message`` returns).
            log_time_ns: receive time, nanoseconds since the Unix epoch (or sim-time epoch); playback order.
            publish_time_ns: send time, same clock; defaults to ``log_time_ns``.
        """
        self._check_open()
        channel_id = self.channel_id(channel) if isinstance(channel, str) else channel
        if channel_id not in self._sequence:
            raise ParameterError("channel", channel, f"a channel id returned by add_channel() {sorted(self._sequence)}")
        log_time = _check_time("log_time_ns", log_time_ns)
        publish = log_time if publish_time_ns is None else _check_time("publish_time_ns", publish_time_ns)
        if not isinstance(cdr, (bytes, bytearray, memoryview)):
            raise ParameterError("cdr", type(cdr).__name__, "bytes (serialized CDR)")
        with self._lock:
            self._check_open()
            sequence = self._sequence[channel_id]
            self._sequence[channel_id] = (sequence + 1) & 0xFFFFFFFF
            with self._naming_errors():
                self._writer.add_message(channel_id, log_time, bytes(cdr), publish, sequence)
            self.message_count += 1

    def write_message(self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Serialize an rclpy message object and append it; registers ``topic`` with defaults on first use."""
        if topic not in self._channels:
            self.add_channel(topic, message_type_name(msg))
        self.write(topic, serialize(msg), log_time_ns, publish_time_ns)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write a metadata record (a name and string key/value pairs) now, outside any chunk.

        The name ``rosbag2`` is refused: rosbag2 parses that record strictly as its full bag metadata.
        """
        self._check_open()
        if not isinstance(name, str) or not name:
            raise ParameterError("metadata name", name, "a non-empty string")
        if name == "rosbag2":
            raise ParameterError("metadata name", name, "any name but 'rosbag2' (rosbag2 decodes that record strictly)")
        bad = {k: type(v).__name__ for k, v in data.items() if not (isinstance(k, str) and isinstance(v, str))}
        if bad:
            raise ParameterError(f"metadata {name!r}", bad, "string keys and string values")
        with self._lock, self._naming_errors():
            self._check_open()
            self._writer.add_metadata(name, dict(data))

    def add_drill_twin_metadata(self, config_yaml: str, extra: Mapping[str, str] | None = None) -> None:
        """Write the ``drill_twin`` record: the resolved configuration and the package version, to re-simulate.

        Call it right after opening, so that it survives a crash. ``extra`` adds string entries (e.g. command).
        """
        if not isinstance(config_yaml, str):
            raise ParameterError("config_yaml", type(config_yaml).__name__, "the resolved configuration as YAML text")
        self.add_metadata(DRILL_TWIN_METADATA, {**(extra or {}), CONFIG_YAML_KEY: config_yaml,
                                                VERSION_KEY: __version__})

    # -- durability and closing -----------------------------------------------------------------------------------

    def flush(self, fsync: bool = False) -> None:
        """End the current chunk and hand everything written so far to the OS.

        After this returns, a SIGKILL of this process loses nothing written before it. With ``fsync=True`` the
        data is also forced to the disk (survives power loss; costs milliseconds). Each flush ends a chunk, so
        flushing more often than every ~100 ms makes compression worse and the index bigger.
        """
        with self._lock, self._naming_errors():
            self._check_open()
            if hasattr(self._writer, "flush"):
                self._writer.flush()
            else:  # older mcap releases have no public way to end a chunk: use the private method
                self._writer._Writer__finalize_chunk()  # type: ignore[attr-defined]
                self._file.flush()
            if fsync:
                os.fsync(self._file.fileno())

    def close(self) -> None:
        """Write the last chunk, the summary (schemas, channels, statistics, indexes) and the footer; close the file.

        Calling it again does nothing.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            with self._naming_errors():
                try:
                    self._writer.finish()
                finally:
                    self._file.close()

    @contextlib.contextmanager
    def _naming_errors(self):
        """An OSError of the file (disk full, I/O error) as McapFileError naming it."""
        try:
            yield
        except OSError as exc:
            raise McapFileError(self.path, exc.strerror or str(exc)) from None

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    def __enter__(self) -> "McapLogWriter":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- internals -----------------------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise McapWriterClosedError(self.path, "the writer is closed", "open a new McapLogWriter")

    def _schema_id(self, type_name: str) -> int:
        if type_name not in self._schemas:
            definition = message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(definition.name, definition.encoding,
                                                                    definition.data)
        return self._schemas[type_name]

    @staticmethod
    def _type_hash(type_name: str, given: object) -> str:
        if given is not None:
            try:
                return format_type_hash(given)
            except ValueError as exc:
                raise ParameterError("type_hash", given, "an RIHS01 string or an rclpy TypeHash", str(exc)) from None
        try:
            return type_hash(type_name)
        except MessageDefinitionError as exc:
            _log.warning("no type hash for %s, writing an empty topic_type_hash: %s", type_name, exc)
            return ""


def serialize(msg: Any) -> bytes:
    """CDR bytes of an rclpy message object: :func:`.cdr.encode` for the twin's per-sample types, else
    ``rclpy.serialization.serialize_message`` (imports rclpy)."""
    from . import cdr

    if cdr.encodable(msg):
        return cdr.encode(msg)
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def message_type_name(msg_or_class: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message object or class (from its generated module ``pkg.msg._type``)."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split(".")
    if len(parts) < 2:
        raise ParameterError("message", cls.__name__, "an rclpy message (class from a generated pkg.msg module)")
    return full_type_name(f"{parts[0]}/{parts[1]}/{cls.__name__}")


def _check_time(name: str, value: object) -> int:
    """``value`` as an int (numpy integers accepted) if it is a valid MCAP timestamp, in ns."""
    try:
        ns = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        ns = -1
    if isinstance(value, bool) or not 0 <= ns <= _U64_MAX:
        raise ParameterError(name, value, "an integer number of nanoseconds in [0, 2**64)")
    return ns
