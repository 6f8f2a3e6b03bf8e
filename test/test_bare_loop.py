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
    # (how many samples, how late, how fast: the bench's figures, not asserted here)
    rt = bare_loop.run(layout, rate_hz=200.0, duration_s=1.0, env=env)
    assert rt['samples'] > 0 and rt['late_fraction'] is not None, rt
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


@pytest.mark.parametrize('reference', [False, True])
def test_the_reference_traffic_is_wired_only_when_asked(domain_id, reference):
    rclpy.init()
    try:
        nodes = bare_loop._make_nodes(bare_loop.NODES, 1000.0, 1.0, True, os.devnull,
                                      reference=reference)
        wired = {n.get_name(): ({p.topic_name for p in n.publishers},
                                {s.topic_name for s in n.subscriptions}) for n in nodes}
        extra = {('plant', 'pub', '/clock'), ('reference', 'pub', '/reference'),
                 ('reference', 'sub', '/clock'), ('controller', 'sub', '/reference')}
        assert {(name, kind, topic) for name, kind, topic in extra
                if topic in wired[name][kind == 'sub']} == (extra if reference else set())
        for n in nodes:
            n.destroy_node()
    finally:
        rclpy.shutdown()
