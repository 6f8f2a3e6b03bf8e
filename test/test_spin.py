"""A node process's main: a stop during the start-up is a clean stop."""

import signal

import pytest
import rclpy
from rclpy.signals import uninstall_signal_handlers

from ftdob_ros.nodes.reference import ReferenceNode
from ftdob_ros.nodes.spin import spin_node


class StoppedWhileStarting(ReferenceNode):
    """A reference whose start-up is interrupted as SIGINT's handler would interrupt it."""

    def _configure(self):
        super()._configure()
        rclpy.try_shutdown()   # what rclpy's SIGINT handler does, between two transitions


@pytest.fixture
def own_signals():
    """Give this process its signal handlers back after a node's main installed its own."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    uninstall_signal_handlers()
    for s, handler in before.items():
        signal.signal(s, handler)


def test_sigint_during_the_autostart_transitions_exits_0(domain_id, capfd, own_signals):
    code = spin_node(StoppedWhileStarting, args=['--ros-args', '-p', 'lockstep:=false'])
    assert code == 0
    assert 'Traceback' not in capfd.readouterr().err
