"""Trajectory → keyframe conversion (§4.1)."""

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from klfd.conversion import (
    conversion_derivatives,
    demonstration_to_keyframes,
    reproduce_through,
    trajectory_to_keyframes,
)
from klfd.demonstration import Demonstration
from klfd.learning import LearningConfig


def _keyframes(demo, config=None):
    """``demonstration_to_keyframes`` with the parameters of ``config`` (default ``LearningConfig()``)."""
    config = LearningConfig() if config is None else config
    return demonstration_to_keyframes(demo, config.threshold, config.weight_vector(demo.n_dims), config.cutoff_hz,
                                      config.quaternion_start)


def _reproduce(demo, indices):
    """``reproduce_through`` with the derivatives the conversion uses by default."""
    config = LearningConfig()
    return reproduce_through(demo, indices, *conversion_derivatives(demo, config.cutoff_hz, config.quaternion_start))


def _weighted_max_error(demo, indices, weights=None):
    reproduction = _reproduce(demo, indices)
    w = np.ones(demo.n_dims) if weights is None else np.asarray(weights)
    return float(np.max(np.linalg.norm((reproduction.x - demo.x) * w, axis=1)))


def _wavy(n, seed=0, noise=0.0, rate=240.0, d=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    frequencies = rng.uniform(0.05, 0.6, size=(3, d))
    phases = rng.uniform(0, 2 * np.pi, size=(3, d))
    x = sum(0.2 * np.sin(2 * np.pi * frequencies[i] * t[:, None] + phases[i]) for i in range(3))
    return t, x + rng.normal(scale=noise, size=x.shape)


def test_a_straight_line_at_constant_speed_converts_to_its_two_end_points():
    t = np.arange(480) / 240.0
    x = np.array([0.1, 0.2, 0.3]) + np.outer(t, [0.05, -0.02, 0.01])
    sequence, trace = _keyframes(Demonstration(t, x), LearningConfig(threshold=1e-6))
    np.testing.assert_array_equal(sequence.sample_index, [0, 479])
    assert trace.n_iterations == 0 and trace.max_errors[-1] < 1e-9
    np.testing.assert_allclose(sequence.velocity, [[0.05, -0.02, 0.01]] * 2, atol=1e-9)


def test_a_rest_to_rest_straight_line_converts_to_its_two_end_points():
    t = np.arange(720) / 240.0
    s = t / t[-1]
    fraction = 10 * s**3 - 15 * s**4 + 6 * s**5
    x = np.outer(fraction, [0.3, -0.1])  # 0.32 long
    # The 2 Hz filter smears the start and end accelerations (about 0.03 instead
    # of 0), which bends the two-keyframe reproduction by about 3e-3.
    sequence, _ = _keyframes(Demonstration(t, x), LearningConfig(threshold=5e-3))
    np.testing.assert_array_equal(sequence.sample_index, [0, 719])


def test_a_quintic_with_its_own_derivatives_is_reproduced_exactly_by_two_keyframes():
    t = np.linspace(0.0, 2.0, 301)
    c = np.array([[0.1, -0.3], [0.5, 0.2], [-0.4, 0.1], [0.3, 0.2], [-0.2, 0.05], [0.04, -0.03]])
    powers = np.arange(6)
    x = (t[:, None] ** powers) @ c
    v = (powers[1:] * t[:, None] ** (powers[1:] - 1)) @ c[1:]
    a = (powers[2:] * (powers[2:] - 1) * t[:, None] ** (powers[2:] - 2)) @ c[2:]
    demo = Demonstration(t, x, velocity=v, acceleration=a)
    sequence, trace = _keyframes(demo, LearningConfig(threshold=1e-9))
    np.testing.assert_array_equal(sequence.sample_index, [0, 300])
    assert trace.max_errors[0] < 1e-12
    np.testing.assert_allclose(_reproduce(demo, [0, 300]).x, x, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 400), st.integers(0, 1000), st.floats(1e-4, 0.2), st.floats(0.0, 0.01))
def test_conversion_always_ends_under_its_threshold(n, seed, threshold, noise):
    t, x = _wavy(n, seed, noise)
    demo = Demonstration(t, x)
    sequence, trace = _keyframes(demo, LearningConfig(threshold=threshold))
    assert trace.max_errors[-1] <= threshold
    assert np.all(trace.max_errors[:-1] > threshold)
    assert _weighted_max_error(demo, sequence.sample_index) <= threshold
    assert sequence.sample_index[0] == 0 and sequence.sample_index[-1] == n - 1


def test_every_step_of_the_trace_can_be_reproduced_with_its_error():
    t, x = _wavy(600, seed=3, noise=1e-3)
    demo = Demonstration(t, x)
    _, trace = _keyframes(demo, LearningConfig(threshold=2e-3))
    assert trace.n_iterations >= 3
    for iteration, (indices, error) in enumerate(trace.iterations):
        assert len(indices) == 2 + iteration
        assert _weighted_max_error(demo, indices) == pytest.approx(error, rel=1e-12, abs=1e-15)
    assert trace.added_indices[0] not in (0, 599)


def test_the_added_sample_is_the_worst_one():
    t, x = _wavy(300, seed=4)
    demo = Demonstration(t, x)
    _, trace = _keyframes(demo, LearningConfig(threshold=1e-3))
    first = _reproduce(demo, trace.indices_at(0))
    assert trace.added_indices[0] == int(np.argmax(np.linalg.norm(first.x - demo.x, axis=1)))


def test_weights_scale_the_error_and_a_zero_weight_ignores_a_dimension():
    rng = np.random.default_rng(5)
    t = np.arange(480) / 240.0
    x = np.column_stack([0.1 * t, 0.05 * np.sin(40 * t) + rng.normal(scale=0.01, size=480)])
    sequence, _ = _keyframes(Demonstration(t, x), LearningConfig(threshold=1e-4, weights=(1.0, 0.0)))
    assert sequence.n_keyframes == 2
    trace_1 = trajectory_to_keyframes(t, x, np.zeros_like(x), np.zeros_like(x), 1e-3, weights=[1.0, 1.0])
    trace_3 = trajectory_to_keyframes(t, x, np.zeros_like(x), np.zeros_like(x), 3e-3, weights=[3.0, 3.0])
    np.testing.assert_array_equal(trace_1.final_indices, trace_3.final_indices)
    np.testing.assert_allclose(trace_3.max_errors, 3.0 * trace_1.max_errors)


def _hybrid():
    # marked, 100 trajectory samples, marked, one unmarked sample, marked, 80 trajectory samples
    rng = np.random.default_rng(6)
    n = 1 + 100 + 1 + 1 + 1 + 80
    t = np.cumsum(rng.uniform(0.003, 0.005, n))
    x = np.column_stack([np.sin(3 * t), np.cos(2 * t), t]) + rng.normal(scale=1e-4, size=(n, 3))
    keyframe = np.zeros(n, dtype=bool)
    keyframe[[0, 101, 103]] = True
    return Demonstration(t, x, keyframe=keyframe)


def test_hybrid_demos_keep_marked_keyframes_and_convert_each_segment():
    demo = _hybrid()
    sequence, trace = _keyframes(demo, LearningConfig(threshold=1e-3))
    index = list(sequence.sample_index)
    for kept in (0, 1, 100, 101, 102, 103, 104, 183):
        assert kept in index
    for fixed in (0, 101, 102, 103):  # marked keyframes and the one-sample segment
        position = index.index(fixed)
        assert not sequence.from_trajectory[position]
        np.testing.assert_array_equal(sequence.velocity[position], 0.0)
        np.testing.assert_array_equal(sequence.acceleration[position], 0.0)
        np.testing.assert_array_equal(sequence.x[position], demo.x[fixed])
    in_segment = [(1 <= i <= 100) or (104 <= i <= 183) for i in index]
    np.testing.assert_array_equal(sequence.from_trajectory, in_segment)
    both_in_one_segment = [
        (1 <= a <= 100 and 1 <= b <= 100) or (104 <= a <= 183 and 104 <= b <= 183)
        for a, b in zip(index[:-1], index[1:])
    ]
    np.testing.assert_array_equal(sequence.timed_interval, both_in_one_segment)
    assert trace.max_errors[-1] <= 1e-3
    assert _weighted_max_error(demo, index) <= 1e-3


def test_a_keyframe_demo_is_its_keyframes_with_zero_velocity():
    t = np.array([0.0, 2.0, 5.0])
    x = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]])
    sequence, trace = _keyframes(Demonstration(t, x, keyframe=np.ones(3, bool)))
    np.testing.assert_array_equal(sequence.x, x)
    np.testing.assert_array_equal(sequence.velocity, 0.0)
    assert not sequence.from_trajectory.any() and not sequence.timed_interval.any()
    assert trace.n_iterations == 0 and trace.max_errors.tolist() == [0.0]


def test_measured_derivatives_are_used_where_the_demo_carries_them():
    t, x = _wavy(200, seed=7)
    v = np.full_like(x, 0.25)
    sequence, _ = _keyframes(Demonstration(t, x, velocity=v, acceleration=np.zeros_like(x)))
    np.testing.assert_array_equal(sequence.velocity, 0.25)


def test_cost_grows_about_linearly_with_trajectory_length():
    def seconds(n):
        t = np.linspace(0.0, 10.0, n)
        x = np.column_stack([np.sin(t), np.cos(0.7 * t), 0.3 * np.sin(1.3 * t)])
        demo = Demonstration(t, x, velocity=np.gradient(x, t, axis=0), acceleration=np.zeros_like(x))
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            sequence, _ = _keyframes(demo, LearningConfig(threshold=1e-3))
            best = min(best, time.perf_counter() - start)
        return best, sequence.n_keyframes

    short, k_short = seconds(2_000)
    long, k_long = seconds(32_000)
    assert abs(k_long - k_short) <= 2  # same curve, same keyframes: only the sample count changes
    assert long / short < 40  # 16× the samples; quadratic growth would be ~256×


def test_bad_arguments_are_rejected():
    t, x = _wavy(10)
    with pytest.raises(ValueError, match="threshold"):
        trajectory_to_keyframes(t, x, x, x, -1.0)
    with pytest.raises(ValueError, match="weights"):
        trajectory_to_keyframes(t, x, x, x, 0.1, weights=[1.0, 1.0])
    with pytest.raises(ValueError, match="velocity"):
        trajectory_to_keyframes(t, x, x[:5], x, 0.1)
    _, trace = _keyframes(Demonstration(t, x))
    with pytest.raises(ValueError, match="iteration"):
        trace.indices_at(trace.n_iterations + 1)
    with pytest.raises(ValueError, match="indices"):
        _reproduce(Demonstration(t, x), [1, 9])
