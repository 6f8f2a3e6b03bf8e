"""
``ftdob bringup``: the graph of DESIGN.md, one OS process per node (or, with --compose, all
nodes in this process on one executor), from one params file.

It runs for the duration (plant time: sim time in lockstep), stops every node with SIGINT,
prints a summary (samples, rate, Me, mu_e, sigma_e), a line whenever a node's diagnostic
status changes, and exits non-zero if any node failed or did not stop.
"""

from __future__ import annotations

import json
import os
import signal
import tempfile
import threading
import time
from pathlib import Path

import yaml

from ftdob_ros import topics
from ftdob_ros.core import metrics as M
from ftdob_ros.core import params as P
from ftdob_ros.core.references import at_stamps
from ftdob_ros.core.timebase import NS_PER_S
from ftdob_ros.core.timebase import header_ns
from ftdob_ros.graph import config
from ftdob_ros.graph import launcher


class BringupError(ValueError):
    """The graph could not be brought up as asked."""


def apply_overrides(node_params: dict, *, observer=None, lockstep=None, duration=None,
                    sets=()) -> dict:
    """Apply the command-line overrides; every node is re-checked against its specs."""
    out = {k: dict(v) for k, v in node_params.items()}
    for name in ('plant', 'observer', 'controller', 'reference'):
        if name not in out:
            raise BringupError(f'the params file has no parameters for node {name!r}: the '
                               f'graph needs plant, reference, observer and controller')
    if observer is not None:
        out['observer']['observer_type'] = observer
    if lockstep is not None:
        for name in out:
            out[name]['lockstep'] = bool(lockstep)
    if duration is not None:
        out['plant']['duration_s'] = float(duration)
    for item in sets:
        key, sep, text = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or node not in out:
            raise BringupError(f'--set {item!r}: expected NODE.PARAM=VALUE with NODE one of '
                               f'{", ".join(out)}')
        out[node][param] = yaml.safe_load(text)
    for name, p in out.items():
        try:
            checked = P.check_types(name, p)
            P.BUILDERS[name](p)
        except ValueError as err:
            raise BringupError(f'node {name}: {err}') from err
        # the converted values (--set plant.rate_hz=500 is the float 500.0 a node declares:
        # rclpy refuses an integer for a double parameter)
        out[name] = {k: checked.get(k, v) for k, v in p.items()}
    return out


def node_names(record: bool) -> list:
    """The nodes of the graph in start order (topics.NODES), the recorder only if recording."""
    return [n for n in topics.NODES if record or n != 'recorder']


STOP_ORDER = tuple(reversed(topics.NODES))  # the graph first, the recorder last


def graph_params(node_params: dict, *, record=None, storage: str = 'mcap',
                 collect: bool = False, params_file=None, scenario=None) -> dict:
    """
    The parameters the graph's nodes run with: the plant starts once every /joint_states
    subscriber is there (observer, controller, recorder, bringup's monitor), and with a
    bag directory the recorder gets its output, storage and the run's configuration.

    Raises
    ------
    BringupError
        The bag directory exists (a bag is never overwritten).
    """
    out = {k: dict(v) for k, v in node_params.items()}
    out['plant']['start_subscribers'] = 2 + bool(record) + bool(collect)
    out.pop('recorder', None)
    if record:
        if Path(record).exists():
            raise BringupError(f'{record} exists already: a bag is never overwritten')
        rec = dict(node_params.get('recorder', {}))
        rec.update({'output': str(Path(record).absolute()), 'storage': storage,
                    'lockstep': bool(out['plant'].get('lockstep', False)),
                    'run_config': json.dumps(run_config(out, params_file=params_file,
                                                        scenario=scenario))})
        out['recorder'] = rec
    return out


def run_config(node_params: dict, *, params_file=None, scenario=None) -> dict:
    """The configuration the recorder stores in the bag."""
    return {'scenario': scenario, 'params_file': str(params_file) if params_file else None,
            'lockstep': bool(node_params['plant'].get('lockstep', False)),
            'parameters': node_params}


class Monitor:
    """
    The bringup's own node: follows /diagnostics (status changes, plant completion) and,
    without a recorder, /joint_states and /reference for the summary.
    """

    def __init__(self, context, *, collect: bool, say=print):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from ftdob_ros.nodes import qos

        self.node = Node('ftdob_bringup', context=context)
        self.say = say
        self.levels = {}
        self.complete = None
        self.plant_status = {}
        self.recorder_waiting = None   # topics the recorder has no publisher for yet
        self.states = {}
        self.refs = {}
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag,
                                      qos.DIAGNOSTICS)
        if collect:
            keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                  reliability=ReliabilityPolicy.RELIABLE)
            self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_state,
                                          keep_all)
            self.node.create_subscription(JointTrajectory, topics.REFERENCE, self._on_ref,
                                          keep_all)

    def _on_diag(self, msg):
        for st in msg.status:
            level = int.from_bytes(st.level, 'little') if isinstance(st.level, bytes) \
                else int(st.level)
            values = {kv.key: kv.value for kv in st.values}
            if st.name == 'recorder' and 'waiting_for' in values:
                w = values['waiting_for']
                self.recorder_waiting = set() if w == '-' else set(w.split(', '))
            if st.name == 'plant':
                self.plant_status = values
                phase = values.get('phase', '')
                if phase.startswith('complete'):
                    self.complete = phase
            old = self.levels.get(st.name)
            if old != (level, st.message):
                names = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
                self.say(f'status {st.name}: {names.get(level, level)} {st.message}')
                self.levels[st.name] = (level, st.message)

    def _on_state(self, msg):
        if msg.position:
            self.states[header_ns(msg)] = \
                msg.position[0]  # a re-sent state keeps its last value

    def _on_ref(self, msg):
        if msg.points and msg.points[0].positions:
            p = msg.points[0]
            self.refs[header_ns(msg)] = (
                p.positions[0], p.velocities[0] if p.velocities else 0.0,
                p.accelerations[0] if p.accelerations else 0.0)

    def tracking(self):
        """(t [s] from the first sample, e [rad]): the reference at each state's stamp, as
        the bag reader computes it (``references.at_stamps``)."""
        import numpy as np

        if not self.states or not self.refs:
            return None
        stamps = np.array(sorted(self.states), dtype=np.int64)
        ref_stamps = sorted(self.refs)
        x1d, _exact = at_stamps(stamps, ref_stamps, [self.refs[s] for s in ref_stamps])
        e = np.array([self.states[int(s)] for s in stamps]) - x1d
        return (stamps - stamps[0]) / NS_PER_S, e


def summary_lines(node_params, wall_s, monitor=None, bag=None, stats=None):
    """The summary: samples, rate achieved, Me, mu_e, sigma_e."""
    lines = []
    period = P.reference_period(node_params['reference'])
    samples = None
    t = e = None
    if bag is not None:
        from ftdob_ros.bag.reader import read_run
        try:
            run = read_run(bag)
            t, e = run.t, run.e
            samples = int(run.t_ns.size)
        except Exception as err:  # noqa: BLE001 - the summary must not hide the run's result
            lines.append(f'summary: cannot read the bag {bag}: {err}')
    elif monitor is not None:
        got = monitor.tracking()
        if got is not None:
            t, e = got
            samples = int(t.size)
    if stats:
        samples = stats.get('samples', samples)
    lines.append(f'samples: {samples}   wall time: {wall_s:.2f} s')
    lockstep = bool(node_params['plant'].get('lockstep', False))
    if lockstep and stats and stats.get('steps_per_s'):
        lines.append(f'rate achieved: {stats["steps_per_s"]:.0f} steps/s (lockstep)')
    elif lockstep and samples:  # stopped before completion: the plant did not time it
        lines.append(f'rate achieved: {samples / wall_s:.0f} steps/s of wall time with the '
                     f'start-up (lockstep, stopped early)')
    elif samples:
        lines.append(f'rate achieved: {samples / wall_s:.0f} samples/s of wall time '
                     f'(plant at {node_params["plant"].get("rate_hz", 1000.0):g} Hz)')
    if stats and stats.get('late_fraction') is not None:
        lat = ''
        if stats.get('latency_p50_ms') is not None:
            lat = (f'   latency p50 {stats["latency_p50_ms"]:.3f} ms, '
                   f'p99 {stats["latency_p99_ms"]:.3f} ms')
        after = stats.get('late_after_late_tick_fraction')
        after = f' ({100 * after:.2f} % right after a plant tick that woke late)' \
            if after is not None else ''
        lines.append(f'late commands: {100 * stats["late_fraction"]:.2f} %{after}{lat}')
    table1 = None
    if e is not None and period and len(e) > 1:
        try:
            table1 = M.table1(t, e, period, 2)
            lines.append(f'Me = {table1["max_abs_error"]:.6g} rad   mu_e = '
                         f'{table1["mean_abs_error"]:.6g} rad   sigma_e = '
                         f'{table1["std_error"]:.6g} rad   (last 2 periods)')
        except M.MetricsError as err:
            lines.append(f'Table 1 not available: {err}')
    return lines, table1


def _write_params(node_params, directory) -> Path:
    path = Path(directory) / 'params.yaml'
    path.write_text(config.dump_params(node_params))
    return path


def bringup(node_params: dict, *, duration=None, record=None, storage='mcap', compose=False,
            domain_id=None, params_file=None, quiet=False, say=print, timeout_s=None,
            scenario=None, collect=True) -> dict:
    """
    Run the graph; returns {'code', 'summary' (lines), 'table1' (Me, mu_e, sigma_e or None),
    'stats' (the plant's timing), 'bag', 'wall_s', 'nodes': {name: exit code}}.
    ``duration`` is already in node_params (plant.duration_s) unless given.
    """
    if duration is not None:
        node_params = apply_overrides(node_params, duration=duration)
    lockstep = bool(node_params['plant'].get('lockstep', False))
    d = node_params['plant'].get('duration_s', 0.0)
    if not d and timeout_s is None:
        say('no duration: running until Ctrl-C')
    domain = domain_id if domain_id is not None else launcher.private_domain_id()
    tmp = tempfile.TemporaryDirectory(prefix='ftdob_bringup_')
    stats_file = Path(tmp.name) / 'plant_stats.json'
    collect = collect and not record  # with a bag, the summary reads the bag
    node_params = graph_params(node_params, record=record, storage=storage, collect=collect,
                               params_file=params_file, scenario=scenario)
    node_params['plant']['stats_file'] = str(stats_file)
    if record:
        Path(record).parent.mkdir(parents=True, exist_ok=True)
    params_path = _write_params(node_params, tmp.name)
    say(f'bringup: {"lockstep" if lockstep else "realtime"}, observer '
        f'{node_params["observer"].get("observer_type", "ftdob")}, ROS_DOMAIN_ID={domain}'
        f'{", composed" if compose else ""}{f", recording to {record}" if record else ""}')
    try:
        if compose:
            result = _run_composed(node_params, params_path, domain, say, quiet, timeout_s,
                                   collect=collect)
        else:
            result = _run_processes(node_params, params_path, domain, say, quiet, timeout_s,
                                    collect=collect)
        stats = json.loads(stats_file.read_text()) if stats_file.exists() else None
        result['stats'] = stats
        result['bag'] = str(record) if record else None
        result['summary'], result['table1'] = summary_lines(
            node_params, result['wall_s'], result.pop('monitor', None),
            bag=record if record and Path(record).exists() else None, stats=stats)
        return result
    finally:
        tmp.cleanup()


def _interrupted():
    """SIGINT/SIGTERM set a flag (main thread only; a bringup in a thread has none)."""
    flag = []
    if threading.current_thread() is not threading.main_thread():
        return flag, {}

    def handler(signum, frame):
        flag.append(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    return flag, old


class _Session:
    """
    One rclpy context on ``domain`` with bringup's Monitor on an executor; SIGINT/SIGTERM
    set ``flag`` meanwhile (main thread). Both ways of running the graph use it.
    """

    def __init__(self, domain, say, *, collect, args=None):
        self.domain, self.say, self.collect, self.args = domain, say, collect, args

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.task import Future

        from ftdob_ros.nodes.common import make_executor
        # the domain goes to this context only (in os.environ it would become every later
        # bringup's domain in this process: private_domain_id prefers $ROS_DOMAIN_ID)
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.flag, self._old = _interrupted()
        self.context = Context()
        rclpy.init(args=self.args, context=self.context, domain_id=self.domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.monitor = Monitor(self.context, collect=self.collect, say=self.say)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.monitor.node)
        self._never = Future()
        return self

    def __exit__(self, *exc):
        import rclpy
        for s, h in self._old.items():
            signal.signal(s, h)
        self.monitor.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin(self, timeout_s=0.05):
        self.executor.spin_until_future_complete(self._never, timeout_sec=timeout_s)

    def wait(self, timeout_s, dead=lambda: []):
        """
        Spin until the plant reports completion, an interrupt, a node in ``dead()`` or the
        timeout; returns 'complete', 'interrupted', 'dead' or 'timeout' and the wall time.
        """
        t_start = time.monotonic()
        while True:
            self.spin()
            if self.flag:
                self.say('bringup: interrupted, stopping the graph')
                outcome = 'interrupted'
            elif self.monitor.complete:
                self.say(f'bringup: plant reports {self.monitor.complete}')
                outcome = 'complete'
            elif dead():
                outcome = 'dead'
            elif timeout_s is not None and time.monotonic() - t_start > timeout_s:
                self.say(f'bringup: no completion within {timeout_s:g} s, stopping')
                outcome = 'timeout'
            else:
                continue
            return outcome, time.monotonic() - t_start


def _run_processes(node_params, params_path, domain, say, quiet, timeout_s, collect):
    env = launcher.graph_env(domain)
    procs = {}
    codes = {}
    failed = []

    def dead():
        gone = [n for n, p in procs.items() if not p.running]
        for n in gone:
            codes[n] = procs[n].proc.returncode
            failed.append(n)
            say(f'bringup: node {n} exited early with code {codes[n]}')
        return gone

    with _Session(domain, say, collect=collect) as session:
        try:
            for name in node_names('recorder' in node_params):
                if name == 'plant' and 'recorder' in procs:
                    _wait_for_recorder(session, procs, say)
                procs[name] = launcher.NodeProcess(
                    name, ['--ros-args', '--params-file', str(params_path)], env,
                    relay=None if quiet else say)
            outcome, wall = session.wait(timeout_s, dead)
            if outcome == 'timeout':
                failed.append('timeout')
            if 'recorder' in procs and outcome == 'complete':
                time.sleep(0.5)  # the last samples reach the recorder
            # stop: the graph first, the recorder last so it sees everything
            for n in [n for n in STOP_ORDER if n in procs]:
                p = procs[n]
                if p.running:
                    p.interrupt()
                    code = p.wait(15.0)
                    if code is None:
                        say(f'bringup: node {n} did not stop on SIGINT within 15 s: killed')
                        p.kill()
                        failed.append(n)
                        code = p.proc.returncode
                    codes.setdefault(n, code)
                else:
                    codes.setdefault(n, p.proc.returncode)
                session.spin(0.01)  # drain the monitor while nodes stop
        finally:
            for p in procs.values():
                if p.running:
                    p.kill()
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    code = 0 if not bad and not failed else 1
    if bad:
        say('bringup: nodes that failed: ' + ', '.join(f'{n} (exit {c})' for n, c in bad.items()))
    return {'code': code, 'wall_s': wall, 'nodes': codes, 'monitor': session.monitor,
            'failed': failed}


PLANT_TOPICS = {topics.JOINT_STATES, topics.TRUE_DISTURBANCE, topics.CLOCK}


def _wait_for_recorder(session, procs, say, timeout_s=30.0):
    """
    Before the plant starts: wait until the recorder is subscribed to every topic whose
    publisher is already up (DDS discovery on a loaded host can take seconds), so that it
    records the run from its first sample.
    """
    t0 = time.monotonic()
    waiting = None
    while time.monotonic() - t0 < timeout_s:
        session.spin()
        waiting = session.monitor.recorder_waiting
        if waiting is not None and waiting <= PLANT_TOPICS:
            return
        if not procs['recorder'].running:
            return
    say(f'bringup: the recorder still waits for {", ".join(sorted(waiting or []))} after '
        f'{timeout_s:g} s; starting the plant anyway')


def _run_composed(node_params, params_path, domain, say, quiet, timeout_s, collect):
    from ftdob_ros.nodes.controller import ControllerNode
    from ftdob_ros.nodes.observer import ObserverNode
    from ftdob_ros.nodes.plant import PlantNode
    from ftdob_ros.nodes.recorder import RecorderNode
    from ftdob_ros.nodes.reference import ReferenceNode

    classes = {'recorder': RecorderNode, 'reference': ReferenceNode, 'observer': ObserverNode,
               'controller': ControllerNode, 'plant': PlantNode}
    # the nodes log on this process's console: --quiet keeps their warnings and errors only
    args = ['--ros-args', '--params-file', str(params_path)] + \
        (['--log-level', 'warn'] if quiet else [])
    nodes = {}
    codes = {}
    failed = []
    with _Session(domain, say, collect=collect, args=args) as session:
        for name in node_names('recorder' in node_params):
            nodes[name] = classes[name](context=session.context)
            session.executor.add_node(nodes[name])
        outcome, wall = session.wait(timeout_s)
        if outcome == 'timeout':
            failed.append('timeout')
        for _ in range(5):
            session.executor.spin_once(timeout_sec=0.02)
        for name in [n for n in STOP_ORDER if n in nodes]:
            try:
                nodes[name].shutdown()
                codes[name] = 0
            except Exception as err:  # noqa: BLE001
                say(f'bringup: {name} failed to shut down: {err}')
                codes[name] = 1
            nodes[name].destroy_node()
    code = 0 if all(c == 0 for c in codes.values()) and not failed else 1
    return {'code': code, 'wall_s': wall, 'nodes': codes, 'monitor': session.monitor,
            'failed': failed}


def main_bringup(args) -> int:
    """The ``ftdob bringup`` command."""
    try:
        node_params = config.load_params_file(args.params)
        node_params = apply_overrides(node_params, observer=args.observer,
                                      lockstep=args.lockstep, duration=args.duration,
                                      sets=args.set)
    except (config.ConfigError, BringupError) as err:
        print(f'ftdob bringup: {err}', flush=True)
        return 2
    try:
        result = bringup(node_params, record=args.record, storage=args.storage,
                         compose=args.compose, domain_id=args.domain_id,
                         params_file=args.params, quiet=args.quiet)
    except BringupError as err:
        print(f'ftdob bringup: {err}', flush=True)
        return 2
    print('\n'.join(result['summary']), flush=True)
    return result['code']
