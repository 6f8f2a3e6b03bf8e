"""Plant models (31)/(36), the lumped disturbance (32), RK4 and the encoder."""

import math

import numpy as np
import pytest

from ftdob_ros.core import models
from ftdob_ros.core.plant import Encoder
from ftdob_ros.core.plant import Plant
from ftdob_ros.core.profiles import Constant
from ftdob_ros.core.profiles import Sine


def test_dc_motor_theta_from_physical_parameters():
    m = models.DCMotorParameters().model()
    assert (m.theta1, m.theta2, m.theta3) == pytest.approx((3.0, 3.6, 2.0))
    # (36): x2' = theta1 u - theta2 x2 - theta3 tanh(500 x2)
    x = (0.0, 0.01)
    assert m.f(x) + m.g(x) * 2.0 == pytest.approx(3.0 * 2.0 - 3.6 * 0.01 - 2.0 * math.tanh(5.0))


def test_lumped_disturbance_is_32():
    actual, nominal = models.mechanical_actual(), models.mechanical_nominal()
    plant = Plant(actual, disturbance=Sine(100.0, 1.0, -math.pi / 3))
    x, u, t = (0.3, -2.0), 1.7, 0.4
    d = plant.lumped_disturbance(x, u, t, nominal)
    # d_l = theta~1 u - theta~2 x2 - theta3 Sf(x2) + d(t)
    expected = (10 - 5) * u - (15 - 8) * x[1] - 5 * math.copysign(1, x[1]) \
        + 100 * math.sin(2 * math.pi * t - math.pi / 3)
    assert d == pytest.approx(expected)
    # it is exactly what makes the nominal model reproduce the actual derivative
    assert nominal.f(x) + nominal.g(x) * u + d == pytest.approx(plant.derivative(x, u, t)[1])


def test_rk4_matches_the_exact_linear_solution():
    # x2' = theta1 u - theta2 x2 with constant u: x2(t) = (theta1 u / theta2)(1 - e^{-theta2 t})
    model = models.FrictionModel(2.0, 4.0, 0.0)
    plant = Plant(model, substeps=4)
    dt_ns = 10_000_000
    for k in range(100):
        plant.step(1.5, k * dt_ns, dt_ns)
    t = 1.0
    x2 = 0.75 * (1 - math.exp(-4 * t))
    x1 = 0.75 * (t - (1 - math.exp(-4 * t)) / 4)
    assert plant.x == pytest.approx((x1, x2), rel=1e-8)


def test_general_chain_plant_and_batch_components():
    chain = models.ChainModel(3, lambda x: -x[2], lambda x: 1.0)
    p = Plant(chain, disturbance=Constant(1.0))
    p.step(0.0, 0, 1_000_000)
    assert len(p.x) == 3 and p.x[2] > 0
    batch = Plant(models.FrictionModel(np.array([1.0, 2.0]), 0.0, 0.0),
                  x0=(np.zeros(2), np.zeros(2)))
    batch.step(1.0, 0, 1_000_000)
    assert batch.x[1] == pytest.approx([1e-3, 2e-3])


def test_saturation():
    p = Plant(models.mechanical_actual(), input_limit=12.0)
    assert p.saturate(20.0) == 12.0 and p.saturate(-20.0) == -12.0 and p.saturate(3.0) == 3.0
    assert Plant(models.mechanical_actual()).saturate(1e6) == 1e6


def test_encoder_quantises_and_differences():
    enc = Encoder(20000)
    q = 2 * math.pi / 20000
    y0 = enc.measure((10.5 * q, 123.0), 1e-3)
    assert y0 == (10 * q, 0.0)
    y1 = enc.measure((13.2 * q, 123.0), 1e-3)
    assert y1[0] == pytest.approx(13 * q) and y1[1] == pytest.approx(3 * q / 1e-3)
    assert Encoder(0).measure((0.123, 4.0), 1e-3) == (0.123, 4.0)


@pytest.mark.parametrize('make, name', [
    (lambda: models.FrictionModel(0.0, 1.0, 1.0), 'theta1'),
    (lambda: models.FrictionModel(1.0, -1.0, 1.0), 'theta2'),
    (lambda: models.FrictionModel(1.0, 1.0, float('nan')), 'theta3'),
    (lambda: models.DCMotorParameters(J=0.0), 'J'),
    (lambda: models.Coulomb('tanh', -1.0), 'coulomb_slope'),
    (lambda: models.Coulomb('cubic'), 'coulomb'),
    (lambda: Plant(models.mechanical_actual(), substeps=0), 'substeps'),
    (lambda: Plant(models.mechanical_actual(), x0=(0.0, float('inf'))), 'x0'),
    (lambda: Plant(models.mechanical_actual(), input_limit=-1.0), 'input_limit'),
    (lambda: Encoder(-5), 'counts_per_rev'),
    (lambda: models.ChainModel(0, None, None), 'n'),
])
def test_invalid_arguments_name_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()
