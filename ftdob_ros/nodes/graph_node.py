"""
The base class of every node of the graph, a managed (lifecycle) node.

What a plant, an observer, a controller, a reference and the recorder all have: parameters,
throttled warnings, rejections, diagnostics, and the lifecycle of ros2_control's
controllers and nav2's servers (``ros2 lifecycle get/set``, services ``<node>/get_state``,
``<node>/change_state``, ...).
"""

from __future__ import annotations

import numpy as np
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.lifecycle import LifecycleNode
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from ftdob_ros import topics
from ftdob_ros.core import params as P
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.messages import read_joints
from ftdob_ros.nodes import clocks
from ftdob_ros.nodes import rclpy_private
from ftdob_ros.nodes.diagnostics import Diagnostics
from ftdob_ros.nodes.diagnostics import ERROR
from ftdob_ros.nodes.inputs import InputWatch
from ftdob_ros.nodes.inputs import Rejections
from ftdob_ros.nodes.inputs import StreamGuard
from ftdob_ros.nodes.keeping_up import KeepingUp
from ftdob_ros.nodes.parameters import ParameterSet
from ftdob_ros.nodes.rclpy_private import RCLError
from ftdob_ros.nodes.spin import spin_node
from ftdob_ros.nodes.throttle import Throttle

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class Listeners:
    """The subscriptions a publisher has, from its matched events (``listened_publisher``)."""

    def __init__(self):
        self.count = 0

    def matched(self, info):
        """Take a matched event (rmw_matched_status_t): the subscriptions matched now."""
        self.count = info.current_count


class GraphNode(LifecycleNode):
    """
    A node of the graph: parameters, throttled warnings, rejections, diagnostics, lifecycle.

    Its parameters are declared from the core specs and validated by the core builder
    when it configures (with autostart, a bad params file fails the start, named); it
    watches the publishers of its inputs and publishes diagnostics at 1 Hz, in every
    lifecycle state.

    Lifecycle: configure checks the parameters (``ParameterSet.check``), builds the core
    objects and creates the publishers (lifecycle publishers: they publish while active),
    subscriptions and timers (:meth:`_configure`); activate and deactivate switch the
    publishers and call :meth:`_activate` / :meth:`_deactivate`; cleanup and shutdown
    release what configure made. The callbacks of :meth:`subscription` and :meth:`timer`
    run only while ``active``. With ``autostart`` (the default) the node configures and
    activates itself, so ``ros2 run`` alone brings it to active.

    Subclasses set ``kind`` (node name and parameter set), ``inputs`` (topics whose
    publishers are watched; ``input_topics()`` if they depend on the parameters), and
    implement ``_setup()`` (state kept in every lifecycle state), ``_configure()``,
    ``status()`` (their own diagnostic values) and ``_on_params(names)`` (rebuild after an
    accepted parameter change, once configured).

    ``joints`` are the node's joints in the order of its message arrays. The values of
    one sample travel through the core as floats for one joint and as arrays (J,) for
    several: :meth:`pack` and :meth:`unpack` convert from and to message fields.
    """

    kind = ''
    inputs = ()
    own_signals = False
    startup_errors = ()
    # lockstep: does the node run on the plant's /clock (sim time)? One driven by the stamps
    # of its messages (or by the /clock messages themselves, as the reference) does not, and
    # with use_sim_time off rclpy's TimeSource takes no /clock message per sample for it
    follows_clock = True
    # realtime: what the node's samples are, for its overload measure (keeping_up); '' for
    # a node without one
    samples_are = ''

    def __init__(self, **kwargs):
        super().__init__(self.kind, **kwargs)
        self._refuse_invalid_transitions()
        self.params = ParameterSet(self, self.kind, on_applied=self._changed)
        self.throttle = Throttle(self)
        self.lockstep = self.params['lockstep']
        # the one home of use_sim_time in lockstep: sim time exactly for the nodes that
        # follow /clock (a params file need not set it; realtime leaves the user's value,
        # e.g. a bag replayed with its clock)
        if self.lockstep and self.get_parameter('use_sim_time').value != self.follows_clock:
            self.set_parameters([Parameter('use_sim_time', value=self.follows_clock)])
        self.ros_now = clocks.RosNow(self)   # its ROS time [ns], stamps and latencies
        self.joints = P.joints_of(self.kind, self.params.values)
        self.joint = self.joints[0]
        self.one_joint = len(self.joints) == 1
        self.last_latency_ns = None
        self.configured = False
        self.active = False
        self.keeping_up = None
        self._configure_error = ''
        self._entities = []
        self.diag = Diagnostics(self, self._diagnostic_values)
        self.rejections = Rejections(self.throttle, self.diag.resolve)
        inputs = self.input_topics()
        self.watch = InputWatch(self, inputs, self.throttle, self.diag) if inputs else None
        self.diag.set_phase('unconfigured')
        self._setup()
        if self.params['autostart']:
            if self.trigger_configure() != SUCCESS:
                raise ValueError(self._configure_error or 'configure failed (see the log)')
            self.trigger_activate()

    def _refuse_invalid_transitions(self):
        """
        Answer a transition the current state does not have with success = False.

        rclpy's change_state service raises on one (ros2 lifecycle set asks only for the
        available ones; a direct service call would get no answer at all).
        """
        def change_state(inner, request, response):
            try:
                return inner(request, response)
            except RCLError as err:
                self.get_logger().warning(f'transition {request.transition.id} '
                                          f'{request.transition.label!r} refused: {err}')
                response.success = False
                return response

        rclpy_private.wrap_change_state(self, change_state)

    # --- lifecycle ------------------------------------------------------------------------
    def _setup(self):
        """Set up what the node keeps in every state (before an autostart configures it)."""

    def _configure(self):
        """Build the core objects; create publishers, subscriptions, timers (tracked)."""

    def _activate(self):
        """Start working (the publishers are already switched on)."""

    def _deactivate(self):
        """Stop working (the publishers are still on: a last message may go out)."""

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        """Create a timer whose callback stops once the context is shut down (see below)."""
        return super().create_timer(timer_period_sec, self._while_up(callback), *args,
                                    **kwargs)

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        """Create a subscription whose callback stops once the context is shut down."""
        return super().create_subscription(msg_type, topic, self._while_up(callback), *args,
                                           **kwargs)

    def _while_up(self, callback, *, active_only: bool = False):
        """
        Wrap ``callback`` so that it does nothing once the context is shut down.

        SIGINT shuts the context down from rclpy's signal handler while the executor may
        still run a callback: a publish then fails ("publisher's context is invalid"), and
        the EventsExecutor logs that as FATAL. The node is going: nothing is lost.

        ``active_only``: it runs only while the node is active. Configured and inactive, a
        node keeps its subscriptions and timers but does no work: what arrives meanwhile is
        dropped, as a lifecycle publisher drops what is published. (One wrapper for both:
        it runs once per message on the loop's path.)
        """
        def guarded(*args):
            if active_only and not self.active:
                return None
            if not self.context.ok():
                return None
            try:
                return callback(*args)
            except RCLError:
                if self.context.ok():
                    raise
                return None
        return guarded

    def publisher(self, *args, **kwargs):
        """Create a lifecycle publisher, released on cleanup."""
        pub = self.create_lifecycle_publisher(*args, **kwargs)
        self._entities.append(('publisher', pub))
        return pub

    def listened_publisher(self, msg_type, topic, qos_profile):
        """
        Create a lifecycle publisher, released on cleanup, that knows whether it is heard.

        Returns (publisher, listeners): ``listeners.count`` is its number of subscriptions,
        kept from the publisher's matched events. A view published only while someone
        subscribes then asks the middleware nothing per sample.
        """
        listeners = Listeners()
        pub = self.publisher(msg_type, topic, qos_profile,
                             event_callbacks=PublisherEventCallbacks(matched=listeners.matched))
        return pub, listeners

    def subscription(self, msg_type, topic, callback, *args, always=False, **kwargs):
        """
        Create a subscription, released on cleanup, whose callback runs while active.

        ``always``: in every state it exists in (bookkeeping that must not miss a message
        while the node is inactive).
        """
        sub = super().create_subscription(msg_type, topic,
                                          self._while_up(callback, active_only=not always),
                                          *args, **kwargs)
        self._entities.append(('subscription', sub))
        return sub

    def timer(self, period_s, callback, *args, always=False, **kwargs):
        """Create a timer, released on cleanup, whose callback runs while active (or always)."""
        timer = super().create_timer(period_s, self._while_up(callback, active_only=not always),
                                     *args, **kwargs)
        self._entities.append(('timer', timer))
        return timer

    def service(self, *args, **kwargs):
        """Create a service, released on cleanup."""
        srv = self.create_service(*args, **kwargs)
        self._entities.append(('service', srv))
        return srv

    def _release(self):
        for kind, entity in reversed(self._entities):
            if kind == 'publisher':
                self.destroy_lifecycle_publisher(entity)
            else:
                getattr(self, f'destroy_{kind}')(entity)
        self._entities = []
        self.configured = self.active = False

    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            self.params.check()
            self._configure()
        except Exception as err:  # noqa: BLE001 - a refused configure says why, whatever it is
            self._release()
            if not isinstance(err, (ValueError, TypeError) + tuple(self.startup_errors)):
                err = f'{type(err).__name__}: {err}'   # (an invalid topic name, ...)
            self._configure_error = str(err)
            self.diag.fault('lifecycle', ERROR, f'configure failed: {err}')
            self.get_logger().error(f'configure failed: {err}')
            return FAILURE
        self.configured = True
        self.diag.clear('lifecycle')
        self.diag.set_phase('inactive')
        return SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        ret = super().on_activate(state)   # (the lifecycle publishers)
        if ret == SUCCESS:
            self.active = True
            self.keeping_up = self._keeping_up()   # (an inactive spell is not counted)
            self.diag.arrivals.clear()             # (nor is it silence)
            self._activate()
        return ret

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self._deactivate()
        self.active = False
        if self.keeping_up is not None:
            self.keeping_up.pause()             # (nothing to keep up with while inactive)
        self.diag.set_phase('inactive')
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._release()
        self.diag.set_phase('unconfigured')
        return SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        if self.active:
            self._deactivate()
        self._release()
        self.diag.set_phase('finalized')
        return SUCCESS

    def _changed(self, names):
        if self.configured:
            if self.active and set(names) & {spec.name for spec in P.KEEPING_UP}:
                self.keeping_up = self._keeping_up()
            self._on_params(names)

    def _keeping_up(self):
        """Return the overload measure of a realtime node (None in lockstep, or without)."""
        if self.lockstep or not self.samples_are:
            return None
        self.diag.clear(KeepingUp.KEY)
        return KeepingUp(self, window_s=self.params['overload_window_s'],
                         threshold=self.params['overload_late_fraction'],
                         what=self.samples_are)

    def count_answer(self, stamp: int, period, skipped: int = 0):
        """
        Realtime: count the answer to the state stamped ``stamp``, sent just now.

        Its latency (``last_latency_ns``, at the answer) and whether it is late against the
        states' ``period`` (a SamplePeriod), after ``skipped`` states it never answered.
        """
        now = self.ros_now()
        self.last_latency_ns = now - stamp
        self.count_samples(late=skipped + period.late(now, stamp), samples=skipped + 1)

    def count_samples(self, late: int = 0, samples: int = 1):
        """Count realtime samples for the overload measure: ``late`` of ``samples`` late."""
        if self.keeping_up is not None:
            self.keeping_up.add(clocks.now_steady_ns(), late, samples)

    # --- per-joint values -----------------------------------------------------------------
    def input_topics(self) -> tuple:
        """Return the topics whose publishers are watched (``inputs`` by default)."""
        return self.inputs

    def pack(self, values):
        """Return per-joint message values as the core takes them (float, or array (J,))."""
        return values[0] if self.one_joint else np.array(values, dtype=float)

    def unpack(self, value) -> list:
        """Return a core value (float, or array (J,)) as a message field's list."""
        return [float(value)] if self.one_joint else [float(v) for v in value]

    def zeros(self):
        """Return a zero per joint: 0.0 for one joint, an array (J,) of them for several."""
        return 0.0 if self.one_joint else np.zeros(len(self.joints))

    def _on_params(self, names):
        """React to an accepted parameter change (names of the changed parameters)."""

    def read_state(self, msg, guard, fields=('position', 'velocity')):
        """
        Read a joint_states message as the observer and the controller take it.

        The ``fields`` of the node's joints (``messages.read_joints``) and the verdict of
        ``guard`` (a StreamGuard) on its stamp, judged in realtime against the node's ROS
        time too (a stamp from the future). Returns (stamp [ns], values, verdict, reason), or
        None for a message refused (counted and warned).
        """
        self.diag.count_in(topics.JOINT_STATES)
        values, kind, why = read_joints(msg, self.joints, fields)
        if values is None:
            return self.reject(topics.JOINT_STATES, kind, why)
        stamp = header_ns(msg)
        now = None if self.lockstep else self.ros_now()
        verdict, why = guard.check(stamp, now_ns=now)
        if verdict in StreamGuard.REJECT:
            return self.reject(topics.JOINT_STATES, verdict, why)
        return stamp, values, verdict, why

    @property
    def lifecycle_state(self) -> str:
        """Return the label of the current lifecycle state ('unconfigured', 'active', ...)."""
        return rclpy_private.lifecycle_state(self)

    def reject(self, topic: str, kind: str, reason: str):
        """Count and warn about (throttled) a message that is not used."""
        self.rejections.reject(topic, kind, reason)

    def status(self) -> dict:
        """Return the node's own diagnostic values (once configured)."""
        return {}

    def _diagnostic_values(self) -> dict:
        out = self.status() if self.configured else {}
        out['lifecycle'] = self.lifecycle_state
        out['rejected'] = self.rejections.total
        out['parameters_refused'] = self.params.refused
        out.update({f'rejected {k}': v for k, v in self.rejections.counts.items()})
        out.update({f'published {t}': n for t, n in self.diag.counts_out.items()})
        if self.watch is not None:
            out.update(self.watch.status())
        if self.last_latency_ns is not None:
            out['last_latency_ms'] = f'{self.last_latency_ns * 1e-6:.3f}'
        if self.keeping_up is not None:
            out.update(self.keeping_up.status(clocks.now_steady_ns()))
        return out

    def destroy_node(self):
        """
        Destroy the node, its lifecycle state machine too.

        rclpy's LifecycleNode leaves the state machine, which holds the node's handle, to the
        garbage collector: until then the destroyed node stays in the graph, with its
        lifecycle services, and a new node of the same name in this process gets the
        ghost's requests (``ftdob bringup --compose`` followed by another bringup).
        """
        super().destroy_node()
        rclpy_private.destroy_state_machine(self)

    def drain(self, executor):
        """Take what has arrived after the spin stopped, before shutdown (own_signals)."""

    def shutdown(self):
        """Report what was published (one log line)."""
        self.diag.log_totals()

    @classmethod
    def main(cls, args=None):
        """Run the node as a process: the console script of ``ros2 run ftdob_ros <kind>``."""
        raise SystemExit(spin_node(cls, args))
