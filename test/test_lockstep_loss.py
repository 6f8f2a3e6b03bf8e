"""
A message lost on the way is recovered by the lockstep re-send protocol.

The graph's subscribers are best effort; the protocol recovers the lost message and the run
still equals ``ftdob sim`` to the last bit.

The loss is made in-process: the graph runs in this process (bringup ``in_process``), and
one node's callback drops the first delivery of one stamp, as a lost delivery would. The
evidence of the recovery is a later delivery of that stamp (a re-send) and the bit-exact
run.
"""

import pytest

from ftdob_ros.core.timebase import header_ns
from ftdob_ros.core.timebase import stamp_to_ns
from ftdob_ros.nodes.controller import ControllerNode
from ftdob_ros.nodes.observer import ObserverNode
from ftdob_ros.nodes.plant import PlantNode
from ftdob_ros.nodes.reference import ReferenceNode
from graph_helpers import assert_same_trajectories
from graph_helpers import run_graph
from graph_helpers import sim_series

pytestmark = pytest.mark.graph

LOST_NS = 100_000_000   # the sample at t = 0.1 s
DURATION = 0.3


def _lose_first(monkeypatch, cls, name, stamp_of, wanted=lambda self: True):
    """
    Patch cls.name (before the nodes subscribe) to drop the first delivery of LOST_NS.

    Returns the list of its deliveries of LOST_NS (the first one dropped).
    """
    seen = []
    deliver = getattr(cls, name)

    def lossy(self, msg):
        if stamp_of(msg) == LOST_NS and wanted(self):
            seen.append(msg)
            if len(seen) == 1:
                return None
        return deliver(self, msg)

    monkeypatch.setattr(cls, name, lossy)
    return seen


def _run_and_check(tmp_path, domain_id, seen):
    _, run = run_graph(tmp_path, domain_id, observer='eso', duration=DURATION, in_process=True,
                       sets=['plant.lockstep_timeout_s=0.2'])
    assert seen, 'the message to lose never came'
    assert len(seen) >= 2, 'the lost message was never sent again'
    assert_same_trajectories(run, sim_series('dc_motor', 'eso', DURATION))


@pytest.mark.parametrize('node_cls, callback', [
    (ObserverNode, '_on_state'),          # /joint_states to the observer
    (ControllerNode, '_on_state'),        # /joint_states to the controller
    (ControllerNode, '_on_estimates'),    # /joint_estimates
    (ControllerNode, '_on_reference'),    # /reference (the reference re-sends it itself)
    (PlantNode, '_on_command'),           # /joint_commands
], ids=['observer-state', 'controller-state', 'controller-estimate',
        'controller-reference', 'plant-command'])
def test_a_lost_message_is_recovered_and_lockstep_stays_exact(
        tmp_path, domain_id, monkeypatch, node_cls, callback):
    seen = _lose_first(monkeypatch, node_cls, callback, header_ns)
    _run_and_check(tmp_path, domain_id, seen)


def test_a_lost_clock_tick_at_the_reference_is_recovered(tmp_path, domain_id, monkeypatch):
    """
    A /clock tick lost at the reference is recovered by the plant's re-send.

    The reference takes /clock as a best-effort data subscriber; the plant's re-send after
    lockstep_timeout_s carries /clock again.
    """
    seen = _lose_first(monkeypatch, ReferenceNode, '_on_clock',
                       lambda m: stamp_to_ns(m.clock.sec, m.clock.nanosec))
    _run_and_check(tmp_path, domain_id, seen)
