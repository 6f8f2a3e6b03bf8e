"""
The ``container`` executable: observer, controller and reference in one process.

As ``ros2 run ftdob_ros container`` hosts them, beside the plant and the recorder as their
own processes (the layout ``control``). Each hosted node keeps its name, parameters and
services; SIGINT stops each as it would stop alone; SIGKILL takes all three, and the
plant's watchdog answers for them. The lifecycle transitions of a hosted node are in
test_lifecycle (run there in both layouts).
"""

import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from ftdob_ros import topics
from ftdob_ros.bag.reader import read_messages
from ftdob_ros.bag.reader import read_run
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.graph import environment
from ftdob_ros.graph.processes import executable
from ftdob_ros.graph.processes import NodeGraph
from graph_helpers import count_lines
from graph_helpers import endless_params
from graph_helpers import ParameterClient
from graph_helpers import stamps_of

pytestmark = pytest.mark.graph

RATE = 250.0
ZEROED = 'input set to zero (watchdog)'
RELEASED = 'watchdog released'


@pytest.fixture(scope='module')
def hosted(tmp_path_factory, module_domain_id):
    """Run a realtime graph of layout control: parameters set, the container killed, back."""
    params = endless_params(False, [f'plant.rate_hz={RATE}', 'controller.beta1=9.5'])
    g = NodeGraph.autostarted(tmp_path_factory.mktemp('container'), module_domain_id, params,
                              layout='control')
    out = SimpleNamespace(g=g)
    client = None
    try:
        g.start_all()
        g.wait_recording()
        g.run_for(2.0)
        client = ParameterClient()
        out.values = client.get_parameters('/controller', ['beta1', 'beta2'])
        out.set_observer = client.set_parameter('observer_type', 'ldob')
        out.set_gain = client.set_parameter('beta2', 1.5, node='/controller')
        out.after = client.get_parameters('/controller', ['beta2'])
        g.run_for(2.0)
        zeroed = count_lines(g, 'plant', ZEROED)
        released = count_lines(g, 'plant', RELEASED)
        out.t_kill, out.t_back = g.outage('container', 1.0,
                                          noticed=lambda: count_lines(g, 'plant', ZEROED) > zeroed)
        assert g.run_for(30.0, check=lambda: count_lines(g, 'plant', RELEASED) > released), \
            g.log('plant')[-5:]
        g.run_for(2.0)
    finally:
        if client is not None:
            client.close()
        out.codes, _killed = g.stop_all()
    out.run = read_run(g.bag)
    out.msgs = read_messages(g.bag)
    return out


def test_the_hosted_nodes_take_their_own_params_file_sections_and_services(hosted):
    assert hosted.values == {'beta1': 9.5, 'beta2': 1.25}
    assert hosted.set_observer == (True, '')
    assert hosted.set_gain == (True, '') and hosted.after == {'beta2': 1.5}
    # (the restarted container's observer starts with the params file's type again: the
    # recorder sees that change if it hears the new node's parameter events, sent once)
    changes = [c[1] for c in hosted.run.meta['observer_changes']]
    assert changes[:2] == ['ftdob', 'ldob'] and set(changes[2:]) <= {'ftdob'}, changes


def test_the_contained_loop_tracks_as_a_separate_graph_does(hosted):
    """Commands answer the states, and the error is pulled in (test_graph's own checks)."""
    r = hosted.run
    before = r.t_ns < hosted.t_kill
    commands = stamps_of(hosted.msgs, topics.JOINT_COMMANDS)
    states = r.t_ns[before]
    assert states.size > 2 * RATE, states.size
    # the loop is closed, as test_graph's realtime check has it: a loop beside the suite's
    # busy workers answers the freshest state and skips those it falls behind on, and how
    # well it keeps up is for `ftdob bench --graph` to measure, not for a test to assert
    answered = np.isin(states, commands).mean()
    assert answered > 0.5, answered
    e = np.abs(r.e[before])
    assert np.isfinite(e).all() and e.max() < 150.0
    late = before & (r.t_ns > hosted.t_kill - 1_000_000_000)
    assert np.abs(r.e[late]).max() < 0.7 * e[:int(RATE)].max()


def test_sigkill_takes_the_three_and_the_plant_watchdog_answers(hosted):
    """The plant applies zero while the container is gone, and its commands once back."""
    eff = {header_ns(m): m.effort[0] for m in hosted.msgs[topics.JOINT_STATES]}
    stamps = np.array(sorted(eff), dtype=np.int64)
    dead = (stamps > hosted.t_kill + 150_000_000) & (stamps < hosted.t_back)
    assert dead.sum() > 0.5 * RATE * 0.5 and all(eff[s] == 0.0 for s in stamps[dead].tolist())
    commands = sorted(header_ns(m) for m in hosted.msgs[topics.JOINT_COMMANDS])
    assert commands[-1] > hosted.t_back, 'the restarted container sent no command'


def test_sigint_stops_each_hosted_node_as_it_stops_alone(hosted):
    assert hosted.codes == {'plant': 0, 'container': 0, 'recorder': 0}, hosted.codes
    for node in ('observer', 'controller', 'reference'):
        assert any('published {' in ln for ln in hosted.g.log(node)), node


@pytest.mark.parametrize('args, words', [
    (['-p', 'nodes:=[observer, kalman]'], 'nodes must name each of'),
    (['-p', 'nodes:=[observer, observer]'], 'nodes must name each of'),
    (['-p', 'nodes:=[observer]', '-p', 'ftdob.r2:=-1.0'], 'observer: ftdob.r2'),
])
def test_a_refused_configuration_ends_the_container_with_2(domain_id, args, words):
    out = subprocess.run(executable('container') + ['--ros-args', '-p', 'lockstep:=false']
                         + args, capture_output=True, text=True, timeout=60,
                         env=environment.graph_env(domain_id))
    assert out.returncode == 2, out.stdout + out.stderr
    assert '[ERROR] [container]: invalid configuration' in out.stdout and words in out.stdout, \
        out.stdout
