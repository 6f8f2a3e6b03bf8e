"""The periodic loop's grid (core/timebase), shared by the plant's timer and the bench."""

from ftdob_ros.core.timebase import next_due
from ftdob_ros.core.timebase import woke_late


def test_next_due_skips_missed_periods_as_rcl_timers_do():
    assert next_due(10, 10, 4) == (0, 14)     # on time
    assert next_due(10, 9, 4) == (-1, 14)     # a hair early: still the tick due at 10
    assert next_due(10, 19, 4) == (9, 22)     # 18 passed in the stall: missed
    assert [woke_late(lag, 4) for lag in (2, 3)] == [False, True]
