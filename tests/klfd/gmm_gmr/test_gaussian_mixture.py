"""EM for full-covariance Gaussian mixtures (klfd.gmm_gmr.gaussian_mixture), the
density model of the GMM+GMR baseline (paper §6)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture

from klfd.gmm_gmr.gaussian_mixture import (
    fit_gaussian_mixture,
    kmeans_labels,
    mixture_log_likelihood,
    time_slice_labels,
)


def separated_blobs(seed: int = 0, per_blob: int = 200) -> np.ndarray:
    """Three well-separated 3-D Gaussian blobs with distinct full covariances, (600, 3)."""
    rng = np.random.default_rng(seed)
    centres = np.array([[0.0, 0.0, 0.0], [12.0, 0.0, 3.0], [0.0, 14.0, -6.0]])
    blobs = []
    for k, centre in enumerate(centres):
        mixing = rng.normal(size=(3, 3)) * 0.6 + np.eye(3) * (0.5 + 0.3 * k)
        blobs.append(centre + rng.normal(size=(per_blob, 3)) @ mixing)
    return np.concatenate(blobs)


def trajectory_data(seed: int = 0) -> np.ndarray:
    """(t, x) samples of three noisy copies of a 2-D curve, shape (300, 3)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, 100)
    rows = [np.column_stack((t, np.cos(np.pi * t), np.sin(2 * t))) for _ in range(3)]
    data = np.concatenate(rows)
    data[:, 1:] += rng.normal(0.0, 0.05, (data.shape[0], 2))
    return data


def sorted_by_first_coordinate(means: np.ndarray, *others: np.ndarray):
    order = np.lexsort(means.T[::-1])
    return (means[order],) + tuple(o[order] for o in others)


@pytest.mark.parametrize("init", ["kmeans", "time"])
def test_em_log_likelihood_never_decreases(init):
    # Without regularisation each M-step is the exact maximiser, so EM's
    # log-likelihood cannot fall (up to rounding).
    fit = fit_gaussian_mixture(trajectory_data(), 6, seed=3, init=init, tol=0.0, max_iter=60, reg_covar=0.0)
    steps = np.diff(fit.log_likelihoods)
    assert fit.n_iter == 60 and fit.log_likelihoods.shape == (61,)
    assert steps.min() >= -1e-12
    assert fit.log_likelihoods[-1] > fit.log_likelihoods[0] + 0.01  # EM did improve on its start


def test_regularised_em_dips_by_no_more_than_the_regularisation():
    # reg_covar on the diagonal makes the M-step inexact; near convergence
    # the log-likelihood may fall, but only by amounts far below reg_covar.
    fit = fit_gaussian_mixture(trajectory_data(), 6, seed=3, tol=0.0, max_iter=60, reg_covar=1e-6)
    assert np.diff(fit.log_likelihoods).min() >= -1e-6
    assert fit.log_likelihoods[-1] > fit.log_likelihoods[0] + 0.01


def test_reported_log_likelihood_is_that_of_the_returned_parameters():
    data = trajectory_data(1)
    fit = fit_gaussian_mixture(data, 4, seed=0)
    by_hand = np.log(
        sum(p * multivariate_normal(m, c).pdf(data) for p, m, c in zip(fit.priors, fit.means, fit.covariances))
    ).mean()
    assert fit.log_likelihood == pytest.approx(by_hand, rel=1e-10, abs=1e-10)
    assert mixture_log_likelihood(data, fit.priors, fit.means, fit.covariances) == pytest.approx(by_hand, rel=1e-10)


def test_log_likelihood_of_far_samples_is_finite():
    data = trajectory_data()
    fit = fit_gaussian_mixture(data, 3, seed=0)
    far = data[:2] + 1e4  # every component density underflows to 0 in linear scale
    value = mixture_log_likelihood(np.concatenate((data, far)), fit.priors, fit.means, fit.covariances)
    assert np.isfinite(value) and value < -1e6


def test_same_seed_gives_the_same_fit():
    data = trajectory_data(2)
    a = fit_gaussian_mixture(data, 5, seed=7)
    b = fit_gaussian_mixture(data, 5, seed=7)
    for name in ("priors", "means", "covariances", "log_likelihoods"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_different_seeds_start_k_means_differently():
    data = np.random.default_rng(0).normal(size=(400, 2))  # no structure: the start decides
    labelings = {tuple(kmeans_labels(data, 6, seed)) for seed in range(4)}
    assert len(labelings) > 1


def test_agrees_with_scikit_learn_on_well_separated_clusters():
    data = separated_blobs()
    ours = fit_gaussian_mixture(data, 3, seed=0, tol=1e-10, max_iter=500, reg_covar=1e-6)
    theirs = GaussianMixture(3, covariance_type="full", tol=1e-10, max_iter=500, reg_covar=1e-6,
                             random_state=0).fit(data)
    assert ours.converged and theirs.converged_
    assert ours.log_likelihood == pytest.approx(theirs.score(data), abs=1e-7)
    means, covariances, priors = sorted_by_first_coordinate(ours.means, ours.covariances, ours.priors)
    their_means, their_covariances, their_priors = sorted_by_first_coordinate(theirs.means_, theirs.covariances_,
                                                                              theirs.weights_)
    np.testing.assert_allclose(means, their_means, atol=1e-6)
    np.testing.assert_allclose(covariances, their_covariances, atol=1e-6)
    np.testing.assert_allclose(priors, their_priors, atol=1e-8)


def test_converges_by_tolerance_or_stops_at_max_iter():
    data = separated_blobs(1)
    converged = fit_gaussian_mixture(data, 3, seed=0, tol=1e-6, max_iter=500)
    assert converged.converged and converged.n_iter < 500
    assert abs(converged.log_likelihoods[-1] - converged.log_likelihoods[-2]) < 1e-6
    stopped = fit_gaussian_mixture(data, 3, seed=0, tol=0.0, max_iter=2)
    assert not stopped.converged and stopped.n_iter == 2 and stopped.log_likelihoods.shape == (3,)
    initial_only = fit_gaussian_mixture(data, 3, seed=0, max_iter=0)
    assert initial_only.n_iter == 0 and initial_only.log_likelihoods.shape == (1,)


def test_regularisation_keeps_a_flat_dimension_positive_definite():
    data = trajectory_data()
    data[:, 2] = 0.5  # zero variance in one coordinate
    fit = fit_gaussian_mixture(data, 4, seed=0, reg_covar=1e-4)
    smallest = np.linalg.eigvalsh(fit.covariances).min()
    assert smallest == pytest.approx(1e-4, rel=1e-6)
    np.testing.assert_allclose(fit.priors.sum(), 1.0)


def test_without_regularisation_a_singular_covariance_is_reported():
    data = trajectory_data()
    data[:, 2] = 0.5
    with pytest.raises(ValueError, match="reg_covar"):
        fit_gaussian_mixture(data, 4, seed=0, reg_covar=0.0)


def test_time_slices_have_equal_counts_in_time_order():
    times = np.random.default_rng(0).permutation(np.linspace(0.0, 1.0, 100))
    labels = time_slice_labels(times, 4)
    assert np.bincount(labels).tolist() == [25, 25, 25, 25]
    assert np.all(np.diff(labels[np.argsort(times)]) >= 0)


def test_k_means_finds_repeated_points_and_leaves_no_cluster_empty():
    points = np.array([[0.0, 0.0], [5.0, 5.0], [10.0, 0.0]])
    data = np.repeat(points, [30, 5, 1], axis=0)
    labels = kmeans_labels(data, 3, seed=0)
    assert sorted(np.bincount(labels, minlength=3).tolist()) == [1, 5, 30]
    assert len(set(labels[:30])) == 1 and len(set(labels[30:35])) == 1


def test_more_components_than_distinct_points_still_fits():
    data = np.repeat(np.array([[0.0, 0.0], [1.0, 1.0]]), 10, axis=0)
    fit = fit_gaussian_mixture(data, 4, seed=0, reg_covar=1e-3)
    assert np.all(np.isfinite(fit.log_likelihoods)) and np.all(np.isfinite(fit.means))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"init": "random"}, "unknown init"),
        ({"n_components": 0}, "n_components"),
        ({"n_components": 301}, "n_components"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs, message):
    arguments = {"n_components": 3, **kwargs}
    with pytest.raises(ValueError, match=message):
        fit_gaussian_mixture(trajectory_data(), **arguments)


def test_non_finite_data_raise_value_error():
    data = trajectory_data()
    data[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_gaussian_mixture(data, 3)
