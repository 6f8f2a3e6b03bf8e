"""A node process's main: a stop during the start-up is a clean stop."""

import subprocess
import sys

# a reference whose start-up is interrupted as SIGINT's handler interrupts it, between two
# of its autostart transitions; run as a process, as a node runs
STOPPED_WHILE_STARTING = """
import rclpy
from ftdob_ros.nodes.reference import ReferenceNode
from ftdob_ros.nodes.spin import spin_node


class StoppedWhileStarting(ReferenceNode):
    def _configure(self):
        super()._configure()
        rclpy.try_shutdown()


raise SystemExit(spin_node(StoppedWhileStarting, ['--ros-args', '-p', 'lockstep:=false']))
"""


def test_sigint_during_the_autostart_transitions_exits_0(domain_id):
    out = subprocess.run([sys.executable, '-c', STOPPED_WHILE_STARTING], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'Traceback' not in out.stdout + out.stderr
