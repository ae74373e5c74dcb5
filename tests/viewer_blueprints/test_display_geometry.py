"""Display geometry (viewer_blueprints/display_geometry.py): covariance
ellipsoids reproduce the covariance, rotations are proper, quaternions are
x-y-z-w, 2D states sit at z = 0."""

from __future__ import annotations

import numpy as np
import pytest

from viewer_blueprints.display_geometry import (
    covariance_ellipsoid,
    covariance_ellipsoids,
    embed_3d,
    matrix_to_quaternion,
    orientation_axes,
    quaternion_to_matrix,
)


def _random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@pytest.mark.parametrize("seed", range(5))
def test_ellipsoid_half_sizes_and_rotation_give_back_the_covariance(seed):
    rng = np.random.default_rng(seed)
    rotation = _random_rotation(rng)
    sigmas = np.array([0.01, 0.03, 0.002]) * (1 + rng.random(3))
    covariance = rotation @ np.diag(sigmas**2) @ rotation.T
    half, quaternion = covariance_ellipsoid(covariance, sigma_scale=2.0)
    axes = quaternion_to_matrix(quaternion)
    rebuilt = axes @ np.diag((half / 2.0) ** 2) @ axes.T
    np.testing.assert_allclose(rebuilt, covariance, atol=1e-12)
    np.testing.assert_allclose(np.sort(half), np.sort(2.0 * sigmas), rtol=1e-9)
    assert quaternion[3] >= 0 and np.isclose(np.linalg.norm(quaternion), 1.0)


def test_ellipsoid_rotation_is_proper_even_when_eigenvectors_are_a_reflection():
    covariance = np.diag([1.0, 4.0, 9.0])[[0, 2, 1]][:, [0, 2, 1]]  # eigh may return a reflection
    _, quaternion = covariance_ellipsoid(covariance)
    assert np.isclose(np.linalg.det(quaternion_to_matrix(quaternion)), 1.0)


def test_only_the_position_block_of_a_robot_covariance_is_drawn():
    covariance = np.eye(7) * 1e-4
    covariance[3:, 3:] = 5.0  # quaternion variance must not leak into the ellipsoid
    half, _ = covariance_ellipsoid(covariance, sigma_scale=1.0)
    np.testing.assert_allclose(half, [0.01, 0.01, 0.01])


def test_two_dimensional_covariance_is_a_flat_ellipse_and_rank_deficient_is_clipped():
    half, _ = covariance_ellipsoid(np.array([[4.0, 0.0], [0.0, 1.0]]), sigma_scale=1.0)
    np.testing.assert_allclose(np.sort(half), [0.0, 1.0, 2.0])
    degenerate = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]]) - 1e-15 * np.eye(3)
    half, quaternion = covariance_ellipsoid(degenerate)
    assert np.all(np.isfinite(half)) and np.all(half >= 0) and np.all(np.isfinite(quaternion))


def test_stack_of_covariances():
    half, quaternions = covariance_ellipsoids(np.stack([np.eye(3), 4 * np.eye(3)]), sigma_scale=1.0)
    assert half.shape == (2, 3) and quaternions.shape == (2, 4)
    np.testing.assert_allclose(half[1], [2.0, 2.0, 2.0])


@pytest.mark.parametrize("seed", range(5))
def test_matrix_quaternion_round_trip(seed):
    rotation = _random_rotation(np.random.default_rng(seed))
    np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(rotation)), rotation, atol=1e-12)


def test_quaternion_order_is_xyzw():
    # 90 degrees about z: x axis goes to y
    q = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(quaternion_to_matrix(q) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


def test_embedding_keeps_positions_and_puts_letters_at_z_zero():
    robot = np.array([[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(embed_3d(robot), [[0.1, 0.2, 0.3]], rtol=1e-6)
    letters = np.array([[10.0, 20.0], [30.0, 40.0]])
    np.testing.assert_array_equal(embed_3d(letters), [[10, 20, 0], [30, 40, 0]])
    with pytest.raises(ValueError, match="embed_3d"):
        embed_3d(np.zeros((3, 0)))


def test_orientation_axes_are_the_rotated_unit_axes():
    q = np.array([[0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]])
    origins, vectors, colors = orientation_axes(np.array([[1.0, 2.0, 3.0]]), q, length=0.5)
    np.testing.assert_allclose(origins, [[1, 2, 3]] * 3)
    np.testing.assert_allclose(vectors, [[0, 0.5, 0], [-0.5, 0, 0], [0, 0, 0.5]], atol=1e-12)
    assert colors.shape == (3, 3) and colors[0, 0] > colors[0, 1]
