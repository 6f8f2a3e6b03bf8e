"""Helpers of the graph tests: run the real node processes, compare with ftdob sim."""

from __future__ import annotations

import numpy as np

from ftdob_ros.bag.reader import read_run
from ftdob_ros.core.scenarios import get_scenario
from ftdob_ros.graph import config
from ftdob_ros.graph.bringup import apply_overrides
from ftdob_ros.graph.bringup import bringup


def run_graph(tmp_path, domain_id, *, scenario='dc_motor', observer='ftdob', duration=1.0,
              lockstep=True, name='bag', storage='mcap', compose=False, sets=()):
    """Bring the graph up with recording; returns (result dict, RunSeries of the bag)."""
    params = config.scenario_node_params(scenario, observer)
    params = apply_overrides(params, lockstep=lockstep, duration=duration, sets=sets)
    bag = tmp_path / name
    lines = []
    result = bringup(params, record=bag, storage=storage, domain_id=domain_id,
                     compose=compose, say=lines.append, timeout_s=120.0, scenario=scenario)
    result['log'] = lines
    assert result['code'] == 0, '\n'.join(lines[-60:])
    return result, read_run(bag)


def sim_series(scenario, observer, duration):
    """The offline result of the same configuration, as arrays."""
    return get_scenario(scenario).simulate(observer, duration=duration)


def assert_same_trajectories(run, sim):
    """Graph run (RunSeries of a bag) equals ftdob sim, sample by sample."""
    assert run.t_ns.tolist() == sim.t_ns.tolist()
    pairs = {'position': (run.position, sim.y[:, 0]), 'velocity': (run.velocity, sim.y[:, 1]),
             'u': (run.u, sim.u_cmd), 'd': (run.d, sim.d), 'd_hat': (run.d_hat, sim.d_hat),
             'x1d': (run.x1d, sim.ref[:, 0])}
    for name, (a, b) in pairs.items():
        assert a is not None, f'{name} missing from the bag'
        if not np.array_equal(a, b):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=name)


class Graph:
    """The node processes of one test, started and stopped one by one."""

    def __init__(self, tmp_path, domain_id, params, *, record=True, storage='mcap'):
        import json

        from ftdob_ros import topics
        from ftdob_ros.graph import launcher

        self.launcher = launcher
        self.params = {k: dict(v) for k, v in params.items()}
        lockstep = bool(self.params['plant'].get('lockstep'))
        self.bag = tmp_path / 'bag'
        if record:
            self.params['recorder'] = {'output': str(self.bag), 'storage': storage,
                                       'lockstep': lockstep, 'flush_period_s': 0.2,
                                       'run_config': json.dumps({'parameters': self.params})}
        self.path = tmp_path / 'params.yaml'
        self.path.write_text(config.dump_params(self.params))
        self.env = launcher.graph_env(domain_id)
        self.lines = []
        self.procs = {}
        self.names = [n for n in topics.NODES if n in self.params]

    def start(self, name):
        self.procs[name] = self.launcher.NodeProcess(
            name, ['--ros-args', '--params-file', str(self.path)], self.env,
            relay=lambda line, n=name: self.lines.append(line))
        return self.procs[name]

    def start_all(self):
        for name in self.names:
            self.start(name)

    def kill(self, name):
        self.procs[name].kill()

    def log(self, name):
        return [ln for ln in self.lines if ln.startswith(f'[{name}]')]

    def stop_all(self):
        codes = {}
        for name in ('plant', 'controller', 'observer', 'reference', 'recorder'):
            p = self.procs.get(name)
            if p is None:
                continue
            if p.running:
                p.interrupt()
                code = p.wait(20.0)
                if code is None:
                    p.kill()
                codes[name] = code
            else:
                codes[name] = p.proc.returncode
        return codes
