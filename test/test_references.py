"""References: analytic derivatives against finite differences, order checks."""

import math

import pytest

from ftdob_ros.core import references as rf

CASES = [
    (rf.Sine(100.0, 1.0, math.pi / 18, 3.0), 4, [0.1, 0.37, 1.9]),
    (rf.SmoothStep(2.0, 0.5, 1.5, -1.0), 2, [0.6, 1.0, 1.7]),
    (rf.SmoothSquare(1.5, 0.5, 0.2, 0.5), 2, [0.05, 0.13, 1.07, 1.5]),
    (rf.Chirp(2.0, 0.5, 3.0, 4.0, 0.3, 1.0), 3, [0.2, 1.1, 3.3]),
    (rf.Constant(4.0), 3, [0.0, 2.0]),
]


@pytest.mark.parametrize('ref, order, times', CASES)
def test_each_derivative_matches_finite_differences(ref, order, times):
    h = 1e-5
    for t in times:
        vals = ref.evaluate(t, order)
        assert len(vals) == order + 1
        for k in range(order):
            lo = ref.evaluate(t - h, order)[k]
            hi = ref.evaluate(t + h, order)[k]
            fd = (hi - lo) / (2 * h)
            scale = max(1.0, abs(vals[k + 1]))
            assert vals[k + 1] == pytest.approx(fd, abs=1e-4 * scale), (type(ref), t, k)


def test_smooth_step_ends_and_square_levels():
    s = rf.SmoothStep(2.0, 1.0, 0.5)
    assert s.evaluate(0.0, 2) == (0.0, 0.0, 0.0)
    assert s.evaluate(2.0, 2) == (2.0, 0.0, 0.0)
    sq = rf.SmoothSquare(1.0, 1.0, 0.1)
    assert sq.evaluate(0.3, 0)[0] == pytest.approx(1.0)
    assert sq.evaluate(0.8, 0)[0] == pytest.approx(-1.0)


def test_too_high_order_is_refused_with_the_order_named():
    with pytest.raises(ValueError, match='order 3'):
        rf.SmoothStep(1.0).evaluate(0.0, 3)
    with pytest.raises(ValueError, match='non-negative'):
        rf.Sine(1.0, 1.0).evaluate(0.0, -1)


@pytest.mark.parametrize('kind, kwargs, name', [
    ('sine', {'amplitude': 1.0, 'frequency': -1.0}, 'frequency'),
    ('smooth_step', {'amplitude': 1.0, 'rise_time': 0.0}, 'rise_time'),
    ('smooth_square', {'amplitude': 1.0, 'frequency': 1.0, 'rise_time': 0.9}, 'rise_time'),
    ('chirp', {'amplitude': 1.0, 'f0': 1.0, 'f1': 2.0, 'duration': -1.0}, 'duration'),
    ('nope', {}, 'reference type'),
])
def test_invalid_reference_arguments(kind, kwargs, name):
    with pytest.raises(ValueError, match=name):
        rf.make_reference(kind, **kwargs)


def test_at_stamps_takes_the_own_point_else_advances_the_latest_earlier_one():
    # points at 1 s and 2 s: (x1d, x1d', x1d'')
    stamps = [1_000_000_000, 2_000_000_000]
    points = [(1.0, 2.0, 4.0), (10.0, -1.0, 0.0)]
    t = [500_000_000, 1_000_000_000, 1_500_000_000, 2_000_000_000, 2_250_000_000]
    x1d, exact = rf.at_stamps(t, stamps, points)
    assert exact.tolist() == [False, True, False, True, False]
    # before the first point: the first one (h = -0.5 s); own stamps: exact;
    # in between: 1 + 2 h + 2 h^2 at h = 0.5; after the last: 10 - h at h = 0.25
    assert x1d.tolist() == [1.0 - 1.0 + 0.5, 1.0, 1.0 + 1.0 + 0.5, 10.0, 9.75]
