"""The GMM+GMR baseline (paper §6): DTW time alignment, the mixture on
(t, x), GMR, reproduction, orientation handling and the model file."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import norm

import klfd
from klfd import quaternion
from klfd.gmm_gmr.gmm_gmr import align_in_time, gaussian_mixture_regression, warp_along_path


def quarter_circle(n: int = 201, duration: float = 2.0, radius: float = 100.0) -> klfd.Demonstration:
    t = np.linspace(0.0, duration, n)
    angle = 0.5 * np.pi * t / duration
    return klfd.Demonstration(t, radius * np.column_stack((np.cos(angle), np.sin(angle))))


def warped_copy(demo: klfd.Demonstration, strength: float, n: int | None = None) -> klfd.Demonstration:
    """The same path traversed with a different timing (monotone warp)."""
    n = demo.n_samples if n is None else n
    u = np.linspace(0.0, 1.0, n)
    phase = u + strength * np.sin(np.pi * u) * (1.0 - u)  # monotone for |strength| < 0.5
    source = phase * (demo.n_samples - 1)
    x = np.column_stack([np.interp(source, np.arange(demo.n_samples), column) for column in demo.x.T])
    return klfd.Demonstration(np.linspace(demo.t[0], demo.t[-1], n), x)


def rotation_about(axis, angles) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.column_stack((np.sin(0.5 * angles)[:, None] * axis, np.cos(0.5 * angles)))


def robot_demo(seed: int, n: int = 150) -> tuple[klfd.Demonstration, np.ndarray]:
    """A 7-D pose demonstration [p (m), q xyzw] and its true unit quaternions."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3.0, n)
    position = np.column_stack((0.3 + 0.1 * t / 3, 0.05 * np.sin(t), np.full(n, 0.2))) + rng.normal(0, 1e-3, (n, 3))
    q = rotation_about([0.2, 1.0, 0.1], 0.8 * t / 3 + 0.2)
    return klfd.Demonstration(t, np.column_stack((position, q))), q


def test_gmr_of_one_repeated_demo_returns_that_demo():
    demo = quarter_circle()
    model = klfd.GMMGMR(n_components=10).fit([demo, demo, demo])
    np.testing.assert_array_equal(model.aligned_states, np.stack([demo.x] * 3))
    np.testing.assert_array_equal(model.aligned_times, demo.t)
    mean, _ = model.predict(demo.t)
    error = np.linalg.norm(mean - demo.x, axis=1)
    assert error.max() < 1.5 and error.mean() < 0.5  # pixels, on a radius of 100


def test_gmr_follows_the_demo_more_closely_with_more_components():
    demo = quarter_circle()
    errors = []
    for k in (3, 12):
        mean, _ = klfd.GMMGMR(n_components=k).fit([demo, demo]).predict(demo.t)
        errors.append(np.abs(mean - demo.x).max())
    assert errors[1] < 0.5 * errors[0]


def test_time_alignment_undoes_a_time_warp():
    demo = quarter_circle()
    fast, slow = warped_copy(demo, 0.3), warped_copy(demo, -0.3, n=260)
    model = klfd.GMMGMR(n_components=4).fit([fast, demo, slow])
    assert model.reference_index == 1  # the middle timing is the cheapest to the others
    assert model.aligned_states.shape == (3, demo.n_samples, 2)
    before = np.abs(fast.x - demo.x).max()
    after = np.abs(model.aligned_states[0] - demo.x).max()
    assert before > 15.0 and after < 1.0


def test_reference_is_the_demo_with_the_lowest_total_dtw_cost():
    demo = quarter_circle(80)
    far = klfd.Demonstration(demo.t, demo.x + 40.0)
    near = warped_copy(demo, 0.2)
    demos = [far, near, demo]
    costs = klfd.pairwise_dtw_costs([d.x for d in demos])
    reference, aligned = align_in_time([d.x for d in demos])
    assert reference == int(np.argmin(costs.sum(axis=1))) and reference != 0
    np.testing.assert_array_equal(aligned[reference], demos[reference].x)


def test_warping_averages_the_samples_paired_with_one_reference_index():
    states = np.array([[0.0], [0.9], [1.1], [2.0], [3.0]])
    path = np.array([[0, 0], [1, 1], [1, 2], [2, 3], [2, 4]])
    np.testing.assert_allclose(warp_along_path(states, path), [[0.0], [1.0], [2.5]])


def test_gmr_matches_conditioning_written_out_per_component():
    rng = np.random.default_rng(4)
    K, d = 3, 2
    means = rng.normal(size=(K, 1 + d))
    factors = rng.normal(size=(K, 1 + d, 1 + d))
    covariances = factors @ np.swapaxes(factors, 1, 2) + 0.1 * np.eye(1 + d)
    priors = np.array([0.2, 0.5, 0.3])
    t = np.linspace(-2.0, 2.0, 7)
    mean, cov = gaussian_mixture_regression(priors, means, covariances, t)
    calinon_mean, calinon_cov = gaussian_mixture_regression(priors, means, covariances, t, "calinon2007")
    np.testing.assert_allclose(calinon_mean, mean)
    for i, ti in enumerate(t):
        weights = np.array([p * norm(m[0], np.sqrt(c[0, 0])).pdf(ti) for p, m, c in zip(priors, means, covariances)])
        weights /= weights.sum()
        conditional = [m[1:] + c[1:, 0] / c[0, 0] * (ti - m[0]) for m, c in zip(means, covariances)]
        spread = [c[1:, 1:] - np.outer(c[1:, 0], c[0, 1:]) / c[0, 0] for c in covariances]
        expected_mean = sum(w * mu for w, mu in zip(weights, conditional))
        second_moment = sum(w * (s + np.outer(mu, mu)) for w, mu, s in zip(weights, conditional, spread))
        np.testing.assert_allclose(mean[i], expected_mean, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(cov[i], second_moment - np.outer(expected_mean, expected_mean), rtol=1e-9,
                                   atol=1e-12)
        np.testing.assert_allclose(calinon_cov[i], sum(w * w * s for w, s in zip(weights, spread)), rtol=1e-10,
                                   atol=1e-12)


def test_predicted_covariances_are_symmetric_positive_semidefinite_far_outside_the_data():
    demos = [robot_demo(seed)[0] for seed in range(3)]
    model = klfd.GMMGMR(n_components=4, quaternion_start=3).fit(demos)
    mean, cov = model.predict(np.array([-50.0, 0.0, 1.5, 3.0, 80.0]))
    assert mean.shape == (5, 7) and cov.shape == (5, 7, 7)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
    np.testing.assert_allclose(cov, np.swapaxes(cov, 1, 2), atol=1e-15)
    assert np.linalg.eigvalsh(cov).min() > -1e-12


def test_quaternions_are_renormalised_and_sign_consistent_before_fitting():
    demos, truths = zip(*(robot_demo(seed) for seed in range(3)))
    bent = []
    for index, demo in enumerate(demos):
        x = demo.x.copy()
        x[:, 3:] *= 1.0 + 0.05 * np.sin(np.arange(demo.n_samples))[:, None]  # not unit
        x[demo.n_samples // 2 :, 3:] *= -1.0  # sign flip mid-demonstration
        if index == 1:
            x[:, 3:] *= -1.0  # a whole demonstration on the other hemisphere
        bent.append(klfd.Demonstration(demo.t, x))
    model = klfd.GMMGMR(n_components=5, quaternion_start=3).fit(bent)
    q = model.aligned_states[:, :, 3:]
    np.testing.assert_allclose(np.linalg.norm(q, axis=2), 1.0, atol=1e-12)
    assert np.einsum("nmi,nmi->nm", q[:, 1:], q[:, :-1]).min() > 0.99  # continuous within each
    assert np.einsum("mi,mi->m", q[0], q[1]).min() > 0.99 and np.einsum("mi,mi->m", q[0], q[2]).min() > 0.99
    reproduction = model.reproduce(rate_hz=50.0)
    np.testing.assert_allclose(np.linalg.norm(reproduction.x[:, 3:], axis=1), 1.0, atol=1e-12)
    predicted = quaternion.normalize(model.predict(demos[0].t)[0][:, 3:])
    closeness = np.abs(np.einsum("mi,mi->m", predicted, truths[model.reference_index]))
    assert closeness.min() > 0.999


def test_without_quaternion_handling_the_same_demos_break_the_fit():
    # The counterpart of the test above: the flips are what the handling removes.
    demo, _ = robot_demo(0)
    x = demo.x.copy()
    x[demo.n_samples // 2 :, 3:] *= -1.0
    model = klfd.GMMGMR(n_components=5).fit([klfd.Demonstration(demo.t, x)] * 2)
    q = model.aligned_states[0, :, 3:]
    assert np.einsum("mi,mi->m", q[1:], q[:-1]).min() < 0.0


def test_reproduce_covers_the_aligned_duration_at_the_rate():
    demo = quarter_circle(duration=2.0)
    model = klfd.GMMGMR(n_components=8).fit([demo, warped_copy(demo, 0.2)])
    trajectory = model.reproduce(rate_hz=30.0)
    assert isinstance(trajectory, klfd.Trajectory)
    assert trajectory.t[0] == 0.0 and trajectory.t[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(np.diff(trajectory.t)[:-1], 1.0 / 30.0)
    mean, cov = model.predict(trajectory.t)
    np.testing.assert_allclose(trajectory.x, mean)
    np.testing.assert_allclose(trajectory.covariance, cov)
    fixed = model.reproduce(n_samples=11)
    np.testing.assert_allclose(fixed.t, np.linspace(0.0, 2.0, 11))


def test_reproduced_derivatives_approach_those_of_the_gmr_mean():
    demo = quarter_circle(duration=2.0)
    model = klfd.GMMGMR(n_components=6, reg_covar=1.0).fit([demo, warped_copy(demo, 0.2)])
    trajectory = model.reproduce(rate_hz=400.0)
    t, h = trajectory.t, 1e-4
    exact_velocity = (model.predict(t + h)[0] - model.predict(t - h)[0]) / (2 * h)
    exact_acceleration = (model.predict(t + h)[0] - 2 * model.predict(t)[0] + model.predict(t - h)[0]) / h**2
    inner = slice(10, -10)
    np.testing.assert_allclose(trajectory.velocity, exact_velocity, atol=1e-3 * np.abs(exact_velocity).max())
    np.testing.assert_allclose(
        trajectory.acceleration[inner], exact_acceleration[inner], atol=1e-2 * np.abs(exact_acceleration).max()
    )


def test_attributes_and_shapes():
    demos = [robot_demo(seed)[0] for seed in range(2)]
    model = klfd.GMMGMR(n_components=3, quaternion_start=3, seed=5).fit(demos)
    assert model.priors.shape == (3,) and model.priors.sum() == pytest.approx(1.0)
    assert model.means.shape == (3, 8) and model.covariances.shape == (3, 8, 8)
    assert model.aligned_times.shape == (150,) and model.aligned_states.shape == (2, 150, 7)
    assert 0.0 <= model.means[:, 0].min() and model.means[:, 0].max() <= 3.0  # time is coordinate 0
    assert model.log_likelihood == model.log_likelihoods[-1]


def test_same_seed_same_model():
    demos = [robot_demo(seed)[0] for seed in range(3)]
    a = klfd.GMMGMR(n_components=4, seed=11, quaternion_start=3).fit(demos)
    b = klfd.GMMGMR(n_components=4, seed=11, quaternion_start=3).fit(demos)
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covariances, b.covariances)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"n_component": 3}, "unknown option 'n_component'"),
        ({"regularisation": 1e-3}, "unknown option 'regularisation'"),
        ({"init": "random"}, "'init'"),
        ({"gmr_covariance": "diagonal"}, "'gmr_covariance'"),
        ({"n_components": 0}, "'n_components'"),
        ({"reg_covar": -1.0}, "'reg_covar'"),
        ({"tol": float("nan")}, "'tol'"),
        ({"max_iter": 2.5}, "'max_iter'"),
        ({"quaternion_start": -1}, "'quaternion_start'"),
    ],
)
def test_bad_options_raise_value_error_naming_the_option(options, message):
    with pytest.raises(ValueError, match=message):
        klfd.GMMGMR(**options)


def test_fit_rejects_bad_demonstration_sets():
    demo = quarter_circle(20)
    with pytest.raises(ValueError, match="at least one"):
        klfd.GMMGMR(n_components=2).fit([])
    with pytest.raises(ValueError, match="dimension"):
        klfd.GMMGMR(n_components=2).fit([demo, klfd.Demonstration(demo.t, np.column_stack((demo.x, demo.t)))])
    with pytest.raises(ValueError, match="quaternion_start"):
        klfd.GMMGMR(n_components=2, quaternion_start=0).fit([demo])
    with pytest.raises(ValueError, match="n_components"):
        klfd.GMMGMR(n_components=41).fit([demo, demo])


def test_an_unfitted_model_says_so():
    with pytest.raises(RuntimeError, match="not fitted"):
        klfd.GMMGMR().predict([0.0])


def test_save_and_load_round_trip(tmp_path):
    demos = [robot_demo(seed)[0] for seed in range(3)]
    model = klfd.GMMGMR(n_components=4, quaternion_start=3, init="time", gmr_covariance="calinon2007").fit(demos)
    path = model.save(tmp_path / "gmm_gmr.json")
    assert [p.name for p in tmp_path.iterdir()] == ["gmm_gmr.json"]  # no temporary left behind
    document = json.loads(path.read_text())
    assert document["format"] == "klfd.gmm_gmr" and document["version"] == 1
    loaded = klfd.GMMGMR.load(path)
    assert loaded.options == model.options
    for name in ("aligned_times", "aligned_states", "priors", "means", "covariances", "log_likelihoods"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name))
    assert (loaded.reference_index, loaded.n_iter, loaded.converged) == (model.reference_index, model.n_iter,
                                                                         model.converged)
    t = np.linspace(0.0, 3.0, 17)
    for ours, theirs in zip(loaded.predict(t), model.predict(t)):
        np.testing.assert_array_equal(ours, theirs)
    np.testing.assert_array_equal(loaded.reproduce().x, model.reproduce().x)


def test_saving_again_replaces_the_file(tmp_path):
    demo = quarter_circle(40)
    path = tmp_path / "model.json"
    klfd.GMMGMR(n_components=2).fit([demo]).save(path)
    klfd.GMMGMR(n_components=3).fit([demo]).save(path)
    assert klfd.GMMGMR.load(path).options["n_components"] == 3


def test_the_baseline_never_loads_scikit_learn_or_gmr():
    code = (
        "import numpy as np, sys, klfd\n"
        "t = np.linspace(0, 1, 30)\n"
        "klfd.GMMGMR(n_components=2).fit([klfd.Demonstration(t, np.column_stack((t, t * t)))]).reproduce()\n"
        "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in ('sklearn', 'gmr'))))\n"
    )
    output = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert output.strip() == ""
