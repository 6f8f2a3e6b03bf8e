"""GraphNode: callbacks quiet after a shutdown, as a SIGINT'd node must be; destroy; clocks."""

import time

from builtin_interfaces.msg import Time
import pytest
import rclpy
from rclpy.context import Context
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Empty

from ftdob_ros.nodes.controller import ControllerNode
from ftdob_ros.nodes.diagnostics import ERROR
from ftdob_ros.nodes.observer import ObserverNode
from ftdob_ros.nodes.rclpy_private import RCLError
from ftdob_ros.nodes.reference import ReferenceNode
from ftdob_ros.nodes.spin import make_executor


@pytest.fixture
def make_node(domain_id):
    """Return make(cls, *ros_args): a node in a context of its own, both shut at teardown."""
    made = []

    def make(cls, *ros_args):
        ctx = Context()
        rclpy.init(context=ctx, args=['--ros-args', *ros_args])
        try:
            made.append(cls(context=ctx))
        except BaseException:
            rclpy.try_shutdown(context=ctx)
            raise
        return made[-1]

    yield make
    for n in made:
        n.destroy_node()
        rclpy.try_shutdown(context=n.context)


@pytest.fixture
def node(make_node):
    return make_node(ReferenceNode, '-p', 'lockstep:=false')


def test_a_callback_runs_while_the_context_is_up_and_not_after(node):
    calls = []
    wrapped = node._while_up(calls.append)
    wrapped('a')
    rclpy.try_shutdown(context=node.context)
    wrapped('b')
    assert calls == ['a']


def test_a_publish_failing_after_shutdown_is_quiet_and_before_it_raises(node):
    def publish(_msg):
        raise RCLError("Failed to publish: publisher's context is invalid")

    wrapped = node._while_up(publish)
    with pytest.raises(RCLError):
        wrapped(None)       # the context is up: a real failure, not hidden
    # shut down between the check and the publish (SIGINT from another thread)
    state = {'up': True}

    def shut_then_publish(msg):
        rclpy.try_shutdown(context=node.context)
        state['up'] = False
        publish(msg)

    assert node._while_up(shut_then_publish)(None) is None
    assert not state['up']


def test_the_node_timers_and_subscriptions_are_wrapped(node):
    fired = []
    timer = node.create_timer(10.0, lambda: fired.append('timer'))
    sub = node.create_subscription(Empty, 'ftdob_test', lambda _msg: fired.append('sub'), 1)
    timer.callback()
    sub.callback(Empty())
    assert fired == ['timer', 'sub']
    rclpy.try_shutdown(context=node.context)
    timer.callback()
    sub.callback(Empty())
    assert fired == ['timer', 'sub']


def test_a_destroyed_node_leaves_the_graph_at_once(domain_id):
    ctx = Context()
    rclpy.init(context=ctx, args=['--ros-args', '-p', 'lockstep:=false'])
    try:
        probe = Node('probe', context=ctx)
        ref = ReferenceNode(context=ctx)
        assert 'reference' in probe.get_node_names()
        ref.destroy_node()
        # no garbage collection in between: a reference kept by the caller is enough to
        # keep a node whose state machine still holds its handle
        assert 'reference' not in probe.get_node_names()
        assert not [n for n, _ in probe.get_service_names_and_types()
                    if n.startswith('/reference/') and 'state' in n]
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_subscriptions_and_timers_work_only_while_active_unless_always(make_node):
    n = make_node(ReferenceNode, '-p', 'lockstep:=false', '-p', 'autostart:=false')
    n.trigger_configure()
    fired = []
    work = n.subscription(Empty, 'ftdob_test', lambda _m: fired.append('work'), 1)
    books = n.timer(10.0, lambda: fired.append('books'), always=True)
    work.callback(Empty())
    books.callback()
    assert fired == ['books']            # inactive: only the bookkeeping
    n.trigger_activate()
    work.callback(Empty())
    assert fired == ['books', 'work']
    n.trigger_deactivate()
    work.callback(Empty())
    books.callback()
    assert fired == ['books', 'work', 'books']
    assert n.trigger_activate() == TransitionCallbackReturn.SUCCESS and n.active
    rclpy.try_shutdown(context=n.context)   # active, and the context down: quiet all the same
    work.callback(Empty())
    books.callback()
    assert fired == ['books', 'work', 'books']


@pytest.mark.parametrize('args, waits', [
    (['-p', 'lockstep:=true'], True),
    (['-p', 'lockstep:=false', '-p', 'estimate_timing:=same_stamp'], True),
    (['-p', 'lockstep:=false', '-p', 'estimate_timing:=freshest'], False),
])
def test_the_controller_says_whether_a_state_waits_for_its_estimate(make_node, args, waits):
    assert make_node(ControllerNode, *args).status()['waits_for_estimate'] is waits


@pytest.mark.parametrize('source', ['command', 'command_array'])
@pytest.mark.parametrize('lockstep', [True, False])
def test_the_observer_takes_its_input_u_reliably_in_lockstep(make_node, source, lockstep):
    # a lost u cannot be recovered in lockstep: the plant re-sends states, not commands;
    # in realtime the newest u is all that counts, so best effort
    n = make_node(ObserverNode, '-p', f'lockstep:={str(lockstep).lower()}',
                  '-p', f'input_source:={source}')
    topic = n.resolve_topic_name(n.input_topic())
    subs = [s for s in n.subscriptions if s.topic_name == topic]
    assert len(subs) == 1
    assert (subs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE) is lockstep


@pytest.mark.parametrize('start, fix', [
    (('observer_type', 'bogus'), ('observer_type', 'eso')),       # a choice rclpy cannot see
    (('ftdob.r2', -1.0), ('ftdob.r2', 5.0)),                      # out of the declared range
    (('motor_joint.ldob.k', -3.0), ('motor_joint.ldob.k', 4.0)),  # a joint's own value
    (('ftdob.r1', 7), ('ftdob.r1', 9.0)),                         # an int for a double
])
def test_a_start_value_refused_fails_configure_until_it_is_set(make_node, start, fix):
    # as a lifecycle node: the process stays up, unconfigured, and says why
    name, value = start
    n = make_node(ObserverNode, '-p', 'autostart:=false', '-p', f'{name}:={value}')
    assert n.trigger_configure() == TransitionCallbackReturn.FAILURE
    level, reason = n.diag.faults['lifecycle']
    assert level == ERROR and name in reason and repr(value) in reason, reason
    assert n.get_parameter(name).value != value     # the node never ran on it
    assert n.set_parameters([Parameter(fix[0], value=fix[1])])[0].successful
    assert n.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert n.params[fix[0]] == fix[1]


def test_a_read_only_start_value_refused_needs_a_restart(make_node):
    n = make_node(ObserverNode, '-p', 'autostart:=false', '-p', 'input_source:=xx')
    assert n.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert 'restart' in n.diag.faults['lifecycle'][1]
    assert not n.set_parameters([Parameter('input_source', value='command')])[0].successful


def test_a_start_set_the_builder_refuses_fails_configure_and_the_clock_setting_holds(
        make_node):
    # each value passes its spec; together they do not (rise time over half a period)
    n = make_node(ReferenceNode, '-p', 'lockstep:=true', '-p', 'autostart:=false',
                  '-p', 'reference_type:=smooth_square', '-p', 'frequency:=10.0',
                  '-p', 'rise_time:=0.1', '-p', 'use_sim_time:=true')
    # lockstep: the ticks of /clock are its input, it does not run on sim time itself
    assert n.get_parameter('use_sim_time').value is False
    assert n.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert 'rise_time' in n.diag.faults['lifecycle'][1]
    assert n.set_parameters([Parameter('rise_time', value=0.01)])[0].successful
    assert n.trigger_configure() == TransitionCallbackReturn.SUCCESS


def test_ros_time_is_the_system_clock_until_use_sim_time_and_then_clock(make_node):
    # ros_now follows use_sim_time as the node's clock does (RosNow asks the clock again
    # after each change)
    n = make_node(ReferenceNode, '-p', 'lockstep:=false')
    before = time.time_ns()
    assert before <= n.ros_now() <= time.time_ns()
    assert n.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    other = Node('ftdob_clock', context=n.context)
    pub = other.create_publisher(ClockMsg, '/clock', 10)
    executor = make_executor(context=n.context)
    executor.add_node(n)
    try:
        end = time.monotonic() + 10.0
        while time.monotonic() < end and n.get_clock().now().nanoseconds != 7_000_000_005:
            pub.publish(ClockMsg(clock=Time(sec=7, nanosec=5)))
            executor.spin_once(timeout_sec=0.05)
        assert n.ros_now() == 7_000_000_005 == n.get_clock().now().nanoseconds
        assert n.set_parameters([Parameter('use_sim_time', value=False)])[0].successful
        assert n.ros_now() >= before
    finally:
        executor.shutdown()
        other.destroy_node()


def test_a_listened_publisher_counts_its_subscriptions_from_matched_events(make_node):
    n = make_node(ReferenceNode, '-p', 'lockstep:=false')
    pub, listeners = n.listened_publisher(Empty, 'ftdob_heard', 10)
    other = Node('ftdob_listener', context=n.context)
    executor = make_executor(context=n.context)
    executor.add_node(n)
    executor.add_node(other)

    def spin_until(condition, timeout_s=10.0):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if condition():
                return True
        return False

    try:
        assert listeners.count == 0
        sub = other.create_subscription(Empty, 'ftdob_heard', lambda _m: None, 10)
        assert spin_until(lambda: listeners.count == 1)
        assert pub.get_subscription_count() == 1
        other.destroy_subscription(sub)
        assert spin_until(lambda: listeners.count == 0)
    finally:
        executor.shutdown()
        other.destroy_node()
