"""Covariance-aware reproduction (§4.3.1, ``klfd.covariance_reproduction``):
exact through zero-variance clusters, close to tight ones, loose at wide
ones; selectable through ``LearningConfig.reproduction``."""

from __future__ import annotations

import numpy as np
import pytest

from klfd.covariance_reproduction import covariance_aware_knots, jerk_forms
from klfd.demonstration import Demonstration
from klfd.learning import LearningConfig, learn
from klfd.quintic import evaluate_quintic, quintic_coefficients
from klfd.spd.model import SPD

MEANS = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, -1.0], [3.0, 1.5], [4.0, 0.0]])


def _spd(variances, metadata=None):
    covariances = np.stack([np.eye(2) * v for v in variances])
    zeros = np.zeros_like(MEANS)
    return SPD(means=MEANS, covariances=covariances, velocities=zeros, accelerations=zeros, durations=np.ones(4),
               member_counts=np.ones(5, dtype=int), metadata=metadata or {})


def _position_at(spd: SPD, t: float) -> np.ndarray:
    x, _, _ = spd.evaluate(np.array([t]))
    return x[0]


def test_jerk_forms_integrate_the_squared_jerk_of_the_quintic():
    rng = np.random.default_rng(0)
    ends = rng.normal(size=6)
    T = 1.7
    form = jerk_forms(np.array([T]))[0]
    c = quintic_coefficients(*(np.array([[value]]) for value in ends), np.array([T]))[0, :, 0]
    tau = np.linspace(0.0, T, 20001)
    jerk = 6 * c[3] + 24 * c[4] * tau + 60 * c[5] * tau**2
    integral = np.sum((jerk[1:] ** 2 + jerk[:-1] ** 2) / 2 * np.diff(tau))
    assert abs(ends @ form @ ends - integral) < 1e-6 * integral


def test_a_zero_variance_cluster_is_passed_exactly_and_a_wide_one_loosely():
    rho = 1e-3  # the mechanism at a jerk weight where a wide cluster is left visibly (the default is smaller)
    spd = _spd([1e-2, 1e-2, 0.0, 1.0, 1e-2],
               metadata={"config": {"reproduction": "covariance", "covariance_jerk_weight": rho}})
    knots, _, _ = covariance_aware_knots(spd, rho)
    covariance_spd_path = spd.reproduce(rate_hz=100.0)  # knot times are on the 100 Hz grid
    at_zero_variance = covariance_spd_path.x[200]
    assert np.max(np.abs(at_zero_variance - MEANS[2])) < 1e-9
    assert np.max(np.abs(knots[2] - MEANS[2])) < 1e-9
    deviation = np.linalg.norm(knots - MEANS, axis=1)
    assert deviation[3] > 10 * deviation[1]  # the wide cluster (variance 1) is left far more than a tight one
    assert deviation[3] > 0.05


def test_a_learned_skill_of_identical_demonstrations_with_tiny_regularisation_passes_every_mean_exactly():
    keyframes = np.array([[0.0, 0.0], [10.0, 5.0], [20.0, -3.0], [25.0, 10.0]])
    demos = [Demonstration(np.arange(4.0), keyframes, keyframe=np.ones(4, bool)) for _ in range(3)]
    config = LearningConfig(threshold=1.0, covariance_regularization=1e-15, reproduction="covariance")
    spd = learn(demos, config)
    knots, _, _ = covariance_aware_knots(spd)
    assert np.max(np.abs(knots - spd.means)) < 1e-9
    path = spd.reproduce()
    for k, t in enumerate(spd.knot_times):
        nearest = int(np.argmin(np.abs(path.t - t)))
        if abs(path.t[nearest] - t) < 1e-12:
            assert np.max(np.abs(path.x[nearest] - spd.means[k])) < 1e-9


def test_the_covariance_path_has_less_jerk_than_the_quintics_when_clusters_are_wide():
    spd = _spd([0.2] * 5)
    quintic = spd.reproduce(method="quintic")
    covariance = spd.reproduce(method="covariance")

    def jerk(path) -> float:
        return float(np.sum(np.gradient(path.acceleration, path.t, axis=0) ** 2))

    assert jerk(covariance) < 0.9 * jerk(quintic)
    assert covariance.t.shape == quintic.t.shape


def test_tight_clusters_make_it_the_quintics_path_with_free_knot_velocities():
    spd = _spd([1e-10] * 5)
    knots, velocities, _ = covariance_aware_knots(spd)
    assert np.max(np.abs(knots - MEANS)) < 1e-6
    assert np.max(np.abs(velocities[1:-1])) > 0.1  # interior knots are passed moving, not stopped


def test_reproduction_method_is_checked():
    with pytest.raises(ValueError, match="LearningConfig.reproduction"):
        LearningConfig(reproduction="spline")
    with pytest.raises(ValueError, match="method"):
        _spd([1.0] * 5).reproduce(method="spline")
    with pytest.raises(ValueError, match="covariance_jerk_weight"):
        LearningConfig(covariance_jerk_weight=0.0)


def test_segment_end_states_of_the_knots_join_with_c2_continuity():
    spd = _spd([1e-2, 0.5, 1e-3, 0.5, 1e-2])
    knots, velocities, accelerations = covariance_aware_knots(spd)
    coefficients = quintic_coefficients(knots[:-1], velocities[:-1], accelerations[:-1], knots[1:], velocities[1:],
                                        accelerations[1:], spd.durations)
    end = evaluate_quintic(coefficients, np.arange(4), spd.durations)
    start = evaluate_quintic(coefficients, np.arange(4), np.zeros(4))
    for derivative in range(3):
        np.testing.assert_allclose(end[derivative][:-1], start[derivative][1:], atol=1e-9)
