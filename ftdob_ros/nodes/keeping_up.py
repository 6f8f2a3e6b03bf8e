"""
Whether a realtime node keeps its rate: its late samples over a sliding window.

The share is said in /diagnostics and in the log.

Each node counts its samples as it knows them: the plant its timer's periods (a period
merged into a late tick, and a tick whose previous command had not come, are late), the
observer and the controller the samples of joint_states (one skipped in the stamps, or
answered more than a sample period after its stamp, is late), the reference its timer's
periods. :class:`LateWindow` keeps the counts per tenth of the window; :class:`KeepingUp`
turns the fraction into the ``overload`` fault (WARN, with the figure) and back, with a
throttled warning meanwhile and a line when the node keeps up again.
"""

from __future__ import annotations

from collections import deque

from ftdob_ros.core.timebase import to_ns
from ftdob_ros.nodes.diagnostics import WARN

BUCKETS = 10      # the window in tenths
RECOVER = 0.5     # back to OK below this share of the threshold (no flapping at its edge)


class LateWindow:
    """
    Counts of samples and of late ones, per tenth of a sliding window (plain Python).

    ``add(now_ns, late, samples=1)`` counts samples due by ``now_ns``; :meth:`fraction`
    is the late share over the last ``window_ns`` (None until half a window has data).
    """

    def __init__(self, window_ns: int):
        self.window_ns = window_ns
        self.bucket_ns = max(1, window_ns // BUCKETS)
        self._buckets = deque()   # [start_ns, samples, late]
        self._first_ns = None

    def add(self, now_ns: int, late: int = 0, samples: int = 1) -> bool:
        """
        Count ``samples`` due samples, ``late`` of them late, at ``now_ns``.

        Returns whether they began a new tenth of the window.
        """
        if self._first_ns is None:
            self._first_ns = now_ns
        start = now_ns - now_ns % self.bucket_ns
        if self._buckets and self._buckets[-1][0] == start:
            self._buckets[-1][1] += samples
            self._buckets[-1][2] += late
            return False
        self._buckets.append([start, samples, late])
        self._drop(now_ns)
        return True

    def _drop(self, now_ns: int):
        while self._buckets and self._buckets[0][0] <= now_ns - self.window_ns:
            self._buckets.popleft()

    def counts(self, now_ns: int) -> tuple[int, int]:
        """Return (samples, late) over the window ending at ``now_ns``."""
        self._drop(now_ns)
        return (sum(b[1] for b in self._buckets), sum(b[2] for b in self._buckets))

    def fraction(self, now_ns: int):
        """Return the late share over the window, or None before half a window of data."""
        if self._first_ns is None or now_ns - self._first_ns < self.window_ns // 2:
            return None
        samples, late = self.counts(now_ns)
        return late / samples if samples else None


class KeepingUp:
    """
    The ``overload`` fault of a realtime node, from a :class:`LateWindow`.

    WARN when more than ``threshold`` of the samples of the last ``window_s`` were late
    (the message says how many: "late 7.3 % over the last 1 s"), OK again below half of it;
    a throttled warning while it lasts, an info line when the node keeps up again.
    ``what`` names the samples in the messages ("states answered").
    """

    KEY = 'overload'

    def __init__(self, node, *, window_s: float, threshold: float, what: str):
        self.node = node
        self.window = LateWindow(to_ns(window_s))
        self.window_s, self.threshold, self.what = window_s, threshold, what
        self.overloaded = False
        self.worst = 0.0     # the largest late share seen over a whole window

    def add(self, now_ns: int, late: int = 0, samples: int = 1):
        """Count samples (see LateWindow.add); update the fault once per tenth of a window."""
        # judged when a tenth begins, not per sample (it is counted on the loop's path): a
        # change of the share is seen within a tenth of the window
        if not self.window.add(now_ns, late, samples):
            return
        share = self.window.fraction(now_ns)
        if share is None:
            return
        self.worst = max(self.worst, share)
        text = (f'late {100.0 * share:.1f} % over the last {self.window_s:g} s '
                f'({self.what})')
        if share > self.threshold:
            self.overloaded = True
            self.node.diag.fault(self.KEY, WARN, text)
            self.node.throttle.warn(self.KEY, f'not keeping up: {text}')
        elif self.overloaded and share <= RECOVER * self.threshold:
            self.overloaded = False
            if self.node.diag.clear(self.KEY):
                self.node.get_logger().info(f'keeping up again: {text}')

    def pause(self):
        """Inactive: no overload to report; the worst share seen stays for the summary."""
        self.overloaded = False
        self.node.diag.clear(self.KEY)

    def status(self, now_ns: int) -> dict:
        """Return the diagnostic values: the late share of the window, and the worst."""
        share = self.window.fraction(now_ns)
        return {'late_fraction': 'n/a' if share is None else f'{share:.4f}',
                'late_fraction_worst': f'{self.worst:.4f}',
                'overloaded': self.overloaded}


class TimerTicks:
    """
    The periods of a timer each of its ticks stands for: one, or more after a stall.

    Counted from its first tick after :meth:`start`, less half a period, so that a tick's
    jitter of up to half a period either way does not look like a merged period.
    """

    def __init__(self, period_ns: int):
        self.period_ns = period_ns
        self.start()

    def start(self):
        """Count afresh from the next tick (an activation: an inactive spell is not late)."""
        self._origin = None
        self._counted = 0

    def tick(self, now_ns: int) -> tuple[int, int]:
        """Return (late, samples): the periods since the last tick, those beyond one late."""
        if self._origin is None:
            self._origin = now_ns - self.period_ns // 2
            return 0, 1
        periods = (now_ns - self._origin) // self.period_ns
        samples = max(1, periods - self._counted)
        self._counted += samples
        return samples - 1, samples


class SamplePeriod:
    """
    The sample period of a stream, estimated from its stamps (the median gap), and its gaps.

    The median of the last ``size`` positive gaps, computed again every ``size`` samples
    (every sample while there are fewer): a merged or skipped sample moves it not at all.
    :meth:`arrive` takes the next stamp and says how many samples it skipped, :meth:`late`
    whether an answer to a stamp is late.
    """

    def __init__(self, size: int = 64):
        self.size = size
        self._gaps = deque(maxlen=size)
        self._last = None
        self._new = 0
        self.period_ns = None

    def arrive(self, stamp_ns: int) -> int:
        """Take the next stamp; return how many samples it skipped since the last one."""
        last = self._last
        self._last = stamp_ns
        if last is None or stamp_ns <= last:
            return 0
        self._gaps.append(stamp_ns - last)
        self._new += 1
        if len(self._gaps) < self.size or self._new >= self.size:
            gaps = sorted(self._gaps)
            self.period_ns = gaps[len(gaps) // 2]
            self._new = 0
        return max(0, round((stamp_ns - last) / self.period_ns) - 1)

    def late(self, now_ns: int, stamp_ns: int) -> bool:
        """Tell whether an answer at ``now_ns`` to the sample stamped ``stamp_ns`` is late."""
        return self.period_ns is not None and now_ns - stamp_ns > self.period_ns
