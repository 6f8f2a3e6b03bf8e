"""A node process's main: a stop during the start-up is a clean stop."""

import rclpy

from ftdob_ros.nodes.reference import ReferenceNode
from ftdob_ros.nodes.spin import spin_node


class StoppedWhileStarting(ReferenceNode):
    """A reference whose start-up is interrupted as SIGINT's handler would interrupt it."""

    def _configure(self):
        super()._configure()
        rclpy.try_shutdown()   # what rclpy's SIGINT handler does, between two transitions


def test_sigint_during_the_autostart_transitions_exits_0(domain_id, capfd):
    code = spin_node(StoppedWhileStarting, args=['--ros-args', '-p', 'lockstep:=false'])
    assert code == 0
    assert 'Traceback' not in capfd.readouterr().err
