"""
Disturbance observers behind one interface: FTDOB (4)/(30), LDOB (33)/(39), ESO (34)/(40).

Each observer estimates the lumped disturbance d of (1) relative to a nominal model f, g.

Interface
---------
``update(x, u, dt) -> d_hat``
    Called once per sample with the measured state x at t_k (a sequence of n values;
    the ESO reads only x[0]), the input u that was held over the interval (t_{k-1}, t_k]
    and dt = t_k - t_{k-1} [s]. Returns the estimate d_hat(t_k) [rad/s^2].
``reset(x=None, d_hat=0.0)``
    Restart. With a measurement x, the observer is initialised so that its output at that
    measurement equals ``d_hat`` (bumpless switch between observers or gain sets); the next
    ``update`` integrates from there.
``estimate``, ``state``, ``state_estimate``
    The last estimate, the internal state as an array, and (ESO) the estimated plant state.

Discretisation
--------------
Every observer is an ODE driven by the measurement y and the input u. Over one sample
(t_{k-1}, t_k] the input is held (zero-order hold, exactly what the plant received) and the
measurement is known at both ends when ``update`` runs. The step is implicit-explicit:

* the known signal f(y) + g(y) u is integrated by the trapezoid rule between y_{k-1} and
  y_k (second order);
* the observer's own error injection (r1 x~ + r2 S(c x~) for the FTDOB, k d_hat for the
  LDOB, the l_i (x1 - x_hat_1) and chain terms of the ESO) is taken at the end of the
  sample, backward Euler. This is L-stable for any gain times dt, and for the sign FTDOB
  it is the implicit discretisation of the set-valued sign: x~ reaches exactly zero in
  finite time and stays there, and d_hat is the equivalent value (no chattering), instead
  of the +-r2 chattering an explicit step produces.
* the ESO's model term f(x_hat) + g(x_hat) u uses the previous estimate (explicit).

The scheme is consistent, so results converge to the continuous-time observer as the sample
shrinks (first order in gain * dt; ``test_observers`` checks both).

FTDOB: with p = xn_k - x_hat_{k-1} - dt * mean(f + g u), the new error solves the monotone
equation x~ + dt (r1 x~ + r2 S(c x~)) = p, and d_hat_k = (p - x~_k) / dt, which equals
r1 x~_k + r2 S(c x~_k) (any value in [-r2, r2] at x~ = 0 for the sign law).

On the first update after a reset without a measurement there is no previous sample; the
observer only evaluates its output (no integration).
"""

from __future__ import annotations

import math

import numpy as np

from ftdob_ros.core import _num
from ftdob_ros.core import validation

OBSERVER_TYPES = ('ftdob', 'ftdob_sign', 'ldob', 'eso', 'none')


class Observer:
    """Base class: one implicit-explicit step per sample (see the module docstring)."""

    kind = 'observer'

    def __init__(self, model):
        if not hasattr(model, 'f') or not hasattr(model, 'g') or not hasattr(model, 'n'):
            raise TypeError('model must provide n, f(x) and g(x) (the nominal model)')
        self.model = model
        self.n = model.n
        self.validate = True
        self._fg_cache = None
        self.reset()

    # --- to implement -------------------------------------------------------------------
    def _initial_state(self):
        raise NotImplementedError

    def _output(self, xi, y):
        raise NotImplementedError

    def _state_for_output(self, y, d_hat):
        """Give the internal state whose output at measurement y equals d_hat (bumpless start)."""
        raise NotImplementedError

    def gains(self) -> dict:
        """Return the observer gains by name."""
        return {}

    def get_state(self):
        """Return the whole state (xi, previous measurement, estimate), to continue it."""
        return self._xi, self._y_prev, self._d_hat

    def set_state(self, xi, y_prev, d_hat):
        """Continue from a state :meth:`get_state` gave (of an observer of the same gains)."""
        self._xi, self._y_prev, self._d_hat = tuple(xi), y_prev, d_hat
        self._fg_cache = None

    # --- interface ----------------------------------------------------------------------
    def reset(self, x=None, d_hat=0.0):
        """
        Restart the observer.

        Parameters
        ----------
        x : sequence of n values, optional
            Current measurement. When given, the internal state is set so that the output
            at x equals ``d_hat`` and the next update integrates from x.
        d_hat : float
            Estimate to start from [rad/s^2].

        """
        if x is None:
            self._xi = self._initial_state()
            self._y_prev = None
            self._d_hat = 0.0 * d_hat
            return
        y = validation.state('x', x, self.n)
        validation.finite('d_hat', d_hat)
        if isinstance(y[-1], np.ndarray) and not isinstance(d_hat, np.ndarray):
            d_hat = np.full(y[-1].shape, float(d_hat))   # one estimate per member of a batch
        self._xi = self._state_for_output(y, d_hat)
        self._y_prev = y
        self._d_hat = d_hat if self.kind != 'none' else 0.0 * d_hat

    def update(self, x, u, dt: float):
        """
        Advance one sample and return the new estimate d_hat(t_k).

        Parameters
        ----------
        x : sequence of n values
            Measured state at t_k.
        u : float
            Input held over (t_{k-1}, t_k] [V].
        dt : float
            t_k - t_{k-1} [s] (> 0).

        Raises
        ------
        ValueError
            If x or u is not finite, x has the wrong length, or dt <= 0.

        """
        if self.validate:
            y = validation.state('x', x, self.n)
            validation.finite('u', u)
            if not (isinstance(dt, (int, float)) and dt > 0.0 and math.isfinite(dt)):
                raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
        else:
            y = tuple(x)
        if self._y_prev is None:
            self._d_hat = self._output(self._xi, y)
        else:
            self._xi, self._d_hat = self._step(self._xi, self._y_prev, y, u, dt)
        self._y_prev = y
        return self._d_hat

    def _known(self, y, u):
        """Return the known part f(y) + g(y) u of x_n' at measurement y."""
        return self.model.f(y) + self.model.g(y) * u

    def _fg(self, y):
        """(f(y), g(y)), remembered for the last measurement (it is the next sample's y0)."""
        cache = self._fg_cache
        if cache is not None and cache[0] is y:
            return cache[1], cache[2]
        f, g = self.model.f(y), self.model.g(y)
        self._fg_cache = (y, f, g)
        return f, g

    def _mean_known(self, y0, y1, u):
        """Trapezoid mean of f + g u over the sample (measurement linear in between)."""
        f0, g0 = self._fg(y0)
        f1, g1 = self._fg(y1)
        return 0.5 * ((f0 + g0 * u) + (f1 + g1 * u))

    def _step(self, xi, y0, y1, u, dt):
        """One sample: return (xi_k, d_hat_k)."""
        raise NotImplementedError

    @property
    def estimate(self):
        """Return the last estimate d_hat [rad/s^2]."""
        return self._d_hat

    @property
    def state(self) -> np.ndarray:
        """Return the internal state xi as an array."""
        return np.array(self._xi, dtype=float)

    @property
    def state_estimate(self):
        """Estimated plant state (x1_hat, ..., xn_hat), or None if the observer has none."""
        return None

    def __repr__(self):
        inner = ', '.join(f'{k}={v!r}' for k, v in self.gains().items())
        return f'{type(self).__name__}({inner})'


class FTDOB(Observer):
    """
    Finite-time disturbance observer (30) (``switching='tanh'``) or (4) (``'sign'``).

    x_hat_n' = f(x) + g(x) u + d_hat,  d_hat = r1 x~n + r2 S(c x~n),  x~n = xn - x_hat_n,

    with S = tanh (30) or sign (4). With |d| <= D < r2 the sign version reaches x~n = 0 no
    later than T_c = ln(1 + r1 |x~n(0)| / (r2 - D)) / r1 (Theorem 1).

    Parameters
    ----------
    model : nominal model (n, f, g)
    r1 : float
        Linear gain [1/s] (> 0).
    r2 : float
        Switching gain [rad/s^2] (> 0; > D for finite-time convergence).
    c : float
        tanh slope [s/rad] (> 0), ignored for ``sign``.
    switching : {'tanh', 'sign'}

    """

    kind = 'ftdob'

    def __init__(self, model, r1: float, r2: float, c: float = 1.0, *,
                 switching: str = 'tanh'):
        self.r1 = _num.param(validation.positive('r1', r1))
        self.r2 = _num.param(validation.positive('r2', r2))
        self.c = _num.param(validation.positive('c', c))
        if switching not in ('tanh', 'sign'):
            raise ValueError(f"switching must be 'tanh' or 'sign', got {switching!r}")
        self.switching = switching
        if switching == 'sign':
            self.kind = 'ftdob_sign'
        super().__init__(model)

    def gains(self):
        out = {'r1': self.r1, 'r2': self.r2}
        if self.switching == 'tanh':
            out['c'] = self.c
        return out

    def _law(self, e):
        """d_hat = r1 x~n + r2 S(c x~n)  (4)/(30)."""
        if self.switching == 'sign':
            return self.r1 * e + self.r2 * _num.sign(e)
        return self.r1 * e + self.r2 * _num.tanh(self.c * e)

    def _initial_state(self):
        return (0.0,)

    def _output(self, xi, y):
        return self._law(y[-1] - xi[0])

    def _step(self, xi, y0, y1, u, dt):
        # x_hat_k = x_hat_{k-1} + dt (mean(f + g u) + d_hat_k), d_hat_k = law(x~_k)   (30)
        p = y1[-1] - xi[0] - dt * self._mean_known(y0, y1, u)
        e = self._solve(p, dt * self.r1, dt * self.r2)
        return (y1[-1] - e,), (p - e) / dt

    def _solve(self, p, a, b):
        """Solve (1 + a) e + b S(c e) = p for e (S monotone; unique solution)."""
        if self.switching == 'sign':
            if isinstance(p, np.ndarray):
                return np.where(np.abs(p) <= b, 0.0, (p - np.sign(p) * b) / (1.0 + a))
            if abs(p) <= b:
                return 0.0
            return (p - math.copysign(b, p)) / (1.0 + a)
        return _solve_tanh(p, 1.0 + a, b, self.c)

    def _state_for_output(self, y, d_hat):
        return (y[-1] - self._error_for(d_hat),)

    def _error_for(self, d_hat):
        """x~ whose output is d_hat: the inverse of r1 e + r2 S(c e)."""
        if self.switching == 'sign':
            # at x~ = 0 the set-valued sign gives any d_hat in [-r2, r2]; per-joint (array)
            # gains come with array measurements, so reset has made d_hat an array too
            if isinstance(d_hat, np.ndarray):
                return np.where(np.abs(d_hat) <= self.r2, 0.0,
                                (d_hat - np.sign(d_hat) * self.r2) / self.r1)
            if abs(d_hat) <= self.r2:
                return 0.0
            return (d_hat - math.copysign(self.r2, d_hat)) / self.r1
        return _solve_tanh(d_hat, self.r1, self.r2, self.c)


SMALL = 16  # arrays up to this size are solved element by element (numpy's per-call cost)


def _solve_tanh(p, a, b, c):
    """
    Solve a e + b tanh(c e) = p for e (a, b, c > 0: strictly increasing, unique root).

    Newton's method safeguarded by bisection on the bracket [(p - b)/a, (p + b)/a], on
    floats and on arrays (any of p, a, b, c), until every element has converged. A small
    array (the joints of a node) is solved element by element on floats, a large one (a
    batch) at once.
    """
    lo, hi = (p - b) / a, (p + b) / a
    e = p / (a + b * c)  # the root of the linearisation at 0
    if isinstance(e, np.ndarray):
        if e.size <= SMALL:
            args = np.broadcast_arrays(p, a, b, c)
            return np.array([_solve_tanh(*(float(v[i]) for v in args))
                             for i in range(e.size)]).reshape(e.shape)
        e = np.clip(e, lo, hi)
        scale = np.maximum(np.abs(p) / a, 1e-300)
        for _ in range(100):
            th = np.tanh(c * e)
            g = a * e + b * th - p
            lo = np.where(g < 0.0, e, lo)
            hi = np.where(g > 0.0, e, hi)
            nxt = e - g / (a + b * c * (1.0 - th * th))
            nxt = np.where(g == 0.0, e, np.where((nxt > lo) & (nxt < hi), nxt, 0.5 * (lo + hi)))
            done = np.abs(nxt - e) <= 4e-16 * np.maximum(np.abs(e), scale)
            e = nxt
            if done.all():
                break
        return e
    e = min(max(e, lo), hi)
    for _ in range(100):
        g = a * e + b * math.tanh(c * e) - p
        if g == 0.0:
            return e
        if g < 0.0:
            lo = e
        else:
            hi = e
        dg = a + b * c / math.cosh(min(abs(c * e), 350.0)) ** 2
        nxt = e - g / dg
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - e) <= 4e-16 * max(abs(e), abs(p) / a, 1e-300):
            return nxt
        e = nxt
    return e


class LDOB(Observer):
    """
    Linear disturbance observer (33)/(39).

    d_hat = z + k x_n,  z' = -k d_hat - k (f(x) + g(x) u).

    Parameters
    ----------
    model : nominal model
    k : float
        Observer gain (bandwidth) [1/s] (> 0).

    """

    kind = 'ldob'

    def __init__(self, model, k: float):
        self.k = _num.param(validation.positive('k', k))
        super().__init__(model)

    def gains(self):
        return {'k': self.k}

    def _initial_state(self):
        return (0.0,)

    def _output(self, xi, y):
        return xi[0] + self.k * y[-1]  # (33)

    def _step(self, xi, y0, y1, u, dt):
        k = self.k
        # z_k = z_{k-1} + dt (-k (z_k + k xn_k) - k mean(f + g u))   (33), implicit in z_k
        z = (xi[0] - dt * k * (k * y1[-1] + self._mean_known(y0, y1, u))) / (1.0 + k * dt)
        return (z,), z + k * y1[-1]

    def _state_for_output(self, y, d_hat):
        return (d_hat - self.k * y[-1],)


class ESO(Observer):
    """
    Extended state observer (34)/(40) of order n + 1 with bandwidth w.

    x_hat_i' = x_hat_{i+1} + l_i (x1 - x_hat_1),          i < n
    x_hat_n' = f(x_hat) + g(x_hat) u + x_hat_e + l_n (x1 - x_hat_1)
    x_hat_e' = l_{n+1} (x1 - x_hat_1)

    with l_i = C(n+1, i) w^i (all poles at -w): 3w, 3w^2, w^3 for n = 2. Only x1 is used;
    ``state_estimate`` gives (x_hat_1, ..., x_hat_n), whose x_hat_2 can replace the measured
    velocity in the controller (C3).

    Parameters
    ----------
    model : nominal model
    w : float
        Observer bandwidth [rad/s] (> 0).

    """

    kind = 'eso'

    def __init__(self, model, w: float):
        self.w = _num.param(validation.positive('w', w))
        n = model.n
        self.gains_l = tuple(math.comb(n + 1, i) * self.w ** i for i in range(1, n + 2))
        super().__init__(model)

    def gains(self):
        return {'w': self.w}

    def _initial_state(self):
        return (0.0,) * (self.n + 1)

    def _output(self, xi, y):
        return xi[self.n]

    def _step(self, xi, y0, y1, u, dt):
        # Backward Euler on the linear part of (34), the model term at the last estimate:
        #   xi_i,k - dt (xi_{i+1},k - l_i s) = xi_i,k-1 + dt l_i x1_k (+ dt m at i = n)
        #   xi_e,k + dt l_{n+1} s = xi_e,k-1 + dt l_{n+1} x1_k,       s = x_hat_1,k.
        # Every xi_i,k is affine in s (p_i + q_i s); back-substitution from xi_e gives s.
        n, l_ = self.n, self.gains_l
        m = self._known(xi[:n], u)  # f(x_hat) + g(x_hat) u
        y = y1[0]
        p = xi[n] + dt * l_[n] * y
        q = -dt * l_[n]
        ps, qs = [p], [q]
        for i in range(n - 1, -1, -1):
            b = xi[i] + dt * l_[i] * y + (dt * m if i == n - 1 else 0.0)
            p = b + dt * p
            q = dt * q - dt * l_[i]
            ps.append(p)
            qs.append(q)
        s = ps[-1] / (1.0 - qs[-1])
        new = [pi + qi * s for pi, qi in zip(reversed(ps), reversed(qs))]  # x_hat_1..n, e
        return tuple(new), new[n]

    def _state_for_output(self, y, d_hat):
        return tuple(y) + (d_hat,)

    @property
    def state_estimate(self):
        return tuple(self._xi[:self.n])


class NoObserver(Observer):
    """No disturbance compensation: d_hat = 0."""

    kind = 'none'

    def _initial_state(self):
        return ()

    def _output(self, xi, y):
        return 0.0 * y[-1]

    def _step(self, xi, y0, y1, u, dt):
        return (), 0.0 * y1[-1]

    def _state_for_output(self, y, d_hat):
        return ()


def make_observer(kind: str, model, **gains) -> Observer:
    """
    Build an observer by type name with its gains.

    Parameters
    ----------
    kind : {'ftdob', 'ftdob_sign', 'ldob', 'eso', 'none'}
        Observer type.
    model : nominal model
        Nominal model (n, f, g) the observer compares the measurement with.
    **gains
        r1, r2, c (ftdob; ftdob_sign ignores c), k (ldob), w (eso). Gains that belong to
        other observers are ignored, so one gain dict can serve every type.

    Raises
    ------
    ValueError
        Unknown type, a missing gain or an invalid value.

    """
    needed = {'ftdob': ('r1', 'r2', 'c'), 'ftdob_sign': ('r1', 'r2'), 'ldob': ('k',),
              'eso': ('w',), 'none': ()}
    if kind not in needed:
        raise ValueError(f'observer_type must be one of {OBSERVER_TYPES}, got {kind!r}')
    missing = [g for g in needed[kind] if g not in gains]
    if missing:
        raise ValueError(f'observer {kind!r} needs gain(s) {", ".join(missing)}')
    if kind == 'ftdob':
        return FTDOB(model, gains['r1'], gains['r2'], gains['c'], switching='tanh')
    if kind == 'ftdob_sign':
        return FTDOB(model, gains['r1'], gains['r2'], gains.get('c', 1.0), switching='sign')
    if kind == 'ldob':
        return LDOB(model, gains['k'])
    if kind == 'eso':
        return ESO(model, gains['w'])
    return NoObserver(model)
