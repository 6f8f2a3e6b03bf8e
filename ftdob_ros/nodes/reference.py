"""
``reference``: the reference trajectory x1d(t) as a ROS node.

Publishes reference (trajectory_msgs/JointTrajectory with one point: positions [x1d],
velocities [x1d'], accelerations [x1d''] for each of its joint_names, header.stamp = the
time it is for; each joint may follow its own trajectory). In lockstep
it answers each /clock tick; in realtime it publishes on its own timer at ``rate_hz``, with
t measured from its first tick.
"""

from __future__ import annotations

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from ftdob_ros import topics
from ftdob_ros.core import builders
from ftdob_ros.core.timebase import period_ns
from ftdob_ros.core.timebase import seconds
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
    samples_are = 'timer periods'

    def _setup(self):
        self.reference = None
        self.t0 = None
        self.last_clock = None
        self._last_move_ns = 0
        self._jump = None

    def _configure(self):
        self.reference = builders.build_reference(self.params.values)
        self.pub = self.publisher(JointTrajectory, topics.REFERENCE, qos.DATA_PUB)
        if self.lockstep:
            # on sim time (GraphNode sets it in lockstep) the node's clock follows /clock:
            # answer each tick from a clock jump callback instead of a second /clock
            # subscription, and re-send the current reference while the clock stands still
            # (the graph waits for it)
            self._jump = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1),
                              min_backward=Duration(nanoseconds=-1), on_clock_change=True),
                post_callback=self._while_up(self._on_jump, active_only=True))
            self.timer(STILL_S, self._on_still, clock=clocks.steady_clock())
        else:
            self._ticks = TimerTicks(period_ns(self.params['rate_hz']))
            self.timer(seconds(self._ticks.period_ns), self._tick, clock=clocks.steady_clock())
        self.get_logger().info(f'reference {self.reference.params()}')

    def _activate(self):
        if not self.lockstep:
            self._ticks.start()
        self.diag.set_phase('running')

    def _release(self):
        if self._jump is not None:
            self._jump.unregister()
            self._jump = None
        super()._release()

    def _on_params(self, names):
        self.reference = builders.build_reference(self.params.values)
        self.get_logger().info(f'reference now {self.reference.params()}')

    def _on_jump(self, jump):
        self.diag.count_in(topics.CLOCK)
        self._tick_at(self.get_clock().now().nanoseconds)

    def _on_still(self):
        t_ns = self.get_clock().now().nanoseconds
        still = clocks.now_steady_ns() - self._last_move_ns > to_ns(STILL_S)
        if self.last_clock is None or (t_ns == self.last_clock and still):
            self._tick_at(t_ns, resend=True)

    def _tick_at(self, t_ns, resend=False):
        if self.last_clock is not None and t_ns < self.last_clock:
            self.throttle.warn('clock', 'the clock went backwards (plant restarted?)')
        if t_ns == self.last_clock and not resend:
            return
        if t_ns != self.last_clock:
            self._last_move_ns = clocks.now_steady_ns()
        self.last_clock = t_ns
        self._publish(t_ns, t_ns)

    def _tick(self):
        merged, samples = self._ticks.tick(clocks.now_steady_ns())
        self.count_samples(late=merged, samples=samples)
        stamp = self.get_clock().now().nanoseconds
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
