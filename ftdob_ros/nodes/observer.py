"""
``observer``: the disturbance observer as a ROS node.

Subscribes joint_states (position, velocity). Publishes one joint_estimates JointState per
sample for all its joints (position, velocity: the state estimate, i.e. the measured
position with the ESO's velocity estimate or the measured one; effort: d_hat [rad/s^2]),
stamped with the stamp of the state it comes from: the one estimate message the controller
needs. Several joints are estimated in one call (``core.joints.ObserverBank``, one
observer per joint). With one joint it also publishes the same estimate as
disturbance_estimate (geometry_msgs/AccelStamped, accel.angular.z = d_hat) and
state_estimate (JointState), but only while someone subscribes to them: they are views for
people and tools, off the loop's path.

The input u held over each sample comes from ``input_source``:

- ``state_effort``: JointState.effort of the state (the input applied over the sample
  before it: this package's plant and topic-based drivers that echo the applied voltage);
- ``command``: the u of the controller's joint_commands (``input_topic``) answering the
  previous state, matched by stamp (lockstep: the state waits for it; realtime: the newest
  command stamped before the state, the one in force then);
- ``command_array``: a std_msgs/Float64MultiArray such as forward_command_controller takes
  (``input_topic``, values in joint_names order), the newest received; it has no stamps.

A command is what was asked, not what the driver applied: ``u_limit`` models the driver's
saturation.

``observer_type`` and every gain can change while it runs (``ros2 param set /observer
observer_type eso``, or one joint's: ``ros2 param set /observer j2.observer_type eso``):
the changed joints start from the current measurement and their last estimate
(bumpless). A time jump (stamps going backwards, or a gap longer than ``reset_gap_s``), an
activation and the ``~/reset`` service (std_srvs/Trigger) restart it from the next
measurement with d_hat = 0.
"""

from __future__ import annotations

from geometry_msgs.msg import AccelStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from ftdob_ros import topics
from ftdob_ros.core import builders
from ftdob_ros.core.joints import continue_observer
from ftdob_ros.core.plant import saturate
from ftdob_ros.core.simulator import observe
from ftdob_ros.core.simulator import state_estimate
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import to_ns
from ftdob_ros.messages import finite
from ftdob_ros.messages import MISMATCHED
from ftdob_ros.messages import NON_FINITE
from ftdob_ros.messages import read_joints
from ftdob_ros.messages import set_stamp
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.graph_node import GraphNode
from ftdob_ros.nodes.inputs import FUTURE_NS
from ftdob_ros.nodes.inputs import StampedBuffer
from ftdob_ros.nodes.inputs import StreamGuard
from ftdob_ros.nodes.keeping_up import SamplePeriod

# the input topic of each input_source when input_topic is empty
DEFAULT_INPUT_TOPICS = {'command': topics.JOINT_COMMANDS,
                        'command_array': 'forward_effort_controller/commands'}


class ObserverNode(GraphNode):
    """Disturbance observer node; see the module docstring."""

    kind = 'observer'
    follows_clock = False   # lockstep: the stamps of its inputs are its time
    samples_are = 'states answered within a sample period'

    def input_topics(self):
        source = self.params['input_source']
        extra = () if source == 'state_effort' else (self.input_topic(),)
        return (topics.JOINT_STATES,) + extra

    def input_topic(self) -> str:
        """Return the topic of the input u (for the command sources)."""
        return self.params['input_topic'] or DEFAULT_INPUT_TOPICS.get(
            self.params['input_source'], '')

    def _setup(self):
        self.resets = 0
        self.switches = 0
        self.observer = None

    def _configure(self):
        self.observer = builders.build_observer(self.params.values)
        self.u_limit = builders.observer_input_limit(self.params.values)
        self.source = self.params['input_source']
        self.guard = StreamGuard(to_ns(self.params['reset_gap_s']),
                                 future_ns=None if self.lockstep else FUTURE_NS)
        self._restart()
        self.pub_est = self.publisher(JointState, topics.JOINT_ESTIMATES, qos.DATA_PUB)
        # one message refilled per sample (a publish serializes it at once)
        self._est_msg = JointState(name=list(self.joints))
        # the one-joint views, published while they have a subscriber
        self.pub_views = (self.listened_publisher(AccelStamped, topics.DISTURBANCE_ESTIMATE,
                                                  qos.DATA_PUB),
                          self.listened_publisher(JointState, topics.STATE_ESTIMATE,
                                                  qos.DATA_PUB)) if self.one_joint else ()
        # lockstep takes every sample; realtime never works through a stale backlog
        sub_qos = qos.DATA_SUB if self.lockstep else qos.RECENT
        # the input first: the SingleThreadedExecutor serves subscriptions that are ready
        # together in creation order, so a command comes before the state it caused (the
        # EventsExecutor takes them in arrival order, which is that order too)
        # lockstep: the input u must not be lost (the plant re-sends states, nobody re-sends
        # a command), so it comes reliably; realtime: the newest one is what is in force
        input_qos = qos.INPUT_LOCKSTEP if self.lockstep else None
        if self.source == 'command':
            self.subscription(JointState, self.input_topic(), self._on_command,
                              input_qos or sub_qos)
        elif self.source == 'command_array':
            self.subscription(Float64MultiArray, self.input_topic(), self._on_array,
                              input_qos or qos.LATEST)
        self.subscription(JointState, topics.JOINT_STATES, self._on_state, sub_qos)
        self.service(Trigger, '~/reset', self._on_reset)
        self.get_logger().info(f'observer {self.observer!r} on joints {", ".join(self.joints)}'
                               f', input u from {self._input_name()}')

    def _input_name(self):
        if self.source == 'state_effort':
            return f'{topics.JOINT_STATES} effort'
        return self.diag.resolve(self.input_topic())

    def _restart(self):
        """Start again from the next state (with d_hat = 0), forgetting the inputs."""
        self._last = None       # (stamp, y) of the last accepted state
        self._last_out = None
        self._pending = None    # lockstep, input_source command: a state awaiting its u
        self._period = SamplePeriod()   # realtime: the states' period, from their stamps
        self.commands = StampedBuffer()
        self._array = None

    def _activate(self):
        self._restart()
        self.guard = StreamGuard(self.guard.gap_ns, future_ns=self.guard.future_ns)
        self.diag.set_phase(f'{self.observer.kind}: waiting for joint_states')

    def _on_params(self, names):
        # bumpless: the changed joints start from the current measurement and their last
        # estimate, the others go on as they were
        new = continue_observer(builders.build_observer(self.params.values), self.observer)
        old = self.observer.kind
        self.observer = new
        self.u_limit = builders.observer_input_limit(self.params.values)
        self.guard.gap_ns = to_ns(self.params['reset_gap_s'])
        self.switches += 1
        self.get_logger().info(f'observer now {new!r} (was {old}; changed: '
                               f'{", ".join(names)})')
        if self.active:
            self.diag.set_phase(f'{new.kind}: running')

    def _on_reset(self, request, response):
        if not self.active:
            response.success = False
            response.message = (f'not restarted: the observer is '
                                f'{self.lifecycle_state}, not active')
            return response
        self._restart()
        self.resets += 1
        self.get_logger().info('restarted by ~/reset')
        response.success = True
        response.message = ('restarted: the next state starts the observer from its '
                            'measurement with d_hat = 0')
        return response

    # --- inputs ---------------------------------------------------------------------------
    def _on_command(self, msg: JointState):
        self.diag.count_in(self.input_topic())
        values, kind, why = read_joints(msg, self.joints, ('effort',))
        if values is None:
            return self.reject(self.input_topic(), kind, why)
        self.commands.add(header_ns(msg), self.pack(values[0]))
        pending = self._pending
        if pending is not None and self._last is not None and self._last[0] in self.commands:
            self._pending = None
            self._estimate(*pending)
        return None

    def _on_array(self, msg: Float64MultiArray):
        self.diag.count_in(self.input_topic())
        if len(msg.data) != len(self.joints):
            return self.reject(self.input_topic(), MISMATCHED,
                               f'{len(msg.data)} values for {len(self.joints)} joints')
        u = self.pack(list(msg.data))
        if not finite(u):
            return self.reject(self.input_topic(), NON_FINITE, f'u {list(msg.data)}')
        self._array = u
        return None

    def _on_state(self, msg: JointState):
        fields = ('position', 'velocity', 'effort') if self.source == 'state_effort' \
            else ('position', 'velocity')
        state = self.read_state(msg, self.guard, fields)
        if state is None:
            return None
        stamp, values, verdict, why = state
        y = (self.pack(values[0]), self.pack(values[1]))
        if verdict == 'duplicate':
            if self._last_out is not None and self._last is not None and \
                    self._last[0] == stamp:
                self._publish(stamp, *self._last_out)  # lockstep re-send: the same answer
            elif self._pending is not None and self._pending[0] == stamp:
                self.throttle.warn('pending', f'the state at {seconds(stamp):.6f} s waits for '
                                              f'the command of the sample before it on '
                                              f'{self.input_topic()}')
            return None
        if verdict == 'reset':
            self.resets += 1
            self.throttle.warn('reset', f'{why}: observer restarted')
            self._restart()
        effort = self.pack(values[2]) if self.source == 'state_effort' else None
        if self.source == 'command' and self.lockstep and self._last is not None and \
                self._last[0] not in self.commands:
            self._pending = (stamp, y, effort)   # its u has not come yet
            return None
        return self._estimate(stamp, y, effort)

    def _input(self, stamp, effort):
        """Return the input u held over the sample before the state stamped ``stamp``."""
        if self.source == 'state_effort':
            return effort
        if self.source == 'command':
            # the command answering the previous state (lockstep: exactly that one)
            s = self.commands.freshest(stamp - 1)
            u = self.commands[s] if s is not None else None
        else:
            u = self._array
        if u is None:
            self.throttle.warn('input', f'no input u on {self._input_name()} yet: u = 0')
            return self.zeros()
        return saturate(u, self.u_limit)

    def _estimate(self, stamp, y, effort):
        dt = None if self._last is None else seconds(stamp - self._last[0])
        u = self._input(stamp, effort) if dt is not None else self.zeros()
        d_hat = observe(self.observer, y, u, dt)  # the simulator's step 4
        x_hat = state_estimate(y, self.observer)
        if not finite(d_hat, *x_hat):  # cannot happen for finite input; never publish it
            self.get_logger().error(f'non-finite estimate {d_hat}: observer restarted')
            self._restart()
            return None
        first = self._last_out is None
        self._last = (stamp, y)
        self._last_out = (d_hat, x_hat)
        self._publish(stamp, d_hat, x_hat)
        if not self.lockstep:
            # the states skipped since the last, and this one's answer, late or not
            self.count_answer(stamp, self._period, skipped=self._period.arrive(stamp))
        if first:
            self.diag.set_phase(f'{self.observer.kind}: running')
        return None

    def _publish(self, stamp, d_hat, x_hat):
        # all joints in one message: state estimate in position/velocity, d_hat in effort
        est = self._est_msg
        set_stamp(est.header, stamp)
        est.position, est.velocity = self.unpack(x_hat[0]), self.unpack(x_hat[1])
        est.effort = self.unpack(d_hat)
        self.pub_est.publish(est)
        self.diag.count_out(topics.JOINT_ESTIMATES)
        if not self.pub_views:
            return
        (pub_d, heard_d), (pub_x, heard_x) = self.pub_views
        if heard_d.count:
            view = AccelStamped()
            set_stamp(view.header, stamp)
            view.header.frame_id = self.joint
            view.accel.angular.z = float(d_hat)
            pub_d.publish(view)
            self.diag.count_out(topics.DISTURBANCE_ESTIMATE)
        if heard_x.count:
            view = JointState(name=est.name, position=est.position, velocity=est.velocity)
            view.header.stamp = est.header.stamp
            pub_x.publish(view)
            self.diag.count_out(topics.STATE_ESTIMATE)

    def status(self):
        out = {'observer_type': self.observer.kind, 'estimate': self.observer.estimate,
               'input_source': self.source, 'resets': self.resets, 'switches': self.switches}
        out.update({f'gain {k}': v for k, v in self.observer.gains().items()})
        out.update({f'adapted {k}': v for k, v in self.observer.status().items()})
        if self._last is not None:
            out['last_stamp_s'] = f'{seconds(self._last[0]):.6f}'
        return out


main = ObserverNode.main

if __name__ == '__main__':
    main()
