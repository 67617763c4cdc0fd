"""Playback of MCAP logs (ours or rosbag2's): the raw CDR republished with the logged timing.

:class:`Player` opens the log (clear :class:`~drill_twin.mcap_io.McapFileError` for a missing, foreign or truncated
file), creates one publisher per playable topic and republishes the bytes from a dedicated thread that sleeps to
absolute deadlines: message *k* goes out at ``start + (log_time_k - log_time_first) / rate``. A message that is
late is sent at once (nothing is dropped), so delays never accumulate.

- Every CRC of the file is checked before anything is published (a damaged chunk is a
  :class:`~drill_twin.mcap_io.CorruptMcapError` naming its byte offset), and a message whose log time lies outside
  the file's own time range (its statistics record) is never published (counted in ``out_of_range``).
- Types whose Python package is not installed are skipped, with one warning per type; the rest plays.
- Publisher QoS follows the channel's ``offered_qos_profiles`` (integer enums of older bags or Jazzy strings), as
  rosbag2 adapts it: reliable only if every recorded publisher was, transient-local only if every one was,
  keep-last with the recorded depth (10 when unknown). Unparseable or absent: reliable, volatile, depth 10.
  Volatile publishers keep at least ``queue_depth`` messages, so that reliable retransmission still reaches a
  subscriber whose side of discovery completes late (the first messages are otherwise lost).
- ``clock``: ``/clock`` carries the log time ("player time", interpolated between messages) at ``clock_rate_hz``
  and once before playing, so nodes with ``use_sim_time`` follow the log (as rosbag2's ``--clock``).

Used by ``drill-twin replay`` (:mod:`drill_twin.commands.replay`) and ``player_node``.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.errors import ParameterError
from ..core.settings import setting
from ..mcap_io import McapFileError, McapLog, open_log
from .flat_settings import message_class

_RELIABILITY = {1: "reliable", 2: "best_effort"}  # integer enums of bags older than Jazzy (rmw order)
_DURABILITY = {1: "transient_local", 2: "volatile"}
_HISTORY = {1: "keep_last", 2: "keep_all"}


@dataclass(frozen=True)
class PlayerSettings:
    """What to play and how (the parameters of ``player_node``, the options of ``drill-twin replay``)."""

    file: str = setting("", "", doc="the .mcap log to play", live=False)
    rate: float = setting(1.0, "-", 0.001, 1000.0, "playback speed: 2 = twice as fast", live=False)
    loop: bool = setting(False, "", doc="start again at the end, until stopped", live=False)
    topics: tuple[str, ...] = setting(("",), "", doc="play only these recorded topics; [''] = all", live=False)
    remap: tuple[str, ...] = setting(("",), "", doc="rename topics: 'old:=new' entries", live=False)
    clock: bool = setting(False, "", doc="publish /clock with the log time (for use_sim_time listeners)",
                          live=False)
    clock_rate_hz: float = setting(100.0, "Hz", 1.0, 10000.0, "/clock publishing rate with clock on", live=False)
    start_offset_s: float = setting(0.0, "s", 0.0, 1e9, "skip this much log time at the start", live=False)
    queue_depth: int = setting(100, "-", 1, 100000, "keep-last depth of the volatile publishers (at least the "
                               "recorded one): what reliable retransmission can still deliver", live=False)
    wait_for_subscribers: bool = setting(False, "", doc="before playing, wait until every played topic that has "
                                         "messages has a subscriber (messages sent before a subscriber matched never "
                                         "reach it); the topics waited for are logged", live=False)
    wait_timeout_s: float = setting(30.0, "s", 0.0, 1e6, "with wait_for_subscribers: play anyway after this long, "
                                    "with a warning naming the topics still without a subscriber; 0 = no limit",
                                    live=False)
    delay_s: float = setting(0.5, "s", 0.0, 3600.0, "then wait this long before playing (time for discovery to "
                             "match the subscribers)", live=False)

    def remaps(self) -> dict[str, str]:
        """``remap`` as a dict (raises ParameterError on an entry without ``:=``)."""
        out = {}
        for entry in (r.strip() for r in self.remap if r.strip()):
            old, sep, new = entry.partition(":=")
            if not sep or not old.strip() or not new.strip():
                raise ParameterError("remap", entry, "'old_topic:=new_topic'")
            out[old.strip()] = new.strip()
        return out


def qos_from_offers(offered_qos_profiles: str, min_volatile_depth: int = 1) -> QoSProfile:
    """Publisher QoS for a channel's ``offered_qos_profiles`` YAML (see the module docstring).

    Args:
        offered_qos_profiles: the channel metadata (YAML list; "" or unparseable gives the default).
        min_volatile_depth: the least keep-last depth of a volatile publisher.
    """
    default = QoSProfile(depth=max(10, min_volatile_depth))
    try:
        offers = yaml.safe_load(offered_qos_profiles) if offered_qos_profiles else None
        if not isinstance(offers, list) or not offers or not all(isinstance(o, dict) for o in offers):
            return default
        rel = [_RELIABILITY.get(o.get("reliability"), o.get("reliability")) for o in offers]
        dur = [_DURABILITY.get(o.get("durability"), o.get("durability")) for o in offers]
        depths = [int(o.get("depth") or 0) for o in offers
                  if _HISTORY.get(o.get("history"), o.get("history")) == "keep_last"]
    except (yaml.YAMLError, TypeError, ValueError, AttributeError):
        return default
    depth = max(depths) if depths and max(depths) > 0 else 10
    latched = all(d == "transient_local" for d in dur)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth if latched else max(depth, min_volatile_depth),
        reliability=ReliabilityPolicy.RELIABLE if all(r == "reliable" for r in rel) else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Player:
    """Plays one log through ``node``'s publishers.

    Args:
        node: the rclpy node that owns the publishers (and whose logger reports).
        settings: see :class:`PlayerSettings`.

    Raises:
        McapFileError: the file is missing, not MCAP, truncated (hint: drill-twin recover) or corrupt.
        ParameterError: a bad remap entry, or a rate <= 0.
    """

    def __init__(self, node: Any, settings: PlayerSettings) -> None:
        if not settings.rate > 0:
            raise ParameterError("rate", settings.rate, "a playback speed factor > 0")
        remaps = settings.remaps()
        self.settings = settings
        self._logger = node.get_logger()
        self._log: McapLog = open_log(settings.file)
        try:
            unverified = self._log.check_intact().unverified_note()  # every CRC before anything is published
        except McapFileError:
            self._log.close()
            raise
        note = self._log.recovery_note()
        if note:
            self._logger.warn(f"{settings.file}: {note}")
        if unverified:
            self._logger.warn(f"{settings.file}: {unverified}")
        wanted = {t.strip() for t in settings.topics if t.strip()}
        self.skipped_types: dict[str, str] = {}
        self.published: dict[str, int] = {}
        self._publishers: dict[str, Any] = {}
        for channel in self._log.channels.values():
            if (wanted and channel.topic not in wanted) or channel.topic in self._publishers:
                continue
            if channel.type_name in self.skipped_types:
                continue
            try:
                msg_type = message_class(channel.type_name)
            except LookupError as exc:
                self.skipped_types[channel.type_name] = str(exc)
                self._logger.warn(f"skipping the topics of type {channel.type_name}: {exc}")
                continue
            topic = remaps.get(channel.topic, channel.topic)
            qos = qos_from_offers(channel.offered_qos_profiles, settings.queue_depth)
            try:
                self._publishers[channel.topic] = node.create_publisher(msg_type, topic, qos)
            except Exception as exc:  # noqa: BLE001 - e.g. an invalid topic name or missing type support
                self._logger.warn(f"skipping {channel.topic}: cannot publish it as {topic}: {exc}")
                continue
            self.published[channel.topic] = 0
        # a log without a statistics record counts 0 everywhere: then every played topic may have messages
        counted = self._log.message_count > 0
        self._with_messages = sorted({c.topic for c in self._log.channels.values()
                                      if c.topic in self._publishers and (c.message_count > 0 or not counted)})
        self._clock_pub = None
        if settings.clock:
            from rosgraph_msgs.msg import Clock
            self._clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=1))
            self._clock_msg = Clock()
        time_range = self._log.time_range_ns
        self._first_ns = time_range[0] if time_range else 0
        self._last_ns = time_range[1] if time_range else 0
        self.out_of_range = 0  # messages not published: log time outside the file's own time range
        self._start_ns = self._first_ns + round(settings.start_offset_s * 1e9)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.loops = 0
        self.max_late_s = 0.0
        self.error = ""
        self.done = threading.Event()

    @property
    def topics(self) -> list[str]:
        """The recorded topics being played (before remapping)."""
        return list(self._publishers)

    def start(self) -> None:
        """Play in a background thread; :attr:`done` is set at the end (never with ``loop``) or on :meth:`stop`."""
        self._thread = threading.Thread(target=self.run, name="drill_twin_player", daemon=True)
        self._thread.start()

    def stop(self, wait_acked_s: float = 0.0) -> None:
        """Stop playing (returns once the thread ended) and close the file.

        Args:
            wait_acked_s: first wait up to this long [s] for reliable subscribers to acknowledge what was sent, so
                that the last messages are not lost when the process exits right after.
        """
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        if wait_acked_s > 0:
            from rclpy.duration import Duration

            end = time.monotonic() + wait_acked_s
            for pub in self._publishers.values():
                pub.wait_for_all_acked(Duration(nanoseconds=max(0, round((end - time.monotonic()) * 1e9))))
        self._log.close()

    def run(self) -> None:
        """Play in the calling thread until the end (or forever with ``loop``, until :meth:`stop`)."""
        try:
            if self.settings.wait_for_subscribers and not self.wait_for_subscribers():
                return
            if self._stop.wait(self.settings.delay_s):
                return
            while not self._stop.is_set():
                self._play_once()
                self.loops += 1
                if not self.settings.loop:
                    break
        except McapFileError as exc:  # e.g. a chunk that cannot be decoded: what came before it was played
            self.error = str(exc)
            self._logger.error(f"playback stopped: {exc}")
        finally:
            self.done.set()

    def without_subscriber(self) -> list[str]:
        """The played topics that have messages in the log but no subscriber yet (the ones waited for)."""
        return [t for t in self._with_messages if self._publishers[t].get_subscription_count() == 0]

    def wait_for_subscribers(self, remind_s: float = 10.0) -> bool:
        """Wait until every played topic with messages has a subscriber, at most ``wait_timeout_s``; log what is
        waited for (at the start, then every ``remind_s``) and a timeout. False if stopped meanwhile."""
        timeout, t0 = self.settings.wait_timeout_s, time.monotonic()
        waiting = self.without_subscriber()
        limit = f"up to {timeout:g} s" if timeout > 0 else "without a time limit"
        if waiting:
            self._logger.info(f"waiting {limit} for a subscriber on each of {len(waiting)} topics with messages: "
                              + ", ".join(waiting))
        remind = t0 + remind_s
        while waiting:
            if self._stop.wait(0.01):
                return False
            waiting, now = self.without_subscriber(), time.monotonic()
            if waiting and timeout > 0 and now - t0 >= timeout:
                self._logger.warn(f"no subscriber after {timeout:g} s on {', '.join(waiting)}: playing anyway")
                return True
            if waiting and now >= remind:
                self._logger.info(f"still waiting for a subscriber on: {', '.join(waiting)}")
                remind = now + remind_s
        self._logger.info(f"every topic with messages has a subscriber ({time.monotonic() - t0:.1f} s): playing")
        return True

    def _play_once(self) -> None:
        rate, base = self.settings.rate, self._start_ns
        clock_period = 1.0 / self.settings.clock_rate_hz
        t0 = time.monotonic()
        next_clock = t0
        if self._clock_pub is not None:
            self._publish_clock(base)
            next_clock += clock_period
        if not self._publishers:
            return
        last_ns = None
        for m in self._log.messages(self.topics, start_ns=base):
            if not self._first_ns <= m.log_time_ns <= self._last_ns:
                self._count_out_of_range(m)
                continue
            due = t0 + (m.log_time_ns - base) / 1e9 / rate
            while True:
                now = time.monotonic()
                if now >= due:
                    if self._clock_pub is not None and now >= next_clock:  # late (a loaded machine): the clock
                        self._publish_clock(m.log_time_ns)  # still steps, to this message's time, before it
                        next_clock = now + clock_period
                    break
                if self._clock_pub is not None and now >= next_clock:
                    self._publish_clock(base + round((now - t0) * rate * 1e9))
                    next_clock += clock_period
                    continue
                wake = min(due, next_clock) if self._clock_pub is not None else due
                if self._stop.wait(wake - now):
                    return
            self.max_late_s = max(self.max_late_s, now - due)
            self._publishers[m.topic].publish(m.cdr)
            self.published[m.topic] += 1
            last_ns = m.log_time_ns
            if self._stop.is_set():
                return
        if self._clock_pub is not None and last_ns is not None:  # the end of the log, whatever the scheduler did
            self._publish_clock(last_ns)

    def _count_out_of_range(self, m) -> None:
        """A message stamped outside the statistics' [first, last] log time is damaged: never published."""
        self.out_of_range += 1
        if self.out_of_range == 1:
            self._logger.warn(f"{self.settings.file}: not publishing messages whose log time lies outside the "
                              f"file's time range [{self._first_ns}, {self._last_ns}] ns (first: {m.topic} at "
                              f"{m.log_time_ns} ns); the file is damaged")

    def _publish_clock(self, t_ns: int) -> None:
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(max(int(t_ns), 0), 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)

    def summary_line(self) -> str:
        total = sum(self.published.values())
        skipped = f"; skipped types: {', '.join(sorted(self.skipped_types))}" if self.skipped_types else ""
        if self.out_of_range:
            skipped += f"; not published (log time outside the file's range): {self.out_of_range}"
        return (f"played {total} messages on {len(self.published)} topics from {self.settings.file} "
                f"({self.loops} pass{'es' if self.loops != 1 else ''}, max lateness {self.max_late_s * 1e3:.1f} ms)"
                f"{skipped}")
