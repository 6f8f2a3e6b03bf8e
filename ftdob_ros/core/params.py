"""
The parameters of every node: names, types, defaults, units and ranges (the specs).

:class:`ParamSpec` describes one parameter and checks a value as rclpy does for a declared
parameter (its type, and the range of its descriptor), plus the choices of a string
parameter, so that a parameter set checked here is one the nodes will accept. Plain Python:
the nodes turn a spec into a ROS ParameterDescriptor (``nodes.parameters.descriptor``).

A scenario is nothing but a complete set of these parameters (see ``scenarios``), the
config/*.yaml files hold the same sets, and the nodes declare their ROS parameters from
these specs (description with unit, range). Whether a set of values makes a valid core
object is decided by its builder (``builders``).

Parameter names are flat strings; a dot groups them (``motor.J``) as ROS 2 does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
import re

from ftdob_ros import topics
from ftdob_ros.core import models
from ftdob_ros.core import observers as obs
from ftdob_ros.core import references as refs

BIG = 1e12  # the range bound of parameters without a physical one


@dataclass(frozen=True)
class ParamSpec:
    """
    One node parameter.

    ``default`` fixes the type (bool, int, float, str, or list of str). ``low``/``high``
    give the range rclpy enforces (None: unbounded); ``choices`` the allowed strings.
    ``read_only`` parameters take effect at start only. A ``per_joint`` parameter may be
    set for one joint of a multi-joint node as ``<joint>.<name>`` (the ros2_control way);
    the node-level value applies to every joint that does not.
    """

    name: str
    default: object
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    read_only: bool = False
    per_joint: bool = False

    @property
    def type_name(self) -> str:
        """Return 'bool', 'int', 'float', 'str' or 'list'."""
        return type(self.default).__name__

    def text(self) -> str:
        """Return the description with its unit and choices, as ros2 param describe shows."""
        out = self.description
        if self.unit:
            out += f' [{self.unit}]'
        if self.choices:
            out += f' (one of: {", ".join(self.choices)})'
        return out

    def check(self, value, *, as_rclpy: bool = False, name: str | None = None):
        """
        Return ``value`` checked against this spec (type, range, choices).

        An int is accepted for a float parameter (and an integral float for an int one)
        and converted, unless ``as_rclpy``: rclpy refuses a value of another type, and a
        params file reaches the nodes verbatim (``--params-file``, ``ros2 launch``). The
        messages name the parameter ``name`` (default the spec's: a joint's own value is
        ``<joint>.<name>``).

        Raises
        ------
        ValueError
            Wrong type, not finite, out of range or not among the choices (names it).

        """
        name, kind = name or self.name, type(self.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            if as_rclpy:
                raise ValueError(f'{name} must be a float (write {value}.0: rclpy refuses an '
                                 f'integer for a double parameter)')
            value = float(value)
        if kind is int and isinstance(value, float) and value.is_integer():
            if as_rclpy:
                raise ValueError(f'{name} must be an integer (write {int(value)}: rclpy '
                                 f'refuses a double for an integer parameter)')
            value = int(value)
        if kind is list:
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str)
                                                               for v in value):
                raise ValueError(f'{name} must be a list of strings, got {value!r}')
            value = list(value)
        if type(value) is not kind:
            raise ValueError(f'{name} must be {kind.__name__}, got {value!r}')
        if kind in (int, float):
            if kind is float and not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            if self.low is not None and value < self.low:
                raise ValueError(f'{name} must be >= {self.low}, got {value!r}')
            if self.high is not None and value > self.high:
                raise ValueError(f'{name} must be <= {self.high}, got {value!r}')
        if self.choices and value not in self.choices:
            raise ValueError(f'{name} must be one of {", ".join(self.choices)}, got {value!r}')
        return value


NODE_NAMES = ('plant', 'reference', 'observer', 'controller')


def _p(*args, **kwargs):
    return ParamSpec(*args, **kwargs)


DEFAULT_JOINT = 'motor_joint'

COMMON = (
    _p('lockstep', False, 'Lockstep timing: the plant waits for the command of each sample '
       "before it advances; the nodes go by the plant's /clock or by its stamps. "
       'False: realtime', read_only=True),
    _p('joint_name', DEFAULT_JOINT, 'Name of the joint in JointState messages (the one-joint '
       'form of joint_names)', read_only=True),
    _p('joint_names', [DEFAULT_JOINT], 'The joints of this node, in the order of its message '
       'arrays; each may override a per-joint parameter as <joint>.<parameter>',
       read_only=True),
    _p('autostart', True, 'Configure and activate at start, so that ros2 run alone brings the '
       'node to active; false: wait for the lifecycle transitions (a launch system, ftdob '
       'bringup, ros2 lifecycle set)', read_only=True),
)


# the observer and the controller tell a restarted source of /joint_states by one rule
RESET_GAP = _p('reset_gap_s', 0.5, 'A gap between state stamps longer than this, or time '
               'going backwards after a pause that long, means the source restarted: the '
               'observer restarts from the next state, the controller drops its buffered '
               'inputs', 's', 1e-6, 3600.0)


# realtime: does a node keep its rate? (nodes.keeping_up; lockstep waits, nothing is late)
KEEPING_UP = (
    _p('overload_window_s', 1.0, 'Realtime: the sliding window over which the node counts its '
       'late samples (the plant and the reference their timer periods, the observer and '
       'the controller the states they answer)', 's', 0.1, 60.0),
    _p('overload_late_fraction', 0.05, "Realtime: more than this share of the window's "
       'samples late is an overload: WARN in /diagnostics with the figure and a throttled '
       'warning; OK again below half of it', '', 1e-6, 1.0),
)


def nominal_params(model) -> dict:
    """Return the nominal.* parameters that describe a FrictionModel."""
    return {f'nominal.{k}': v for k, v in model.params().items()}


_N = nominal_params(models.dc_motor_nominal())  # defaults: the paper's DC motor (36)
_MECH = models.mechanical_actual()               # the actual mechanical system (31)

NOMINAL = (
    _p('nominal.theta1', _N['nominal.theta1'], 'Nominal input gain theta1 = Kt/J of (36)/(32)',
       'rad/s^2/V', 1e-9, BIG),
    _p('nominal.theta2', _N['nominal.theta2'], 'Nominal viscous coefficient theta2 = B/J',
       '1/s', 0.0, BIG),
    _p('nominal.theta3', _N['nominal.theta3'], 'Nominal Coulomb level theta3 = tau_c/J',
       'rad/s^2', 0.0, BIG),
    _p('nominal.coulomb', _N['nominal.coulomb'], 'Nominal Coulomb shape S_f',
       choices=models.COULOMB_MODELS),
    _p('nominal.coulomb_slope', _N['nominal.coulomb_slope'], 'Slope of tanh(slope x2) in the '
       'nominal S_f', 's/rad', 1e-9, BIG),
)

PLANT = COMMON + (
    _p('rate_hz', 1000.0, 'Sample rate of the plant (control rate)', 'Hz', 1.0, 1e6,
       read_only=True),
    _p('model', 'dc_motor', 'Plant model: the DC motor (36) from motor.* or the mechanical '
       'system (31) from mechanical.*', choices=('dc_motor', 'mechanical')),
    _p('motor.Kt', 0.15, 'Actual torque constant of the motor', 'N m/V', 1e-9, BIG),
    _p('motor.J', 0.05, 'Actual rotor + load inertia', 'kg m^2', 1e-9, BIG),
    _p('motor.B', 0.18, 'Actual viscous friction', 'N m s/rad', 0.0, BIG),
    _p('motor.tau_c', 0.1, 'Actual Coulomb friction torque', 'N m', 0.0, BIG),
    _p('mechanical.theta1', _MECH.theta1, 'Actual theta1 of (31)', 'rad/s^2/V', 1e-9, BIG),
    _p('mechanical.theta2', _MECH.theta2, 'Actual theta2 of (31)', '1/s', 0.0, BIG),
    _p('mechanical.theta3', _MECH.theta3, 'Actual theta3 of (31)', 'rad/s^2', 0.0, BIG),
    _p('coulomb', 'tanh', 'Actual Coulomb friction shape S_f', choices=models.COULOMB_MODELS),
    _p('coulomb_slope', 500.0, 'Slope of tanh(slope x2) in the actual S_f', 's/rad', 1e-9, BIG),
    _p('disturbance', '', "External disturbance d(t) entering x2' as a profile spec, e.g. "
       '"square(amplitude=50, frequency=0.5)"; empty for none', 'rad/s^2'),
    _p('load_torque', '', 'Load torque tau_L(t) as a profile spec (dc_motor: enters as '
       '-tau_L/J); empty for none', 'N m'),
    _p('encoder_counts_per_rev', 0, 'Encoder counts per revolution after decoding (0: ideal '
       'sensor; E40H8-5000 with x4 decoding: 20000)', 'counts', 0, 10**9),
    _p('input_limit', 0.0, 'Actuator saturation |u| <= input_limit (0: none)', 'V', 0.0, BIG),
    _p('state_effort', 'applied', 'What joint_states effort carries: the input applied over '
       'the last sample (as this plant and topic-based drivers), or zero (as '
       "joint_state_broadcaster's measured effort may look to the observer)",
       choices=('applied', 'zero'), read_only=True),
    _p('substeps', 1, 'RK4 integration steps per sample', '', 1, 10000, read_only=True),
    _p('initial_position', 0.0, 'Initial position x1(0)', 'rad', -BIG, BIG, read_only=True),
    _p('initial_velocity', 0.0, 'Initial velocity x2(0)', 'rad/s', -BIG, BIG, read_only=True),
    _p('command_timeout_s', 0.05, 'Realtime watchdog: a command older than this is replaced '
       'by zero input', 's', 1e-6, 3600.0),
    _p('lockstep_timeout_s', 2.0, 'Lockstep: wait this long for the command of a sample '
       'before reporting and re-sending the state (the plant holds, never advances)', 's',
       1e-3, 3600.0),
    _p('start_subscribers', 0, 'Publish the first sample (lockstep) or start the motor '
       '(realtime) only once /joint_states has this many subscribers (and, if > 0, '
       '/joint_commands a publisher); bringup sets it so that nothing is missed', '', 0, 1000,
       read_only=True),
    _p('duration_s', 0.0, 'Stop advancing after this much plant time and report the run '
       'complete (0: run until stopped)', 's', 0.0, BIG, read_only=True),
    _p('stats_file', '', 'If set, write timing statistics (late commands, latency) as JSON '
       'to this path at shutdown', read_only=True),
) + KEEPING_UP + NOMINAL


def observer_type_spec() -> ParamSpec:
    """Return the spec of observer_type: its choices and description from the laws."""
    laws = obs.laws()
    return _p('observer_type', 'ftdob', 'Disturbance observer: ' + ', '.join(
        f'{law.name} = {law.title}' for law in laws.values()), choices=tuple(laws))


def gain_specs() -> tuple:
    """Return the specs of every law's gains, ``<group>.<gain>``, each once, per joint."""
    out = {}
    for law in obs.laws().values():
        for gain in law.gains:
            name = law.parameter(gain)
            out.setdefault(name, _p(name, float(gain.default), gain.description + (
                f' {gain.equation}' if gain.equation else ''), gain.unit, gain.low,
                gain.high, per_joint=True))
    return tuple(out.values())


OBSERVER = COMMON + (observer_type_spec(),) + gain_specs() + (
    _p('input_source', 'state_effort', 'Where the input u held over each sample comes from: '
       'joint_states effort (the applied input: this plant, topic-based drivers), the '
       "controller's joint_commands matched by stamp (command), or a Float64MultiArray in "
       'joint_names order as forward_command_controller takes (command_array)',
       choices=('state_effort', 'command', 'command_array'), read_only=True),
    _p('input_topic', '', 'The topic of u for input_source command or command_array (empty: '
       'joint_commands, or forward_effort_controller/commands)', read_only=True),
    _p('u_limit', 0.0, 'The driver saturation |u| <= u_limit a commanded input is clipped '
       'to (the command sources do not see it; 0: none)', 'V', 0.0, BIG),
) + (RESET_GAP,) + KEEPING_UP + NOMINAL

CONTROLLER = COMMON + (
    _p('beta1', 8.5, 'Backstepping gain beta1 (12)', '1/s', 1e-9, BIG),
    _p('beta2', 1.25, 'Backstepping gain beta2 (15)/(23)', '1/s', 1e-9, BIG),
    _p('half_zn_term', False, "Include the -z_n/2 term of (23) (the paper's (35)/(37) omit "
       'it)'),
    _p('u_limit', 0.0, 'Controller output limit |u| <= u_limit (0: none)', 'V', 0.0, BIG),
    _p('use_velocity_estimate', False, "Use the velocity of the observer's state estimate "
       "(joint_estimates: the ESO's estimate, C3; other observers pass the measurement "
       'through) instead of the measured one'),
    _p('estimate_timing', 'freshest', 'Realtime: answer a state at once with the freshest '
       'estimate (freshest: one sample older, a computational delay of one sample; two hops '
       "per sample), or once the observer's estimate of the same stamp arrives (same_stamp: "
       'three hops). Lockstep always uses the same stamp',
       choices=('same_stamp', 'freshest')),
    _p('estimate_timeout_s', 0.05, 'Realtime: an estimate older than this is replaced by '
       'd_hat = 0 (the controller keeps working without the observer)', 's', 1e-6, 3600.0),
    _p('reference_timeout_s', 0.05, 'Realtime: the freshest reference is advanced to the '
       "state's stamp by its derivatives; with none newer than this, hold the position "
       '(x1d = the position at the loss, derivatives 0) and warn', 's', 1e-6, 3600.0),
    _p('command_mirror_topic', '', 'If set, also publish u as std_msgs/Float64MultiArray on '
       'this topic (for ros2_control forward command controllers)', read_only=True),
) + (RESET_GAP,) + KEEPING_UP + NOMINAL

REFERENCE = COMMON + (
    _p('rate_hz', 100.0, 'Realtime publishing rate (lockstep: one per /clock tick); the '
       "controller advances the freshest reference to each state's stamp by its "
       'derivatives', 'Hz', 1.0, 1e6, read_only=True),
    _p('reference_type', 'sine', 'Reference trajectory x1d(t)', choices=refs.REFERENCE_TYPES),
    _p('amplitude', 100.0, 'Amplitude (sine, smooth_square, chirp) or step height '
       '(smooth_step)', 'rad', -BIG, BIG),
    _p('frequency', 0.5, 'Frequency (sine, smooth_square); start frequency f0 (chirp)', 'Hz',
       0.0, BIG),
    _p('phase', 0.0, 'Phase (sine, chirp)', 'rad', -BIG, BIG),
    _p('offset', 0.0, 'Offset added to x1d', 'rad', -BIG, BIG),
    _p('rise_time', 0.1, 'Blend time of smooth_step and smooth_square edges', 's', 1e-9, BIG),
    _p('start_time', 0.0, 'Start of the smooth_step', 's', -BIG, BIG),
    _p('f1', 5.0, 'End frequency of the chirp', 'Hz', 0.0, BIG),
    _p('chirp_duration', 10.0, 'Sweep time of the chirp from frequency to f1', 's', 1e-9, BIG),
) + KEEPING_UP

RECORDER = COMMON + (
    _p('output', '', 'Bag directory to create (must not exist); empty: bag_<date>_<time> in '
       'the working directory', read_only=True),
    _p('storage', 'mcap', 'rosbag2 storage format', choices=('mcap', 'sqlite3'),
       read_only=True),
    _p('topics', list(topics.RECORDED), 'Topics to record, relative names resolved in the '
       "recorder's namespace (each is subscribed once a publisher appears, with QoS "
       'compatible with its publishers)', read_only=True),
    _p('flush_period_s', 0.5, 'Make recorded data durable this often (a killed recorder loses '
       'at most this much)', 's', 0.01, 3600.0, read_only=True),
    _p('run_config', '', "JSON of the run's configuration (scenario, parameters), stored in "
       "the bag's custom metadata; ftdob bringup fills it in", read_only=True),
)

# the parameters a joint of a multi-joint node may set for itself (<joint>.<name>)
PER_JOINT = {
    'plant': ('model', 'motor.Kt', 'motor.J', 'motor.B', 'motor.tau_c', 'mechanical.theta1',
              'mechanical.theta2', 'mechanical.theta3', 'coulomb', 'coulomb_slope',
              'disturbance', 'load_torque', 'encoder_counts_per_rev', 'input_limit',
              'initial_position', 'initial_velocity'),
    'observer': ('observer_type', 'u_limit') + tuple(s.name for s in gain_specs()),
    'controller': ('beta1', 'beta2', 'u_limit'),
    'reference': ('reference_type', 'amplitude', 'frequency', 'phase', 'offset', 'rise_time',
                  'start_time', 'f1', 'chirp_duration'),
    'recorder': (),
}
_NOMINAL_NAMES = tuple(s.name for s in NOMINAL)


def _mark_per_joint(node, specs):
    names = PER_JOINT[node] + (_NOMINAL_NAMES if node != 'reference' else ())
    return tuple(dataclasses.replace(s, per_joint=True) if s.name in names else s
                 for s in specs)


SPECS = {name: _mark_per_joint(name, specs) for name, specs in (
    ('plant', PLANT), ('observer', OBSERVER), ('controller', CONTROLLER),
    ('reference', REFERENCE), ('recorder', RECORDER))}
JOINT_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')


def defaults(node: str) -> dict:
    """Return the default parameter values of a node."""
    return {s.name: s.default for s in SPECS[node]}


def value(node: str, params: dict, name: str):
    """Return parameter ``name`` of a node's (possibly partial) params: its value or default."""
    return params[name] if name in params else spec_map(node)[name].default


def spec_map(node: str) -> dict:
    """Return {name: ParamSpec} of a node's parameters."""
    return {s.name: s for s in SPECS[node]}


def joints_of(node: str, p: dict) -> list:
    """
    Return the joints of a node: its joint_names, or [joint_name] (the one-joint form).

    Raises
    ------
    ValueError
        Both given and different, no joint, a joint named twice, or a name that is not a
        parameter name token or would collide with the node's parameters.

    """
    names = list(p.get('joint_names', [DEFAULT_JOINT]))
    single = p.get('joint_name', DEFAULT_JOINT)
    if names == [DEFAULT_JOINT]:
        names = [single]   # joint_names at its default: joint_name decides
    elif single != DEFAULT_JOINT and names != [single]:
        raise ValueError(f'give joint_names or joint_name, not both (joint_names {names}, '
                         f'joint_name {single!r})')
    if not names:
        raise ValueError('joint_names must name at least one joint')
    if len(set(names)) != len(names):
        raise ValueError(f'joint_names names a joint twice: {names}')
    groups = {s.name.split('.')[0] for s in SPECS[node]}
    for name in names:
        if not JOINT_NAME.match(name):
            raise ValueError(f'joint name {name!r} must be letters, digits and _ (it prefixes '
                             "the joint's parameters, <joint>.<parameter>)")
        if name in groups:
            raise ValueError(f'joint name {name!r} collides with the {node} parameters '
                             f'{name}.*/{name}')
    return names


def check_types(node: str, params: dict, *, as_rclpy: bool = False) -> dict:
    """
    Complete ``params`` with defaults and check names, types, ranges and choices.

    Returns the completed dict; each value is checked by its spec (``ParamSpec.check``,
    ``as_rclpy`` as there). ``use_sim_time`` (rclpy's own) is left out. A per-joint value
    ``<joint>.<name>`` (a joint of the node, a per-joint parameter) is checked by the
    parameter's spec; None means not set (the node-level value applies).

    Raises
    ------
    ValueError
        Unknown name, wrong type, out of range or not among the choices.

    """
    specs = spec_map(node)
    out = defaults(node)
    joint_level = {}
    for name, value in params.items():
        if name == 'use_sim_time':
            continue
        if name in specs:
            out[name] = specs[name].check(value, as_rclpy=as_rclpy)
        else:
            joint_level[name] = value
    if joint_level:
        joints = joints_of(node, out)
        for name, value in joint_level.items():
            joint, _, base = name.partition('.')
            spec = specs.get(base)
            if spec is None or not spec.per_joint:
                raise ValueError(f'{node} has no parameter {name!r}')
            if joint not in joints:
                raise ValueError(f'{name}: {joint!r} is not one of the joints '
                                 f'{", ".join(joints)}')
            out[name] = None if value is None else spec.check(value, as_rclpy=as_rclpy,
                                                              name=name)
    return out


def joint_values(node: str, params: dict) -> list:
    """
    Return one complete parameter set per joint, in joint order.

    Each is the node-level values with the joint's own ``<joint>.<name>`` values where set,
    and ``joint_name`` the joint: the parameters of a one-joint node for that joint, which
    the builders take as they are.

    Raises
    ------
    ValueError
        As :func:`check_types` and :func:`joints_of`.

    """
    p = check_types(node, params)
    joints = joints_of(node, p)
    specs = spec_map(node)
    node_level = {k: v for k, v in p.items() if k in specs}
    out = []
    for joint in joints:
        mine = dict(node_level, joint_name=joint, joint_names=[joint])
        for spec in SPECS[node]:
            value = p.get(f'{joint}.{spec.name}')
            if spec.per_joint and value is not None:
                mine[spec.name] = value
        out.append(mine)
    return out
