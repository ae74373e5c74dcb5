"""Quintic segments from boundary position, velocity, acceleration and duration (§4.3)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.quintic import evaluate_quintic, evaluate_spline, quintic_coefficients

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 4).flatmap(
        lambda S: st.tuples(
            arrays(float, (6, S, 3), elements=finite),
            arrays(float, (S,), elements=st.floats(0.05, 5.0)),
        )
    )
)
def test_segments_meet_their_boundary_conditions(case):
    (x0, v0, a0, x1, v1, a1), T = case
    c = quintic_coefficients(x0, v0, a0, x1, v1, a1, T)
    S = len(T)
    assert c.shape == (S, 6, 3)
    start = evaluate_quintic(c, np.arange(S), np.zeros(S))
    end = evaluate_quintic(c, np.arange(S), T)
    scale = 1.0 + np.max(np.abs([x0, v0, a0, x1, v1, a1]))
    for got, want in zip(start, (x0, v0, a0)):
        np.testing.assert_allclose(got, want, atol=1e-9 * scale)
    for got, want, power in zip(end, (x1, v1, a1), (0, 1, 2)):
        tolerance = 1e-8 * scale * (1.0 + 1.0 / T.min() ** (power + 2))
        np.testing.assert_allclose(got, want, atol=tolerance)


def test_a_quintic_reproduces_a_quintic_exactly():
    rng = np.random.default_rng(0)
    truth = rng.normal(size=(6, 2))  # coefficients of τ^0..τ^5, two dimensions
    T = 1.7
    powers = np.arange(6)

    def at(tau, derivative):
        factor = {0: np.ones(6), 1: powers.astype(float), 2: (powers * (powers - 1)).astype(float)}[derivative]
        exponents = np.maximum(powers - derivative, 0)
        return (factor * tau**exponents) @ truth

    bounds = [at(tau, k)[None] for tau in (0.0, T) for k in (0, 1, 2)]
    c = quintic_coefficients(*bounds, np.array([T]))
    np.testing.assert_allclose(c[0], truth, atol=1e-12)
    tau = np.linspace(0, T, 50)
    x, v, a = evaluate_quintic(c, np.zeros(50, dtype=int), tau)
    np.testing.assert_allclose(x, np.array([at(s, 0) for s in tau]), atol=1e-12)
    np.testing.assert_allclose(v, np.array([at(s, 1) for s in tau]), atol=1e-11)
    np.testing.assert_allclose(a, np.array([at(s, 2) for s in tau]), atol=1e-10)


def test_rest_to_rest_is_the_minimum_jerk_straight_line():
    x0, x1 = np.array([[0.0, 1.0, 2.0]]), np.array([[3.0, -1.0, 2.5]])
    zero = np.zeros((1, 3))
    c = quintic_coefficients(x0, zero, zero, x1, zero, zero, np.array([2.0]))
    tau = np.linspace(0.0, 2.0, 101)
    x, _, _ = evaluate_quintic(c, np.zeros(101, dtype=int), tau)
    s = tau / 2.0
    fraction = 10 * s**3 - 15 * s**4 + 6 * s**5
    np.testing.assert_allclose(x, x0 + fraction[:, None] * (x1 - x0), atol=1e-12)


def test_velocity_and_acceleration_are_the_derivatives_of_position():
    rng = np.random.default_rng(1)
    c = quintic_coefficients(*rng.normal(size=(6, 1, 2)), np.array([1.3]))
    tau = np.linspace(0.1, 1.2, 23)
    h = 1e-5
    seg = np.zeros(tau.size, dtype=int)
    x_plus, v_plus, _ = evaluate_quintic(c, seg, tau + h)
    x_minus, v_minus, _ = evaluate_quintic(c, seg, tau - h)
    _, v, a = evaluate_quintic(c, seg, tau)
    np.testing.assert_allclose((x_plus - x_minus) / (2 * h), v, atol=1e-6)
    np.testing.assert_allclose((v_plus - v_minus) / (2 * h), a, atol=1e-5)


def test_a_spline_of_segments_with_shared_knots_is_c2_at_the_knots():
    rng = np.random.default_rng(2)
    knots_x, knots_v, knots_a = rng.normal(size=(3, 4, 2))
    durations = np.array([0.5, 1.0, 0.7])
    c = quintic_coefficients(knots_x[:-1], knots_v[:-1], knots_a[:-1], knots_x[1:], knots_v[1:], knots_a[1:], durations)
    knot_times = np.concatenate([[0.0], np.cumsum(durations)])
    for k in (1, 2):
        left = evaluate_quintic(c, np.array([k - 1]), durations[k - 1 : k])
        right = evaluate_quintic(c, np.array([k]), np.zeros(1))
        for l_part, r_part in zip(left, right):
            np.testing.assert_allclose(l_part, r_part, atol=1e-9)
    x, _, _ = evaluate_spline(knot_times, c, knot_times)
    np.testing.assert_allclose(x, knots_x, atol=1e-9)


def test_evaluate_spline_picks_the_segment_of_each_time():
    c = np.zeros((2, 6, 1))
    c[0, 0, 0], c[1, 0, 0] = 1.0, 2.0  # constant 1 on [0, 1), 2 on [1, 3]
    x, _, _ = evaluate_spline(np.array([0.0, 1.0, 3.0]), c, np.array([-0.5, 0.0, 0.99, 1.0, 2.5, 3.0, 4.0]))
    np.testing.assert_array_equal(x[:, 0], [1, 1, 1, 2, 2, 2, 2])


@pytest.mark.parametrize("duration", [0.0, -1.0, np.nan])
def test_a_duration_that_is_not_positive_is_rejected(duration):
    zero = np.zeros((1, 2))
    with pytest.raises(ValueError, match="duration: segment 0"):
        quintic_coefficients(zero, zero, zero, zero, zero, zero, np.array([duration]))


def test_wrong_shapes_are_rejected():
    with pytest.raises(ValueError, match="v0"):
        quintic_coefficients(np.zeros((2, 3)), np.zeros((3, 3)), 0, 0, 0, 0, np.ones(2))
    with pytest.raises(ValueError, match="duration"):
        quintic_coefficients(np.zeros((2, 3)), 0, 0, 0, 0, 0, np.ones(3))
    with pytest.raises(ValueError, match="coefficients"):
        evaluate_quintic(np.zeros((2, 5, 3)), np.zeros(1, dtype=int), np.zeros(1))
