"""Per-cluster SPD statistics: means, covariances, velocities, durations (§4.2, §4.3)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from klfd.keyframes import KeyframeSequence
from klfd.spd.estimation import estimate_spd


def _sequence(x, t=None, velocity=None, from_trajectory=None, timed=None):
    x = np.asarray(x, dtype=float)
    k = len(x)
    t = np.arange(k, dtype=float) if t is None else np.asarray(t, dtype=float)
    moving = np.zeros(k, bool) if from_trajectory is None else np.asarray(from_trajectory)
    return KeyframeSequence(
        t=t,
        x=x,
        velocity=np.zeros_like(x) if velocity is None else np.asarray(velocity, dtype=float),
        acceleration=np.zeros_like(x),
        from_trajectory=moving,
        timed_interval=np.zeros(k - 1, bool) if timed is None else np.asarray(timed),
        sample_index=np.arange(k),
    )


def test_means_and_covariances_of_a_cluster_are_the_members_moments_plus_regularisation():
    a = _sequence([[0.0, 0.0], [1.0, 2.0]])
    b = _sequence([[0.2, 0.0], [3.0, 0.0]])
    spd = estimate_spd([a, b], [np.array([[0, 0], [1, 0]]), np.array([[0, 1], [1, 1]])], covariance_regularization=1e-3)
    np.testing.assert_allclose(spd.means, [[0.1, 0.0], [2.0, 1.0]])
    np.testing.assert_allclose(spd.covariances[1], [[1.0 + 1e-3, -1.0], [-1.0, 1.0 + 1e-3]])
    np.testing.assert_allclose(spd.covariances[0], np.diag([0.01 + 1e-3, 1e-3]))
    np.testing.assert_array_equal(spd.member_counts, [2, 2])


def test_one_and_two_member_clusters_have_positive_definite_covariances():
    a = _sequence([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    b = _sequence([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    spd = estimate_spd([a, b], [np.array([[0, 0]]), np.array([[0, 1], [1, 1]])])
    assert np.all(np.linalg.eigvalsh(spd.covariances) > 0)


def test_the_quaternion_part_is_averaged_as_rotations_not_components():
    q = Rotation.from_rotvec(np.outer([0.2, 0.4, 0.6], [0.0, 1.0, 0.0])).as_quat()
    members = np.column_stack([np.zeros((3, 1)), q * np.array([[1.0], [-1.0], [1.0]])])  # one written with -q
    sequences = [_sequence(np.stack([members[i], members[i] + [1, 0, 0, 0, 0]])) for i in range(3)]
    spd = estimate_spd(sequences, [np.array([[0, 0], [1, 0], [2, 0]]), np.array([[0, 1], [1, 1], [2, 1]])],
                       quaternion_start=1)
    expected = Rotation.from_rotvec([0.0, 0.4, 0.0]).as_quat()
    assert abs(spd.means[0, 1:] @ expected) == pytest.approx(1.0, abs=1e-6)
    # members put on the mean's hemisphere: the spread is the small rotation spread, not ~2
    assert np.trace(spd.covariances[0]) < 0.05


def test_keyframe_members_contribute_zero_velocity_and_trajectory_members_their_own():
    moving = _sequence([[0.0], [1.0]], velocity=[[2.0], [4.0]], from_trajectory=[True, True], timed=[True])
    still = _sequence([[0.0], [1.0]], velocity=[[9.0], [9.0]])  # marked keyframes: their velocity is ignored
    spd = estimate_spd([moving, still], [np.array([[0, 0], [1, 0]]), np.array([[0, 1], [1, 1]])])
    np.testing.assert_allclose(spd.velocities, [[1.0], [2.0]])


def test_durations_come_from_timed_intervals_else_from_the_keyframe_speed():
    timed = _sequence([[0.0], [1.0], [3.0]], t=[0.0, 0.5, 2.0], from_trajectory=[True] * 3, timed=[True, False])
    other = _sequence([[0.0], [1.0], [3.0]], t=[0.0, 1.5, 9.0], from_trajectory=[True] * 3, timed=[True, False])
    members = [np.array([[0, i], [1, i]]) for i in range(3)]
    spd = estimate_spd([timed, other], members, keyframe_speed=0.5)
    np.testing.assert_allclose(spd.durations, [(0.5 + 1.5) / 2, 2.0 / 0.5])
    assert spd.metadata["duration_sources"] == ["demonstrated", "keyframe_speed"]


def test_durations_run_between_the_mean_times_of_a_demo_s_members():
    a = _sequence([[0.0], [0.1], [1.0]], t=[0.0, 1.0, 3.0], from_trajectory=[True] * 3, timed=[True, True])
    spd = estimate_spd([a], [np.array([[0, 0], [0, 1]]), np.array([[0, 2]])])
    np.testing.assert_allclose(spd.durations, [3.0 - 0.5])


def test_coincident_means_get_the_minimum_duration():
    a = _sequence([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    spd = estimate_spd([a], [np.array([[0, 0]]), np.array([[0, 1]]), np.array([[0, 2]])], min_keyframe_duration=0.2,
                       keyframe_speed=1.0)
    np.testing.assert_allclose(spd.durations, [0.2, 1.0])


def test_quaternion_means_are_sign_continuous_along_the_clusters():
    q = Rotation.from_rotvec(np.outer([0.0, 0.5, 1.0], [1.0, 0.0, 0.0])).as_quat()
    written = q * np.array([[1.0], [-1.0], [1.0]])  # the middle one with the other sign
    a = _sequence(written, velocity=np.tile([0.1, 0.0, 0.0, 0.0], (3, 1)), from_trajectory=[True] * 3)
    spd = estimate_spd([a], [np.array([[0, i]]) for i in range(3)], quaternion_start=0)
    np.testing.assert_allclose(spd.means, q, atol=1e-12)
    np.testing.assert_allclose(spd.velocities[:, 0], [0.1, -0.1, 0.1])  # flipped with its quaternion


def test_empty_clusters_are_rejected():
    a = _sequence([[0.0], [1.0]])
    with pytest.raises(ValueError, match="cluster 1 has no members"):
        estimate_spd([a], [np.array([[0, 0]]), np.zeros((0, 2), int)])
    with pytest.raises(ValueError, match="at least one cluster"):
        estimate_spd([a], [])


def test_an_interval_no_demo_has_both_ends_of_is_timed_by_the_trajectories_spanning_it():
    # Split clusters: demo a passes 0 -> 1 -> 3, demo b passes 0 -> 2 -> 3; the
    # middle clusters hold one each, so no demo has members in clusters 1 and 2.
    # Each demo's time over the span 0.5 s is shared by distance, not taken
    # from the keyframe speed (the paper times trajectory intervals by the
    # demonstrations).
    a = _sequence([[0.0], [1.0], [3.0]], t=[0.0, 1.0, 2.0], from_trajectory=[True] * 3, timed=[True, True])
    b = _sequence([[0.0], [2.0], [3.0]], t=[0.0, 1.5, 2.5], from_trajectory=[True] * 3, timed=[True, True])
    members = [np.array([[0, 0], [1, 0]]), np.array([[0, 1]]), np.array([[1, 1]]), np.array([[0, 2], [1, 2]])]
    spd = estimate_spd([a, b], members, keyframe_speed=100.0)
    # a spans clusters 1 -> 3 in 1.0 s over distances |2-1| + |3-2| = 2: interval 1->2 gets 0.5 s;
    # b spans 0 -> 2 in 1.5 s over |1-0| + |2-1| = 2: interval 1->2 gets 0.75 s.
    assert spd.metadata["duration_sources"] == ["demonstrated", "spanning", "demonstrated"]
    np.testing.assert_allclose(spd.durations, [1.0, (0.5 + 0.75) / 2, 1.0])


def test_untimed_spans_still_fall_back_to_the_keyframe_speed():
    a = _sequence([[0.0], [1.0], [3.0]])  # marked keyframes: no timed interval
    b = _sequence([[0.0], [2.0], [3.0]])
    members = [np.array([[0, 0], [1, 0]]), np.array([[0, 1]]), np.array([[1, 1]]), np.array([[0, 2], [1, 2]])]
    spd = estimate_spd([a, b], members, keyframe_speed=2.0)
    assert spd.metadata["duration_sources"] == ["keyframe_speed"] * 3
    np.testing.assert_allclose(spd.durations, [0.5, 0.5, 0.5])
