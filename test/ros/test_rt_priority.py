"""The real-time loop thread runs under SCHED_FIFO while it paces, and at normal priority when it runs flat out."""
from __future__ import annotations

import os
import threading

import pytest

from drill_twin.ros.rt_loop import RealTimeLoop
from ros_helpers import wait_until


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux-only")
def test_fifo_while_pacing_normal_when_running_flat_out():
    policies: list[int] = []
    reports: list[tuple[bool, str]] = []

    def tick(slots: int) -> float:
        policies.append(os.sched_getscheduler(0))  # the loop thread's own policy
        return 0.01 * slots

    loop = RealTimeLoop(tick, lambda: 0.01, 1.0, priority=10, on_priority=lambda ok, t: reports.append((ok, t)))
    loop.start()
    try:
        assert wait_until(lambda: len(policies) >= 5, 5.0)
        granted = loop.realtime
        if granted:  # root, CAP_SYS_NICE or an rtprio limit
            assert policies[-1] == os.SCHED_FIFO and reports[0] == (True, "real-time loop: SCHED_FIFO priority 10")
        else:  # refused: said once, the loop keeps running at normal priority
            assert policies[-1] == os.SCHED_OTHER and reports[0][0] is False and "refused" in reports[0][1]
        loop.real_time_factor = 0.0  # as fast as possible: never at real-time priority
        n = len(policies)
        assert wait_until(lambda: len(policies) > n + 100, 5.0)
        assert policies[-1] == os.SCHED_OTHER and not loop.realtime
        assert len(reports) == (2 if granted else 1)
    finally:
        loop.stop()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread was never touched
    assert threading.current_thread() is threading.main_thread()


def test_priority_zero_never_touches_the_scheduler():
    seen: list[int] = []
    loop = RealTimeLoop(lambda n: seen.append(os.sched_getscheduler(0)) or 0.01, lambda: 0.01, 1.0, priority=0,
                        on_priority=lambda ok, t: pytest.fail(t))
    loop.start()
    try:
        assert wait_until(lambda: len(seen) >= 3, 5.0)
        assert set(seen) == {os.SCHED_OTHER} and not loop.realtime
    finally:
        loop.stop()


def test_a_loop_flipping_in_and_out_of_saturation_warns_once_a_minute():
    """Saturation reports are throttled: one WARN (and its INFO) per SATURATION_REPORT_S, the flips counted in the
    next WARN (a loop at the edge of what the machine sustains flipped 14 times in a minute)."""
    from drill_twin.ros.rt_loop import SATURATION_REPORT_S

    now = [1000.0]
    lines: list[tuple[bool, str]] = []
    loop = RealTimeLoop(lambda slots: 0.01, lambda: 0.01, 1000.0, clock=lambda: now[0],
                        on_saturated=lambda on, text: lines.append((on, text)))
    for _ in range(14):  # 14 flips within 14 s
        loop._set_saturated(True)
        loop._set_saturated(False)
        now[0] += 1.0
    assert [on for on, _ in lines] == [True, False]  # the first episode only
    now[0] += SATURATION_REPORT_S
    loop._set_saturated(True)
    assert lines[-1][0] is True and "(saturated 13 more times since the last line)" in lines[-1][1]
    loop._set_saturated(False)
    assert lines[-1] == (False, "real_time_factor 1000 is sustained again")
