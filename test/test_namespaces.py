"""
Two motors in one ROS graph: two namespaced graphs on one domain at once, in realtime.

Lockstep graphs need a domain each (/clock is global); realtime ones share one.
"""

import math
import threading
from types import SimpleNamespace

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest

from ftdob_ros import topics
from ftdob_ros.bag.reader import read_messages
from ftdob_ros.bag.reader import read_run
from ftdob_ros.graph.bringup import bringup
from ftdob_ros.nodes import qos
from graph_helpers import endless_params
from graph_helpers import ProbeNode

pytestmark = pytest.mark.graph

RATE = 100.0     # two graphs of five processes each share two cores: keep each tick cheap
# namespace -> its reference amplitude [rad]: 100 and 50 degrees, within the 10 V input limit
MOTORS = {'/m1': math.radians(100.0), '/m2': math.radians(50.0)}


@pytest.fixture(scope='module')
def two_motors(tmp_path_factory, module_domain_id):
    """Both graphs run for 6 s of plant time, each recorded; the probe asks their nodes."""
    out = tmp_path_factory.mktemp('namespaces')
    results, logs = {}, {ns: [] for ns in MOTORS}

    def run(ns, amplitude):
        params = endless_params(False, [f'plant.rate_hz={RATE}', f'reference.rate_hz={RATE}',
                                        f'reference.amplitude={amplitude}'])
        params['plant']['duration_s'] = 6.0
        results[ns] = bringup(params, record=out / ns.strip('/'), domain_id=module_domain_id,
                              namespace=ns, say=logs[ns].append, timeout_s=180.0)

    # the probe listens before the graphs start, so that it hears every node's first status
    probe = ProbeNode('namespace_probe')
    statuses = set()   # every status name on /diagnostics (global: both graphs publish there)
    probe.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS,
                                   lambda m: statuses.update(s.name for s in m.status),
                                   qos.reliable_volatile(100))
    expected = {f'{ns}/{n}' for ns in MOTORS for n in topics.NODES}
    threads = [threading.Thread(target=run, args=item) for item in MOTORS.items()]
    for t in threads:
        t.start()
    try:
        asked = {ns: {**probe.get_parameters(f'{ns}/plant', ('motor.J', 'motor.B')),
                      **probe.get_parameters(f'{ns}/reference', ('amplitude',))}
                 for ns in MOTORS}
        probe.spin_until(lambda: statuses >= expected, 30.0)
    finally:
        probe.close()
        for t in threads:
            t.join(timeout=300.0)
    return SimpleNamespace(results=results, logs=logs, asked=asked, statuses=statuses,
                           runs={ns: read_run(out / ns.strip('/')) for ns in MOTORS},
                           references={ns: np.array([m.points[0].positions[0] for m in
                                                     read_messages(out / ns.strip('/'))[
                                                         topics.REFERENCE]])
                                       for ns in MOTORS})


def test_both_graphs_run_and_stop_cleanly(two_motors):
    for ns, result in two_motors.results.items():
        assert result['code'] == 0, (ns, two_motors.logs[ns][-30:])


@pytest.mark.parametrize('ns', list(MOTORS))
def test_namespaced_nodes_hold_the_params_files_values(two_motors, ns):
    # dc_motor.yaml's values (not the defaults 0.05, 0.18): its /**/plant keys apply
    assert two_motors.asked[ns] == {'motor.J': 0.055, 'motor.B': 0.216,
                                    'amplitude': MOTORS[ns]}


@pytest.mark.parametrize('ns', list(MOTORS))
def test_no_node_hears_the_other_motor(two_motors, ns):
    heard = [ln for ln in two_motors.logs[ns] if 'publishers on' in ln or 'rejected' in ln]
    assert heard == []


def test_diagnostics_status_names_are_the_nodes_fully_qualified_names(two_motors):
    # both motors' nodes on the one /diagnostics, none under a bare name
    assert two_motors.statuses >= {f'{ns}/{n}' for ns in MOTORS for n in topics.NODES}
    assert not {n for n in two_motors.statuses if n.count('/') < 2}


@pytest.mark.parametrize('ns', list(MOTORS))
def test_each_graph_tracks_its_own_reference(two_motors, ns):
    run = two_motors.runs[ns]
    amplitude = MOTORS[ns]
    assert run.meta['namespace'] == ns and run.label == f'{ns} ftdob'
    assert run.t_ns.size > 0.8 * RATE * 6.0
    # the points its reference node sent (amplitude A sin(pi t) sampled at RATE)
    assert np.max(np.abs(two_motors.references[ns])) == pytest.approx(amplitude, rel=1e-3)
    last = run.t > run.t[-1] - 1.0
    assert np.median(np.abs(run.e[last])) < 0.1 * amplitude
