"""Measured surface signals as a rig streams them: range checks, reordering, late, duplicate and stale data.

A sample is ``(channel, stamp_s, value)`` in SI units, ``stamp_s`` the measurement time [s] on the rig's clock.
:class:`RigInputs` takes samples in arrival order and releases them in stamp order once they are older than the
newest stamp by ``reorder_window_s``; a sample that arrives after a later one was released is *late* and dropped
(the estimator cannot step back), as are exact duplicates. Every decision is counted per channel, with the rate,
the period jitter and the largest gap (:meth:`RigInputs.report`). No ROS here.
"""
from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Iterator

from ..core.errors import ParameterError


@dataclass(frozen=True)
class ChannelSpec:
    """One measured signal: its name (topic ``rig/<name>``), unit, accepted range and role."""

    name: str
    unit: str
    lo: float
    hi: float
    used: bool  # True: drives or corrects the model; False: accepted, checked and reported only (issue 18)
    doc: str


#: The rig's surface signals. rotary_speed and wob drive the model, surface_torque corrects it, and so does
#: hook_load while the string trips without rotation; bit_depth is compared with the model's bit depth and says
#: whether the string trips (follow/tripping.py).
CHANNELS: tuple[ChannelSpec, ...] = (
    ChannelSpec("rotary_speed", "rad/s", -5.0, 60.0, True, "top-drive rotary speed"),
    ChannelSpec("surface_torque", "N*m", -2e5, 5e5, True, "top-drive (surface) torque, positive drilling"),
    ChannelSpec("hook_load", "N", 0.0, 2e7, False, "hook load (tripping without rotation: the friction)"),
    ChannelSpec("wob", "N", 0.0, 2e6, False, "weight on bit from surface (imposed at the members' bit)"),
    ChannelSpec("bit_depth", "m", 0.0, 20000.0, False, "measured depth of the bit (checked against the model)"),
)
CHANNEL_NAMES = tuple(c.name for c in CHANNELS)
_SPECS = {c.name: c for c in CHANNELS}
RATE_RANGE_HZ = (0.5, 100.0)  # the data rates the follower is specified and tested for


@dataclass
class ChannelStats:
    """Counters of one channel (see :meth:`RigInputs.report`)."""

    received: int = 0
    released: int = 0
    rejected: int = 0  # bad value (non-finite, out of range) or bad stamp
    late: int = 0  # arrived after a later sample was released
    duplicates: int = 0
    reordered: int = 0  # arrived before an earlier-stamped one, put back in order
    gaps: int = 0  # periods longer than the gap threshold (surface_torque) or 5 median periods (others)
    max_gap_s: float = 0.0
    last_stamp_s: float = -math.inf  # newest stamp received
    last_arrival_s: float = -math.inf  # wall time of the newest arrival
    last_error: str = ""
    periods: deque = field(default_factory=lambda: deque(maxlen=50))

    def rate_hz(self) -> float:
        """Median sample rate of the last 50 released periods [Hz] (nan before two samples)."""
        if not self.periods:
            return math.nan
        p = sorted(self.periods)[len(self.periods) // 2]
        return 1.0 / p if p > 0.0 else math.nan

    def jitter_s(self) -> float:
        """Standard deviation of the last 50 released periods [s] (nan before three samples)."""
        if len(self.periods) < 2:
            return math.nan
        m = sum(self.periods) / len(self.periods)
        return math.sqrt(sum((p - m) ** 2 for p in self.periods) / (len(self.periods) - 1))


def check_sample(name: str, stamp_s: object, value: object) -> tuple[float, float]:
    """``(stamp_s, value)`` as floats, or :class:`ParameterError` naming the channel, the value and its range."""
    spec = _SPECS.get(name)
    if spec is None:
        raise ParameterError("rig channel", name, "one of " + ", ".join(CHANNEL_NAMES))
    expected = f"a finite value in [{spec.lo:g}, {spec.hi:g}] {spec.unit}"
    try:
        t = float(stamp_s)
    except (TypeError, ValueError):
        t = math.nan
    if not math.isfinite(t) or t < 0.0:
        raise ParameterError(f"rig/{name} stamp", stamp_s, "a finite time >= 0 s")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"rig/{name}", value, expected) from None
    if not (math.isfinite(v) and spec.lo <= v <= spec.hi):
        raise ParameterError(f"rig/{name}", value, expected)
    return t, v


class RigInputs:
    """Reorder buffer and bookkeeping of the rig's channels.

    Args:
        reorder_window_s: hold time [s] (stamp clock) before a sample is released.
        gap_s: a surface-torque period longer than this counts as a gap.
    """

    def __init__(self, reorder_window_s: float, gap_s: float) -> None:
        self.window_s = float(reorder_window_s)
        self.gap_s = float(gap_s)
        self.stats = {name: ChannelStats() for name in CHANNEL_NAMES}
        self._heap: list[tuple[float, int, str, float]] = []
        self._seq = 0
        self._newest = -math.inf  # newest stamp received on any channel
        self._released_to = -math.inf  # every sample up to this stamp has been released
        self._last_released = {name: -math.inf for name in CHANNEL_NAMES}

    def add(self, name: str, stamp_s: object, value: object, arrival_s: float | None = None) -> str:
        """Take one sample; return "" if accepted, else the one-line reason it was dropped (also counted)."""
        st = self.stats.get(name)
        if st is None:
            return str(ParameterError("rig channel", name, "one of " + ", ".join(CHANNEL_NAMES)))
        st.received += 1
        try:
            t, v = check_sample(name, stamp_s, value)
        except ParameterError as exc:
            st.rejected += 1
            st.last_error = str(exc)
            return st.last_error
        if arrival_s is not None:
            st.last_arrival_s = float(arrival_s)
        if t <= self._last_released[name] or t < self._released_to:
            if t == self._last_released[name]:
                st.duplicates += 1
                return f"rig/{name}: duplicate stamp {t:.3f} s dropped"
            st.late += 1
            return (f"rig/{name}: sample stamped {t:.3f} s arrived after {self._released_to:.3f} s was processed "
                    f"(later than follow.reorder_window_s = {self.window_s:g} s): dropped")
        if t < st.last_stamp_s:
            st.reordered += 1
        st.last_stamp_s = max(st.last_stamp_s, t)
        self._newest = max(self._newest, t)
        heapq.heappush(self._heap, (t, self._seq, name, v))
        self._seq += 1
        return ""

    def release(self, flush: bool = False) -> Iterator[tuple[str, float, float]]:
        """Yield ``(name, stamp_s, value)`` in stamp order: those older than the newest stamp by the reorder window
        (all of them with ``flush``)."""
        limit = math.inf if flush else self._newest - self.window_s
        while self._heap and self._heap[0][0] <= limit:
            t, _, name, v = heapq.heappop(self._heap)
            if t == self._last_released[name]:  # two arrivals with one stamp, both still held
                self.stats[name].duplicates += 1
                continue
            self._note_release(name, t)
            self._released_to = t
            yield name, t, v

    def _note_release(self, name: str, t: float) -> None:
        st = self.stats[name]
        prev = self._last_released[name]
        self._last_released[name] = t
        st.released += 1
        if prev == -math.inf:
            return
        period = t - prev
        limit = self.gap_s if name == "surface_torque" else 5.0 / st.rate_hz() if st.periods else math.inf
        if period > limit:
            st.gaps += 1
        else:
            st.periods.append(period)
        st.max_gap_s = max(st.max_gap_s, period)

    def stale(self, now_s: float, stale_s: float, names: tuple[str, ...] = ("rotary_speed", "surface_torque")
              ) -> list[str]:
        """The channels among ``names`` whose last arrival is older than ``stale_s`` at wall time ``now_s``."""
        return [n for n in names if now_s - self.stats[n].last_arrival_s > stale_s]

    def report(self) -> dict[str, dict[str, float | int | str]]:
        """Per channel: counts, rate [Hz], jitter [s], largest gap [s], the last rejection."""
        out = {}
        for name, st in self.stats.items():
            out[name] = {"received": st.received, "released": st.released, "rejected": st.rejected,
                         "late": st.late, "duplicates": st.duplicates, "reordered": st.reordered, "gaps": st.gaps,
                         "max_gap_s": st.max_gap_s, "rate_hz": st.rate_hz(), "jitter_s": st.jitter_s(),
                         "last_error": st.last_error}
        return out


__all__ = ["CHANNELS", "CHANNEL_NAMES", "ChannelSpec", "ChannelStats", "RATE_RANGE_HZ", "RigInputs",
           "check_sample"]
