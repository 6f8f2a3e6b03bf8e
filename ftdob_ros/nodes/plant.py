"""
``plant``: the simulated DC motor (or the paper's mechanical system) as a ROS node.

Publishes /joint_states (position, velocity as the sensor measures them, effort = the input
actually applied over the last sample, after saturation), /true_disturbance (the lumped
disturbance (32) the plant really felt, for evaluation) and, in lockstep, /clock.
Subscribes /joint_commands (effort = commanded u, header.stamp = the state it answers).

lockstep: publish sample k, wait for the command stamped k, integrate to k+1. If it does
not come within ``lockstep_timeout_s`` the plant says so, re-sends sample k, and holds.
realtime: integrate on a wall-clock timer at ``rate_hz``, applying the latest command; a
command older than ``command_timeout_s`` is replaced by zero (watchdog).
"""

from __future__ import annotations

import json
import math
from collections import deque

from geometry_msgs.msg import AccelStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from ftdob_ros import topics
from ftdob_ros.core import params as P
from ftdob_ros.core.timebase import ns_to_stamp
from ftdob_ros.core.timebase import seconds
from ftdob_ros.nodes import common
from ftdob_ros.nodes import qos


class PlantNode(Node):
    """Simulated plant; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        self.params = common.ParameterSet(self, 'plant', on_applied=self._on_params)
        self.throttle = common.Throttle(self)
        self.rejections = common.Rejections(self.throttle)
        self.lockstep = self.params['lockstep']
        self.joint = self.params['joint_name']
        if self.lockstep and self.get_parameter('use_sim_time').value:
            # the plant is the source of /clock: it does not listen to itself
            self.set_parameters([Parameter('use_sim_time', value=False)])
        self.plant = None
        self._build()
        self.dt_ns = P.build_plant(self.params.values)[3]
        self.k = 0
        self.t_ns = 0              # plant time of sample k (drives the disturbance profiles)
        self.stamp_ns = 0          # its stamp: the plant time in lockstep, ROS time in realtime
        self.effort = 0.0          # input applied over the last sample
        self.complete = False
        self._first_command_ns = common.now_steady_ns()
        self.steps_per_s = None
        # timing statistics (realtime) for bench --graph
        self.late = 0
        self.ticks = 0
        self.latencies_ns = deque(maxlen=200000)
        self._published_at = {}
        self._last_cmd = None      # (u, stamp_ns, steady receipt ns)
        self._answered = set()

        self.pub_state = self.create_publisher(JointState, topics.JOINT_STATES, qos.DATA_PUB)
        self.pub_true = self.create_publisher(AccelStamped, topics.TRUE_DISTURBANCE,
                                              qos.DATA_PUB)
        self.pub_clock = self.create_publisher(ClockMsg, topics.CLOCK, qos.CLOCK) \
            if self.lockstep else None
        self.create_subscription(JointState, topics.JOINT_COMMANDS, self._on_command,
                                 qos.DATA_SUB)
        self.watch = common.PublisherWatch(self, [topics.JOINT_COMMANDS], self.throttle)
        self.diag = common.Diagnostics(self, self._status)
        self._waiting_since = None
        if self.lockstep:
            self._wait_timer = self.create_timer(0.05, self._lockstep_watch,
                                                 clock=common.steady_clock())
            self.diag.set_level(common.OK, 'lockstep: waiting for the graph')
            self._started = False
            self._start_when_ready()
        else:
            self._t0_steady = None
            self._last_tick = None
            self.timer = self.create_timer(self.dt_ns / 1e9, self._tick,
                                           clock=common.steady_clock())
            self.diag.set_level(common.OK, f'realtime at {1e9 / self.dt_ns:g} Hz')
        self.get_logger().info(
            f'{self.params["model"]} plant, {"lockstep" if self.lockstep else "realtime"}, '
            f'dt = {self.dt_ns / 1e9:g} s, joint {self.joint!r}')

    # --- configuration ------------------------------------------------------------------
    def _build(self):
        plant, sensor, nominal, _ = P.build_plant(self.params.values)
        if getattr(self, 'plant', None) is not None:
            plant.x = self.plant.x          # a parameter change keeps the motor's state
            sensor._last_position = self.sensor._last_position
        self.plant, self.sensor, self.nominal = plant, sensor, nominal
        d = self.params['duration_s']
        self.duration_ns = int(round(d * 1e9)) if d > 0 else None

    def _on_params(self, names):
        self._build()
        self.get_logger().info(f'parameters changed: {", ".join(names)}')

    # --- publishing ---------------------------------------------------------------------
    def _publish_sample(self, dt_ns=None):
        """Measure and publish sample k (state, true disturbance, clock)."""
        t = seconds(self.t_ns)
        x = self.plant.x
        # the encoder's difference velocity divides by the time since the last count
        y = self.sensor.measure(x, seconds(dt_ns if dt_ns is not None else self.dt_ns))
        self._y = y
        self._d = self.plant.lumped_disturbance(x, self.effort, t, self.nominal)  # (32)
        self._send()

    def _send(self):
        sec, nanosec = ns_to_stamp(self.stamp_ns)
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.name = [self.joint]
        msg.position = [float(self._y[0])]
        msg.velocity = [float(self._y[1])]
        msg.effort = [float(self.effort)]
        self.pub_state.publish(msg)  # first: the observer -> controller path is the critical one
        if self.pub_clock is not None:
            c = ClockMsg()
            c.clock.sec, c.clock.nanosec = sec, nanosec
            self.pub_clock.publish(c)
        if self.pub_true.get_subscription_count():  # evaluation only: skip when nobody listens
            true = AccelStamped()
            true.header.stamp = msg.header.stamp
            true.header.frame_id = self.joint
            true.accel.angular.z = float(self._d)
            self.pub_true.publish(true)
            self.diag.count_out(topics.TRUE_DISTURBANCE)
        self._published_at[self.stamp_ns] = common.now_steady_ns()
        if len(self._published_at) > 10000:  # commands that never came
            self._published_at.clear()
        self.diag.count_out(topics.JOINT_STATES)
        if self.pub_clock is not None:
            self.diag.count_out(topics.CLOCK)
        self._waiting_since = common.now_steady_ns()

    # --- commands -----------------------------------------------------------------------
    def _on_command(self, msg: JointState):
        self.diag.count_in(topics.JOINT_COMMANDS)
        names = list(msg.name)
        if names and self.joint not in names:
            return self.rejections.reject(topics.JOINT_COMMANDS,
                                          f'no joint {self.joint!r} (names: {", ".join(names)})')
        i = names.index(self.joint) if names else 0
        if len(msg.effort) <= i or (names and len(msg.effort) != len(names)):
            return self.rejections.reject(topics.JOINT_COMMANDS,
                                          f'effort has {len(msg.effort)} entries for '
                                          f'{len(names)} names')
        u = float(msg.effort[i])
        if not math.isfinite(u):
            return self.rejections.reject(topics.JOINT_COMMANDS, f'effort is {u}')
        stamp = common.stamp_ns(msg)
        now = common.now_steady_ns()
        sent = self._published_at.pop(stamp, None)
        if sent is not None:
            self.latencies_ns.append(now - sent)
        if self.lockstep:
            if stamp != self.stamp_ns:
                if stamp > self.stamp_ns:
                    self.rejections.reject(topics.JOINT_COMMANDS,
                                           f'stamp {stamp * 1e-9:.6f} s is from the future '
                                           f'(waiting for {self.t_ns * 1e-9:.6f} s)')
                return None  # an old or repeated command: already applied
            if self.complete:
                return None
            self._advance(u)
        else:
            if self._last_cmd is not None and stamp < self._last_cmd[1]:
                return self.rejections.reject(topics.JOINT_COMMANDS,
                                              f'stamp {stamp * 1e-9:.6f} s is older than the '
                                              f'last command')
            self._last_cmd = (u, stamp, now)
        return None

    def _advance(self, u):
        """Lockstep: apply the command of sample k and publish sample k + 1."""
        if self.k == 0:
            self._first_command_ns = common.now_steady_ns()
        u_applied = self.plant.saturate(u)
        self.plant.step(u_applied, self.t_ns, self.dt_ns)
        self.effort = u_applied
        self.k += 1
        self.t_ns += self.dt_ns
        self.stamp_ns = self.t_ns
        if self.duration_ns is not None and self.t_ns >= self.duration_ns:
            self._finish()
            return
        if self.diag.level != common.OK:
            self.diag.set_level(common.OK, 'lockstep: running')
        self._publish_sample()

    def _finish(self):
        self.complete = True
        wall = (common.now_steady_ns() - self._first_command_ns) * 1e-9
        self.steps_per_s = (self.k - 1) / wall if wall > 0 and self.k > 1 else None
        rate = f', {self.steps_per_s:.0f} steps/s' if self.steps_per_s else ''
        self.get_logger().info(f'run complete: {self.k} samples, '
                               f'{seconds(self.t_ns):g} s of plant time{rate}')
        self.diag.set_level(common.OK, f'complete: {self.k} samples')

    def _graph_ready(self) -> bool:
        need = self.params['start_subscribers']
        if need <= 0:
            return True
        return self.pub_state.get_subscription_count() >= need and \
            self.count_publishers(topics.JOINT_COMMANDS) >= 1

    def _start_when_ready(self):
        need = self.params['start_subscribers']
        have = self.pub_state.get_subscription_count()
        if have >= need:
            self._started = True
            self._publish_sample()
        elif self._waiting_since is None:
            self._waiting_since = common.now_steady_ns()

    def _lockstep_watch(self):
        if not self._started:
            self._start_when_ready()
            waited = common.now_steady_ns() - self._waiting_since
            if not self._started and waited > int(self.params['lockstep_timeout_s'] * 1e9):
                self.throttle.warn('start', f'waiting for {self.params["start_subscribers"]} '
                                            f'subscribers of {topics.JOINT_STATES} (have '
                                            f'{self.pub_state.get_subscription_count()})')
            return
        if self.complete or self._waiting_since is None:
            return
        waited = common.now_steady_ns() - self._waiting_since
        timeout_ns = int(self.params['lockstep_timeout_s'] * 1e9)
        if waited >= timeout_ns:
            msg = (f'no command for sample {self.k} (t = {seconds(self.t_ns):g} s) within '
                   f'{self.params["lockstep_timeout_s"]:g} s: holding, re-sending the state')
            self.throttle.warn('lockstep', msg)
            self.diag.set_level(common.WARN if self.k else common.OK,
                                msg if self.k else 'lockstep: waiting for the graph')
            self._send()
        elif self.k == 0 and waited >= 200_000_000:
            self._send()  # start-up: nodes that appear late get sample 0 again

    # --- realtime -----------------------------------------------------------------------
    def _tick(self):
        if self.complete:
            return
        now = common.now_steady_ns()
        if self._last_tick is None and not self._graph_ready():
            return  # the motor stands still until the graph is there (start_subscribers)
        if self._last_tick is None:
            self._t0_steady = now
            self._last_tick = now
            self._publish_realtime(now)
            return
        elapsed = now - self._last_tick
        self._last_tick = now
        if elapsed > 10 * self.dt_ns:
            self.throttle.warn('stall', f'the plant timer stalled for {elapsed * 1e-9:.3f} s; '
                                        f'integrating {10 * self.dt_ns * 1e-9:g} s only')
            elapsed = 10 * self.dt_ns
        # the command answering the previous sample arrived in time?
        self.ticks += 1
        if self._last_cmd is None or self._last_cmd[1] < self.stamp_ns:
            self.late += 1
        u = 0.0
        timeout_ns = int(self.params['command_timeout_s'] * 1e9)
        if self._last_cmd is not None and now - self._last_cmd[2] <= timeout_ns:
            u = self._last_cmd[0]
            if self.diag.level == common.WARN and 'watchdog' in self.diag.message:
                self.diag.set_level(common.OK, 'realtime: commands flowing')
        elif self._last_cmd is not None or self.ticks > 1000:
            self.throttle.warn('watchdog', f'no command for {self.params["command_timeout_s"]:g}'
                                           f' s: input set to zero (watchdog)')
            self.diag.set_level(common.WARN, 'watchdog: input zeroed')
        u_applied = self.plant.saturate(u)
        self.plant.step(u_applied, self.t_ns, int(elapsed))
        self.effort = u_applied
        self.t_ns += int(elapsed)
        self.k += 1
        if self.duration_ns is not None and self.t_ns >= self.duration_ns:
            self._finish()
            return
        self._publish_realtime(now, int(elapsed))

    def _publish_realtime(self, now, elapsed_ns=None):
        """Realtime: stamp sample k with ROS time (the plant time drives the profiles)."""
        self.stamp_ns = self.get_clock().now().nanoseconds
        self._publish_sample(elapsed_ns)

    # --- diagnostics and shutdown -------------------------------------------------------
    def _status(self):
        lat = sorted(self.latencies_ns)[-1] if self.latencies_ns else None
        out = {'samples': self.k, 'plant_time_s': f'{seconds(self.t_ns):.6f}',
               'rejected': self.rejections.total, 'parameters_refused': self.params.refused}
        if lat is not None:
            out['last_latency_ms'] = f'{self.latencies_ns[-1] * 1e-6:.3f}'
        if not self.lockstep:
            out['late_commands'] = self.late
        out.update({f'rejected {k}': v for k, v in self.rejections.counts.items()})
        out.update(self.watch.status())
        return out

    def stats(self) -> dict:
        """Timing statistics: samples, late commands, latency percentiles [ms]."""
        lat = sorted(self.latencies_ns)

        def pct(p):
            if not lat:
                return None
            return lat[min(len(lat) - 1, int(round(p / 100 * (len(lat) - 1))))] * 1e-6

        return {'samples': self.k, 'ticks': self.ticks, 'late': self.late,
                'late_fraction': self.late / self.ticks if self.ticks else None,
                'latency_p50_ms': pct(50), 'latency_p99_ms': pct(99),
                'latency_samples': len(lat), 'complete': self.complete,
                'steps_per_s': self.steps_per_s}

    def shutdown(self):
        """Report what was published; write the statistics file if asked to."""
        self.diag.log_totals()
        path = self.params['stats_file']
        if path:
            with open(path, 'w') as fh:
                json.dump(self.stats(), fh, indent=2)


def main(args=None):
    """Console-script entry point: ``ros2 run ftdob_ros plant``."""
    raise SystemExit(common.spin_node(PlantNode, args))


if __name__ == '__main__':
    main()
