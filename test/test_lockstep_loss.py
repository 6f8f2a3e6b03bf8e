"""
A message lost on the way (the graph's subscribers are best effort): the lockstep re-send
protocol recovers it and the run still equals ``ftdob sim`` to the last bit.

The loss is made in-process: the composed graph runs in this process, and one node's
callback drops the first delivery of one stamp, as a lost delivery would.
"""

import pytest

from ftdob_ros.core.timebase import header_ns
from ftdob_ros.nodes.controller import ControllerNode
from ftdob_ros.nodes.observer import ObserverNode
from ftdob_ros.nodes.plant import PlantNode
from graph_helpers import assert_same_trajectories
from graph_helpers import run_graph
from graph_helpers import sim_series

pytestmark = pytest.mark.graph

LOST_NS = 100_000_000   # the sample at t = 0.1 s
DURATION = 0.3


# who recovers it, and the log line that shows it did
PLANT_HOLDS = 'no command for sample 100 '   # the plant re-sends the state after the timeout
REFERENCE_RESENDS = '[reference]: published {"/reference": 301}'   # 300 + the one re-sent
# while the clock stood still for 0.1 s, before the plant's timeout


@pytest.mark.parametrize('node_cls, callback, evidence', [
    (ObserverNode, '_on_state', PLANT_HOLDS),          # /joint_states to the observer
    (ControllerNode, '_on_state', PLANT_HOLDS),        # /joint_states to the controller
    (ControllerNode, '_on_estimate', PLANT_HOLDS),     # /disturbance_estimate
    (ControllerNode, '_on_xhat', PLANT_HOLDS),         # /state_estimate
    (ControllerNode, '_on_reference', REFERENCE_RESENDS),  # /reference
    (PlantNode, '_on_command', PLANT_HOLDS),           # /joint_commands
], ids=['observer-state', 'controller-state', 'controller-estimate', 'controller-xhat',
        'controller-reference', 'plant-command'])
def test_a_lost_message_is_recovered_and_lockstep_stays_exact(
        tmp_path, domain_id, monkeypatch, capfd, node_cls, callback, evidence):
    lost = []
    deliver = getattr(node_cls, callback)

    def lossy(self, msg):
        if header_ns(msg) == LOST_NS and not lost:
            lost.append(msg)
            return None
        return deliver(self, msg)

    monkeypatch.setattr(node_cls, callback, lossy)   # before the nodes subscribe
    _, run = run_graph(tmp_path, domain_id, observer='eso', duration=DURATION, compose=True,
                       sets=['plant.lockstep_timeout_s=0.2'])
    assert len(lost) == 1, 'the message to lose never came'
    logs = ''.join(capfd.readouterr())   # the composed nodes log to this process
    assert evidence in logs, logs[-3000:]
    assert_same_trajectories(run, sim_series('dc_motor', 'eso', DURATION))


def test_a_lost_clock_tick_at_the_reference_is_recovered(tmp_path, domain_id, monkeypatch,
                                                         capfd):
    """/clock reaches the reference through rclpy's TimeSource (best effort, depth 1)."""
    from rclpy.time_source import TimeSource

    lost = []
    deliver = TimeSource.clock_callback

    def lossy(self, msg):
        node = self._get_node()
        at = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if node is not None and node.get_name() == 'reference' and at == LOST_NS and not lost:
            lost.append(msg)
            return None
        return deliver(self, msg)

    monkeypatch.setattr(TimeSource, 'clock_callback', lossy)   # before the nodes subscribe
    _, run = run_graph(tmp_path, domain_id, observer='eso', duration=DURATION, compose=True,
                       sets=['plant.lockstep_timeout_s=0.2'])
    assert len(lost) == 1, 'the tick to lose never came'
    logs = ''.join(capfd.readouterr())
    assert PLANT_HOLDS in logs, logs[-3000:]   # the plant's re-send carries /clock again
    assert_same_trajectories(run, sim_series('dc_motor', 'eso', DURATION))
