"""
What every node shares: parameters declared from the core specs and validated by the core
builders, message checks, throttled warnings, rejected-message counts, diagnostics and the
Jazzy main() shape.
"""

from __future__ import annotations

import json
import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.exceptions import ParameterException
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from ftdob_ros import topics
from ftdob_ros.core import params as P
from ftdob_ros.core.timebase import ns_to_stamp
from ftdob_ros.core.timebase import seconds
from ftdob_ros.nodes import qos

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
LEVEL_NAMES = {OK: 'ok', WARN: 'warn', ERROR: 'error'}
STEADY = ClockType.STEADY_TIME


def steady_clock() -> Clock:
    """A clock that runs on the host's monotonic time, whatever use_sim_time says."""
    return Clock(clock_type=STEADY)


def now_steady_ns() -> int:
    """Monotonic time [ns] (for timeouts and latencies)."""
    return time.monotonic_ns()


def descriptor(spec: P.ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor of a core ParamSpec: description with unit, range, read_only."""
    d = ParameterDescriptor(description=spec.text(), read_only=spec.read_only)
    if isinstance(spec.default, bool) or isinstance(spec.default, str):
        if spec.choices:
            d.additional_constraints = f'one of: {", ".join(spec.choices)}'
        return d
    if isinstance(spec.default, int):
        if spec.low is not None or spec.high is not None:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=0)]
    elif isinstance(spec.default, float):
        if spec.low is not None or spec.high is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    return d


class ParameterSet:
    """
    A node's parameters: declared from the specs, validated as a whole by the core builder.

    A change is accepted only if the builder accepts the complete new set (so ranges,
    choices and cross-parameter rules such as r2 > 0 hold), else refused with the builder's
    reason and nothing changes. ``on_applied(names)`` runs after an accepted change.
    """

    def __init__(self, node: Node, node_kind: str, on_applied=None):
        self.node = node
        self.kind = node_kind
        self.specs = P.spec_map(node_kind)
        self.values = {}
        for spec in P.SPECS[node_kind]:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
            self.values[spec.name] = param.value
        # the whole declared set must be valid (a bad params file fails at start, named)
        P.BUILDERS[node_kind](self.values)
        self.on_applied = on_applied
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)
        self.refused = 0

    def __getitem__(self, name):
        return self.values[name]

    def _validate(self, parameters) -> SetParametersResult:
        candidate = dict(self.values)
        for p in parameters:
            if p.name not in self.specs:
                continue  # not ours (use_sim_time, qos overrides, ...)
            spec = self.specs[p.name]
            if spec.read_only:
                self.refused += 1
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read-only (set it at start)')
            candidate[p.name] = p.value  # (its type: rclpy refuses another before this runs)
        try:
            P.BUILDERS[self.kind](candidate)
        except (ValueError, TypeError) as err:
            self.refused += 1
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _applied(self, parameters):
        changed = []
        for p in parameters:
            if p.name in self.specs:
                self.values[p.name] = p.value
                changed.append(p.name)
        if changed and self.on_applied is not None:
            self.on_applied(changed)


class Throttle:
    """Log at most once per ``period_s`` per key (wall clock), counting what it held back."""

    def __init__(self, node: Node, period_s: float = 2.0):
        self.node = node
        self.period_ns = int(period_s * 1e9)
        self._last = {}
        self.suppressed = {}

    def warn(self, key: str, message: str):
        text = self._due(key, message)
        if text is not None:
            self.node.get_logger().warning(text)

    def info(self, key: str, message: str):
        # (its own call: rclpy's logger refuses two severities from one line of code)
        text = self._due(key, message)
        if text is not None:
            self.node.get_logger().info(text)

    def _due(self, key, message):
        """``message`` (with the count held back) if ``key`` may log now, else None."""
        now = now_steady_ns()
        last = self._last.get(key)
        if last is None or now - last >= self.period_ns:
            n = self.suppressed.pop(key, 0)
            self._last[key] = now
            return message + (f' ({n} more since the last report)' if n else '')
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return None


# realtime: a message stamped further ahead of the node's clock is rejected
FUTURE_NS = 500_000_000

# the kinds of rejected messages, counted per topic in /diagnostics
NON_FINITE = 'non-finite value'
EMPTY = 'empty arrays'
WRONG_JOINT = 'wrong joint name'
MISMATCHED = 'mismatched arrays'
OUT_OF_ORDER = 'out of order'
FUTURE = 'stamp from the future'
MALFORMED = 'malformed message'


class Rejections:
    """Counts of rejected messages per topic and kind, with a throttled warning for each."""

    def __init__(self, throttle: Throttle):
        self.throttle = throttle
        self.counts = {}

    def reject(self, topic: str, kind: str, reason: str):
        key = f'{topic}: {kind}'
        self.counts[key] = self.counts.get(key, 0) + 1
        self.throttle.warn(key, f'rejected a message on {topic}: {kind}: {reason}')

    @property
    def total(self) -> int:
        return sum(self.counts.values())


def finite(*values) -> bool:
    """True if every value is a finite float."""
    return all(math.isfinite(v) for v in values)


def set_stamp(header, ns: int):
    """Write integer nanoseconds into a header's stamp."""
    header.stamp.sec, header.stamp.nanosec = ns_to_stamp(ns)


def read_joint(msg, joint_name: str, fields=('position', 'velocity')):
    """
    The named fields of one joint of a JointState, checked.

    Returns (values, kind, reason): values a tuple of floats, or None with the rejection
    kind and reason (no names, wrong joint, arrays not one entry per name, non-finite).
    """
    names = list(msg.name)
    if not names:
        return None, EMPTY, 'the name array is empty'
    if joint_name not in names:
        return None, WRONG_JOINT, f'no joint {joint_name!r} (names: {", ".join(names)})'
    i = names.index(joint_name)
    values = []
    for f in fields:
        arr = getattr(msg, f)
        if len(arr) != len(names):
            return None, MISMATCHED, f'{f} has {len(arr)} entries for {len(names)} names'
        values.append(float(arr[i]))
    if not finite(*values):
        return None, NON_FINITE, ', '.join(f'{f} {v}' for f, v in zip(fields, values))
    return tuple(values), '', ''


class StreamGuard:
    """
    Order of one input stream, by header stamp and receive time.

    ``check(stamp)`` returns (verdict, reason): 'new', 'duplicate' (the same stamp again: a
    lockstep re-send), 'reset' (the source restarted: the stamps went backwards after a
    quiet spell longer than ``gap_ns``, or jumped forwards by more than ``gap_ns``), or one
    of the rejection kinds in ``REJECT``: OUT_OF_ORDER (older than the last stamp while the
    stream is live, typically a second publisher) or FUTURE.

    This rclpy's EventsExecutor delivers no MessageInfo (publisher sequence numbers), so a
    second publisher is recognised by the order of its stamps here and by the publisher
    count of the topic (:class:`PublisherWatch`).
    """

    REJECT = (OUT_OF_ORDER, FUTURE)

    def __init__(self, gap_ns: int, *, future_ns: int | None = None):
        self.gap_ns = gap_ns
        self.future_ns = future_ns
        self.last_stamp = None
        self.last_rx_ns = None

    def check(self, stamp: int, now_ns: int | None = None, rx_ns: int | None = None):
        """Classify one message (``rx_ns``: its steady receive time, default now)."""
        rx = now_steady_ns() if rx_ns is None else rx_ns
        if self.future_ns is not None and now_ns is not None and stamp > now_ns + self.future_ns:
            return FUTURE, f'stamp {seconds(stamp):.6f} s, now {seconds(now_ns):.6f} s'
        if self.last_stamp is None:
            return self._accept('new', stamp, rx)
        quiet = rx - self.last_rx_ns > self.gap_ns
        if stamp == self.last_stamp:
            return self._accept('duplicate', stamp, rx)
        if stamp < self.last_stamp:
            if quiet:
                return self._accept('reset', stamp, rx,
                                    'time went backwards after a pause (source restarted)')
            return OUT_OF_ORDER, (f'stamp {seconds(stamp):.6f} s is older than the last '
                                  f'({seconds(self.last_stamp):.6f} s): a second publisher?')
        if stamp - self.last_stamp > self.gap_ns:
            return self._accept('reset', stamp, rx,
                                f'gap of {seconds(stamp - self.last_stamp):.3f} s in the stamps')
        return self._accept('new', stamp, rx)

    def _accept(self, verdict, stamp, rx, why=''):
        self.last_stamp = stamp
        self.last_rx_ns = rx
        return verdict, why


class PublisherWatch:
    """Warns (throttled) when an input topic has more than one publisher."""

    def __init__(self, node: Node, topic_names, throttle: Throttle, diag):
        self.node = node
        self.topics = list(topic_names)
        self.throttle = throttle
        self.diag = diag
        self.publishers = {}
        node.create_timer(0.5, self.check, clock=steady_clock())

    def check(self):
        for topic in self.topics:
            infos = self.node.get_publishers_info_by_topic(topic)
            names = sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos)
            self.publishers[topic] = names
            key = f'publishers {topic}'
            if len(names) > 1:
                self.throttle.warn(key, (
                    f'{len(names)} publishers on {topic} ({", ".join(names)}): only one may '
                    f'publish; messages that break the stamp order are rejected'))
                self.diag.fault(key, WARN, f'{len(names)} publishers on {topic}')
            else:
                self.diag.clear(key)

    def status(self) -> dict:
        return {f'publishers {t}': len(v) for t, v in self.publishers.items()}


class Diagnostics:
    """
    One DiagnosticStatus per node on /diagnostics at 1 Hz (wall clock) and at once when its
    level or message changes: state, phase, message rates in and out, rejected counts, last
    latency, extras.

    The node's ``phase`` (what it is doing: 'running', 'complete: 1000 samples') and its
    ``faults`` (named conditions, each set and cleared by its own code: 'watchdog',
    'estimate', 'publishers /joint_states') are kept apart, so one condition never hides
    or clears another. Level: the worst fault, OK without; message: the faults', or the
    phase.
    """

    def __init__(self, node: Node, status_fn, period_s: float = 1.0):
        self.node = node
        self.status_fn = status_fn
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
        self.phase = ''
        self.faults = {}          # key -> (level, message)
        self._shown = None        # (level, message) last published
        self.counts_in = {}
        self.counts_out = {}
        self._last_counts = ({}, {})
        self._last_t = time.monotonic()
        node.create_timer(period_s, self.publish, clock=steady_clock())

    @staticmethod
    def _rank(level) -> int:
        return level[0] if isinstance(level, bytes) else int(level)  # (the levels are bytes)

    @property
    def level(self):
        return max((lv for lv, _ in self.faults.values()), key=self._rank, default=OK)

    @property
    def message(self) -> str:
        if not self.faults:
            return self.phase
        worst_first = sorted(self.faults.values(), key=lambda f: -self._rank(f[0]))
        return '; '.join(m for _, m in worst_first)

    def set_phase(self, message: str):
        """What the node is doing now."""
        if message != self.phase:
            self.phase = message
            self._changed()

    def fault(self, key: str, level: int, message: str):
        """Raise (or update) the named condition ``key``."""
        if self.faults.get(key) != (level, message):
            self.faults[key] = (level, message)
            self._changed()

    def clear(self, key: str) -> bool:
        """The named condition ``key`` is over; whether it had been raised (else a no-op)."""
        if self.faults.pop(key, None) is None:
            return False
        self._changed()
        return True

    def _changed(self):
        if (self.level, self.message) != self._shown:
            self.publish()

    def log_totals(self):
        """One log line with the messages published per topic (JSON), at shutdown."""
        if not self.node.get_logger().is_enabled_for(LoggingSeverity.INFO):
            return
        print(f'[INFO] [{self.node.get_name()}]: published {json.dumps(self.counts_out)}',
              flush=True)

    def count_in(self, topic: str):
        self.counts_in[topic] = self.counts_in.get(topic, 0) + 1

    def count_out(self, topic: str):
        self.counts_out[topic] = self.counts_out.get(topic, 0) + 1

    def _rates(self):
        now = time.monotonic()
        dt = max(now - self._last_t, 1e-9)
        prev_in, prev_out = self._last_counts
        rin = {k: (v - prev_in.get(k, 0)) / dt for k, v in self.counts_in.items()}
        rout = {k: (v - prev_out.get(k, 0)) / dt for k, v in self.counts_out.items()}
        self._last_counts = (dict(self.counts_in), dict(self.counts_out))
        self._last_t = now
        return rin, rout

    def publish(self):
        try:
            extra = self.status_fn()
        except Exception as err:  # a diagnostics bug must not stop the node
            extra = {'diagnostics_error': str(err)}
        rin, rout = self._rates()
        self._shown = (self.level, self.message)
        status = DiagnosticStatus(level=self._shown[0], name=self.node.get_name(),
                                  message=self._shown[1],
                                  hardware_id=self.node.get_fully_qualified_name())
        values = [KeyValue(key='state', value=LEVEL_NAMES.get(status.level, 'unknown')),
                  KeyValue(key='phase', value=self.phase)]
        for k, v in rin.items():
            values.append(KeyValue(key=f'rate_in {k} [Hz]', value=f'{v:.1f}'))
        for k, v in rout.items():
            values.append(KeyValue(key=f'rate_out {k} [Hz]', value=f'{v:.1f}'))
        for k, v in extra.items():
            values.append(KeyValue(key=str(k), value=str(v)))
        status.values = values
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        try:
            self.pub.publish(msg)
        except Exception:  # context shutting down
            pass


def make_executor(context=None):
    """
    The executor every node spins: rclpy's EventsExecutor (about twice the message rate of
    the SingleThreadedExecutor here), or the SingleThreadedExecutor if it is missing.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def spin_forever(executor, should_stop=lambda: False, log=None):
    """
    Spin ``executor`` until shutdown (SIGINT/SIGTERM) or ``should_stop()``.

    The EventsExecutor of this rclpy busy-waits when it spins without a timeout (and then
    ignores signals), so it always spins with a finite one. An exception escaping a
    callback is logged and spinning goes on: one bad message must not stop a node.
    """
    never = Future()
    while rclpy.ok() and not should_stop():
        try:
            executor.spin_until_future_complete(never, timeout_sec=0.2)
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as err:  # noqa: BLE001 - keep the node alive, say what happened
            if not rclpy.ok():
                break
            if log is not None:
                log.error(f'callback failed: {type(err).__name__}: {err}')


def quiet_interrupts():
    """
    Let SIGINT stop the node through rclpy only (call before rclpy.init).

    rclpy's handler shuts the context down and then calls the previous Python handler; the
    default one raises KeyboardInterrupt wherever the main thread is, which inside a C++
    callback of the EventsExecutor aborts the process. A no-op handler avoids that; the
    spin loop sees the shutdown and returns.
    """
    signal.signal(signal.SIGINT, lambda signum, frame: None)


def spin_node(node_class, args=None) -> int:
    """
    The Jazzy main() shape: init, spin until SIGINT/SIGTERM, destroy, try_shutdown.

    rclpy's own signal handlers turn both SIGINT and SIGTERM into a clean shutdown (exit
    code 0), unless the class sets ``own_signals``: then SIGINT/SIGTERM only stop the spin
    and the node's ``drain(executor)`` runs before ``shutdown()`` (the recorder empties its
    queues into the bag). A configuration error (an invalid parameter in the params file,
    or one of the class's ``startup_errors``) is reported in one line with exit code 2; a
    failing ``shutdown()`` gives exit code 1.
    """
    stop = []
    if node_class.own_signals:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, frame: stop.append(signum))
    else:
        quiet_interrupts()
        rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_class()
        executor = make_executor()
        executor.add_node(node)
        spin_forever(executor, should_stop=lambda: bool(stop), log=node.get_logger())
        node.drain(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) + tuple(node_class.startup_errors) \
            as err:
        print(f'[ERROR] [{node_class.kind}]: invalid configuration: {err}',
              flush=True)
        code = 2
    finally:
        if node is not None:
            try:
                node.shutdown()
            except Exception as err:  # noqa: BLE001
                print(f'[ERROR] [{node.get_name()}]: during shutdown: {err}', flush=True)
                code = code or 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code


class GraphNode(Node):
    """
    What every node of the graph has: its parameters (declared from the core specs and
    validated by the core builder), throttled warnings, rejected-message counts, a watch on
    the publishers of its inputs, and diagnostics at 1 Hz.

    Subclasses set ``kind`` (node name and parameter set), ``inputs`` (topics whose
    publishers are watched), and implement ``status()`` (their own diagnostic values) and
    ``_on_params(names)`` (rebuild after an accepted parameter change).
    """

    kind = ''
    inputs = ()
    own_signals = False
    startup_errors = ()

    def __init__(self, **kwargs):
        super().__init__(self.kind, **kwargs)
        self.params = ParameterSet(self, self.kind, on_applied=self._on_params)
        self.throttle = Throttle(self)
        self.rejections = Rejections(self.throttle)
        self.lockstep = self.params['lockstep']
        self.joint = self.params['joint_name']
        self.last_latency_ns = None
        self.diag = Diagnostics(self, self._diagnostic_values)
        self.watch = PublisherWatch(self, self.inputs, self.throttle, self.diag) \
            if self.inputs else None

    def _on_params(self, names):
        """React to an accepted parameter change (names of the changed parameters)."""

    def reject(self, topic: str, kind: str, reason: str):
        """Count and warn about (throttled) a message that is not used."""
        self.rejections.reject(topic, kind, reason)

    def status(self) -> dict:
        """The node's own diagnostic values."""
        return {}

    def _diagnostic_values(self) -> dict:
        out = self.status()
        out['rejected'] = self.rejections.total
        out['parameters_refused'] = self.params.refused
        out.update({f'rejected {k}': v for k, v in self.rejections.counts.items()})
        if self.watch is not None:
            out.update(self.watch.status())
        if self.last_latency_ns is not None:
            out['last_latency_ms'] = f'{self.last_latency_ns * 1e-6:.3f}'
        return out

    def drain(self, executor):
        """After the spin stopped, before shutdown (only with own_signals)."""

    def shutdown(self):
        """Report what was published (one log line)."""
        self.diag.log_totals()

    @classmethod
    def main(cls, args=None):
        """Console-script entry point: ``ros2 run ftdob_ros <kind>``."""
        raise SystemExit(spin_node(cls, args))
