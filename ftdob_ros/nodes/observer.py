"""
``observer``: the disturbance observer as a ROS node.

Subscribes /joint_states (position, velocity, effort = the input applied over the last
sample). Publishes /disturbance_estimate (geometry_msgs/AccelStamped, accel.angular.z =
d_hat [rad/s^2]) and /state_estimate (JointState: measured position, the ESO's velocity
estimate or the measured one), both stamped with the stamp of the state they come from.

``observer_type`` and every gain can change while it runs (``ros2 param set /observer
observer_type eso``): the new observer starts from the current measurement and the last
estimate (bumpless). A time jump (stamps going backwards, or a gap longer than
``reset_gap_s``) restarts the observer instead of integrating across it.
"""

from __future__ import annotations

from geometry_msgs.msg import AccelStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ftdob_ros import topics
from ftdob_ros.core import params as P
from ftdob_ros.core.simulator import state_estimate
from ftdob_ros.core.timebase import seconds
from ftdob_ros.nodes import common
from ftdob_ros.nodes import qos


class ObserverNode(Node):
    """Disturbance observer node; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('observer', **kwargs)
        self.params = common.ParameterSet(self, 'observer', on_applied=self._on_params)
        self.throttle = common.Throttle(self)
        self.rejections = common.Rejections(self.throttle)
        self.joint = self.params['joint_name']
        self.lockstep = self.params['lockstep']
        self.observer = P.build_observer(self.params.values)
        self.guard = common.StreamGuard(int(self.params['reset_gap_s'] * 1e9),
                                        future_ns=None if self.lockstep else 500_000_000)
        self._last = None   # (stamp, y) of the last accepted state
        self._last_out = None
        self.resets = 0
        self.switches = 0
        self.last_latency_ns = None   # realtime: state stamp -> estimate published
        self.pub_est = self.create_publisher(AccelStamped, topics.DISTURBANCE_ESTIMATE,
                                             qos.DATA_PUB)
        self.pub_xhat = self.create_publisher(JointState, topics.STATE_ESTIMATE, qos.DATA_PUB)
        # lockstep takes every sample; realtime never works through a stale backlog
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state,
                                 qos.DATA_SUB if self.lockstep else qos.RECENT)
        self.watch = common.PublisherWatch(self, [topics.JOINT_STATES], self.throttle)
        self.diag = common.Diagnostics(self, self._status)
        self.diag.set_level(common.OK, f'{self.observer.kind}: waiting for /joint_states')
        self.get_logger().info(f'observer {self.observer!r} on joint {self.joint!r}')

    def _on_params(self, names):
        new = P.build_observer(self.params.values)
        if self._last is not None:
            # bumpless: start from the current measurement and the last estimate
            new.reset(self._last[1], self.observer.estimate)
        old = self.observer.kind
        self.observer = new
        self.guard.gap_ns = int(self.params['reset_gap_s'] * 1e9)
        self.switches += 1
        self.get_logger().info(f'observer now {new!r} (was {old}; changed: '
                               f'{", ".join(names)})')
        self.diag.set_level(common.OK, f'{new.kind}: running')

    def _on_state(self, msg: JointState):
        self.diag.count_in(topics.JOINT_STATES)
        i, why = common.joint_index(msg, self.joint, fields=('position', 'velocity', 'effort'))
        if i is None:
            return self.rejections.reject(topics.JOINT_STATES, why)
        y = (float(msg.position[i]), float(msg.velocity[i]))
        u = float(msg.effort[i])
        if not common.finite(*y, u):
            return self.rejections.reject(topics.JOINT_STATES,
                                          f'non-finite value (position {y[0]}, velocity '
                                          f'{y[1]}, effort {u})')
        stamp = common.stamp_ns(msg)
        now = None if self.lockstep else self.get_clock().now().nanoseconds
        verdict, why = self.guard.check(stamp, now_ns=now)
        if verdict == 'reject':
            return self.rejections.reject(topics.JOINT_STATES, why)
        if verdict == 'duplicate':
            if self._last_out is not None:
                self._publish(msg.header, *self._last_out)  # lockstep re-send: same answer
            return None
        if verdict == 'reset':
            self.resets += 1
            self.throttle.warn('reset', f'{why}: observer restarted')
            self.observer.reset()
            self._last = None
        try:
            if self._last is None:
                # first sample (start, restart, time jump): start from the measurement with
                # d_hat = 0, exactly as the offline simulator does at k = 0
                self.observer.reset(y, 0.0)
                d_hat = self.observer.estimate
            else:
                d_hat = self.observer.update(y, u, seconds(stamp - self._last[0]))
        except ValueError as err:
            return self.rejections.reject(topics.JOINT_STATES, str(err))
        x_hat = state_estimate(y, self.observer)
        if not common.finite(d_hat, *x_hat):
            self.get_logger().error(f'non-finite estimate {d_hat}: observer restarted')
            self.observer.reset()
            self._last = None
            return None
        self._last = (stamp, y)
        self._last_out = (d_hat, x_hat)
        if now is not None:
            self.last_latency_ns = self.get_clock().now().nanoseconds - stamp
        self._publish(msg.header, d_hat, x_hat)
        if self.diag.level != common.OK or self.diag.message.endswith('/joint_states'):
            self.diag.set_level(common.OK, f'{self.observer.kind}: running')
        return None

    def _publish(self, header, d_hat, x_hat):
        est = AccelStamped()
        est.header.stamp = header.stamp
        est.header.frame_id = self.joint
        est.accel.angular.z = float(d_hat)
        self.pub_est.publish(est)
        xs = JointState()
        xs.header.stamp = header.stamp
        xs.name = [self.joint]
        xs.position = [float(x_hat[0])]
        xs.velocity = [float(x_hat[1])]
        self.pub_xhat.publish(xs)
        self.diag.count_out(topics.DISTURBANCE_ESTIMATE)
        self.diag.count_out(topics.STATE_ESTIMATE)

    def _status(self):
        out = {'observer_type': self.observer.kind, 'estimate': self.observer.estimate,
               'resets': self.resets, 'switches': self.switches,
               'rejected': self.rejections.total, 'parameters_refused': self.params.refused}
        out.update({f'gain {k}': v for k, v in self.observer.gains().items()})
        out.update(self.watch.status())
        if self.watch.multiple and self.diag.level == common.OK:
            self.diag.level, self.diag.message = common.WARN, 'more than one publisher on an input'
        out.update({f'rejected {k}': v for k, v in self.rejections.counts.items()})
        if self._last is not None:
            out['last_stamp_s'] = f'{self._last[0] * 1e-9:.6f}'
        if self.last_latency_ns is not None:
            out['last_latency_ms'] = f'{self.last_latency_ns * 1e-6:.3f}'
        return out

    def shutdown(self):
        """Report what was published."""
        self.diag.log_totals()


def main(args=None):
    """Console-script entry point: ``ros2 run ftdob_ros observer``."""
    raise SystemExit(common.spin_node(ObserverNode, args))


if __name__ == '__main__':
    main()
