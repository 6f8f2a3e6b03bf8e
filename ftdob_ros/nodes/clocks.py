"""
The clocks of the nodes' own bookkeeping: timeouts, latencies, throttling, timers.

They run on the host's monotonic time whatever ``use_sim_time`` says: a lockstep graph on
sim time still times out, throttles and publishes diagnostics in wall-clock seconds.
Callers use ``clocks.now_steady_ns()`` through the module, so a test can script it.
:class:`RosNow` reads a node's ROS time, which stamps its messages.
"""

from __future__ import annotations

import time

from rclpy.clock import Clock
from rclpy.clock import ClockType


def steady_clock() -> Clock:
    """Return a clock that runs on the host's monotonic time."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class RosNow:
    """
    A node's ROS time [ns], as ``node.get_clock().now()`` gives it, read cheaply.

    The system clock unless the node follows /clock (use_sim_time). Whether it does is
    asked of the clock once, and again after each change of use_sim_time (rclpy's
    TimeSource switches the clock while the change is being set), not on every read: the
    time is read on the loop's path, several times a sample, and the clock's answer takes
    a lock. No Time object is made either.
    """

    def __init__(self, node):
        self._clock = node.get_clock()
        self._follows_clock = self._clock.ros_time_is_active
        node.add_post_set_parameters_callback(self._on_set)

    def _on_set(self, parameters):
        if any(p.name == 'use_sim_time' for p in parameters):
            self._follows_clock = self._clock.ros_time_is_active

    def __call__(self) -> int:
        """Return the ROS time [ns]."""
        return self._clock.now().nanoseconds if self._follows_clock else time.time_ns()


def now_steady_ns() -> int:
    """Return the monotonic time [ns]."""
    return time.monotonic_ns()
