"""
Plant models of the chain form (1): x_i' = x_{i+1}, x_n' = f(x) + g(x) u (+ d).

A model provides the known part f(x), g(x) of (1). The same classes describe the *actual*
plant (what the simulator integrates) and the *nominal* model (what the observers and the
controller know). The lumped disturbance the observers estimate is the difference between
the two plus the external disturbance, exactly as in (32):

    d_l(x, u, t) = (f(x) - f_n(x)) + (g(x) - g_n(x)) u + d(t).

States are sequences of n components; a component is a float (one plant) or an array of
shape (B,) (a batch of B plants simulated at once).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ftdob_ros.core import _num
from ftdob_ros.core import validation

COULOMB_MODELS = ('sign', 'tanh')


@dataclass(frozen=True)
class Coulomb:
    """
    Coulomb friction shape S_f(x2): ``sign`` (31) or ``tanh(slope x2)`` (36).

    Parameters
    ----------
    kind : {'sign', 'tanh'}
        Shape of the friction characteristic.
    slope : float
        Slope of the tanh model [s/rad]; ignored for ``sign``. The paper uses 500.

    """

    kind: str = 'sign'
    slope: float = 500.0

    def __post_init__(self):
        if self.kind not in COULOMB_MODELS:
            raise ValueError(f'coulomb must be one of {COULOMB_MODELS}, got {self.kind!r}')
        if self.kind == 'tanh':
            validation.positive('coulomb_slope', self.slope)

    def __call__(self, x2):
        """Evaluate S_f(x2) (dimensionless, in [-1, 1])."""
        if self.kind == 'sign':
            return _num.sign(x2)
        return _num.tanh(self.slope * x2)


class ChainModel:
    """
    General chain system (1) of order n with user-supplied f(x) and g(x).

    Parameters
    ----------
    n : int
        System order (number of states), n >= 1.
    f : callable
        f(x) -> float (or array for batches); x is a sequence of n components [SI].
    g : callable
        g(x) -> float, the input gain; must not vanish where the controller runs.
    name : str
        A label for logs.

    """

    def __init__(self, n: int, f: Callable, g: Callable, *, name: str = 'chain'):
        if not isinstance(n, int) or n < 1:
            raise ValueError(f'n must be an integer >= 1, got {n!r}')
        if not callable(f) or not callable(g):
            raise TypeError('f and g must be callables f(x), g(x)')
        self.n = n
        self._f = f
        self._g = g
        self.name = name

    def f(self, x):
        """Return the drift term f at x, as in (1)."""
        return self._f(x)

    def g(self, x):
        """Return the input gain g at x, as in (1)."""
        return self._g(x)

    def __repr__(self):
        return f'ChainModel(n={self.n}, name={self.name!r})'


class FrictionModel:
    """
    Second-order plant with viscous and Coulomb friction, (31)/(32) and (36).

    x1' = x2,  x2' = theta1 u - theta2 x2 - theta3 S_f(x2),

    i.e. f(x) = -theta2 x2 - theta3 S_f(x2), g(x) = theta1.

    Parameters
    ----------
    theta1 : float or array
        Input gain [rad/s^2 per unit input] (> 0). For the DC motor theta1 = Kt/J.
    theta2 : float or array
        Viscous friction coefficient [1/s] (>= 0); theta2 = B/J.
    theta3 : float or array
        Coulomb friction level [rad/s^2] (>= 0); theta3 = tau_c/J.
    coulomb : Coulomb
        Friction shape S_f.

    """

    n = 2

    def __init__(self, theta1, theta2, theta3, coulomb: Coulomb | None = None, *,
                 name: str = 'friction'):
        self.theta1 = validation.positive('theta1', theta1)
        self.theta2 = validation.non_negative('theta2', theta2)
        self.theta3 = validation.non_negative('theta3', theta3)
        self.coulomb = coulomb if coulomb is not None else Coulomb('sign')
        self.name = name

    def f(self, x):
        """
        Return the drift term f at x, as in (31).

        f(x) = -theta2 x2 - theta3 S_f(x2)  (31).
        """
        x2 = x[1]
        return -self.theta2 * x2 - self.theta3 * self.coulomb(x2)

    def g(self, x):
        """Return the input gain g = theta1."""
        return self.theta1

    def params(self) -> dict:
        """Return the parameters as a flat dict (theta1..3, coulomb, coulomb_slope)."""
        return {'theta1': self.theta1, 'theta2': self.theta2, 'theta3': self.theta3,
                'coulomb': self.coulomb.kind, 'coulomb_slope': self.coulomb.slope}

    def __repr__(self):
        return (f'FrictionModel(theta1={self.theta1!r}, theta2={self.theta2!r}, '
                f'theta3={self.theta3!r}, coulomb={self.coulomb!r})')


@dataclass(frozen=True)
class DCMotorParameters:
    """
    Physical parameters of the DC motor (36).

    J x2' = Kt u - B x2 - tau_c S_f(x2) - tau_load.

    Parameters
    ----------
    Kt : float
        Torque per unit input [N m/V] (the paper gives 0.15 N m/A with a current-mode
        driver commanded in volts).
    J : float
        Rotor plus load inertia [kg m^2].
    B : float
        Viscous friction coefficient [N m s/rad].
    tau_c : float
        Coulomb friction torque [N m].
    coulomb : Coulomb
        Friction shape; the paper uses tanh(500 x2).

    """

    Kt: float = 0.15
    J: float = 0.05
    B: float = 0.18
    tau_c: float = 0.1
    coulomb: Coulomb = Coulomb('tanh', 500.0)

    def __post_init__(self):
        validation.positive('Kt', self.Kt)
        validation.positive('J', self.J)
        validation.non_negative('B', self.B)
        validation.non_negative('tau_c', self.tau_c)

    def model(self) -> FrictionModel:
        """Return the (36) model: theta1 = Kt/J, theta2 = B/J, theta3 = tau_c/J."""
        return FrictionModel(self.Kt / self.J, self.B / self.J, self.tau_c / self.J,
                             self.coulomb, name='dc_motor')


def mechanical_actual() -> FrictionModel:
    """
    Return the actual mechanical system (31): theta = (10, 15, 5), S_f = sign.

    The one definition the sim scenarios, the plant's mechanical.* defaults and the tests
    share.
    """
    return FrictionModel(10.0, 15.0, 5.0, Coulomb('sign'), name='mechanical_actual')


def mechanical_nominal() -> FrictionModel:
    """Nominal model (32) of the mechanical system: theta_n = (5, 8, 0)."""
    return FrictionModel(5.0, 8.0, 0.0, Coulomb('sign'), name='mechanical_nominal')


def dc_motor_nominal() -> FrictionModel:
    """
    Return the nominal DC motor model (36).

    theta = (Kt/J, B/J, tau_c/J) = (3, 3.6, 2) for the paper's Kt = 0.15, J = 0.05,
    B = 0.18, tau_c = 0.1, S_f = tanh(500 x2). The ratios are written out (0.15 / 0.05 is
    2.9999999999999996 in floating point): this is the one definition the scenarios, the
    node defaults and the tests share.
    """
    return FrictionModel(3.0, 3.6, 2.0, Coulomb('tanh', 500.0), name='dc_motor_nominal')
