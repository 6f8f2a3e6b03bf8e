"""
``plant``: the simulated DC motor (or the paper's mechanical system) as a ROS node.

Publishes joint_states (position, velocity as the sensor measures them, effort = the input
actually applied over the last sample, after saturation), true_disturbance (the lumped
disturbance (32) the plant really felt, for evaluation; joint_disturbances for several
joints) and, in lockstep, /clock. Subscribes joint_commands (effort = commanded u,
header.stamp = the state it answers). With several joints it simulates one motor per joint
(each its own model, load and sensor) and publishes them all in one JointState.

lockstep: publish sample k, wait for the command stamped k, integrate to k+1. If it does
not come within ``lockstep_timeout_s`` the plant says so, re-sends sample k, and holds.
realtime: integrate on a wall-clock timer at ``rate_hz``, applying the latest command; a
command older than ``command_timeout_s`` is replaced by zero (watchdog).

Both modes start only once the graph is there (``start_subscribers``). Each sample runs the
offline simulator's own steps (``core.simulator.measure`` and ``actuate``).
"""

from __future__ import annotations

from collections import deque
import json

from geometry_msgs.msg import AccelStamped
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from ftdob_ros import topics
from ftdob_ros.core import builders
from ftdob_ros.core.metrics import percentile
from ftdob_ros.core.simulator import actuate
from ftdob_ros.core.simulator import measure
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.core.timebase import lockstep_rate
from ftdob_ros.core.timebase import MAX_STEP_SAMPLES
from ftdob_ros.core.timebase import next_due
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import to_ns
from ftdob_ros.core.timebase import woke_late
from ftdob_ros.messages import read_joints
from ftdob_ros.messages import set_stamp
from ftdob_ros.nodes import clocks
from ftdob_ros.nodes import qos
from ftdob_ros.nodes.diagnostics import WARN
from ftdob_ros.nodes.graph_node import GraphNode
from ftdob_ros.nodes.inputs import FUTURE
from ftdob_ros.nodes.inputs import OUT_OF_ORDER
from ftdob_ros.nodes.keeping_up import TimerTicks

START_RESEND_NS = 200_000_000   # lockstep start-up: sample 0 again for nodes that came late
# realtime start-up: plant time a graph that has sent no command yet gets to answer its first
# states before the watchdog says so (the input is zero meanwhile either way)
FIRST_COMMAND_GRACE_NS = 1_000_000_000


class PlantNode(GraphNode):
    """Simulated plant; see the module docstring."""

    kind = 'plant'
    inputs = (topics.JOINT_COMMANDS,)
    follows_clock = False   # it is the source of /clock
    samples_are = 'timer periods, and commands in time'

    def _setup(self):
        self.plant = None
        d = self.params['duration_s']  # read-only
        self.duration_ns = to_ns(d) if d > 0 else None
        self.k = 0
        self.t_ns = 0              # plant time of sample k (drives the disturbance profiles)
        self.stamp_ns = 0          # its stamp: the plant time in lockstep, ROS time in realtime
        self.effort = self.zeros()  # input applied over the last sample (per joint)
        self.started = False
        self.complete = False
        self._first_command_ns = None
        self.steps_per_s = None
        # timing statistics (realtime) for bench --graph
        self.late = 0
        self.late_after_late_tick = 0  # late, its sample sent by a tick > T/2 late
        self.latencies_ns = deque(maxlen=200000)
        self._published_at = {}
        self._last_cmd = None      # (u, stamp_ns, steady receipt ns)
        self._sent_ns = None       # steady time the current sample went out
        self._activated_ns = None
        self._last_tick = None

    def _configure(self):
        self._build()
        self.pub_state = self.publisher(JointState, topics.JOINT_STATES, qos.DATA_PUB)
        # one message refilled per sample (a publish serializes it at once)
        self._state_msg = JointState(name=list(self.joints))
        # the true disturbance: AccelStamped for one joint, a JointState for several
        self._true_topic = topics.TRUE_DISTURBANCE if self.one_joint else \
            topics.JOINT_DISTURBANCES
        self.pub_true, self._true_heard = self.listened_publisher(
            AccelStamped if self.one_joint else JointState, self._true_topic, qos.DATA_PUB)
        self.pub_clock = self.publisher(ClockMsg, topics.CLOCK, qos.CLOCK) \
            if self.lockstep else None
        self.subscription(JointState, topics.JOINT_COMMANDS, self._on_command, qos.DATA_SUB)
        if self.lockstep:
            self.timer(0.05, self._lockstep_watch, clock=clocks.steady_clock())
        else:
            self._due_ns = clocks.now_steady_ns() + self.dt_ns  # the timer's grid (rcl's)
            self._lag_ns = 0       # how late the last tick woke after its due time
            self._ticks = TimerTicks(self.dt_ns)
            self.timer(seconds(self.dt_ns), self._tick, clock=clocks.steady_clock())
        self.get_logger().info(
            f'{self.params["model"]} plant, {"lockstep" if self.lockstep else "realtime"}, '
            f'dt = {seconds(self.dt_ns):g} s, joints {", ".join(self.joints)}')

    def _activate(self):
        self._activated_ns = clocks.now_steady_ns()
        if self.lockstep:
            self.diag.set_phase('lockstep: waiting for the graph' if not self.started
                                else 'lockstep: running')
            self._lockstep_watch()
        else:
            # an inactive spell is not integrated: the motor goes on from where it stood
            self._last_tick = None if not self.started else self._activated_ns
            self._ticks.start()
            self.diag.set_phase(f'realtime at {1.0 / seconds(self.dt_ns):g} Hz')

    # --- configuration ------------------------------------------------------------------
    def _build(self):
        plant, sensor, nominal, self.dt_ns = builders.build_plant(self.params.values)
        if self.plant is not None:
            plant.x = self.plant.x          # a parameter change keeps the motor's state
            sensor.carry_over(self.sensor)
        self.plant, self.sensor, self.nominal = plant, sensor, nominal

    def _on_params(self, names):
        self._build()
        self.get_logger().info(f'parameters changed: {", ".join(names)}')

    def _graph_ready(self) -> bool:
        """/joint_states has ``start_subscribers`` subscribers and a command publisher."""
        need = self.params['start_subscribers']
        return need <= 0 or (self.pub_state.get_subscription_count() >= need
                             and self.count_publishers(topics.JOINT_COMMANDS) >= 1)

    # --- publishing ---------------------------------------------------------------------
    def _publish_sample(self, dt_ns):
        """Measure sample k (the simulator's steps 1-2) and publish it."""
        self._y, self._d = measure(self.plant, self.sensor, self.nominal, self.effort,
                                   self.t_ns, dt_ns)
        self._send()

    def _send(self):
        msg = self._state_msg
        set_stamp(msg.header, self.stamp_ns)
        msg.position = self.unpack(self._y[0])
        msg.velocity = self.unpack(self._y[1])
        # the input applied over the last sample, or zero: as a broadcaster of measured
        # effort without an effort interface looks to the observer (state_effort)
        msg.effort = self.unpack(self.effort if self.params['state_effort'] == 'applied'
                                 else self.zeros())
        self.pub_state.publish(msg)  # first: the observer -> controller path is the critical one
        self.diag.count_out(topics.JOINT_STATES)
        if self.pub_clock is not None:
            c = ClockMsg(clock=msg.header.stamp)
            self.pub_clock.publish(c)
            self.diag.count_out(topics.CLOCK)
        # evaluation only (the simulation's truth, off the loop): published while something
        # subscribes, and for the first samples the transient-local history keeps whoever
        # listens, so that a recorder that matches a moment late still gets them
        if self.k < qos.DATA_DEPTH or self._true_heard.count:
            self._send_truth(msg.header.stamp)
        self._sent_ns = clocks.now_steady_ns()
        self._published_at[self.stamp_ns] = self._sent_ns
        if len(self._published_at) > 10000:  # commands that never came
            self._published_at.clear()

    def _send_truth(self, stamp):
        if self.one_joint:
            true = AccelStamped()
            true.header.frame_id = self.joint
            true.accel.angular.z = float(self._d)
        else:
            true = JointState(name=self.joints, effort=self.unpack(self._d))
        true.header.stamp = stamp
        self.pub_true.publish(true)
        self.diag.count_out(self._true_topic)

    # --- commands -----------------------------------------------------------------------
    def _on_command(self, msg: JointState):
        self.diag.count_in(topics.JOINT_COMMANDS)
        values, kind, why = read_joints(msg, self.joints, ('effort',))
        if values is None:
            return self.reject(topics.JOINT_COMMANDS, kind, why)
        u = self.pack(values[0])
        stamp = header_ns(msg)
        now = clocks.now_steady_ns()
        sent = self._published_at.pop(stamp, None)
        if sent is not None:
            self.last_latency_ns = now - sent
            self.latencies_ns.append(self.last_latency_ns)
        if self.lockstep:
            if stamp > self.stamp_ns:
                return self.reject(topics.JOINT_COMMANDS, FUTURE,
                                   f'stamp {seconds(stamp):.6f} s, waiting for '
                                   f'{seconds(self.stamp_ns):.6f} s')
            if stamp == self.stamp_ns and self.started and not self.complete:
                self._advance(u)
            return None  # an old or repeated command: already applied
        if self._last_cmd is not None and stamp < self._last_cmd[1]:
            return self.reject(topics.JOINT_COMMANDS, OUT_OF_ORDER,
                               f'stamp {seconds(stamp):.6f} s is older than the last command')
        self._last_cmd = (u, stamp, now)
        return None

    def _advance(self, u):
        """Lockstep: apply the command of sample k and publish sample k + 1."""
        if self.k == 0:
            self._first_command_ns = clocks.now_steady_ns()
        self.effort = actuate(self.plant, u, self.t_ns, self.dt_ns)  # the simulator's step 6
        self.k += 1
        self.t_ns += self.dt_ns
        self.stamp_ns = self.t_ns
        if self.duration_ns is not None and self.t_ns >= self.duration_ns:
            return self._finish()
        self.diag.clear('lockstep')
        self.diag.set_phase('lockstep: running')
        return self._publish_sample(self.dt_ns)

    def _finish(self):
        self.complete = True
        self.steps_per_s = lockstep_rate(self.k, self._first_command_ns,
                                         clocks.now_steady_ns())
        rate = f', {self.steps_per_s:.0f} steps/s' if self.steps_per_s else ''
        self.get_logger().info(f'{topics.PLANT_COMPLETE}: {self.k} samples, '
                               f'{seconds(self.t_ns):g} s of plant time{rate}')
        self.diag.set_phase(f'complete: {self.k} samples')

    def _lockstep_watch(self):
        now = clocks.now_steady_ns()
        timeout_ns = to_ns(self.params['lockstep_timeout_s'])
        if not self.started:
            if self._graph_ready():
                self.started = True
                self._publish_sample(self.dt_ns)
            elif now - self._activated_ns > timeout_ns:
                self.throttle.warn('start', f'waiting for {self.params["start_subscribers"]} '
                                            f'subscribers of {self.pub_state.topic_name} (have '
                                            f'{self.pub_state.get_subscription_count()})')
            return
        if self.complete:
            return
        waited = now - self._sent_ns
        if waited >= timeout_ns:
            msg = (f'no command for sample {self.k} (t = {seconds(self.t_ns):g} s) within '
                   f'{self.params["lockstep_timeout_s"]:g} s: holding, re-sending the state')
            self.throttle.warn('lockstep', msg)
            if self.k:  # (sample 0 unanswered: the graph is still starting, phase says so)
                self.diag.fault('lockstep', WARN, 'lockstep: holding, no command for '
                                                  'the current sample')
            self._send()
        elif self.k == 0 and waited >= START_RESEND_NS:
            self._send()

    # --- realtime -----------------------------------------------------------------------
    def _tick(self):
        if self.complete:
            return
        now = clocks.now_steady_ns()
        prev_lag = self._lag_ns
        self._lag_ns, self._due_ns = next_due(self._due_ns, now, self.dt_ns)
        if not self.started:
            if not self._graph_ready():
                return  # the motor stands still until the graph is there
            self.started = True
            self._last_tick = now
            return self._publish_realtime(self.dt_ns)
        elapsed = now - self._last_tick
        self._last_tick = now
        if elapsed > MAX_STEP_SAMPLES * self.dt_ns:
            self.throttle.warn('stall', f'the plant timer stalled for {seconds(elapsed):.3f} s;'
                                        f' integrating {seconds(MAX_STEP_SAMPLES * self.dt_ns):g}'
                                        f' s only')
            elapsed = MAX_STEP_SAMPLES * self.dt_ns
        # the command answering the previous sample arrived in time? (If the tick that sent
        # it woke more than half a period late, as the host floor of bench --graph counts,
        # the graph had less than half a period to answer.)
        late = self._last_cmd is None or self._last_cmd[1] < self.stamp_ns
        if late:
            self.late += 1
            if woke_late(prev_lag, self.dt_ns):
                self.late_after_late_tick += 1
        # the periods this tick took over from the ones it came too late for are late too
        merged, samples = self._ticks.tick(now)
        self.count_samples(late=merged + late, samples=samples)
        u = self.zeros()
        if self._last_cmd is not None and \
                now - self._last_cmd[2] <= to_ns(self.params['command_timeout_s']):
            u = self._last_cmd[0]
            if self.diag.clear('watchdog'):
                self.throttle.info('watchdog back', 'commands are back: watchdog released')
        elif self._last_cmd is not None or self.t_ns > FIRST_COMMAND_GRACE_NS:
            name = self.diag.resolve(topics.JOINT_COMMANDS)
            self.throttle.warn('watchdog', f'no command on {name} for '
                                           f'{self.params["command_timeout_s"]:g} s: input set '
                                           f'to zero (watchdog)')
            self.diag.fault('watchdog', WARN, f'watchdog: no command on {name}, input zeroed')
        self.effort = actuate(self.plant, u, self.t_ns, elapsed)
        self.t_ns += elapsed
        self.k += 1
        if self.duration_ns is not None and self.t_ns >= self.duration_ns:
            return self._finish()
        return self._publish_realtime(elapsed)

    def _publish_realtime(self, elapsed_ns):
        """Realtime: stamp sample k with ROS time (the plant time drives the profiles)."""
        self.stamp_ns = self.ros_now()
        self._publish_sample(elapsed_ns)

    # --- diagnostics and shutdown -------------------------------------------------------
    def status(self):
        out = {'samples': self.k, 'plant_time_s': f'{seconds(self.t_ns):.6f}'}
        if not self.lockstep:
            out['late_commands'] = self.late
        return out

    def stats(self) -> dict:
        """Return the timing statistics: samples, late commands, latency percentiles [ms]."""
        lat = sorted(self.latencies_ns)

        def pct(p):
            return percentile(lat, p) * 1e-6 if lat else None

        ticks = self.k if not self.lockstep else 0
        return {'samples': self.k, 'ticks': ticks, 'late': self.late,
                'late_fraction': self.late / ticks if ticks else None,
                'late_after_late_tick_fraction':
                    self.late_after_late_tick / ticks if ticks else None,
                'latency_p50_ms': pct(50), 'latency_p99_ms': pct(99),
                'latency_samples': len(lat), 'complete': self.complete,
                'steps_per_s': self.steps_per_s}

    def shutdown(self):
        """Report what was published; write the statistics file if asked to."""
        super().shutdown()
        path = self.params['stats_file']
        if path:
            with open(path, 'w') as fh:
                json.dump(self.stats(), fh, indent=2)


main = PlantNode.main

if __name__ == '__main__':
    main()
