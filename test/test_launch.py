"""
launch/ftdob.launch.py starts the nodes ``ftdob bringup`` starts, in the same order.

It gives them the same effective parameters; no process is started here.
"""

import importlib.util
from pathlib import Path

import pytest

from ftdob_ros import config
from ftdob_ros.errors import ConfigError
from ftdob_ros.errors import FtdobError

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILE = ROOT / 'launch' / 'ftdob.launch.py'
PARAMS_FILE = ROOT / 'config' / 'dc_motor.yaml'


def load_launch_module():
    """launch/ftdob.launch.py as a module (as ros2 launch loads it: by path)."""
    spec = importlib.util.spec_from_file_location('ftdob_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# the contract (docs/DESIGN.md): every node once in start order, the recorder first and only if
# recording, the plant last (it starts the run once the others listen)
START_ORDER = ['recorder', 'reference', 'observer', 'controller', 'plant']


@pytest.mark.parametrize('record', [False, True])
def test_node_names_are_the_nodes_bringup_starts(record):
    expected = START_ORDER if record else START_ORDER[1:]
    assert load_launch_module().node_names(record) == expected
    assert config.node_names(record) == expected


def test_default_params_file_is_dc_motor():
    path = Path(load_launch_module().default_params_file())
    assert path.name == 'dc_motor.yaml'
    assert path.is_file()


def test_overrides_give_the_parameters_bringup_runs_with(tmp_path):
    """File + launch overrides, per node, equal bringup's merged params for the same args."""
    module = load_launch_module()
    bag = tmp_path / 'bag'
    overrides = module.node_overrides(PARAMS_FILE, observer_type='eso', lockstep='false',
                                      duration_s='2.5', record=str(bag))
    assert list(overrides) == module.node_names(True)
    from_file = config.load_params_file(PARAMS_FILE)
    expected = config.apply_overrides(from_file, observer='eso', lockstep=False,
                                      duration=2.5)
    # (the launch file lets every node activate itself; bringup drives them: managed)
    expected = config.graph_params(expected, record=bag, params_file=PARAMS_FILE,
                                   managed=False)
    for name in ('plant', 'observer', 'controller', 'reference', 'recorder'):
        got = dict(from_file.get(name, {}))
        got.update(overrides[name])
        assert got == expected[name], name
    # (both sides go through graph_params: its numbers checked on their own too)
    assert overrides['plant']['start_subscribers'] == 3   # observer, controller, recorder
    assert overrides['recorder']['output'] == str(bag)
    # nothing given: only what bringup always sets
    plain = module.node_overrides(PARAMS_FILE)
    start = config.graph_params(config.load_params_file(PARAMS_FILE))['plant']
    assert plain == {'reference': {}, 'observer': {}, 'controller': {},
                     'plant': {'start_subscribers': start['start_subscribers']}}
    assert start['start_subscribers'] == 2                   # observer, controller


def test_set_values_get_the_declared_type():
    """--set plant.rate_hz=500 reaches the node as 500.0 (rclpy refuses an int for a double)."""
    base = config.load_params_file(PARAMS_FILE)
    out = config.apply_overrides(base, sets=['plant.rate_hz=500', 'plant.substeps=2.0'])
    assert out['plant']['rate_hz'] == 500.0 and type(out['plant']['rate_hz']) is float
    assert out['plant']['substeps'] == 2 and type(out['plant']['substeps']) is int
    with pytest.raises(ConfigError, match='rate_hz'):
        config.apply_overrides(base, sets=['plant.rate_hz=fast'])


@pytest.mark.parametrize('kwargs, words', [
    ({'observer_type': 'kalman'}, 'observer_type'),
    ({'lockstep': 'maybe'}, 'lockstep'),
    ({'duration_s': 'long'}, 'duration_s'),
    ({'record': '.'}, 'exists already'),
])
def test_invalid_arguments_are_refused_with_a_reason(kwargs, words):
    module = load_launch_module()
    with pytest.raises(FtdobError, match=words):
        module.node_overrides(PARAMS_FILE, **kwargs)


@pytest.mark.parametrize('layout, processes', [
    ('processes', START_ORDER),
    ('control', ['recorder', 'container', 'plant']),
    ('single', ['container']),
])
def test_a_layout_starts_the_nodes_of_bringup_in_its_processes(tmp_path, layout, processes):
    """The processes bringup starts for a layout, and every node's overrides in its own."""
    module = load_launch_module()
    bag = tmp_path / 'bag'
    overrides = module.node_overrides(PARAMS_FILE, observer_type='eso', record=str(bag))
    got = module.launch_processes(PARAMS_FILE, overrides, layout, True, tmp_path)
    assert [name for _exe, name, _p in got] == processes
    assert dict(config.processes(layout, True)) == \
        {name: tuple(p[-1]['nodes']) if exe == 'container' else (name,)
         for exe, name, p in got}
    for exe, name, parameters in got:
        assert parameters[0] == str(PARAMS_FILE)
        if exe != 'container':
            assert exe == name and parameters[1] == overrides[name]
            continue
        hosted = config.load_params_files([PARAMS_FILE, parameters[1]])
        for node in parameters[2]['nodes']:
            merged = dict(config.load_params_file(PARAMS_FILE).get(node, {}))
            merged.update(overrides[node])
            assert hosted[node] == merged, node
    with pytest.raises(ConfigError, match='layout:=star'):
        module.launch_processes(PARAMS_FILE, overrides, 'star', True, tmp_path)


@pytest.mark.parametrize('record', [False, True])
def test_launch_description_nodes(tmp_path, monkeypatch, record):
    pytest.importorskip('launch_ros', reason='launch_ros is not installable here (not on PyPI)')
    import tempfile

    from launch import LaunchContext
    from launch_ros.actions import Node

    # launch_ros writes the dict parameters to temporary files: keep them in tmp_path
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    module = load_launch_module()
    description = module.generate_launch_description()
    context = LaunchContext()
    context.launch_configurations['params_file'] = str(PARAMS_FILE)
    if record:
        context.launch_configurations['record'] = str(tmp_path / 'bag')
    actions = []
    for entity in description.entities:  # the arguments' defaults, then the OpaqueFunction
        actions += entity.execute(context) or []
    nodes = [a for a in actions if isinstance(a, Node)]
    assert len(nodes) == len(actions)
    expected = START_ORDER if record else START_ORDER[1:]
    assert [n.node_executable for n in nodes] == expected
    assert all(n.node_package == 'ftdob_ros' for n in nodes)
    names = []
    for node in nodes:
        node._perform_substitutions(context)  # node_name is known once substituted
        names.append(node.node_name.lstrip('/'))
    assert names == expected


def test_the_transport_argument_gives_the_profile_and_discovery_of_bringup(monkeypatch):
    from ftdob_ros.graph import environment

    module = load_launch_module()
    # whatever the shell exports: a named transport sets both variables for the nodes
    monkeypatch.setenv(environment.PROFILES_VAR, '/my/profile.xml')
    monkeypatch.setenv(environment.DISCOVERY_VAR, 'LOCALHOST')
    assert module.transport_env('network') == {
        environment.PROFILES_VAR: str(environment.transport_profile('network')),
        environment.DISCOVERY_VAR: 'SUBNET'}
    assert module.transport_env('loopback') == {
        environment.PROFILES_VAR: str(environment.transport_profile('loopback')),
        environment.DISCOVERY_VAR: 'LOCALHOST'}
    # empty: the shell's own setup, untouched (the nodes inherit it)
    assert module.transport_env('') == {}
    with pytest.raises(ConfigError, match='transport:=udp'):
        module.transport_env('udp')
