"""The observers against the theory of the paper."""

import math

import numpy as np
import pytest

from ftdob_ros.core import models
from ftdob_ros.core import observers as ob
from ftdob_ros.core.plant import Plant
from ftdob_ros.core.profiles import Constant
from ftdob_ros.core.profiles import Sine
from ftdob_ros.core.profiles import Step
from ftdob_ros.core.simulator import run
from observer_laws import output_at

KNOWN = models.FrictionModel(2.0, 1.0, 0.0)  # nominal = actual: the lumped d is d(t)


def simulate(observer, disturbance, *, dt_ns=100_000, duration=1.0, x0=(0.0, 0.0),
             u='sine(amplitude=3.0, frequency=1.0)'):
    from ftdob_ros.core.profile_spec import parse_profile
    plant = Plant(KNOWN, disturbance=disturbance, x0=x0)
    return run(plant=plant, nominal=KNOWN, observer=observer, dt_ns=dt_ns,
               steps=int(round(duration * 1e9 / dt_ns)), open_loop=parse_profile(u))


@pytest.mark.parametrize('x2_0, D, r1, r2', [(5.0, 30.0, 10.0, 50.0), (20.0, -10.0, 5.0, 40.0),
                                             (-3.0, 60.0, 20.0, 100.0)])
def test_sign_ftdob_converges_before_tc(x2_0, D, r1, r2):
    """Theorem 1: with |d| <= D < r2, x~n = 0 no later than T_c = ln(1 + r1|x~n(0)|/(r2-D))/r1."""
    from ftdob_ros.core.profile_spec import parse_profile
    dt_ns = 100_000
    dt = dt_ns * 1e-9
    obs = ob.FTDOB(KNOWN, r1, r2, switching='sign')
    plant = Plant(KNOWN, disturbance=Constant(D), x0=(0.0, x2_0))
    u_of_t = parse_profile('sine(amplitude=3.0, frequency=1.0)')
    effort, t_axis, x_tilde, d_hat = 0.0, [], [], []
    for k in range(5000):
        x = plant.x
        d_hat.append(obs.update(x, effort, dt))
        x_tilde.append(x[1] - obs.state[0])
        t_axis.append(k * dt)
        effort = u_of_t(k * dt)
        plant.step(effort, k * dt_ns, dt_ns)
    t_axis, x_tilde, d_hat = map(np.array, (t_axis, x_tilde, d_hat))
    tc = math.log(1 + r1 * abs(x2_0) / (r2 - abs(D))) / r1
    # the implicit step reaches the sliding set x~ = 0 (to rounding) and stays on it
    band = 1e-9 * max(1.0, abs(x2_0))
    inside = np.abs(x_tilde) <= band
    first = int(np.argmax(inside))
    # no later than T_c, up to the sampling grid and the one-step lag of the implicit step
    assert inside[first] and t_axis[first] <= tc + 2 * dt, (t_axis[first], tc)
    assert inside[first:].all()
    # for a constant d the continuous crossing time is exact: ln(1 + r1|x~0|/(r2 - d sgn x~0))/r1
    exact = math.log(1 + r1 * abs(x2_0) / (r2 - D * math.copysign(1.0, x2_0))) / r1
    assert abs(t_axis[first] - exact) <= 0.02 * exact + 2 * dt, (t_axis[first], exact)
    # on the sliding set the estimate is the disturbance, without chattering
    np.testing.assert_allclose(d_hat[first + 1:], D, atol=1e-6 * abs(D))


def test_ldob_answers_a_step_as_first_order():
    """(33): d^' = k (d - d^), so a step of height A gives A (1 - exp(-k t))."""
    k, A = 50.0, 10.0
    r = simulate(ob.LDOB(KNOWN, k), Step(A, 0.0), duration=0.3)
    np.testing.assert_allclose(r.d_hat, A * (1 - np.exp(-k * r.t)), atol=2e-3 * A)


def test_eso_converges_to_a_constant_disturbance():
    w, D = 40.0, 20.0
    obs = ob.ESO(KNOWN, w)
    r = simulate(obs, Constant(D), duration=1.5)
    late = r.t > 1.0
    np.testing.assert_allclose(r.d_hat[late], D, atol=1e-3 * D)
    np.testing.assert_allclose(r.x_hat[late], r.x[late], atol=1e-3, rtol=1e-4)


def test_tanh_ftdob_tracks_a_constant_within_its_band():
    r = simulate(ob.FTDOB(KNOWN, 125.0, 100.0, 5.0), Constant(50.0), duration=0.5)
    assert abs(r.d_hat[-1] - 50.0) < 1e-3


@pytest.mark.parametrize('make', [
    lambda: ob.FTDOB(KNOWN, 40.0, 30.0, 2.0),
    lambda: ob.LDOB(KNOWN, 40.0),
    lambda: ob.ESO(KNOWN, 20.0),
])
def test_discretisation_converges_to_continuous_time(make):
    """The implicit-explicit step is first order: the error halves with the sample."""
    d = Sine(30.0, 2.0, 0.5)
    ref = simulate(make(), d, dt_ns=10_000, duration=0.5)  # 1e-5 s as the reference

    def err(dt_ns):
        r = simulate(make(), d, dt_ns=dt_ns, duration=0.5)
        stride = dt_ns // 10_000
        return np.max(np.abs(r.d_hat - ref.d_hat[::stride]))

    e1, e2 = err(400_000), err(200_000)
    assert e2 < e1 / 1.7, (e1, e2)  # first order: about 2x per halving


@pytest.mark.parametrize('kind', ['ftdob', 'ldob', 'eso', 'ftdob_sign', 'none'])
def test_bumpless_reset_outputs_the_given_estimate(kind):
    obs = ob.make_observer(kind, KNOWN, r1=8.0, r2=8.0, c=2.0, k=12.0, w=20.0)
    y = (1.0, -4.0)
    for d0 in (0.0, 3.3, -57.25, 1e3):
        obs.reset(y, d0)
        expected = 0.0 if kind == 'none' else d0
        if kind == 'none':
            assert obs.estimate == 0.0   # no observer: no estimate, whatever reset is given
        # the internal state is what produces d0 (not just the stored number)
        law = output_at(obs, y)
        if law is None:  # the sign law on its sliding set: any |d_hat| <= r2 is consistent
            assert abs(d0) <= obs.r2
        else:
            assert law == pytest.approx(expected, rel=1e-9, abs=1e-9)
    # and the next sample continues from there without a jump
    obs.reset(y, 25.0)
    after = obs.update((1.0 - 4e-3, -4.0), 0.0, 1e-3)
    if kind == 'none':
        assert after == 0.0
    else:  # (ftdob_sign too: d0 = 25 > r2, off its sliding set the step is as smooth)
        assert abs(after - 25.0) < 2.0


def test_first_update_after_reset_only_evaluates():
    obs = ob.LDOB(KNOWN, 10.0)
    assert obs.update((0.0, 2.0), 1.0, 1e-3) == pytest.approx(20.0)  # z = 0: d^ = k x2
    assert obs.state.tolist() == [0.0]


@pytest.mark.parametrize('make, name', [
    (lambda: ob.FTDOB(KNOWN, 0.0, 1.0, 1.0), 'r1'),
    (lambda: ob.FTDOB(KNOWN, 1.0, 0.0, 1.0), 'r2'),
    (lambda: ob.FTDOB(KNOWN, 1.0, -2.0, 1.0), 'r2'),
    (lambda: ob.FTDOB(KNOWN, 1.0, 1.0, 0.0), 'c'),
    (lambda: ob.LDOB(KNOWN, -1.0), 'k'),
    (lambda: ob.ESO(KNOWN, float('nan')), 'w'),
    (lambda: ob.make_observer('kalman', KNOWN), 'observer_type'),
    (lambda: ob.make_observer('ldob', KNOWN), 'gain'),
])
def test_invalid_gains_name_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()


@pytest.mark.parametrize('x, u, dt, name', [
    ((float('nan'), 0.0), 0.0, 1e-3, 'x'),
    ((0.0, float('inf')), 0.0, 1e-3, 'x'),
    ((0.0,), 0.0, 1e-3, 'x'),
    ((0.0, 0.0), float('nan'), 1e-3, 'u'),
    ((0.0, 0.0), 0.0, 0.0, 'dt'),
    ((0.0, 0.0), 0.0, -1e-3, 'dt'),
])
def test_bad_samples_are_refused_and_change_nothing(x, u, dt, name):
    obs = ob.FTDOB(KNOWN, 8.0, 8.0, 2.0)
    obs.update((0.0, 1.0), 0.0, 1e-3)
    before = (obs.state.tolist(), obs.estimate)
    with pytest.raises(ValueError, match=rf'^{name}\b'):
        obs.update(x, u, dt)
    assert (obs.state.tolist(), obs.estimate) == before


@pytest.mark.parametrize('kind', ['ftdob', 'ldob', 'eso'])
def test_a_late_start_is_forgotten(kind):
    """
    Two observers fed the same samples, one started later, agree from 3 s after its start.

    The samples are those of a closed-loop run, and the later observer starts fresh 0.25-2 s
    later: from 3 s after the later start they agree to 1e-8 rad/s^2 (after starting up to
    240 rad/s^2 apart). The fault test compares a restarted observer node with a replay
    that starts where the bag does, which may be after the node's start.
    """
    from ftdob_ros.core import builders
    from ftdob_ros.core.scenarios import get_scenario
    from ftdob_ros.core.simulator import observe
    scenario = get_scenario('dc_motor')
    dt = 0.002  # the fault test's 500 Hz
    sim = scenario.simulate(kind, dt=dt, duration=6.0)
    params = scenario.node_params(kind, dt=dt)['observer']

    def estimates(k0):
        observer = builders.build_observer(params)
        return np.array([observe(observer, sim.y[k], sim.effort[k], None if k == k0 else dt)
                         for k in range(k0, sim.t_ns.size)])
    first = estimates(0)
    assert np.array_equal(first, sim.d_hat)   # the same steps as the simulator's
    for k0 in (125, 500, 1000):
        late = estimates(k0)
        settled = np.arange(late.size) * dt >= 3.0
        assert np.abs(late - first[k0:])[settled].max() < 1e-8, (k0, late[0] - first[k0])
