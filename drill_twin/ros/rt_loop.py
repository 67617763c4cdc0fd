"""The twin's real-time machinery, without ROS: a paced loop and the engine it drives (unit-testable).

:class:`RealTimeLoop` calls ``tick(slots)`` on a dedicated thread at absolute deadlines of a monotonic clock
(``deadline_k = t0 + k * period``, so errors never accumulate; docs/ROS.md gives the measured
figures against ``create_timer``). Catch-up policy: a tick late by less than ``publish_tolerance_s`` (and less
than a period) is simply run, and the following ticks run back to back until the schedule is met again, so every
slot is published. A tick later than that runs all the missed physics in one go and publishes once (``slots > 1``:
the skipped publish slots are counted; physics steps are never dropped), so simulated time stays locked to wall
time x real_time_factor. Only a backlog beyond ``max_catchup_s`` (a suspended process, a long blocking
reconfiguration) is dropped: the schedule is re-anchored to now and the lost time is counted as a slip.

:class:`TwinEngine` owns the :class:`~drill_twin.core.simulator.Simulator` and the vibration monitor. Setpoints and
configuration changes arrive from other threads and are applied under :attr:`TwinEngine.lock`, i.e. between
steps. Slew limits, the command timeout and the twin's monotonic time (which survives ``reset``) live here.
"""
from __future__ import annotations

import collections
import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from ..core import rotor as R
from ..core.derived import steps_per_sample
from ..core.equivalent import critical_wob_n
from ..core.errors import ParameterError
from ..core.params import Config, rpm_to_rad_s
from ..core.settings import replace_dotted
from ..core.simulator import Simulator, Snapshot

log = logging.getLogger(__name__)

#: At most one saturation WARN (with its INFO at the end) per this interval of wall time [s].
SATURATION_REPORT_S = 60.0
#: Ticks whose per-slot cost decides saturation (their median; docs/ROS.md).
COST_WINDOW = 32
SWITCH_INTERVAL_S = 1e-3  # GIL switch interval while a loop runs [s] (CPython's default is 5 ms)


class LoopStats:
    """Counters of a paced loop. Window statistics cover the ticks since the last :meth:`take_window`."""

    def __init__(self) -> None:
        self.ticks = self.overruns = self.skipped_slots = self.slips = self.errors = 0
        self.slipped_s = 0.0
        self._periods: list[float] = []
        self._late: list[float] = []
        self._sim_s = 0.0
        self._busy_s = 0.0
        self._at_window_start = (0, 0, 0)  # overruns, skipped_slots, slips when the window began
        self.history: list[tuple[float, float]] | None = None  # (period, late) of every tick, if enabled

    def keep_history(self) -> None:
        """Keep (period [s], lateness [s]) of every tick from now on in :attr:`history` (for benchmarks)."""
        self.history = []

    def add(self, period_s: float | None, late_s: float, sim_s: float, busy_s: float = 0.0) -> None:
        """One tick: wall time since the previous wake-up (None for the first), lateness, simulated s advanced,
        wall time spent in the tick."""
        self.ticks += 1
        if period_s is not None:
            self._periods.append(period_s)
            self._late.append(late_s)
            self._sim_s += sim_s
            self._busy_s += busy_s
            if self.history is not None:
                self.history.append((period_s, late_s))

    def take_window(self, nominal_period_s: float) -> dict[str, Any]:
        """Statistics of the window since the previous call, then start a new window.

        Keys: rate_hz (ticks per wall second), period_err_p99_ms / _max_ms (|period - nominal|), late_p99_ms
        (wake-up after the deadline), rtf (simulated s per wall s), the cumulative counters, their increase in
        this window (``window_overruns``, ``window_skipped_slots``, ``window_slips``), and the raw ``periods_s`` /
        ``late_s`` arrays (for benchmarks). Rates are 0 for a window without ticks.
        """
        periods, late = np.asarray(self._periods), np.asarray(self._late)
        wall = float(periods.sum())
        err = np.abs(periods - nominal_period_s) if periods.size else np.zeros(1)
        out = {
            "rate_hz": periods.size / wall if wall > 0 else 0.0, "rtf": self._sim_s / wall if wall > 0 else 0.0,
            "utilization": self._busy_s / wall if wall > 0 else 0.0,
            "period_err_p99_ms": float(np.percentile(err, 99)) * 1e3, "period_err_max_ms": float(err.max()) * 1e3,
            "late_p99_ms": float(np.percentile(late, 99)) * 1e3 if late.size else 0.0, "window_s": wall,
            "ticks": self.ticks, "overruns": self.overruns, "skipped_slots": self.skipped_slots,
            "slips": self.slips, "slipped_s": self.slipped_s, "errors": self.errors,
            "periods_s": periods, "late_s": late,
        }
        now = (self.overruns, self.skipped_slots, self.slips)
        for key, n, n0 in zip(("window_overruns", "window_skipped_slots", "window_slips"), now, self._at_window_start):
            out[key] = n - n0
        self._at_window_start = now
        self._periods, self._late, self._sim_s, self._busy_s = [], [], 0.0, 0.0
        return out


#: The loop status goes WARN when the p99 of |period - nominal| in the last window exceeds this fraction of the
#: nominal period (2.5 ms at 100 Hz), or when the window had an overrun, a skipped slot or a slip (docs/ROS.md).
P99_WARN_FRACTION = 0.25
#: ... or when the achieved tick rate differs from the nominal one by more than this fraction.
RATE_WARN_FRACTION = 0.05


def loop_health(window: Mapping[str, Any], nominal_period_s: float, paused: bool = False,
                fault: str = "") -> tuple[str, str]:
    """The loop status of one :meth:`LoopStats.take_window` window: (``"ok"`` | ``"warn"`` | ``"error"``, message).

    A numerical fault is an error (nothing is stepped or published until a reset); a paused twin is ok and says
    so; otherwise every breach of the thresholds above is named in the message.
    """
    if fault:
        return "error", f"numerical fault, stepping stopped until reset: {fault}"
    if paused:
        return "ok", "paused: not stepping, no state messages"
    problems = []
    for key, what in (("window_overruns", "overruns"), ("window_skipped_slots", "skipped slots"),
                      ("window_slips", "slips")):
        if window.get(key, 0) > 0:
            problems.append(f"{window[key]} {what}")
    if nominal_period_s > 0.0:
        limit_ms = P99_WARN_FRACTION * nominal_period_s * 1e3
        if window.get("period_err_p99_ms", 0.0) > limit_ms:
            problems.append(f"p99 period error {window['period_err_p99_ms']:.2f} ms > {limit_ms:g} ms")
        nominal_hz = 1.0 / nominal_period_s
        if window.get("window_s", 0.0) > 0.0 and abs(window["rate_hz"] - nominal_hz) > RATE_WARN_FRACTION * nominal_hz:
            problems.append(f"rate {window['rate_hz']:.1f} Hz instead of {nominal_hz:g} Hz")
    if problems:
        return "warn", "behind schedule in the last window: " + ", ".join(problems)
    return "ok", "ok"


class RealTimeLoop:
    """Call ``tick(slots) -> simulated seconds advanced`` every ``slot_s / real_time_factor`` wall seconds.

    Args:
        tick: the work of ``slots`` publish slots (>= 1) with one publish; returns the simulated seconds advanced.
        slot_s: callable returning the simulated length of one publish slot [s] (read every tick: it may change).
        real_time_factor: 1 = real time, 0 = as fast as possible (no sleeping, one slot per tick).
        min_sleep_s: the loop sleeps only when at least this far ahead of the next deadline [s]; closer, it runs
            the slot early (a sleep costs a wake-up and overshoots by ~0.1 ms; at short periods slots run in bursts).
        publish_tolerance_s: lateness [s] up to which every slot is still published (ticks run back to back to
            catch up); later, the missed slots are merged into one tick. At least one period.
        max_catchup_s: wall backlog beyond which the schedule is re-anchored instead of caught up [s].
        max_tick_s: wall time one tick may take [s]: the slots merged into one tick are capped from the measured
            cost of a slot, so that the engine's lock (and the GIL) are never held longer than this and the
            executor (parameters, services, diagnostics) keeps answering at every real_time_factor.
        yield_s: pause after each tick of a saturated loop [s], so that a thread waiting for the engine's lock
            gets it (a released lock is otherwise re-taken at once by this thread); at rtf 0 (one slot per tick,
            short ticks) the loop only hands over the GIL (``sleep(0)``).
        on_error: called with an exception raised by ``tick`` (the loop keeps running).
        on_saturated: called with (True, text) when the loop cannot keep up with real_time_factor and runs as fast
            as it can, and with (False, text) when it can again (default: log WARN / INFO).
    """

    def __init__(self, tick: Callable[[int], float], slot_s: Callable[[], float], real_time_factor: float = 1.0,
                 min_sleep_s: float = 2e-3, publish_tolerance_s: float = 0.05, max_catchup_s: float = 0.5,
                 max_tick_s: float = 0.05, yield_s: float = 1e-3,
                 on_error: Callable[[BaseException], None] | None = None,
                 on_saturated: Callable[[bool, str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, priority: int = 0,
                 on_priority: Callable[[bool, str], None] | None = None) -> None:
        self._tick, self._slot_s, self._clock = tick, slot_s, clock
        self.priority = int(priority)
        self._on_priority = on_priority or (lambda ok, text: (log.info if ok else log.warning)(text))
        self.realtime = False  # whether the loop thread runs under SCHED_FIFO now
        self.real_time_factor = float(real_time_factor)
        self.min_sleep_s = float(min_sleep_s)
        self.publish_tolerance_s = float(publish_tolerance_s)
        self.max_catchup_s = float(max_catchup_s)
        self.max_tick_s, self.yield_s = float(max_tick_s), float(yield_s)
        self.saturated = False  # the loop runs as fast as it can and still falls behind real_time_factor
        self._reported_on_at = -math.inf  # when the last saturation WARN was logged (loop clock)
        self._on_reported = False  # whether the current saturation was reported (its end is then, too)
        self._unreported_flips = 0
        self._slot_cost_s = 0.0  # measured wall time of one slot (moving average): how many slots a tick may merge
        self._recent_costs: collections.deque[float] = collections.deque(maxlen=COST_WINDOW)  # per-slot, recent ticks
        self._on_saturated = on_saturated or (lambda on, text: (log.warning if on else log.info)(text))
        self._on_error = on_error or (lambda exc: log.exception("tick failed", exc_info=exc))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stats = LoopStats()

    def period_s(self) -> float:
        """Nominal wall period [s] (0 when running as fast as possible)."""
        rtf = self.real_time_factor
        return self._slot_s() / rtf if rtf > 0.0 else 0.0

    def start(self) -> None:
        """Start the loop thread. Lowers the interpreter's GIL switch interval to at most 1 ms (it is 5 ms by
        default), so that a busy executor thread hands the GIL over to a waking loop within ~1 ms."""
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))
        self._thread = threading.Thread(target=self._run, name="drill_twin_rt_loop", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _sleep_until(self, deadline: float) -> None:
        while not self._stop.is_set():
            left = deadline - self._clock()
            if left <= 0.0:
                return
            time.sleep(min(left, 0.1))  # clock_nanosleep on CLOCK_MONOTONIC; 0.1 s chunks keep stop() responsive

    def _call(self, slots: int) -> float:
        try:
            return float(self._tick(slots) or 0.0)
        except Exception as exc:  # noqa: BLE001 - the loop must survive a failing tick and report it
            self.stats.errors += 1
            self._on_error(exc)
            return 0.0

    def _schedule(self, period: float, asked: bool | None) -> bool:
        """SCHED_FIFO at ``priority`` while the loop paces with sleeps between ticks (period >= 2 min_sleep_s and
        not saturated), normal scheduling otherwise (a loop running back to back must not hold a core at real-time
        priority: a saturated twin at SCHED_FIFO starved its own process's executor under load).
        Returns the state asked for, so that a refused request is not repeated every tick."""
        want = self.priority > 0 and period >= 2.0 * self.min_sleep_s and not self.saturated
        if want == asked or (asked is None and not want):
            return want
        try:
            if want:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            else:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (OSError, AttributeError) as exc:  # no CAP_SYS_NICE / rtprio limit, or not Linux
            self.realtime = False
            if want:
                self._on_priority(False, f"real-time loop: SCHED_FIFO priority {self.priority} refused ({exc}); "
                                  "running at normal priority (timing may suffer on a loaded machine)")
            return want
        self.realtime = want
        self._on_priority(True, f"real-time loop: SCHED_FIFO priority {self.priority}" if want else
                          "real-time loop: normal scheduling (the loop runs back to back at this rate)")
        return want

    def _max_slots(self) -> int:
        """Slots one tick may merge: as many as fit in max_tick_s at the measured cost of a slot (at least 1)."""
        cost = self._slot_cost_s
        return max(1, int(self.max_tick_s / cost)) if cost > 0.0 else 1

    def _measure(self, slots: int, busy_s: float) -> None:
        one = busy_s / slots
        self._slot_cost_s = one if self._slot_cost_s == 0.0 else 0.8 * self._slot_cost_s + 0.2 * one
        self._recent_costs.append(one)

    def _sustained_cost_s(self) -> float:
        """The median per-slot cost of the last COST_WINDOW ticks [s]: what decides saturation. One slow tick (a
        garbage collection, a stall of a loaded machine) moves the moving average above the period for a few ticks
        and must not declare the factor unsustainable."""
        return float(np.median(self._recent_costs)) if self._recent_costs else 0.0

    def _set_saturated(self, on: bool) -> None:
        if on == self.saturated:
            return
        self.saturated = on
        # One WARN (and its INFO) per SATURATION_REPORT_S: a loop at the edge of what the machine sustains flips
        # in and out (14 WARN lines in a minute at a 1-kHz output rate under load); the flips are counted.
        now = self._clock()
        if on and now - self._reported_on_at < SATURATION_REPORT_S:
            self._unreported_flips += 1
            return
        if not on and not self._on_reported:
            return
        self._on_reported = on
        if on:
            self._reported_on_at = now
        rtf = self.real_time_factor
        try:
            self._report_saturation(on, rtf)
        except Exception as exc:  # noqa: BLE001 - a failing report must not stop the loop
            self._on_error(exc)

    def _report_saturation(self, on: bool, rtf: float) -> None:
        cost = self._sustained_cost_s()
        able = self._slot_s() / cost if cost > 0.0 else 0.0
        more = (f" (saturated {self._unreported_flips} more times since the last line)"
                if on and self._unreported_flips else "")
        if on:
            self._unreported_flips = 0
        self._on_saturated(on, f"real_time_factor {rtf:g} is beyond what this machine sustains (about {able:.3g}): "
                               f"running as fast as possible; the achieved factor is on /diagnostics (rtf){more}"
                           if on else f"real_time_factor {rtf:g} is sustained again")

    def _run(self) -> None:
        st = self.stats
        deadline = self._clock()
        prev_wake = None
        fifo = None
        while not self._stop.is_set():
            period = self.period_s()
            fifo = self._schedule(period, fifo)
            if period <= 0.0:  # as fast as possible: no schedule (other threads get the GIL every switch interval)
                self.saturated = False
                wake = self._clock()
                sim_s = self._call(1)
                busy = self._clock() - wake
                st.add(None if prev_wake is None else wake - prev_wake, 0.0, sim_s, busy)
                self._measure(1, busy)
                prev_wake, deadline = wake, wake
                time.sleep(0)  # hand over the GIL (and the engine's lock) to a waiting thread, no pause
                continue
            if self.saturated:  # behind real_time_factor: as much as one tick may do, then yield
                deadline, prev_wake = self._saturated_tick(period, prev_wake, deadline)
                continue
            if deadline - self._clock() >= self.min_sleep_s:  # shorter sleeps overshoot: run the slot early
                self._sleep_until(deadline)
            wake = self._clock()
            late = wake - deadline
            # Late by less than the tolerance: publish this slot and run the next ones back to back (catch up).
            # Later than that: run the missed slots' physics in this tick and publish once (skip slots).
            slots = 1 + int(late // period) if late >= max(period, self.publish_tolerance_s) else 1
            if late > self.max_catchup_s:  # drop the backlog: re-anchor the schedule at now
                keep = max(1, int(self.max_catchup_s // period))
                st.slips += 1
                st.slipped_s += (slots - keep) * period
                slots, deadline = keep, wake - (keep - 1) * period
            if slots > self._max_slots() and st.ticks > 1:  # more than one tick may do
                if self._sustained_cost_s() >= period:  # and a slot costs more wall time than it has: it cannot
                    self._set_saturated(True)
                    continue
                slots = self._max_slots()  # a transient backlog (a stall): caught up over several bounded ticks
            st.skipped_slots += slots - 1
            sim_s = self._call(slots)
            now = self._clock()
            st.add(None if prev_wake is None else wake - prev_wake, late, sim_s, now - wake)
            if st.ticks > 1:
                self._measure(slots, now - wake)
            prev_wake = wake
            deadline += slots * period
            if st.ticks == 1:  # the first tick loads JIT code: start the schedule after it, do not catch it up
                deadline = prev_wake = now
            elif now > deadline:
                st.overruns += 1

    def _saturated_tick(self, period: float, prev_wake: float | None, deadline: float) -> tuple[float, float]:
        """One tick of a saturated loop: the slots due by now, at most what fits in max_tick_s; returns (deadline,
        wake). Never ahead of real_time_factor: merged slots cost less than published ones (one publish for many),
        so a saturated loop that did not wait for its schedule ran at 2-4x the factor asked for."""
        st = self.stats
        if deadline - self._clock() >= self.min_sleep_s:
            self._sleep_until(deadline)
        wake = self._clock()
        slots = max(1, min(self._max_slots(), 1 + int((wake - deadline) // period)))
        sim_s = self._call(slots)
        now = self._clock()
        st.add(None if prev_wake is None else wake - prev_wake, 0.0, sim_s, now - wake)
        st.skipped_slots += slots - 1
        self._measure(slots, now - wake)
        if self._sustained_cost_s() < 0.8 * period:  # it fits again, with a margin
            self._set_saturated(False)
        time.sleep(self.yield_s)
        deadline += slots * period
        lag = self._clock() - deadline
        if lag > self.max_catchup_s:  # far behind: drop the backlog, re-anchor at now
            st.slips += 1
            st.slipped_s += lag
            deadline += lag
        return deadline, wake


@dataclass(frozen=True)
class Frame:
    """What one tick produced: the sample to publish at twin time ``t_s`` [s] (monotonic across resets).

    ``timed_out``: the command timeout took the WOB off.
    """

    t_s: float
    snapshot: Snapshot
    metrics: Mapping[str, Any] | None
    steps: int
    fault: str
    timed_out: bool = False


def _toward(current: float, target: float, max_step: float) -> float:
    if max_step <= 0.0 or abs(target - current) <= max_step:
        return target
    return current + math.copysign(max_step, target - current)


def slew_rates(cfg: Config) -> tuple[float, float, float, float]:
    """The setpoints' slew limits: speed [rad/s per s], WOB [N/s], torque and block velocity (none: 0, the
    drawworks limits its own acceleration); 0 = no limit."""
    d = cfg.drive
    return rpm_to_rad_s(d.speed_slew_rpm_s), d.wob_slew_n_s, 0.0, 0.0


def slewed(current: np.ndarray, target: np.ndarray, rates: tuple[float, ...], sim_dt: float) -> list[float]:
    """The setpoints (rotor.N_INPUT,) one tick of ``sim_dt`` [s] moves from ``current`` toward ``target`` under ``rates``
    (:func:`slew_rates`): the engine's rule, which drill_twin.resimulate repeats for a slot whose record was lost."""
    return [_toward(current[i], target[i], rates[i] * sim_dt) for i in range(R.N_INPUT)]


class TwinEngine:
    """Simulator + vibration monitor + setpoint shaping; every public method is thread-safe.

    Args:
        cfg: the validated configuration; its drive.rotary_speed_rpm, bit.wob_n and drive.torque_n_m are the
            initial setpoints.
        notify: ``notify(level, text)`` for events the node should log (level: "warn" or "info").
        clock: monotonic wall clock [s] for the command timeout.
    """

    def __init__(self, cfg: Config, notify: Callable[[str, str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.lock = threading.RLock()
        self.sim = Simulator(cfg)
        self._target = self.sim.targets  # the setpoints (the applied inputs lag them during off_bottom)
        self._base_s = 0.0
        self._paused = False
        self._notify = notify or (lambda level, text: getattr(log, "warning" if level == "warn" else level)(text))
        self._clock = clock
        self._last_cmd: float | None = None
        self.timed_out = False
        self.rejected = 0
        self.last_rejection = ""

    # -- read-only views -------------------------------------------------------------------------------------------
    @property
    def config(self) -> Config:
        return self.sim.config

    @property
    def steps_per_slot(self) -> int:
        """Physics steps between two publishes: 1 / (output_rate_hz * dt_s), a whole number (checked on every
        configuration by :func:`drill_twin.core.derived.steps_per_sample`, as the offline runs do)."""
        return steps_per_sample(self.sim.config)

    def slot_s(self) -> float:
        """Simulated time between two publishes [s] (exactly steps_per_slot * dt_s)."""
        return self.steps_per_slot * self.sim.config.sim.dt_s

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def targets(self) -> np.ndarray:
        """Setpoint targets (speed [rad/s], WOB [N], torque [N m]); the applied ones follow under slew limits."""
        with self.lock:
            return self._target.copy()

    @property
    def applied(self) -> np.ndarray:
        """The setpoints the physics uses now (speed [rad/s], WOB [N], torque [N m])."""
        with self.lock:
            return self.sim.commands

    def t_s(self) -> float:
        """Twin time [s]: simulated seconds since start, continuing across resets."""
        with self.lock:
            return self._base_s + self.sim.t_s

    # -- inputs (any thread) -----------------------------------------------------------------------------------------
    def command(self, rotary_speed_rad_s: float | None = None, wob_n: float | None = None,
                top_drive_torque_n_m: float | None = None, block_velocity_m_s: float | None = None) -> None:
        """Accept new setpoint targets (SI), or raise ParameterError (the core's message) and keep the old ones."""
        new = {R.U_SPEED: rotary_speed_rad_s, R.U_WOB: wob_n, R.U_TORQUE: top_drive_torque_n_m,
               R.U_BLOCKV: block_velocity_m_s}
        with self.lock:
            try:
                self._set_targets({k: v for k, v in new.items() if v is not None})
            except ParameterError as exc:
                self.rejected += 1
                self.last_rejection = str(exc)
                raise
            self._last_cmd = self._clock()
            self.timed_out = False

    def _set_targets(self, new: Mapping[int, float]) -> None:
        """Validate through Simulator.set_commands; with a slew limit, restore the applied value for ramping."""
        applied = self.sim.targets  # the slewed setpoints fed to the core (its off_bottom start may lag them)
        self.sim.set_commands(*(new.get(i) for i in range(R.N_INPUT)))
        for i, v in new.items():
            self._target[i] = float(v)
        ramped = {i for i in new if i != R.U_TORQUE and slew_rates(self.sim.config)[i] > 0.0}
        if ramped:
            try:
                self.sim.set_commands(*(applied[i] if i in ramped else None for i in range(R.N_INPUT)))
            except ParameterError:  # the old value is outside limits changed meanwhile: jump to the target
                pass

    def reconfigure(self, updates: Mapping[str, Any]) -> Config:
        """Apply dotted-key changes atomically (validated by the core) or raise; the state is kept.

        A change of drive.rotary_speed_rpm, bit.wob_n or drive.torque_n_m is also a new setpoint target.
        """
        with self.lock:
            old = self.sim.config
            new = replace_dotted(old, updates)
            self.sim.configure(new)  # validates; new vibration settings restart the estimators
            targets = {}
            if "drive.rotary_speed_rpm" in updates:
                targets[R.U_SPEED] = rpm_to_rad_s(new.drive.rotary_speed_rpm)
            if "bit.wob_n" in updates:
                targets[R.U_WOB] = new.bit.wob_n
            if "drive.torque_n_m" in updates:
                targets[R.U_TORQUE] = new.drive.torque_n_m
            try:
                self._check_in_use(new)
                self._set_targets(targets)
            except Exception:
                self.sim.configure(old)
                raise
            return new

    def _check_in_use(self, cfg: Config) -> None:
        """Cross-setting rules the other way round: a new limit must admit the setpoints in use (targets and the
        applied, slewed values), else ParameterError with the reason (docs/ROS.md: refused, never clamped)."""
        speed = max(float(self._target[R.U_SPEED]), float(self.sim.targets[R.U_SPEED]))
        vmax = rpm_to_rad_s(cfg.drive.max_rotary_speed_rpm)
        if speed > vmax:
            raise ParameterError("drive.max_rotary_speed_rpm", cfg.drive.max_rotary_speed_rpm,
                                 f">= the rotary speed in use, {speed / rpm_to_rad_s(1.0):.6g} rpm (send a lower "
                                 "cmd/rotary_speed first)")
        wob = max(float(self._target[R.U_WOB]), float(self.sim.targets[R.U_WOB]))
        crit = critical_wob_n(cfg)
        if wob >= crit:
            raise ParameterError("configuration", "this change", f"a critical buckling WOB above the WOB in use, "
                                 f"{wob:.6g} N (it would be {crit:.6g} N; send a lower cmd/wob first)")

    def reset(self) -> None:
        """Restore the initial state; parameters, setpoints and the twin time line are kept."""
        with self.lock:
            self._base_s += self.sim.t_s
            self.sim.reset()  # also restarts the vibration estimators

    def set_paused(self, paused: bool) -> None:
        """Stop or resume stepping. Resuming restarts the command-timeout clock (a pause is not a lost link)."""
        with self.lock:
            if self._paused and not paused and self._last_cmd is not None:
                self._last_cmd = self._clock()
            self._paused = bool(paused)

    # -- the loop's side ---------------------------------------------------------------------------------------------
    def _shape_setpoints(self, sim_dt: float) -> None:
        timeout = self.sim.config.drive.command_timeout_s
        if (timeout > 0.0 and self._last_cmd is not None and not self.timed_out
                and self._clock() - self._last_cmd > timeout):
            self.timed_out = True
            self._target[R.U_WOB] = 0.0
            stop = " and stopping the block" if self._target[R.U_BLOCKV] != 0.0 else ""
            self._target[R.U_BLOCKV] = 0.0  # a lost link must not leave the drawworks running
            self._notify("warn", f"no setpoint for {timeout:g} s: taking WOB off to 0 N{stop} (rotary speed held at "
                         f"{self._target[R.U_SPEED]:.3f} rad/s); send cmd/wob to resume")
        applied = self.sim.targets
        if (applied == self._target).all():  # the usual case: nothing to ramp
            return
        nxt = slewed(applied, self._target, slew_rates(self.sim.config), sim_dt)
        changed = [nxt[i] if nxt[i] != applied[i] else None for i in range(R.N_INPUT)]
        if any(v is not None for v in changed):
            self.sim.set_commands(*changed)

    def advance(self, slots: int = 1) -> Frame | None:
        """Run ``slots`` publish slots of physics; return the sample to publish, or None (paused or faulted)."""
        with self.lock:
            if self._paused or self.sim.fault:
                return None
            n = int(slots) * self.steps_per_slot
            dt = self.sim.config.sim.dt_s
            try:
                self._shape_setpoints(n * dt)
            except ParameterError as exc:  # a ramp value refused by the core: hold, report, keep stepping
                self._notify("warn", f"setpoint ramp refused: {exc}")
            res = self.sim.step(n)  # the core feeds its vibration estimators after every physics step
            snap = self.sim.snapshot()
            return Frame(self._base_s + snap.t_s, snap, self.sim.vibration(), res.steps, snap.fault,
                         self.timed_out)

    def last_frame(self) -> Frame:
        """The current sample without stepping (for a faulted or paused twin)."""
        with self.lock:
            snap = self.sim.snapshot()
            return Frame(self._base_s + snap.t_s, snap, self.sim.vibration(), 0, snap.fault, self.timed_out)


__all__ = ["Frame", "LoopStats", "P99_WARN_FRACTION", "RATE_WARN_FRACTION", "RealTimeLoop", "TwinEngine", "loop_health",
           "slew_rates", "slewed"]
