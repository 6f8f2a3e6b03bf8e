"""
The bare loop of ``ftdob bench --graph`` runs in each layout and measures what it says.

Its figures are the bench's to report; here only that it runs the loop (every sample
answered in lockstep, the plant's samples counted in realtime) in the processes of the
layout, and leaves none behind.
"""

import os

import pytest
import rclpy

from ftdob_ros import config
from ftdob_ros.graph.environment import graph_env
from ftdob_ros.tools import bare_loop

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('layout', ['processes', 'control'])
def test_the_bare_loop_runs_in_the_processes_of_a_layout(domain_id, layout):
    env = graph_env(domain_id)
    processes = set(config.processes(layout, record=False))
    # (how late and how fast: the bench's figures, not asserted here; but the timer never
    # ticks faster than its rate, so 1 s at 200 Hz is at most 201 samples)
    rt = bare_loop.run(layout, rate_hz=200.0, duration_s=1.0, env=env)
    assert 0 < rt['samples'] <= 201 and 0.0 <= rt['late_fraction'] <= 1.0, rt
    assert rt['latency_p99_ms'] > 0.0 and set(rt['cpu']) == processes, rt
    lk = bare_loop.run(layout, duration_s=1.0, lockstep=True, env=env)
    assert lk['samples'] > 0 and lk['steps_per_s'] > 0.0 and lk['late_fraction'] is None, lk


def test_the_bare_loop_passes_the_reference_traffic_when_asked(domain_id):
    # lockstep: the controller waits for a reference per step, which the reference sends on
    # each /clock tick; so every step taken went through it
    env = graph_env(domain_id)
    lk = bare_loop.run('control', duration_s=1.0, lockstep=True, env=env, reference=True)
    assert lk['samples'] > 0 and lk['steps_per_s'] > 0.0, lk
    rt = bare_loop.run('control', rate_hz=200.0, duration_s=1.0, env=env, reference=True,
                       reference_hz=50.0)
    assert rt['samples'] > 0 and set(rt['cpu']) == set(config.processes('control', False))


@pytest.fixture
def bare_nodes(domain_id):
    """Return make(lockstep, reference): the bare nodes in this process, destroyed after."""
    rclpy.init()
    made = []

    def make(lockstep, reference):
        made.extend(bare_loop._make_nodes(bare_loop.NODES, 1000.0, 1.0, lockstep, os.devnull,
                                          reference=reference))
        return {n.get_name(): n for n in made[-len(bare_loop.NODES):]}

    yield make
    for n in made:
        n.destroy_node()
    rclpy.shutdown()


@pytest.mark.parametrize('lockstep', [True, False])
@pytest.mark.parametrize('reference', [False, True])
def test_the_reference_traffic_is_wired_only_when_asked(bare_nodes, lockstep, reference):
    nodes = bare_nodes(lockstep, reference)
    wired = {name: ({p.topic_name for p in n.publishers}, {s.topic_name for s in n.subscriptions},
                    len(list(n.timers))) for name, n in nodes.items()}
    # lockstep: /clock from the plant to the reference; realtime: the reference's own timer
    extra = {('reference', 'pub', '/reference'), ('controller', 'sub', '/reference')}
    extra |= {('plant', 'pub', '/clock'), ('reference', 'sub', '/clock')} if lockstep \
        else {('reference', 'timer', '')}
    found = {(name, kind, topic) for name, kind, topic in extra
             if (wired[name][2] > 0 if kind == 'timer' else topic in wired[name][kind == 'sub'])}
    assert found == (extra if reference else set())
    assert '/clock' not in wired['plant'][0] or lockstep


@pytest.mark.parametrize('reference', [False, True])
def test_in_lockstep_the_controller_answers_once_the_reference_is_there_too(
        bare_nodes, reference):
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from ftdob_ros.messages import set_stamp

    controller = bare_nodes(True, reference)['controller']
    sent = []
    controller.pub.publish = sent.append
    callbacks = {s.topic_name: s.callback for s in controller.subscriptions}
    state, trajectory = JointState(name=['motor_joint'], position=[0.0], velocity=[0.0],
                                   effort=[0.0]), JointTrajectory()
    set_stamp(state.header, 5_000_000)
    set_stamp(trajectory.header, 5_000_000)
    callbacks['/joint_states'](state)
    assert sent == []                       # a state alone: no answer
    if reference:
        callbacks['/reference'](trajectory)
        assert sent == []                   # nor with its reference, without the estimate
    callbacks['/joint_estimates'](state)
    assert len(sent) == 1


def test_in_realtime_the_reference_publishes_on_its_own_timer(bare_nodes):
    reference = bare_nodes(False, True)['reference']
    sent = []
    reference.pub.publish = sent.append
    (timer,) = reference.timers
    assert timer.timer_period_ns == 10_000_000    # (the reference_hz of bare_nodes: 100)
    timer.callback()
    assert len(sent) == 1 and list(sent[0].points[0].positions) == [0.0]
