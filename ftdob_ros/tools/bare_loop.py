"""
The bare loop of ``ftdob bench --graph``: the floor the graph is measured against.

Plain rclpy nodes that compute nothing and pass per sample only the three messages the loop
needs (state, estimate, command), with the graph's QoS (``nodes.qos``), its executor
(``nodes.spin``) and its process layouts (``config.processes``):

- plant: realtime, a steady timer at ``rate_hz`` publishes the state; a sample is late when
  the command answering the previous one had not come by the next tick, as the graph's
  plant counts it, and the latency runs from publishing a state to receiving its command;
  lockstep, the command of sample k makes it publish k + 1 at once (steps per second,
  from the first command on, as the graph's plant times them);
- observer: answers each state with an estimate of the same stamp;
- controller: realtime, answers each state at once (the freshest estimate, the graph's
  default timing); lockstep, once the state and the estimate of its stamp are there;
- reference: an idle node (the graph's reference process, without its messages).

With ``reference`` it also passes the graph's reference traffic, still computing nothing:
lockstep, the plant publishes /clock with each state, the reference answers each tick with
a one-point trajectory of that stamp, and the controller waits for it too; realtime, the
reference publishes on its own timer at ``reference_hz``, and the controller takes it.
That is the floor of a graph with the graph's messages, which the targets' floor (without
them) does not contain.

``python -m ftdob_ros.tools.bare_loop NODE ... --rate-hz 1000 --duration 5`` runs some of
them in one process; :func:`run` starts a whole layout and returns its figures.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

from ftdob_ros import config
from ftdob_ros import topics
from ftdob_ros.core.metrics import percentile
from ftdob_ros.core.timebase import period_ns
from ftdob_ros.core.timebase import seconds
from ftdob_ros.errors import GraphError

NODES = ('plant', 'observer', 'controller', 'reference')
STARTED, COMPLETE = 'bare plant: started', 'bare plant: complete'
JOINT = 'motor_joint'


def _make_nodes(names, rate_hz, duration_s, lockstep, stats_file, reference=False,
                reference_hz=100.0):
    """Return the rclpy nodes ``names`` (rclpy imported here: the module loads without it)."""
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock as ClockMsg
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from trajectory_msgs.msg import JointTrajectoryPoint

    from ftdob_ros.core.timebase import header_ns
    from ftdob_ros.core.timebase import lockstep_rate
    from ftdob_ros.core.timebase import stamp_to_ns
    from ftdob_ros.messages import set_stamp
    from ftdob_ros.nodes import clocks
    from ftdob_ros.nodes import qos

    def joint_state(stamp, value=0.0):
        msg = JointState(name=[JOINT], position=[value], velocity=[value], effort=[value])
        set_stamp(msg.header, stamp)
        return msg

    sub_qos = qos.DATA_SUB if lockstep else qos.LATEST

    class Bare(Node):

        def drain(self, executor):
            """Do nothing: a bare node has no queue (``spin.spin_nodes`` asks each)."""

        def shutdown(self):
            """Do nothing: a bare node has nothing to report."""

    class Plant(Bare):

        def __init__(self):
            super().__init__('plant')
            self.dt_ns = period_ns(rate_hz)
            self.pub = self.create_publisher(JointState, topics.JOINT_STATES, qos.DATA_PUB)
            self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, qos.CLOCK) \
                if lockstep and reference else None
            self.create_subscription(JointState, topics.JOINT_COMMANDS, self.on_command,
                                     qos.DATA_SUB)
            self.k, self.late, self.started, self.done = 0, 0, None, False
            self.first_command = None   # lockstep: steps are timed from it, as the graph's
            self.stamp = 0
            self.answered = -1          # the stamp of the last command
            self.sent_at = {}
            self.latencies = []
            self.create_timer(seconds(self.dt_ns) if not lockstep else 0.05, self.tick,
                              clock=clocks.steady_clock())

        def ready(self):
            return self.pub.get_subscription_count() >= 2 and \
                self.count_publishers(topics.JOINT_COMMANDS) >= 1 and \
                (self.clock_pub is None or self.clock_pub.get_subscription_count() >= 1)

        def send(self):
            self.stamp = self.k * self.dt_ns if lockstep else self.get_clock().now().nanoseconds
            self.sent_at[self.stamp] = time.monotonic_ns()
            msg = joint_state(self.stamp)
            self.pub.publish(msg)
            if self.clock_pub is not None:
                self.clock_pub.publish(ClockMsg(clock=msg.header.stamp))

        def tick(self):
            if self.done:
                return
            if self.started is None:
                if self.ready():
                    self.started = time.monotonic_ns()
                    print(STARTED, flush=True)
                    self.send()
                return
            if lockstep:
                if time.monotonic_ns() - self.sent_at.get(self.stamp, 0) > 200_000_000:
                    self.send()    # a lost sample (best-effort subscribers): again
                return
            self.late += self.answered < self.stamp
            self.k += 1
            self.finish_or(self.send)

        def on_command(self, msg):
            stamp = header_ns(msg)
            sent = self.sent_at.pop(stamp, None)
            if sent is not None:
                self.latencies.append(time.monotonic_ns() - sent)
            self.answered = max(self.answered, stamp)
            if lockstep and stamp == self.stamp and not self.done:
                if self.k == 0:
                    self.first_command = time.monotonic_ns()
                self.k += 1
                self.finish_or(self.send)

        def finish_or(self, send):
            if time.monotonic_ns() - self.started < duration_s * 1e9:
                return send()
            self.done = True
            now = time.monotonic_ns()
            lat = sorted(self.latencies)
            stats = {'samples': self.k,
                     'late_fraction': None if lockstep else self.late / self.k,
                     'latency_p50_ms': percentile(lat, 50) * 1e-6 if lat else None,
                     'latency_p99_ms': percentile(lat, 99) * 1e-6 if lat else None,
                     'steps_per_s': lockstep_rate(self.k, self.first_command, now)
                     if lockstep else None}
            Path(stats_file).write_text(json.dumps(stats))
            print(COMPLETE, flush=True)
            return None

    class Observer(Bare):

        def __init__(self):
            super().__init__('observer')
            self.pub = self.create_publisher(JointState, topics.JOINT_ESTIMATES, qos.DATA_PUB)
            self.create_subscription(JointState, topics.JOINT_STATES, self.on_state,
                                     qos.DATA_SUB if lockstep else qos.RECENT)

        def on_state(self, msg):
            self.pub.publish(joint_state(header_ns(msg)))

    class Controller(Bare):

        def __init__(self):
            super().__init__('controller')
            self.pub = self.create_publisher(JointState, topics.JOINT_COMMANDS, qos.DATA_PUB)
            self.create_subscription(JointState, topics.JOINT_STATES, self.on_state, sub_qos)
            self.create_subscription(JointState, topics.JOINT_ESTIMATES, self.on_estimate,
                                     sub_qos)
            if reference:
                self.create_subscription(JointTrajectory, topics.REFERENCE, self.on_reference,
                                         sub_qos)
            self.states, self.estimates, self.references = set(), set(), set()

        def on_state(self, msg):
            stamp = header_ns(msg)
            if not lockstep:
                return self.pub.publish(joint_state(stamp))
            self.states.add(stamp)
            return self.answer(stamp)

        def on_estimate(self, msg):
            if lockstep:
                stamp = header_ns(msg)
                self.estimates.add(stamp)
                self.answer(stamp)

        def on_reference(self, msg):
            if lockstep:
                stamp = header_ns(msg)
                self.references.add(stamp)
                self.answer(stamp)

        def answer(self, stamp):
            if stamp in self.states and stamp in self.estimates and \
                    (not reference or stamp in self.references):
                for waiting in (self.states, self.estimates, self.references):
                    waiting.discard(stamp)
                self.pub.publish(joint_state(stamp))

    class Reference(Bare):

        def __init__(self):
            super().__init__('reference')
            if not reference:
                return
            self.pub = self.create_publisher(JointTrajectory, topics.REFERENCE, qos.DATA_PUB)
            if lockstep:
                # (as the graph's reference takes /clock)
                self.create_subscription(ClockMsg, topics.CLOCK, self.on_clock, sub_qos)
            else:
                self.create_timer(seconds(period_ns(reference_hz)), self.tick,
                                  clock=clocks.steady_clock())

        def publish_at(self, stamp):
            msg = JointTrajectory(joint_names=[JOINT], points=[JointTrajectoryPoint(
                positions=[0.0], velocities=[0.0], accelerations=[0.0])])
            set_stamp(msg.header, stamp)
            self.pub.publish(msg)

        def on_clock(self, msg):
            self.publish_at(stamp_to_ns(msg.clock.sec, msg.clock.nanosec))

        def tick(self):
            self.publish_at(self.get_clock().now().nanoseconds)

    classes = {'plant': Plant, 'observer': Observer, 'controller': Controller,
               'reference': Reference}
    return [classes[n]() for n in names]


def main(argv=None) -> int:
    """Run the bare nodes named on the command line in this process, until SIGINT."""
    from ftdob_ros.nodes import spin
    ap = argparse.ArgumentParser(prog='bare_loop', description=__doc__.split('\n')[1])
    ap.add_argument('nodes', nargs='+', choices=NODES)
    ap.add_argument('--rate-hz', type=float, default=1000.0)
    ap.add_argument('--duration', type=float, default=5.0, help='plant: run for [s]')
    ap.add_argument('--lockstep', action='store_true')
    ap.add_argument('--stats', default=os.devnull, help='plant: write its figures here')
    ap.add_argument('--reference', action='store_true',
                    help="also pass the graph's reference traffic (see above)")
    ap.add_argument('--reference-hz', type=float, default=100.0,
                    help='realtime, with --reference: the reference rate [Hz]')
    args = ap.parse_args(argv)
    return spin.spin_nodes(lambda: _make_nodes(args.nodes, args.rate_hz, args.duration,
                                               args.lockstep, args.stats, args.reference,
                                               args.reference_hz), name='bare_loop')


def run(layout: str, *, rate_hz: float = 1000.0, duration_s: float = 5.0,
        lockstep: bool = False, env: dict, timeout_s: float = 60.0, reference: bool = False,
        reference_hz: float = 100.0) -> dict:
    """
    Run the bare loop in ``layout`` (``config.processes``) and return its figures.

    ``reference``: with the graph's reference traffic (at ``reference_hz`` in realtime).

    {late_fraction, latency_p50_ms, latency_p99_ms, steps_per_s, cpu: {process: fraction of
    a core}}: the plant's figures, and each process's CPU from the plant's start to its end.
    """
    from ftdob_ros.graph.processes import NodeGraph
    layout_nodes = {p: tuple(n for n in nodes if n in NODES)
                    for p, nodes in config.processes(layout, record=False).items()}
    with tempfile.TemporaryDirectory(prefix='ftdob_bare_') as tmp:
        stats_file = Path(tmp) / 'plant.json'
        common = ['--rate-hz', str(rate_hz), '--duration', str(duration_s),
                  '--stats', str(stats_file)] + (['--lockstep'] if lockstep else []) \
            + (['--reference', '--reference-hz', str(reference_hz)] if reference else [])
        graph = NodeGraph(layout_nodes, common, env, poll_s=0.01, command=lambda _p, nodes: [
            sys.executable, '-m', 'ftdob_ros.tools.bare_loop', *nodes])

        def until(said):
            # (a process that dies meanwhile ends it with its own lines: NodeGraph.run_for)
            if not graph.run_for(timeout_s, check=lambda: any(
                    ln.endswith(said) for ln in graph.lines)):
                raise GraphError(f'the bare loop ({layout}) did not get to "{said}" in '
                                 f'{timeout_s:g} s:\n' + '\n'.join(graph.lines[-20:]))

        try:
            graph.start_all()
            until(STARTED)
            meter = graph.cpu_meter()
            meter.begin()
            until(COMPLETE)
            cpu = meter.stop()
        finally:
            graph.stop_all()
        stats = json.loads(stats_file.read_text())
    stats['cpu'] = cpu
    return stats


if __name__ == '__main__':
    sys.exit(main())
