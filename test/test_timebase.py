"""core/timebase: seconds of integer ns; the periodic loop's grid (the plant's timer, bench)."""

import numpy as np

from ftdob_ros.core.timebase import lockstep_rate
from ftdob_ros.core.timebase import next_due
from ftdob_ros.core.timebase import samples_in
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import woke_late


def test_next_due_skips_missed_periods_as_rcl_timers_do():
    assert next_due(10, 10, 4) == (0, 14)     # on time
    assert next_due(10, 9, 4) == (-1, 14)     # a hair early: still the tick due at 10
    assert next_due(10, 19, 4) == (9, 22)     # 18 passed in the stall: missed
    assert [woke_late(lag, 4) for lag in (2, 3)] == [False, True]


def test_seconds_of_an_array_is_seconds_of_each_element():
    rng = np.random.default_rng(0)
    ns = np.concatenate([np.arange(0, 10_000_000, 333_333, dtype=np.int64),
                         rng.integers(0, 2**53, 10_000, dtype=np.int64)])
    assert np.array_equal(seconds(ns), np.array([seconds(int(v)) for v in ns]))


def test_a_run_has_the_samples_before_its_duration():
    assert samples_in(10_000_000, 1_000_000) == 10          # t = 0 .. 9 ms
    assert samples_in(10_400_000, 1_000_000) == 11          # t = 0 .. 10 ms < 10.4 ms
    assert samples_in(1, 1_000_000) == 1
    assert samples_in(0, 1_000_000) == 1                    # (at least the first one)


def test_a_lockstep_rate_is_timed_from_the_first_command():
    # 1001 samples: 1000 steps after the first command, 0.5 s later
    assert lockstep_rate(1001, 2_000_000_000, 2_500_000_000) == 2000.0
    # a slow start before the first command does not count; nothing to time yet
    assert lockstep_rate(1, 0, 10) is None
    assert lockstep_rate(5, None, 10) is None
