"""Log lines throttled per key, so that a condition that lasts does not flood the log."""

from __future__ import annotations

from ftdob_ros.core.timebase import to_ns
from ftdob_ros.nodes import clocks


class Throttle:
    """Log at most once per ``period_s`` per key (wall clock), counting what it held back."""

    def __init__(self, node, period_s: float = 2.0):
        self.node = node
        self.period_ns = to_ns(period_s)
        self._last = {}
        self.suppressed = {}

    def warn(self, key: str, message: str):
        """Log ``message`` as a warning unless ``key`` logged within the period."""
        text = self._due(key, message)
        if text is not None:
            self.node.get_logger().warning(text)

    def info(self, key: str, message: str):
        """Log ``message`` as info unless ``key`` logged within the period."""
        # (its own call: rclpy's logger refuses two severities from one line of code)
        text = self._due(key, message)
        if text is not None:
            self.node.get_logger().info(text)

    def _due(self, key, message):
        """Return ``message`` (with the count held back) if ``key`` may log now, else None."""
        now = clocks.now_steady_ns()
        last = self._last.get(key)
        if last is None or now - last >= self.period_ns:
            n = self.suppressed.pop(key, 0)
            self._last[key] = now
            return message + (f' ({n} more since the last report)' if n else '')
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return None
