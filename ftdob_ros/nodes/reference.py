"""
``reference``: the reference trajectory x1d(t) as a ROS node.

Publishes reference (trajectory_msgs/JointTrajectory with one point: positions [x1d],
velocities [x1d'], accelerations [x1d''] for each of its joint_names, header.stamp = the
time it is for; each joint may follow its own trajectory). In lockstep
it answers each /clock tick; in realtime it publishes on its own timer at ``rate_hz``, with
t measured from its first tick.

In lockstep the /clock messages are its input, as the states are the observer's: it does
not run on sim time itself. (Sim time would have rclpy's TimeSource set the node's clock
and run its jump callbacks on every step, which costs more than answering the tick.)
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from ftdob_ros import topics
from ftdob_ros.core import builders
from ftdob_ros.core.timebase import period_ns
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import stamp_to_ns
from ftdob_ros.core.timebase import to_ns
from ftdob_ros.messages import set_stamp
from ftdob_ros.nodes import clocks
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.graph_node import GraphNode
from ftdob_ros.nodes.keeping_up import TimerTicks

# lockstep: a clock that has stood still this long [s] (wall clock) gets the current
# reference again, since the graph waits for it (a lost /reference)
STILL_S = 0.1


class ReferenceNode(GraphNode):
    """Reference generator node; see the module docstring."""

    kind = 'reference'
    follows_clock = False   # lockstep: the /clock messages it answers are its time
    samples_are = 'timer periods'

    def _setup(self):
        self.reference = None
        self.t0 = None
        self.last_clock = None
        self._last_move_ns = 0

    def _configure(self):
        self.reference = builders.build_reference(self.params.values)
        self.pub = self.publisher(JointTrajectory, topics.REFERENCE, qos.DATA_PUB)
        if self.lockstep:
            # every tick answered (a best-effort data subscriber, as the others in lockstep:
            # the current reference is sent again while the clock stands still, since the
            # graph waits for it)
            self.subscription(ClockMsg, topics.CLOCK, self._on_clock, qos.DATA_SUB)
            self.timer(STILL_S, self._on_still, clock=clocks.steady_clock())
        else:
            self._ticks = TimerTicks(period_ns(self.params['rate_hz']))
            self.timer(seconds(self._ticks.period_ns), self._tick, clock=clocks.steady_clock())
        self.get_logger().info(f'reference {self.reference.params()}')

    def _activate(self):
        if not self.lockstep:
            self._ticks.start()
        self.diag.set_phase('running')

    def _on_params(self, names):
        self.reference = builders.build_reference(self.params.values)
        self.get_logger().info(f'reference now {self.reference.params()}')

    def _on_clock(self, msg: ClockMsg):
        self.diag.count_in(topics.CLOCK)
        self._tick_at(stamp_to_ns(msg.clock.sec, msg.clock.nanosec))

    def _on_still(self):
        # the last tick's reference again (a lost one: the graph waits for it); before the
        # first tick there is nothing to answer, and the plant sends sample 0 and its tick
        # again until the graph answers it
        if self.last_clock is not None and \
                clocks.now_steady_ns() - self._last_move_ns > to_ns(STILL_S):
            self._publish(self.last_clock, self.last_clock)

    def _tick_at(self, t_ns):
        if t_ns == self.last_clock:
            return   # (a tick sent again: answered already, and again while it stands still)
        if self.last_clock is not None and t_ns < self.last_clock:
            self.throttle.warn('clock', 'the clock went backwards (plant restarted?)')
        self._last_move_ns = clocks.now_steady_ns()
        self.last_clock = t_ns
        self._publish(t_ns, t_ns)

    def _tick(self):
        merged, samples = self._ticks.tick(clocks.now_steady_ns())
        self.count_samples(late=merged, samples=samples)
        stamp = self.ros_now()
        if self.t0 is None:
            self.t0 = stamp
        self._publish(stamp, stamp - self.t0)

    def _publish(self, stamp_ns, t_ns):
        r = self.reference.evaluate(seconds(t_ns), 2)
        msg = JointTrajectory()
        set_stamp(msg.header, stamp_ns)
        msg.joint_names = self.joints
        msg.points = [JointTrajectoryPoint(positions=self.unpack(r[0]),
                                           velocities=self.unpack(r[1]),
                                           accelerations=self.unpack(r[2]))]
        self.pub.publish(msg)
        self.diag.count_out(topics.REFERENCE)

    def status(self):
        return {'reference': self.reference.params()}


main = ReferenceNode.main


if __name__ == '__main__':
    main()
