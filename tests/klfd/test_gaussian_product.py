"""Product of per-frame Gaussians (``klfd.gaussian_product``): the linear
closed form, orientations in the tangent space, signs, floors, weights."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from klfd.gaussian_product import CovarianceFloor, fuse_gaussians
from klfd.quaternion import from_rotation_vector, log_map

NO_FLOOR = CovarianceFloor(position=1e-30, orientation=1e-30, other=1e-30, shrinkage=0.0)


def _stack(*rows):
    return np.stack([np.asarray(r, dtype=float)[None] for r in rows])


def _random_covariance(rng, d, scale):
    a = rng.normal(size=(d, d))
    return scale * (a @ a.T + d * np.eye(d))


def test_positions_fuse_by_the_closed_form_product_of_gaussians():
    rng = np.random.default_rng(4)
    means = [rng.normal(size=3) for _ in range(3)]
    covariances = [_random_covariance(rng, 3, s) for s in (1e-3, 1e-2, 5e-2)]
    fused = fuse_gaussians(_stack(*means), _stack(*covariances), np.zeros((3, 1, 3)), np.zeros((3, 1, 3)), None,
                           NO_FLOOR)
    precisions = [np.linalg.inv(c) for c in covariances]
    expected_covariance = np.linalg.inv(sum(precisions))
    expected_mean = expected_covariance @ sum(p @ m for p, m in zip(precisions, means))
    np.testing.assert_allclose(fused.covariance[0], expected_covariance, rtol=1e-10)
    np.testing.assert_allclose(fused.mean[0], expected_mean, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fused.position_weights.sum(axis=1), 1.0)


def _pose(position, rotation_vector):
    return np.concatenate((position, from_rotation_vector(np.asarray(rotation_vector, dtype=float))))


def test_two_frames_agreeing_on_an_orientation_give_it_whatever_sign_each_writes():
    q_state = _pose([0.4, 0.1, 0.2], [0.3, -1.1, 0.7])
    flipped = q_state.copy()
    flipped[3:] *= -1.0
    rng = np.random.default_rng(1)
    covariances = [_random_covariance(rng, 7, 1e-4), _random_covariance(rng, 7, 3e-3)]
    fused = fuse_gaussians(_stack(q_state, flipped), _stack(*covariances), np.zeros((2, 1, 7)), np.zeros((2, 1, 7)), 3)
    assert np.linalg.norm(log_map(fused.mean[0, 3:], q_state[3:])) < 1e-9
    np.testing.assert_allclose(fused.mean[0, :3], q_state[:3], atol=1e-9)


def test_a_tight_frame_dominates_a_wide_one_in_orientation_and_position():
    tight = _pose([0.5, -0.2, 0.1], [0.0, 0.0, 0.4])
    wide = _pose([0.3, 0.0, 0.2], [0.0, 0.5, -0.6])
    covariances = [np.eye(7) * 1e-6, np.eye(7) * 1e-2]
    fused = fuse_gaussians(_stack(tight, wide), _stack(*covariances), np.zeros((2, 1, 7)), np.zeros((2, 1, 7)), 3)
    angle_to_tight = np.linalg.norm(log_map(fused.mean[0, 3:], tight[3:]))
    angle_between = np.linalg.norm(log_map(wide[3:], tight[3:]))
    assert angle_to_tight < 0.02 * angle_between
    assert np.linalg.norm(fused.mean[0, :3] - tight[:3]) < 0.01 * np.linalg.norm(wide[:3] - tight[:3])
    assert fused.position_weights[0, 0] > 0.98 and fused.orientation_weights[0, 0] > 0.98
    assert abs(np.linalg.norm(fused.mean[0, 3:]) - 1.0) < 1e-12


def test_equal_frames_meet_half_way_on_the_geodesic():
    a, b = from_rotation_vector(np.array([0.0, 0.0, 0.0])), from_rotation_vector(np.array([0.0, 0.0, 1.0]))
    covariance = np.eye(7) * 1e-3
    fused = fuse_gaussians(_stack(np.r_[0, 0, 0, a], np.r_[0, 0, 0, b]), _stack(covariance, covariance),
                           np.zeros((2, 1, 7)), np.zeros((2, 1, 7)), 3)
    expected = Rotation.from_rotvec([0.0, 0.0, 0.5]).as_quat()
    assert np.linalg.norm(log_map(fused.mean[0, 3:], expected)) < 1e-9


def test_the_floor_keeps_a_near_singular_frame_from_dominating():
    certain = np.eye(3) * 1e-14  # a frame that never saw any spread (one member, tiny regularisation)
    other = np.eye(3) * 1e-6
    means = _stack([0.0, 0.0, 0.0], [0.01, 0.0, 0.0])
    with_floor = fuse_gaussians(means, _stack(certain, other), np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), None)
    assert abs(with_floor.mean[0, 0] - 0.005) < 1e-9  # both at the floor (1 mm²): equal shares
    without = fuse_gaussians(means, _stack(certain, other), np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), None, NO_FLOOR)
    assert without.mean[0, 0] < 1e-9


def test_velocities_follow_the_same_combination_as_the_means():
    means = _stack([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    velocities = _stack([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])
    covariances = _stack(np.eye(3) * 1e-2, np.eye(3) * 3e-2)
    fused = fuse_gaussians(means, covariances, velocities, np.zeros((2, 1, 3)), None)
    share = fused.mean[0, 0]  # the second frame's share of x
    assert abs(share - 0.25) < 1e-12
    assert abs(fused.velocity[0, 0] - 2.0 * share) < 1e-12


def test_one_frame_is_returned_as_it_is():
    mean = np.array([[[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]]])
    covariance = np.eye(7)[None, None] * 1e-5
    fused = fuse_gaussians(mean, covariance, mean * 0, mean * 0, 3)
    assert fused.mean is mean[0] or np.array_equal(fused.mean, mean[0])
    assert np.array_equal(fused.covariance, covariance[0])
