"""Backstepping (10)-(23): closed form against general n, Lyapunov decrease, n = 3."""

import math

import numpy as np
import pytest

from ftdob_ros.core import models
from ftdob_ros.core import observers as ob
from ftdob_ros.core.backstepping import Backstepping
from ftdob_ros.core.plant import Plant
from ftdob_ros.core.profiles import Sine as SineD
from ftdob_ros.core.references import Sine
from ftdob_ros.core.references import SmoothStep
from ftdob_ros.core.simulator import run


def test_closed_form_equals_general_form_for_n2():
    nominal = models.dc_motor_nominal()
    closed = Backstepping(nominal, (8.5, 1.25))
    general = Backstepping(nominal, (8.5, 1.25), form='general')
    rng = np.random.default_rng(1)
    for _ in range(50):
        x = tuple(float(v) for v in rng.normal(0, 10, 2))
        ref = tuple(float(v) for v in rng.normal(0, 10, 3))
        d_hat = float(rng.normal(0, 10))
        expected = closed.command(x, ref, d_hat)
        assert general.command(x, ref, d_hat) == pytest.approx(expected, rel=1e-12, abs=1e-9)
        assert general.errors(x, ref) == pytest.approx(closed.errors(x, ref), rel=1e-12)


def test_closed_form_is_35():
    nominal = models.mechanical_nominal()
    c = Backstepping(nominal, (50.0, 25.0))
    x, ref, d_hat = (1.0, -2.0), (0.5, 3.0, -4.0), 7.0
    z1 = x[0] - ref[0]
    a1 = ref[1] - 50 * z1
    z2 = x[1] - a1
    da1 = ref[2] - 50 * (x[1] - ref[1])
    expected = (-d_hat + da1 + 8 * x[1] - 25 * z2 - z1) / 5
    assert c.command(x, ref, d_hat) == pytest.approx(expected)


def _perfect_loop(half_zn_term):
    """Nominal input gain exact, so d = f - f_n + d(t) does not depend on u."""
    actual = models.FrictionModel(5.0, 12.0, 0.0)
    nominal = models.FrictionModel(5.0, 8.0, 0.0)
    plant = Plant(actual, disturbance=SineD(20.0, 1.5), x0=(1.0, 0.0))
    ctrl = Backstepping(nominal, (5.0, 4.0), half_zn_term=half_zn_term)
    ref = Sine(2.0, 0.5)
    dt_ns = 100_000
    V, z1 = [], []
    for k in range(30000):
        t = k * 1e-4
        x = plant.x
        r = ref.evaluate(t, 2)
        d = plant.lumped_disturbance(x, 0.0, t, nominal)  # the perfect estimate
        V.append(ctrl.lyapunov(x, r))
        z1.append(ctrl.errors(x, r)[0])
        plant.step(ctrl.command(x, r, d), k * dt_ns, dt_ns)
    return np.array(V), np.array(z1)


@pytest.mark.parametrize('half_zn_term', [False, True])
def test_lyapunov_function_decreases_with_a_perfect_estimate(half_zn_term):
    V, z1 = _perfect_loop(half_zn_term)
    # (24) with d~ = 0: V' = -sum beta_i z_i^2 (- z_n^2/2) < 0. Sampled at 1e-4 s with the
    # input held, V decreases until it meets the floor the zero-order hold leaves (z ~ 5e-4
    # here, proportional to the sample).
    above_floor = V[:-1] > 1e-4
    assert above_floor[:1000].all()
    assert (np.diff(V)[above_floor] < 0.0).all()
    assert np.max(np.abs(z1[-5000:])) < 1e-3 * abs(z1[0])


def test_third_order_chain_tracks_with_general_n_and_ftdob():
    def f_actual(x):
        return -2.0 * x[2] - 1.5 * x[1] + 0.5 * math.sin(x[0])

    def f_nominal(x):
        return -2.0 * x[2]

    actual = models.ChainModel(3, f_actual, lambda x: 2.4)
    nominal = models.ChainModel(3, f_nominal, lambda x: 2.0)
    betas = (6.0, 6.0, 6.0)
    ref = Sine(1.0, 0.4)
    results = {}
    for kind in ('ftdob', 'none'):
        plant = Plant(actual, disturbance=SineD(3.0, 0.7, 0.2))
        obs = ob.make_observer(kind, nominal, r1=40.0, r2=20.0, c=5.0)
        res = run(plant=plant, nominal=nominal, observer=obs, dt_ns=500_000, steps=20000,
                  controller=Backstepping(nominal, betas), reference=ref)
        late = res.t > 8.0
        results[kind] = float(np.max(np.abs(res.e[late])))
    assert results['ftdob'] < 5e-3
    assert results['ftdob'] < 0.05 * results['none']


@pytest.mark.parametrize('make, name', [
    (lambda: Backstepping(models.mechanical_nominal(), (0.0, 1.0)), 'beta1'),
    (lambda: Backstepping(models.mechanical_nominal(), (1.0, -1.0)), 'beta2'),
    (lambda: Backstepping(models.mechanical_nominal(), (1.0,)), 'betas'),
    (lambda: Backstepping(models.mechanical_nominal(), (1.0, 1.0), u_limit=-2.0), 'u_limit'),
    (lambda: Backstepping(models.ChainModel(3, lambda x: 0.0, lambda x: 1.0), (1, 1, 1),
                          form='closed'), 'closed form'),
])
def test_invalid_controller_arguments(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_command_refuses_bad_input():
    c = Backstepping(models.mechanical_nominal(), (1.0, 1.0))
    with pytest.raises(ValueError, match=r'^x\['):
        c.command((float('nan'), 0.0), (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match='d_hat'):
        c.command((0.0, 0.0), (0.0, 0.0, 0.0), float('inf'))
    with pytest.raises(ValueError, match='order'):
        c.command((0.0, 0.0), (0.0, 0.0), 0.0)
    zero_gain = models.ChainModel(2, lambda x: 0.0, lambda x: 0.0)
    with pytest.raises(ValueError, match='g\\(x\\)'):
        Backstepping(zero_gain, (1.0, 1.0)).command((0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


def test_reference_of_too_low_order_is_refused_before_running():
    chain = models.ChainModel(3, lambda x: 0.0, lambda x: 1.0)
    with pytest.raises(ValueError, match='order 3'):
        run(plant=Plant(chain), nominal=chain, observer=ob.NoObserver(chain), dt_ns=1_000_000,
            steps=10, controller=Backstepping(chain, (1.0, 1.0, 1.0)),
            reference=SmoothStep(1.0))


def test_output_limit():
    c = Backstepping(models.mechanical_nominal(), (50.0, 25.0), u_limit=24.0)
    assert abs(c.command((0.0, 0.0), (100.0, 0.0, 0.0), 0.0)) == 24.0
