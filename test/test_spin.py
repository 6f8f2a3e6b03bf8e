"""A node process's main: a stop during the start-up is a clean stop."""

import os
import subprocess
import sys

import pytest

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


CONFIGURE_REFUSED = """
import sys

from ftdob_ros.nodes.controller import ControllerNode
from ftdob_ros.nodes.observer import ObserverNode
from ftdob_ros.nodes.spin import spin_node

node = {'observer': ObserverNode, 'controller': ControllerNode}[sys.argv[1]]
raise SystemExit(spin_node(node, ['--ros-args', '-p', sys.argv[2]]))
"""


@pytest.mark.parametrize('kind, param, reason', [
    ('observer', 'observer_type:=bogus', "got 'bogus'"),     # a start value its spec refuses
    # a failure that is not a ValueError: rclpy's own exception for a topic name
    ('controller', 'command_mirror_topic:=bad topic', 'InvalidTopicName'),
])
def test_a_configure_refused_at_autostart_exits_2_with_its_reason(domain_id, kind, param,
                                                                  reason):
    out = subprocess.run([sys.executable, '-c', CONFIGURE_REFUSED, kind, param],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    line, = [ln for ln in out.stdout.splitlines() if 'invalid configuration' in ln]
    assert reason in line, line
    assert 'Traceback' not in out.stdout + out.stderr


# a SIGINT (or, for the recorder, a SIGTERM) that comes while the process starts, before
# rclpy's handlers exist; the node must stop, not run on with the signal lost
SIGNALLED_BEFORE_INIT = """
import os
import signal
import sys

import rclpy
from ftdob_ros.nodes.recorder import RecorderNode
from ftdob_ros.nodes.reference import ReferenceNode
from ftdob_ros.nodes.spin import spin_node

init = rclpy.init


def signalled_init(*args, **kwargs):
    os.kill(os.getpid(), getattr(signal, sys.argv[2]))
    return init(*args, **kwargs)


rclpy.init = signalled_init
node = RecorderNode if sys.argv[1] == 'recorder' else ReferenceNode
raise SystemExit(spin_node(node, ['--ros-args', '-p', 'lockstep:=false',
                                  '-p', f'output:={sys.argv[3]}']))
"""


@pytest.mark.parametrize('kind, sig', [('reference', 'SIGINT'), ('recorder', 'SIGINT'),
                                       ('recorder', 'SIGTERM')])
def test_a_signal_while_the_process_starts_stops_it(domain_id, tmp_path, kind, sig):
    out = subprocess.run([sys.executable, '-c', SIGNALLED_BEFORE_INIT, kind, sig,
                          str(tmp_path / 'bag')], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'Traceback' not in out.stdout + out.stderr


def _threads_numpy_adds(first, asked=None):
    """Return (OPENBLAS_NUM_THREADS as seen, threads numpy's loading adds) after ``first``."""
    code = (f'import os\n{first}\nbefore = len(os.listdir("/proc/self/task"))\n'
            'import numpy\nadded = len(os.listdir("/proc/self/task")) - before\n'
            'print(os.environ.get("OPENBLAS_NUM_THREADS", "-"), added)')
    env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
    if asked is not None:
        env['OPENBLAS_NUM_THREADS'] = asked
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    value, added = out.stdout.split()
    return value, int(added)


# on one core OpenBLAS starts no pool at all: nothing to tell apart
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason='a single core: no BLAS pool either way')
def test_a_node_process_loads_numpy_without_a_blas_pool_unless_one_is_asked_for():
    # the control: without the node package, numpy's loading starts the pool's threads
    assert _threads_numpy_adds('import ftdob_ros')[1] >= 1
    # the node package first, as every node executable loads it: no pool
    assert _threads_numpy_adds('import ftdob_ros.nodes') == ('1', 0)
    # a user's value stands
    assert _threads_numpy_adds('import ftdob_ros.nodes', asked='2')[0] == '2'
