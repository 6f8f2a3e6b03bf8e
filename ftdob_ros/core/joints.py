"""
Several joints in one node: banks that compute every joint in one call.

A multi-joint node gets its joints' values as arrays of shape (J,) in joint order
(``x = (x1, x2)``, ``u``, ``d_hat``) and hands them to one bank per block:

* :class:`ObserverBank` and :class:`ControllerBank` group the joints whose law is the same
  (observer type and friction shape) and compute each group in one call over arrays, with
  one gain per joint (the core's batch path). A joint alone in its group computes on floats,
  exactly as a one-joint node does.
* :class:`PlantBank`, :class:`EncoderBank`, :class:`ModelBank` and :class:`ReferenceBank`
  hold one motor, sensor, nominal model or reference per joint (each its own model and
  load) and evaluate them one by one on floats.

Every bank answers the calls of the block it stands for (``update``/``reset``/``estimate``,
``command``, ``step``/``saturate``/``x``, ``measure``, ``f``/``g``, ``evaluate``), so the
simulator and the nodes run several joints with the code that runs one. The builders
(``core.builders``) make a bank whenever a node has more than one joint.
"""

from __future__ import annotations

import numpy as np


def _grouped(params, key):
    """Return [(indices, [params of those joints])] of the joints with equal ``key(p)``."""
    groups = {}
    for i, p in enumerate(params):
        groups.setdefault(key(p), []).append(i)
    return [(idx, [params[i] for i in idx]) for idx in groups.values()]


def _joint_gains(joints, groups) -> dict:
    """Return the gains of grouped blocks by '<joint> <gain>', in joint order."""
    out = {}
    for g in groups:
        members = np.atleast_1d(g.index)
        for name, value in g.block.gains().items():
            values = np.broadcast_to(value, (len(members),))
            for k, j in enumerate(members):
                out[(int(j), name)] = float(values[k])
    return {f'{joints[j]} {name}': v for (j, name), v in sorted(out.items())}


class _Group:
    """Joints computed together: their indices, and whether they run on floats (one joint)."""

    def __init__(self, indices, block):
        self.single = len(indices) == 1
        self.index = indices[0] if self.single else np.array(indices)
        self.block = block

    def take(self, values):
        """Return this group's part of per-joint values (a float for a single joint)."""
        if np.ndim(values) == 0:
            return float(values) if self.single else values
        return float(values[self.index]) if self.single else values[self.index]


class ObserverBank:
    """
    The observers of several joints: one block per group of joints of the same law.

    Parameters
    ----------
    joints : sequence of str
        Joint names, in the order of the arrays.
    params : list of dict
        Each joint's observer parameters (``params.joint_values``).
    key : callable
        key(params) -> hashable: joints with equal keys are computed together.
    build : callable
        build(list of params) -> observer: floats for one joint, arrays for several.

    """

    def __init__(self, joints, params, key, build):
        self.joints = list(joints)
        self.params = list(params)
        self.n = 2
        self.groups = [_Group(idx, build(ps)) for idx, ps in _grouped(self.params, key)]
        self._estimate = np.zeros(len(self.joints))
        self._y = None

    @property
    def kinds(self) -> list:
        """Return each joint's observer type."""
        out = [''] * len(self.joints)
        for g in self.groups:
            for i in np.atleast_1d(g.index):
                out[int(i)] = g.block.kind
        return out

    @property
    def kind(self) -> str:
        """Return the joints' observer type, or 'mixed'."""
        kinds = set(self.kinds)
        return kinds.pop() if len(kinds) == 1 else 'mixed'

    def gains(self) -> dict:
        """Return the gains by '<joint> <gain>'."""
        return _joint_gains(self.joints, self.groups)

    def _scatter(self, per_group):
        out = np.empty(len(self.joints))
        for g, value in zip(self.groups, per_group):
            out[g.index] = value
        return out

    def update(self, x, u, dt):
        """Advance every joint one sample; return d_hat (J,) [rad/s^2]."""
        self._y = x
        self._estimate = self._scatter(
            [g.block.update((g.take(x[0]), g.take(x[1])), g.take(u), dt) for g in self.groups])
        return self._estimate

    def reset(self, x=None, d_hat=0.0):
        """Restart every joint (from the measurement ``x``, with estimates ``d_hat``)."""
        self._y = x
        for g in self.groups:
            g.block.reset(None if x is None else (g.take(x[0]), g.take(x[1])), g.take(d_hat))
        self._estimate = self._scatter([g.block.estimate for g in self.groups])

    @property
    def estimate(self):
        """Return the last estimates (J,) [rad/s^2]."""
        return self._estimate

    @property
    def state_estimate(self):
        """
        Return (x1_hat, x2_hat) (J,): the ESOs' estimates, the measurement elsewhere.

        None if no joint's observer has a state estimate (as a single observer says).
        """
        if all(g.block.state_estimate is None for g in self.groups):
            return None
        zeros = np.zeros(len(self.joints))
        x = [np.array(c, dtype=float) for c in self._y] if self._y is not None \
            else [zeros, zeros.copy()]
        for g in self.groups:
            xs = g.block.state_estimate
            if xs is not None:
                x[0][g.index], x[1][g.index] = xs[0], xs[1]
        return tuple(x)

    def joint_states(self) -> list:
        """Return each joint's observer state (as ``Observer.get_state`` gives it)."""
        out = [None] * len(self.joints)
        for g in self.groups:
            xi, y_prev, d_hat = g.block.get_state()
            for k, j in enumerate(np.atleast_1d(g.index)):
                def at(v, k=k):
                    return v if g.single else float(np.broadcast_to(v, (len(g.index),))[k])
                out[int(j)] = (tuple(at(c) for c in xi),
                               None if y_prev is None else tuple(at(c) for c in y_prev),
                               at(d_hat))
        return out

    def continue_from(self, old, changed, build):
        """
        Continue from ``old``'s states after a parameter change, bumpless.

        The joints not in ``changed`` go on from their own state exactly; a changed joint
        starts from the current measurement and its last estimate (``Observer.reset``), as
        a fresh observer of its new parameters (``build([params])``).
        """
        states = old.joint_states()
        for j in changed:
            fresh = build([self.params[j]])
            x = old._y
            fresh.reset(None if x is None else (float(x[0][j]), float(x[1][j])),
                        float(old.estimate[j]))
            states[j] = fresh.get_state()
        for g in self.groups:
            mine = [states[int(j)] for j in np.atleast_1d(g.index)]
            if g.single:
                g.block.set_state(*mine[0])
                continue
            xi = tuple(np.array(c) for c in zip(*(s[0] for s in mine)))
            y_prev = None if any(s[1] is None for s in mine) else \
                tuple(np.array(c) for c in zip(*(s[1] for s in mine)))
            g.block.set_state(xi, y_prev, np.array([s[2] for s in mine]))
        self._y = old._y
        self._estimate = self._scatter([g.block.estimate for g in self.groups])


class ControllerBank:
    """The backstepping laws of several joints, grouped as :class:`ObserverBank` groups."""

    def __init__(self, joints, params, key, build):
        self.joints = list(joints)
        self.n = 2
        self.groups = [_Group(idx, build(ps)) for idx, ps in _grouped(list(params), key)]

    def gains(self) -> dict:
        """Return the gains by '<joint> <gain>'."""
        return _joint_gains(self.joints, self.groups)

    def command(self, x, ref, d_hat):
        """Return u (J,) [V] for states x, references (x1d, x1d', x1d'') and estimates."""
        out = np.empty(len(self.joints))
        for g in self.groups:
            out[g.index] = g.block.command((g.take(x[0]), g.take(x[1])),
                                           tuple(g.take(r) for r in ref), g.take(d_hat))
        return out


class PlantBank:
    """Several simulated motors, each its own :class:`~ftdob_ros.core.plant.Plant`."""

    n = 2

    def __init__(self, plants):
        self.plants = list(plants)

    @property
    def x(self):
        """Return the true states (x1, x2) (J,)."""
        return (np.array([p.x[0] for p in self.plants]), np.array([p.x[1] for p in self.plants]))

    @x.setter
    def x(self, value):
        for j, p in enumerate(self.plants):
            p.x = (float(value[0][j]), float(value[1][j]))

    def saturate(self, u):
        """Return each motor's saturated input (J,)."""
        return np.array([p.saturate(float(u[j])) for j, p in enumerate(self.plants)])

    def step(self, u, t_ns: int, dt_ns: int):
        """Integrate every motor over one sample with its input held; return the states."""
        for j, p in enumerate(self.plants):
            p.step(float(u[j]), t_ns, dt_ns)
        return self.x

    def lumped_disturbance(self, x, u, t, nominal):
        """Return each motor's lumped disturbance (32) (J,) against ``nominal`` (a ModelBank)."""
        return np.array([p.lumped_disturbance((float(x[0][j]), float(x[1][j])), float(u[j]), t,
                                              nominal.models[j])
                         for j, p in enumerate(self.plants)])


class EncoderBank:
    """The position sensors of several motors."""

    def __init__(self, encoders):
        self.encoders = list(encoders)

    def measure(self, x, dt: float):
        """Return the measured states (x1, x2) (J,) of the true states ``x``."""
        ys = [e.measure((float(x[0][j]), float(x[1][j])), dt)
              for j, e in enumerate(self.encoders)]
        return (np.array([y[0] for y in ys]), np.array([y[1] for y in ys]))

    def carry_over(self, other):
        """Continue counting where ``other`` (an EncoderBank of as many joints) stopped."""
        for mine, theirs in zip(self.encoders, other.encoders):
            mine.carry_over(theirs)


class ModelBank:
    """The nominal models of several joints (f and g per joint)."""

    n = 2

    def __init__(self, models):
        self.models = list(models)


class ReferenceBank:
    """The references of several joints, each its own trajectory."""

    def __init__(self, references):
        self.references = list(references)
        self.kind = 'per joint'

    def check_order(self, order: int):
        """Raise ValueError unless every reference provides derivatives up to ``order``."""
        for r in self.references:
            r.check_order(order)

    def evaluate(self, t: float, order: int):
        """Return (x1d, x1d', ..., x1d^(order)), each (J,), at time t."""
        values = [r.evaluate(t, order) for r in self.references]
        return tuple(np.array(column) for column in zip(*values))

    def params(self) -> list:
        """Return each joint's reference parameters."""
        return [r.params() for r in self.references]


def continue_observer(new, old, build):
    """
    Let ``new`` (rebuilt from changed parameters) continue ``old``'s estimate, bumpless.

    One joint: ``new`` starts from ``old``'s last measurement and estimate
    (``Observer.reset``). Several: the joints whose parameters changed do so, the others
    go on from their own state exactly (:meth:`ObserverBank.continue_from`); ``build`` is
    the builders' observer_group.
    """
    if isinstance(new, ObserverBank):
        changed = [j for j, (a, b) in enumerate(zip(new.params, old.params)) if a != b]
        new.continue_from(old, changed, build)
        return new
    _xi, y_prev, _d_hat = old.get_state()
    if y_prev is not None:
        new.reset(y_prev, old.estimate)
    return new
