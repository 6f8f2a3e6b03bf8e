r"""
The graph on a ROS 2 install (docs/graph.md): the nodes ``ftdob bringup`` starts, in order.

Use, after ``colcon build`` and sourcing the install::

    ros2 launch ftdob_ros ftdob.launch.py observer_type:=eso
    ros2 launch ftdob_ros ftdob.launch.py params_file:=config/paper_simulation.yaml \
        lockstep:=true record:=runs/eso

Arguments (empty means: keep what the params file says):

- ``params_file``: one parameter file for all nodes (default: the installed
  share/ftdob_ros/config/dc_motor.yaml).
- ``observer_type``: ftdob, ftdob_sign, ldob, eso or none.
- ``lockstep``: true or false, on every node (in lockstep each node sets use_sim_time).
- ``duration_s``: plant time after which the plant reports the run complete.
- ``record``: a bag directory (must not exist); the recorder runs only if it is given.
- ``storage``: mcap (default) or sqlite3, the bag's storage format.
- ``namespace``: every node in this namespace (``/m1``: its data topics are /m1/joint_states
  and so on; one launch per motor). Empty: none.
- ``layout``: how the nodes are spread over processes, as ``ftdob bringup --layout``:
  ``processes`` (default, every node its own), ``control`` (observer, controller and
  reference in one ``container``; the plant, or the driver, and the recorder apart) or
  ``single`` (every node in one container).
- ``transport``: the Fast DDS transport of every node, as ``ftdob bringup --transport``:
  ``loopback`` (one host, config/fastdds.xml, discovery on this host) or ``network``
  (across hosts, config/fastdds_network.xml, discovery on the subnet; see
  docs/across_machines.md). Empty: the nodes keep the launching shell's
  FASTRTPS_DEFAULT_PROFILES_FILE and ROS_AUTOMATIC_DISCOVERY_RANGE, whatever they are.

Each node gets ``parameters=[params_file, overrides]``; the overrides are checked against
the nodes' specs before anything starts, as ``ftdob bringup`` checks them. A container's
nodes get theirs in a params file keyed ``/**/<node>`` (each node takes its own section, as
from the main file) and the container its ``nodes``. Unlike bringup, ros2 launch does not
stop the graph when the plant reports the run complete: Ctrl-C does.

The node list comes from ftdob_ros.topics.NODES, and launch/launch_ros are imported only in
generate_launch_description(), so this file also imports (for node_names) where they are
not installed.
"""

from __future__ import annotations

from pathlib import Path

from ftdob_ros.errors import ConfigError
from ftdob_ros.errors import FtdobError

PACKAGE = 'ftdob_ros'
DEFAULT_CONFIG = 'dc_motor.yaml'


def node_names(record: bool) -> list[str]:
    """Return the nodes this launch starts: ``ftdob bringup``'s list, in its order."""
    from ftdob_ros.config import node_names as graph_node_names
    return graph_node_names(record)


def default_params_file() -> str:
    """Find the installed share/ftdob_ros/config/dc_motor.yaml (the source tree's, uninstalled)."""
    from ftdob_ros import config

    found = config.share_path('config', DEFAULT_CONFIG)
    # installed, this file is share/ftdob_ros/launch/: config/ is its sibling either way
    return str(found or Path(__file__).resolve().parent.parent / 'config' / DEFAULT_CONFIG)


def _parse_bool(name: str, text: str) -> bool:
    value = text.strip().lower()
    if value not in ('true', 'false'):
        raise ConfigError(f'{name}:={text!r}: expected true or false')
    return value == 'true'


def node_overrides(params_file, *, observer_type: str = '', lockstep: str = '',
                   duration_s: str = '', record: str = '', storage: str = 'mcap') -> dict:
    """
    Return the parameters each node gets on top of ``params_file``, from the launch arguments.

    Parameters
    ----------
    params_file : str or os.PathLike
        The one parameter file of all nodes.
    observer_type, lockstep, duration_s, record, storage : str
        The launch arguments as given; an empty string leaves the file's value.

    Returns
    -------
    dict
        {node name: {parameter: value}} for every node of ``node_names(bool(record))``.

    Raises
    ------
    ConfigError
        The file or an argument is invalid (the message names it); nothing is started.

    """
    from ftdob_ros.core import params as P
    from ftdob_ros import config

    lock = _parse_bool('lockstep', lockstep) if lockstep.strip() else None
    try:
        duration = float(duration_s) if duration_s.strip() else None
    except ValueError as err:
        raise ConfigError(f'duration_s:={duration_s!r}: expected seconds') from err
    node_params = config.apply_overrides(
        config.load_params_file(params_file), observer=observer_type or None, lockstep=lock,
        duration=duration)
    effective_lockstep = bool(P.value('plant', node_params['plant'], 'lockstep'))
    out = {name: {} for name in node_names(bool(record))}
    if observer_type:
        out['observer']['observer_type'] = observer_type
    for name, params in out.items():
        if lock is not None or name == 'recorder':
            params['lockstep'] = effective_lockstep   # (each node sets use_sim_time from it)
    if duration is not None:
        out['plant']['duration_s'] = duration
    # what bringup adds: the plant waits for every /joint_states subscriber, and the
    # recorder's output, storage and run configuration
    try:
        # (every node activates itself: this launch drives no lifecycle transitions)
        graph = config.graph_params(node_params, record=record or None, storage=storage,
                                    params_file=params_file, managed=False)
        config.apply_overrides(graph)
    except FtdobError as err:
        raise ConfigError(f'record:={record}: {err}' if record else str(err)) from err
    out['plant']['start_subscribers'] = graph['plant']['start_subscribers']
    if record:
        out['recorder'].update({k: graph['recorder'][k]
                                for k in ('output', 'storage', 'run_config', 'topics')})
    return out


def launch_processes(params_file, overrides: dict, layout: str, record: bool,
                     directory) -> list:
    """
    Return what to start: [(executable, name, parameters)], in start order.

    ``overrides`` are :func:`node_overrides`'; a container's go to a params file written
    into ``directory``. Raises ConfigError for an unknown layout.
    """
    from ftdob_ros import config
    from ftdob_ros import topics

    try:
        processes = config.processes(layout or 'processes', record)
    except FtdobError as err:
        raise ConfigError(f'layout:={layout}: {err}') from err
    out = []
    for name, nodes in processes.items():
        if nodes == (name,):
            out.append((name, name, [str(params_file), overrides[name]]))
            continue
        hosted = Path(directory) / f'ftdob_{name}_overrides.yaml'
        hosted.write_text(config.dump_params({n: overrides[n] for n in nodes}))
        out.append((topics.CONTAINER, name, [str(params_file), str(hosted),
                                             {'nodes': list(nodes)}]))
    return out


def transport_env(transport: str) -> dict:
    """
    Return the variables that give a node process ``transport``; {} for '' (as exported).

    {FASTRTPS_DEFAULT_PROFILES_FILE, ROS_AUTOMATIC_DISCOVERY_RANGE}, as ``ftdob bringup
    --transport`` sets them (``environment.apply_transport``: a named transport sets both
    whatever the shell says). Raises ConfigError for an unknown transport.
    """
    from ftdob_ros.graph import environment

    if not transport:
        return {}
    env = {}
    try:
        environment.apply_transport(env, transport)
    except FtdobError as err:
        raise ConfigError(f'transport:={transport}: {err}') from err
    return env


def _launch_setup(context):
    import tempfile

    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    params_file = arg('params_file')
    record = bool(arg('record'))
    overrides = node_overrides(params_file, observer_type=arg('observer_type'),
                               lockstep=arg('lockstep'), duration_s=arg('duration_s'),
                               record=arg('record'), storage=arg('storage'))
    env = transport_env(arg('transport'))
    return [Node(package=PACKAGE, executable=exe, name=name, output='screen',
                 namespace=arg('namespace') or None, parameters=parameters,
                 additional_env=env)
            for exe, name, parameters in launch_processes(
                params_file, overrides, arg('layout'), record,
                tempfile.mkdtemp(prefix='ftdob_launch_'))]


def generate_launch_description():
    """Describe the graph: arguments, then one Node per process of the layout."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.actions import OpaqueFunction

    from ftdob_ros import config
    from ftdob_ros.graph import environment

    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params_file(),
                              description='Parameter file of all nodes'),
        DeclareLaunchArgument('observer_type', default_value='',
                              description='ftdob, ftdob_sign, ldob, eso or none (empty: the '
                                          "params file's)"),
        DeclareLaunchArgument('lockstep', default_value='',
                              description='true or false on every node (empty: the params '
                                          "file's)"),
        DeclareLaunchArgument('duration_s', default_value='',
                              description='Plant time of the run [s] (empty: the params '
                                          "file's)"),
        DeclareLaunchArgument('record', default_value='',
                              description='Bag directory to record to (empty: no recorder)'),
        DeclareLaunchArgument('storage', default_value='mcap', choices=['mcap', 'sqlite3'],
                              description='Storage format of the bag'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of every node (empty: none)'),
        DeclareLaunchArgument('layout', default_value='processes',
                              choices=list(config.LAYOUTS),
                              description='Every node its own process, the control nodes '
                                          'in one container, or all in one'),
        DeclareLaunchArgument('transport', default_value='',
                              choices=['', *environment.USER_TRANSPORTS],
                              description='Fast DDS transport: loopback (one host) or network '
                                          '(across hosts); empty: as the shell exports it'),
        OpaqueFunction(function=_launch_setup),
    ])
