"""Frame poses and robot states expressed in them (``klfd.frames``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from klfd.frames import FramePose, frame_poses_at, left_product_matrix, rotation_matrix, to_frame
from klfd.quaternion import multiply


def _states(rng, n):
    return np.column_stack((rng.normal(size=(n, 3)), Rotation.random(n, random_state=3).as_quat(),
                            rng.normal(size=(n, 1))))


def test_state_maps_there_and_back_and_agree_with_rotations_and_quaternion_products():
    rng = np.random.default_rng(0)
    pose = FramePose([0.4, -0.2, 0.1], Rotation.from_rotvec([0.2, -0.5, 1.0]).as_quat())
    x = _states(rng, 5)  # [p, q, gripper]
    T, c = pose.state_map(8, 3)
    inverse, _ = pose.inverse_map(8, 3)
    np.testing.assert_allclose(inverse @ T, np.eye(8), atol=1e-12)
    base = x @ T.T + c
    np.testing.assert_allclose(base[:, :3], Rotation.from_quat(pose.quaternion).apply(x[:, :3]) + pose.position,
                               atol=1e-12)
    np.testing.assert_allclose(base[:, 3:7], multiply(np.broadcast_to(pose.quaternion, (5, 4)), x[:, 3:7]), atol=1e-12)
    np.testing.assert_array_equal(base[:, 7], x[:, 7])  # other columns are the same in every frame
    back, _, _ = to_frame(base, np.zeros_like(base), np.zeros_like(base), [pose] * 5, 3)
    np.testing.assert_allclose(back, x, atol=1e-12)
    q = Rotation.random(random_state=5).as_quat()
    np.testing.assert_allclose(rotation_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(left_product_matrix(q) @ x[0, 3:7], multiply(q, x[0, 3:7]), atol=1e-15)


def test_identity_poses_leave_states_as_they_are():
    x = _states(np.random.default_rng(1), 4)
    out, _, _ = to_frame(x, x, x, [FramePose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])] * 4, 3)
    assert np.array_equal(out, x)


def test_poses_per_sample_are_interpolated_at_keyframe_times():
    sample_times = np.array([0.0, 1.0, 2.0])
    positions = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    turns = Rotation.from_rotvec([[0.0, 0.0, 0.0], [0.0, 0.0, 0.4], [0.0, 0.0, 0.8]]).as_quat()
    turns[1] *= -1.0  # the same turn written with the other sign
    poses = frame_poses_at((positions, turns), sample_times, np.array([0.5, 1.5]), "frames[0]['cup']")
    np.testing.assert_allclose(poses[0].position, [0.5, 0.0, 0.0])
    np.testing.assert_allclose(poses[1].position, [1.0, 1.0, 0.0])
    angle = Rotation.from_quat(poses[1].quaternion).as_rotvec()[2]
    assert abs(angle - 0.6) < 0.01  # nlerp halfway between 0.4 and 0.8 rad
    with pytest.raises(ValueError, match=r"frames\[0\]\['cup'\]: positions: expected shape"):
        frame_poses_at((positions[:2], turns), sample_times, np.array([0.5]), "frames[0]['cup']")
