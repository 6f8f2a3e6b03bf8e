"""
``controller``: the observer-based backstepping law (35)/(37) as a ROS node.

Subscribes joint_states, reference and joint_estimates (the observer's one message per
sample: d_hat in effort, the state estimate in position and velocity, whose velocity it
uses with ``use_velocity_estimate``, the C3 structure). Publishes joint_commands
(JointState, effort = u [V] per joint, header.stamp = the stamp of the state it answers)
and, if ``command_mirror_topic`` is set, the same u as std_msgs/Float64MultiArray in
joint_names order for ros2_control's forward command controllers. Several joints are
computed in one call (``core.joints``).

lockstep: the command for state k uses exactly the reference and the estimate stamped k.
realtime: with ``estimate_timing`` same_stamp it waits for the estimate of k (until state
k+1 shows the observer late); with freshest it answers at once with the freshest estimate
(that of k-1, as a sample of computational delay). An estimate older than
``estimate_timeout_s`` is replaced by d_hat = 0 with a throttled warning (the controller
keeps working without the observer). The freshest reference is advanced to the state's
stamp with its derivatives.
"""

from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ftdob_ros import topics
from ftdob_ros.core import builders
from ftdob_ros.core.references import advance
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import to_ns
from ftdob_ros.messages import finite
from ftdob_ros.messages import read_joints
from ftdob_ros.messages import read_reference
from ftdob_ros.messages import set_stamp
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.diagnostics import WARN
from ftdob_ros.nodes.graph_node import GraphNode
from ftdob_ros.nodes.inputs import FUTURE_NS
from ftdob_ros.nodes.inputs import StampedBuffer
from ftdob_ros.nodes.inputs import StreamGuard
from ftdob_ros.nodes.keeping_up import SamplePeriod


class ControllerNode(GraphNode):
    """Backstepping controller node; see the module docstring."""

    kind = 'controller'
    follows_clock = False   # lockstep: the stamps of its inputs are its time
    samples_are = 'states answered within a sample period'

    def input_topics(self):
        return (topics.JOINT_STATES, topics.REFERENCE, topics.JOINT_ESTIMATES)

    def _setup(self):
        self.controller = None
        self._forget()

    def _forget(self):
        """Drop every buffered input (a restarted source, an activation)."""
        # inputs by stamp, each filled in stamp order (oldest first)
        self.states = StampedBuffer()      # stamp -> (x1, x2)
        self.refs = StampedBuffer()        # stamp -> (r0, r1, r2)
        self.estimates = StampedBuffer()   # stamp -> d_hat
        self.xhats = StampedBuffer()       # stamp -> (x1, x2), the state estimate
        self.commands = StampedBuffer()    # stamp -> u already sent (lockstep re-sends)
        self._pending = None       # realtime: state waiting for its estimate
        self._degraded = False     # realtime: observer late or gone, answer states at once
        self._hold = None          # realtime: the position held while the reference is lost
        self._period = SamplePeriod()   # realtime: the states' period and gaps, from stamps

    def _configure(self):
        self.controller = builders.build_controller(self.params.values)
        self.use_xhat = self.params['use_velocity_estimate']
        self.guard = StreamGuard(to_ns(self.params['reset_gap_s']),
                                 future_ns=None if self.lockstep else FUTURE_NS)
        self.pub_cmd = self.publisher(JointState, topics.JOINT_COMMANDS, qos.DATA_PUB)
        # one message refilled per sample (a publish serializes it at once)
        self._cmd_msg = JointState(name=list(self.joints))
        mirror = self.params['command_mirror_topic']
        self.pub_mirror = self.publisher(Float64MultiArray, mirror, qos.DATA_PUB) \
            if mirror else None
        # lockstep answers every sample; realtime acts on the newest one only
        sub_qos = qos.DATA_SUB if self.lockstep else qos.LATEST
        self.subscription(JointState, topics.JOINT_STATES, self._on_state, sub_qos)
        self.subscription(JointTrajectory, topics.REFERENCE, self._on_reference, sub_qos)
        self.subscription(JointState, topics.JOINT_ESTIMATES, self._on_estimates, sub_qos)
        self.get_logger().info(f'backstepping {self.controller.gains()} on joints '
                               f'{", ".join(self.joints)}, '
                               f'{"lockstep" if self.lockstep else "realtime"}')

    def _activate(self):
        # what came before the activation is stale: start from the next state
        self._forget()
        self.guard = StreamGuard(self.guard.gap_ns, future_ns=self.guard.future_ns)
        self.diag.set_phase('waiting for joint_states')

    def _deactivate(self):
        # the motor is never left on the last command: u = 0 once, for the last state
        if self.states:
            self._send(next(reversed(self.states)), self.zeros())
            self.get_logger().info('deactivated: sent u = 0 and stopped')

    def _on_params(self, names):
        self.controller = builders.build_controller(self.params.values)
        self.use_xhat = self.params['use_velocity_estimate']
        self.guard.gap_ns = to_ns(self.params['reset_gap_s'])
        self.get_logger().info(f'controller now {self.controller.gains()} (changed: '
                               f'{", ".join(names)})')

    # --- inputs -------------------------------------------------------------------------
    def _on_reference(self, msg: JointTrajectory):
        self.diag.count_in(topics.REFERENCE)
        r, kind, why = read_reference(msg, self.joints)
        if r is None:
            return self.reject(topics.REFERENCE, kind, why)
        stamp = header_ns(msg)
        self.refs.add(stamp, tuple(self.pack(v) for v in r))
        if self.lockstep:
            self._try(stamp)
        return None

    def _on_estimates(self, msg: JointState):
        """Take the state estimates and d_hat of all the joints (one message per sample)."""
        self.diag.count_in(topics.JOINT_ESTIMATES)
        values, kind, why = read_joints(msg, self.joints, ('position', 'velocity', 'effort'))
        if values is None:
            return self.reject(topics.JOINT_ESTIMATES, kind, why)
        stamp = header_ns(msg)
        self.xhats.add(stamp, (self.pack(values[0]), self.pack(values[1])))
        self.estimates.add(stamp, self.pack(values[2]))
        if self.lockstep:
            self._try(stamp)
        else:
            self._realtime_input(stamp)
        return None

    def _on_state(self, msg: JointState):
        state = self.read_state(msg, self.guard)
        if state is None:
            return None
        stamp, values, verdict, why = state
        y = (self.pack(values[0]), self.pack(values[1]))
        if verdict == 'reset':
            self.throttle.warn('reset', f'{why}: dropping buffered inputs')
            self._forget()
        if verdict == 'duplicate' and stamp in self.commands:
            return self._send(stamp, self.commands[stamp])  # lockstep re-send
        self.states.add(stamp, y)
        if self.lockstep:
            self._try(stamp)
        else:
            self._realtime_state(stamp, y)
        return None

    # --- lockstep -----------------------------------------------------------------------
    def _try(self, stamp):
        """Compute the command for ``stamp`` once its state, reference and estimate exist."""
        if stamp in self.commands or stamp not in self.states:
            return
        if stamp not in self.refs or stamp not in self.estimates:
            return
        y = self.states[stamp]
        x = self.xhats[stamp] if self.use_xhat else y
        self._command(stamp, x, self.refs[stamp], self.estimates[stamp])
        for buf in (self.states, self.refs, self.estimates, self.xhats):
            buf.drop_before(stamp)

    # --- realtime -----------------------------------------------------------------------
    # same_stamp: the command for state k waits for the estimate of k, which the observer
    # sends right after the state. If state k+1 comes first, the observer is late or gone:
    # from then on (degraded) each state is answered at once with the freshest estimate,
    # until the observer answers the newest state again.
    def _realtime_state(self, stamp, y):
        gaps = self._period.arrive(stamp)
        if self._pending is not None and self._pending != stamp:
            self._degraded = True
            self._pending = None
            gaps += 1   # (the state that waited for its estimate is not answered)
        if gaps:
            self.count_samples(late=gaps, samples=gaps)
        if self._degraded or self.params['estimate_timing'] == 'freshest' or \
                stamp in self.estimates:
            self._compute_realtime(stamp, y)
        else:
            self._pending = stamp

    def _realtime_input(self, stamp):
        if self._degraded and self.states and stamp == next(reversed(self.states)):
            self._degraded = False
        if self._pending == stamp:
            self._pending = None
            self._compute_realtime(stamp, self.states[stamp])

    def _compute_realtime(self, stamp, y):
        # estimate: the freshest one, unless it is too old (then d_hat = 0)
        timeout = to_ns(self.params['estimate_timeout_s'])
        s_est = self.estimates.freshest(stamp)
        d_hat = self.zeros()
        if s_est is not None and stamp - s_est <= timeout:
            d_hat = self.estimates[s_est]
            if self.diag.clear('estimate'):
                self.throttle.info('estimate back', 'disturbance estimates are back')
        else:
            self.diag.fault('estimate', WARN, 'no fresh disturbance estimate: d_hat = 0')
            self.throttle.warn('estimate', f'no disturbance estimate newer than '
                                           f'{self.params["estimate_timeout_s"]:g} s: '
                                           f'controlling with d_hat = 0')
        # reference: the freshest, advanced to the state's stamp by its derivatives
        s_ref = self.refs.freshest(stamp)
        if s_ref is not None and stamp - s_ref <= to_ns(self.params['reference_timeout_s']):
            ref = advance(self.refs[s_ref], seconds(stamp - s_ref))
            self._hold = None
            if self.diag.clear('reference'):
                self.throttle.info('reference back', 'the reference is back')
        else:
            if self._hold is None:
                self._hold = y[0]
            ref = (self._hold, self.zeros(), self.zeros())
            self.diag.fault('reference', WARN, 'no reference: holding position')
            held = ', '.join(f'{v:.4f}' for v in self.unpack(self._hold))
            self.throttle.warn('reference', f'no reference newer than '
                                            f'{self.params["reference_timeout_s"]:g} s: '
                                            f'holding the position {held} rad')
        x = y
        if self.use_xhat:
            s_x = self.xhats.freshest(stamp)
            if s_x is not None and stamp - s_x <= timeout:
                x = (y[0], self.xhats[s_x][1])
        self._command(stamp, x, ref, d_hat)

    # --- output -------------------------------------------------------------------------
    def _command(self, stamp, x, ref, d_hat):
        try:
            u = self.controller.command(x, ref, d_hat)
            u = float(u) if self.one_joint else u
        except ValueError as err:
            self.throttle.warn('law', f'control law refused its inputs ({err}): u = 0')
            u = self.zeros()
        if not finite(u):
            self.throttle.warn('nonfinite', f'the control law gave u = {u}: sending 0')
            u = self.zeros()
        self.commands.add(stamp, u)
        self._send(stamp, u)
        if not self.lockstep:
            self.count_answer(stamp, self._period)
        self.diag.set_phase('running')

    def _send(self, stamp, u):
        msg = self._cmd_msg
        set_stamp(msg.header, stamp)
        msg.effort = self.unpack(u)
        # the mirror first: a lockstep observer reading it (input_source command_array) has
        # it before the next state, which the plant sends once joint_commands arrived
        if self.pub_mirror is not None:
            self.pub_mirror.publish(Float64MultiArray(data=msg.effort))
            self.diag.count_out(self.params['command_mirror_topic'])
        self.pub_cmd.publish(msg)
        self.diag.count_out(topics.JOINT_COMMANDS)

    def status(self):
        return {'gains': self.controller.gains(), 'use_velocity_estimate': self.use_xhat,
                # does a state wait for its own estimate? (lockstep, or same_stamp while
                # the observer keeps up; freshest never waits)
                'waits_for_estimate': self.lockstep or (
                    self.params['estimate_timing'] == 'same_stamp' and not self._degraded),
                'estimate_stale': 'estimate' in self.diag.faults,
                'reference_lost': self._hold is not None}


main = ControllerNode.main

if __name__ == '__main__':
    main()
