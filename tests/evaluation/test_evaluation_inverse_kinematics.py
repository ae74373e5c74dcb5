"""Iterative IK: converges to ~1e-5 m, stays inside joint limits, warm-starts
along a trajectory, reports unreachable samples with their index and error,
and places object-frame poses correctly in the base frame."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation.inverse_kinematics import InverseKinematics, orientation_error, place_in_base
from klfd.errors import UserError

Q_HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def ik():
    solver = InverseKinematics()
    yield solver
    solver.close()


def _circle(ik, n=120):
    home = ik.tool_pose(Q_HOME)
    s = np.linspace(0.0, 2 * np.pi, n)
    position = home[:3] + np.c_[0.08 * np.sin(s), 0.08 * (np.cos(s) - 1.0), 0.04 * np.sin(2 * s)]
    tilt = Rotation.from_rotvec(np.c_[0.3 * np.sin(s), np.zeros(n), np.zeros(n)])
    orientation = (tilt * Rotation.from_quat(home[3:])).as_quat()
    return np.hstack([position, orientation])


def test_iterative_ik_converges_on_every_sample_of_a_trajectory(ik):
    targets = _circle(ik)
    result = ik.solve(targets, Q_HOME)
    assert result.ok
    assert result.position_error.max() < 2e-5
    assert result.orientation_error.max() < 1e-3
    for q, target in zip(result.q[::10], targets[::10]):
        assert np.linalg.norm(ik.tool_pose(q)[:3] - target[:3]) < 2e-5


def test_solutions_respect_joint_limits_and_stay_on_one_branch(ik):
    result = ik.solve(_circle(ik), Q_HOME)
    assert np.all(result.q >= ik.lower) and np.all(result.q <= ik.upper)
    assert result.within_limits.all()
    # warm starts keep neighbouring solutions close: no jumps between IK branches
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.2


def test_warm_start_needs_few_rounds(ik):
    result = ik.solve(_circle(ik), Q_HOME)
    assert np.median(result.rounds[1:]) <= 3


def test_unreachable_samples_are_reported_with_index_and_error(ik):
    targets = _circle(ik)
    targets[40:43, :3] = [1.6, 0.0, 0.4]  # beyond the arm's 1.3 m reach
    result = ik.solve(targets, Q_HOME)
    assert not result.ok
    assert list(result.unreachable_indices) == [40, 41, 42]
    assert result.position_error[40] > 0.1
    message = result.describe_unreachable()
    assert "3 of 120 samples unreachable" in message and "sample 40" in message and "mm" in message
    # the samples after the gap are solved again
    assert result.reachable[43:].all()


def test_limits_are_kept_and_a_margin_admits_poses_just_past_them(ik):
    """Poses made with joint 7 a little past its stop: without a margin every
    answer stays inside the URDF limits (the bounded fallback finds one or the
    sample is reported); with a margin they are solved."""
    upper7 = ik.upper[6]
    q = Q_HOME.copy()
    targets = []
    for angle in np.linspace(upper7 - 0.1, upper7 + 0.04, 15):
        q[6] = angle
        targets.append(ik.tool_pose(q))
    q_start = Q_HOME.copy()
    q_start[6] = upper7 - 0.1
    strict = ik.solve(np.array(targets), q_start)
    inside = strict.reachable
    assert np.all(strict.q[inside] <= ik.upper + 1e-9) and np.all(strict.q[inside] >= ik.lower - 1e-9)
    with InverseKinematics(limit_margin_rad=np.radians(4.0)) as loose:
        assert loose.upper[6] == pytest.approx(upper7 + np.radians(4.0))
        result = loose.solve(np.array(targets), q_start)
    assert result.ok and result.position_error.max() < 1e-4


def test_place_in_base_composes_frame_and_pose():
    rotation = Rotation.from_euler("z", 90, degrees=True)
    pose_object = np.array([[0.1, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0]])
    placed = place_in_base(pose_object, [0.7, 0.1, 0.0], rotation.as_quat())
    np.testing.assert_allclose(placed[0, :3], [0.7, 0.2, 0.05], atol=1e-12)
    assert orientation_error(placed[0, 3:], rotation.as_quat()) < 1e-9


def test_place_in_base_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r"\(n, 7\)"):
        place_in_base(np.zeros((4, 3)), [0, 0, 0], [0, 0, 0, 1])


def test_missing_urdf_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="missing.urdf"):
        InverseKinematics(str(tmp_path / "missing.urdf"))
