"""
The parameters of every node, and the builders that turn them into core objects.

A scenario is nothing but a complete set of these parameters (see ``scenarios``), the
config/*.yaml files hold the same sets, and the nodes declare their ROS parameters from
the specs below (description with unit, range). The builders are the single place where
parameter values are validated: a node accepts a parameter change only if the builder
accepts the new set, so an invalid value is refused with the builder's reason.

Parameter names are flat strings; a dot groups them (``motor.J``) as ROS 2 does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftdob_ros import topics
from ftdob_ros.core import models
from ftdob_ros.core import observers as obs
from ftdob_ros.core import references as refs
from ftdob_ros.core.backstepping import Backstepping
from ftdob_ros.core.plant import Encoder
from ftdob_ros.core.plant import Plant
from ftdob_ros.core.profiles import Constant
from ftdob_ros.core.profiles import parse_profile
from ftdob_ros.core.timebase import period_ns

NODE_NAMES = ('plant', 'reference', 'observer', 'controller')


@dataclass(frozen=True)
class ParamSpec:
    """
    One node parameter.

    ``default`` fixes the type (bool, int, float, str). ``low``/``high`` give the range
    rclpy enforces (None: unbounded); ``choices`` the allowed strings. ``read_only``
    parameters take effect at start only.
    """

    name: str
    default: object
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    read_only: bool = False

    @property
    def type_name(self) -> str:
        """Return 'bool', 'int', 'float' or 'str'."""
        return type(self.default).__name__

    def text(self) -> str:
        """Return the description with its unit and choices, as shown by ros2 param describe."""
        out = self.description
        if self.unit:
            out += f' [{self.unit}]'
        if self.choices:
            out += f' (one of: {", ".join(self.choices)})'
        return out


def _p(*args, **kwargs):
    return ParamSpec(*args, **kwargs)


BIG = 1e12

COMMON = (
    _p('lockstep', False, 'Lockstep timing: the plant waits for the command of each sample '
       'before it advances; all nodes run on /clock (sim time). False: realtime', read_only=True),
    _p('joint_name', 'motor_joint', 'Name of the joint in JointState messages',
       read_only=True),
)


def nominal_params(model) -> dict:
    """The nominal.* parameters that describe a FrictionModel."""
    return {f'nominal.{k}': v for k, v in model.params().items()}


_N = nominal_params(models.dc_motor_nominal())  # defaults: the paper's DC motor (36)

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
    _p('mechanical.theta1', 10.0, 'Actual theta1 of (31)', 'rad/s^2/V', 1e-9, BIG),
    _p('mechanical.theta2', 15.0, 'Actual theta2 of (31)', '1/s', 0.0, BIG),
    _p('mechanical.theta3', 5.0, 'Actual theta3 of (31)', 'rad/s^2', 0.0, BIG),
    _p('coulomb', 'tanh', 'Actual Coulomb friction shape S_f', choices=models.COULOMB_MODELS),
    _p('coulomb_slope', 500.0, 'Slope of tanh(slope x2) in the actual S_f', 's/rad', 1e-9, BIG),
    _p('disturbance', '', 'External disturbance d(t) entering x2\' as a profile spec, e.g. '
       '"square(amplitude=50, frequency=0.5)"; empty for none', 'rad/s^2'),
    _p('load_torque', '', 'Load torque tau_L(t) as a profile spec (dc_motor: enters as '
       '-tau_L/J); empty for none', 'N m'),
    _p('encoder_counts_per_rev', 0, 'Encoder counts per revolution after decoding (0: ideal '
       'sensor; E40H8-5000 with x4 decoding: 20000)', 'counts', 0, 10**9),
    _p('input_limit', 0.0, 'Actuator saturation |u| <= input_limit (0: none)', 'V', 0.0, BIG),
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
) + NOMINAL

OBSERVER = COMMON + (
    _p('observer_type', 'ftdob', 'Disturbance observer: ftdob (30), ftdob_sign (4), ldob '
       '(33), eso (34), none', choices=obs.OBSERVER_TYPES),
    _p('ftdob.r1', 8.0, 'FTDOB linear gain r1 (30)', '1/s', 1e-9, BIG),
    _p('ftdob.r2', 8.0, 'FTDOB switching gain r2 (30), > |d| bound for finite time',
       'rad/s^2', 1e-9, BIG),
    _p('ftdob.c', 2.0, 'FTDOB tanh slope c (30)', 's/rad', 1e-9, BIG),
    _p('ldob.k', 12.0, 'LDOB gain k (33)', '1/s', 1e-9, BIG),
    _p('eso.w', 20.0, 'ESO bandwidth omega (34), gains 3w, 3w^2, w^3', 'rad/s', 1e-9, BIG),
    _p('reset_gap_s', 0.5, 'A gap between state stamps longer than this (or time going '
       'backwards) resets the observer instead of integrating across it', 's', 1e-6, 3600.0),
) + NOMINAL

CONTROLLER = COMMON + (
    _p('beta1', 8.5, 'Backstepping gain beta1 (12)', '1/s', 1e-9, BIG),
    _p('beta2', 1.25, 'Backstepping gain beta2 (15)/(23)', '1/s', 1e-9, BIG),
    _p('half_zn_term', False, 'Include the -z_n/2 term of (23) (the paper\'s (35)/(37) omit '
       'it)'),
    _p('u_limit', 0.0, 'Controller output limit |u| <= u_limit (0: none)', 'V', 0.0, BIG),
    _p('use_velocity_estimate', False, 'Use the velocity on /state_estimate (the ESO\'s '
       'estimate, C3; other observers pass the measurement through) instead of the '
       'measured one'),
    _p('estimate_timeout_s', 0.05, 'Realtime: an estimate older than this is replaced by '
       'd_hat = 0 (the controller keeps working without the observer)', 's', 1e-6, 3600.0),
    _p('reference_timeout_s', 0.05, 'Realtime: the freshest reference is advanced to the '
       'state\'s stamp by its derivatives; with none newer than this, hold the position '
       '(x1d = the position at the loss, derivatives 0) and warn', 's', 1e-6, 3600.0),
    _p('command_mirror_topic', '', 'If set, also publish u as std_msgs/Float64MultiArray on '
       'this topic (for ros2_control forward command controllers)', read_only=True),
) + NOMINAL

REFERENCE = COMMON + (
    _p('rate_hz', 1000.0, 'Realtime publishing rate (lockstep: one per /clock tick)', 'Hz',
       1.0, 1e6, read_only=True),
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
)

RECORDER = COMMON + (
    _p('output', '', 'Bag directory to create (must not exist); empty: bag_<date>_<time> in '
       'the working directory', read_only=True),
    _p('storage', 'mcap', 'rosbag2 storage format', choices=('mcap', 'sqlite3'),
       read_only=True),
    _p('topics', list(topics.RECORDED), 'Topics to record (each is subscribed once a '
       'publisher appears, with QoS compatible with its publishers)', read_only=True),
    _p('flush_period_s', 0.5, 'Make recorded data durable this often (a killed recorder loses '
       'at most this much)', 's', 0.01, 3600.0, read_only=True),
    _p('run_config', '', 'JSON of the run\'s configuration (scenario, parameters), stored in '
       'the bag\'s custom metadata; ftdob bringup fills it in', read_only=True),
)

SPECS = {'plant': PLANT, 'observer': OBSERVER, 'controller': CONTROLLER,
         'reference': REFERENCE, 'recorder': RECORDER}


def defaults(node: str) -> dict:
    """Default parameter values of a node."""
    return {s.name: s.default for s in SPECS[node]}


def spec_map(node: str) -> dict:
    """Name -> ParamSpec for a node."""
    return {s.name: s for s in SPECS[node]}


def check_types(node: str, params: dict, *, as_rclpy: bool = False) -> dict:
    """
    Complete ``params`` with defaults and check names, types, ranges and choices.

    Returns the completed dict. Ints are accepted for float parameters (converted), unless
    ``as_rclpy``: a params file goes to the nodes verbatim (``ros2 run --params-file``,
    ``ros2 launch``), and rclpy refuses an integer for a double parameter.

    Raises
    ------
    ValueError
        Unknown name, wrong type, out of range or not among the choices.
    """
    specs = spec_map(node)
    out = defaults(node)
    for name, value in params.items():
        if name == 'use_sim_time':
            continue
        if name not in specs:
            raise ValueError(f'{node} has no parameter {name!r}')
        spec = specs[name]
        kind = type(spec.default)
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
            if spec.low is not None and value < spec.low:
                raise ValueError(f'{name} must be >= {spec.low}, got {value!r}')
            if spec.high is not None and value > spec.high:
                raise ValueError(f'{name} must be <= {spec.high}, got {value!r}')
        if spec.choices and value not in spec.choices:
            raise ValueError(f'{name} must be one of {", ".join(spec.choices)}, got {value!r}')
        out[name] = value
    return out


# ---------------------------------------------------------------------------------------
# builders
# ---------------------------------------------------------------------------------------

def build_nominal(p: dict) -> models.FrictionModel:
    """Nominal model (n = 2 friction model) from nominal.* parameters."""
    return models.FrictionModel(
        p['nominal.theta1'], p['nominal.theta2'], p['nominal.theta3'],
        models.Coulomb(p['nominal.coulomb'], p['nominal.coulomb_slope']), name='nominal')


def _is_zero(profile) -> bool:
    return isinstance(profile, Constant) and profile.value == 0.0


def build_plant(params: dict):
    """
    Plant, sensor, nominal model and sample period from plant parameters.

    Returns
    -------
    tuple
        (Plant, Encoder, nominal model, dt_ns).
    """
    p = check_types('plant', params)
    coulomb = models.Coulomb(p['coulomb'], p['coulomb_slope'])
    disturbance = parse_profile(p['disturbance'])
    if p['model'] == 'dc_motor':
        motor = models.DCMotorParameters(p['motor.Kt'], p['motor.J'], p['motor.B'],
                                         p['motor.tau_c'], coulomb)
        model = motor.model()
        load = parse_profile(p['load_torque'])
        if not _is_zero(load):
            load = (-1.0 / motor.J) * load  # J x2' = ... - tau_L
            disturbance = load if _is_zero(disturbance) else disturbance + load
    else:
        if p['load_torque'].strip():
            raise ValueError('load_torque applies to model dc_motor only (the mechanical '
                             'system takes its disturbance in rad/s^2)')
        model = models.FrictionModel(p['mechanical.theta1'], p['mechanical.theta2'],
                                     p['mechanical.theta3'], coulomb, name='mechanical')
    plant = Plant(model, disturbance=disturbance, input_limit=p['input_limit'],
                  substeps=p['substeps'], x0=(p['initial_position'], p['initial_velocity']))
    return plant, Encoder(p['encoder_counts_per_rev']), build_nominal(p), period_ns(p['rate_hz'])


def observer_gains(p: dict) -> dict:
    """Observer gains by the names make_observer takes."""
    return {'r1': p['ftdob.r1'], 'r2': p['ftdob.r2'], 'c': p['ftdob.c'], 'k': p['ldob.k'],
            'w': p['eso.w']}


def build_observer(params: dict):
    """Observer of ``observer_type`` with its gains and the nominal model."""
    p = check_types('observer', params)
    return obs.make_observer(p['observer_type'], build_nominal(p), **observer_gains(p))


def build_controller(params: dict) -> Backstepping:
    """Backstepping controller (35)/(37) from controller parameters."""
    p = check_types('controller', params)
    return Backstepping(build_nominal(p), (p['beta1'], p['beta2']),
                        half_zn_term=p['half_zn_term'], u_limit=p['u_limit'])


def build_reference(params: dict) -> refs.Reference:
    """Reference trajectory from reference parameters."""
    p = check_types('reference', params)
    kind = p['reference_type']
    # which parameters each reference type takes, under its constructor's argument names
    args = {'sine': {'amplitude': 'amplitude', 'frequency': 'frequency', 'phase': 'phase',
                     'offset': 'offset'},
            'smooth_step': {'amplitude': 'amplitude', 'start_time': 'start_time',
                            'rise_time': 'rise_time', 'offset': 'offset'},
            'smooth_square': {'amplitude': 'amplitude', 'frequency': 'frequency',
                              'rise_time': 'rise_time', 'offset': 'offset'},
            'chirp': {'amplitude': 'amplitude', 'f0': 'frequency', 'f1': 'f1',
                      'duration': 'chirp_duration', 'phase': 'phase', 'offset': 'offset'},
            'constant': {'offset': 'offset'}}[kind]
    return refs.make_reference(kind, **{arg: p[name] for arg, name in args.items()})


def build_recorder(params: dict) -> dict:
    """Checked recorder parameters (the recorder has no core object)."""
    p = check_types('recorder', params)
    for t in p['topics']:
        if not t.startswith('/'):
            raise ValueError(f'topics must be absolute names such as /joint_states, got {t!r}')
    if p['run_config']:
        import json
        try:
            json.loads(p['run_config'])
        except ValueError as err:
            raise ValueError(f'run_config must be JSON: {err}') from err
    return p


BUILDERS = {'plant': build_plant, 'observer': build_observer,
            'controller': build_controller, 'reference': build_reference,
            'recorder': build_recorder}


def reference_period(params: dict) -> float | None:
    """The reference's period [s] (sine, smooth_square), or None if it is not periodic."""
    p = check_types('reference', params)
    if p['reference_type'] in ('sine', 'smooth_square') and p['frequency'] > 0.0:
        return 1.0 / p['frequency']
    return None
