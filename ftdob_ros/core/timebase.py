"""
Time as integer nanoseconds, converted to seconds in exactly one place.

The offline simulator and the ROS nodes both keep time as integer nanoseconds (the
resolution of ``builtin_interfaces/Time``) and convert with :func:`seconds`, so both sides
compute bit-identical sample times and step lengths.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000
# the longest step a plant integrates at once, in sample periods: a realtime plant whose
# timer stalls integrates at most this many, with the input held, and its next state's
# effort covers them all; a longer interval between two states is time it did not simulate
MAX_STEP_SAMPLES = 10


def seconds(ns: int) -> float:
    """
    Convert integer nanoseconds to float seconds, the one conversion used everywhere.

    ``ns`` may be an int64 array: numpy divides each element as Python divides an int
    (both operands are exact in float64 below 2**53 ns, 104 days, so both give the
    correctly rounded quotient: the same bits).
    """
    return ns / NS_PER_S


def to_ns(t_s: float) -> int:
    """Convert seconds to the nearest integer nanoseconds."""
    return int(round(t_s * NS_PER_S))


def samples_in(duration_ns: int, dt_ns: int) -> int:
    """
    Return how many samples a run of ``duration_ns`` has: the sample times k dt < duration.

    The plant of the graph stops once its time reaches the duration; the offline simulator
    runs as many steps (at least one).
    """
    return max(1, -(-int(duration_ns) // int(dt_ns)))


def period_ns(rate_hz: float) -> int:
    """
    Return the sample period of ``rate_hz`` in integer nanoseconds.

    Raises
    ------
    ValueError
        If the rate is not positive or gives a period below 1 ns.

    """
    if not rate_hz > 0.0:
        raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
    ns = int(round(NS_PER_S / rate_hz))
    if ns < 1:
        raise ValueError(f'rate_hz={rate_hz!r} gives a period below 1 ns')
    return ns


def stamp_to_ns(sec: int, nanosec: int) -> int:
    """Combine a ROS stamp's sec and nanosec fields into integer nanoseconds."""
    return int(sec) * NS_PER_S + int(nanosec)


def header_ns(msg) -> int:
    """Return the header stamp of a message (ROS or rosbags) in integer nanoseconds."""
    stamp = msg.header.stamp
    return stamp_to_ns(stamp.sec, stamp.nanosec)


def ns_to_stamp(ns: int) -> tuple[int, int]:
    """Split integer nanoseconds into (sec, nanosec) of a ROS stamp."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def next_due(due_ns: int, now_ns: int, period_ns: int) -> tuple[int, int]:
    """
    Return the lag and the next due time of a periodic loop's wake-up.

    The loop woke at ``now_ns`` for its tick due at ``due_ns``: its lag, and the next due
    time, the first point of the grid after now (missed periods are skipped, as rcl's timers
    do).
    """
    lag = now_ns - due_ns
    return lag, due_ns + (max(0, lag) // period_ns + 1) * period_ns


def woke_late(lag_ns: int, period_ns: int) -> bool:
    """Tell whether a wake-up came more than half a period after its due time."""
    return 2 * lag_ns > period_ns


def lockstep_rate(samples: int, first_command_ns, now_ns: int):
    """
    Return a lockstep run's rate [steps/s] at ``now_ns``; None before two samples.

    Timed from the first command applied: the ``samples - 1`` steps after it over the time
    since it, so that a slow start of the graph (its nodes matching) is not its rate. The
    graph's plant and the bench's bare loop count alike.
    """
    if first_command_ns is None or samples < 2 or now_ns <= first_command_ns:
        return None
    return (samples - 1) / seconds(now_ns - first_command_ns)
