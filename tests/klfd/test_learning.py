"""The learning chain (§4): configuration, stages, and known answers and regressions of ``learn``."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import klfd
from klfd.demonstration import Demonstration
from klfd.learning import LearningConfig, learn, learn_stages

KEYFRAMES = np.array([[0.0, 0.0, 0.0], [0.3, 0.1, 0.0], [0.4, 0.4, 0.1], [0.1, 0.5, 0.2]])


def _keyframe_demo(x, seconds=None):
    t = np.arange(len(x), dtype=float) if seconds is None else np.asarray(seconds, dtype=float)
    return Demonstration(t, x, keyframe=np.ones(len(x), dtype=bool))


def _robot_demo(seed, samples=720, rate=240.0, flip_from=None, noise=5e-4):
    """A smooth reach with a turning tool: [p (m), q xyzw], time-warped and noisy."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / rate
    s = t / t[-1]
    s = s + 0.05 * rng.normal() * np.sin(np.pi * s)  # time warp, same end points
    path = np.column_stack([0.3 * s, 0.2 * np.sin(np.pi * s), 0.1 * s**2])
    rotation = Rotation.from_rotvec(np.outer(s, [0.0, 0.0, 1.2]) + np.array([0.3, 0.0, 0.0]))
    x = np.column_stack([path, rotation.as_quat()]) + rng.normal(scale=noise, size=(samples, 7))
    if flip_from is not None:
        x[flip_from:, 3:] *= -1.0  # the same orientations, written with the other sign
    return Demonstration(t, x)


ROBOT = LearningConfig(threshold=0.005, quaternion_start=3, weights=(1, 1, 1, 0.2, 0.2, 0.2, 0.2))


def test_three_identical_keyframe_demos_give_an_spd_whose_means_are_their_keyframes():
    demos = [_keyframe_demo(KEYFRAMES) for _ in range(3)]
    spd = learn(demos, keyframe_speed=0.2)
    np.testing.assert_allclose(spd.means, KEYFRAMES, atol=1e-12)
    np.testing.assert_array_equal(spd.member_counts, [3, 3, 3, 3])
    np.testing.assert_array_equal(spd.velocities, 0.0)
    np.testing.assert_array_equal(spd.accelerations, 0.0)
    np.testing.assert_allclose(spd.durations, np.linalg.norm(np.diff(KEYFRAMES, axis=0), axis=1) / 0.2)
    np.testing.assert_allclose(spd.covariances, np.broadcast_to(np.eye(3) * 1e-6, (4, 3, 3)), atol=1e-18)
    trajectory = spd.reproduce(rate_hz=100.0)
    np.testing.assert_allclose(trajectory.x[-1], KEYFRAMES[-1], atol=1e-12)


def test_trajectory_demos_give_a_reproduction_near_them_with_their_duration():
    demos = [_robot_demo(seed) for seed in range(4)]
    stages = learn_stages(demos, ROBOT)
    spd = stages.spd
    assert spd.duration == pytest.approx(demos[0].duration, rel=0.02)
    assert set(spd.metadata["duration_sources"]) == {"demonstrated"}
    reproduction = spd.reproduce(rate_hz=240.0)
    clean = _robot_demo(0, noise=0.0)
    # same start and end within two conversion thresholds; the path within 3 cm
    # (each demo puts its middle keyframe at another point of the arc, and their
    # mean lies inside it)
    np.testing.assert_allclose(reproduction.x[0, :3], clean.x[0, :3], atol=0.01)
    np.testing.assert_allclose(reproduction.x[-1, :3], clean.x[-1, :3], atol=0.01)
    distance = np.min(np.linalg.norm(reproduction.x[:, None, :3] - clean.x[None, :, :3], axis=2), axis=1)
    assert distance.max() < 0.03
    np.testing.assert_allclose(np.linalg.norm(reproduction.x[:, 3:], axis=1), 1.0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(spd.covariances) > 0)


def test_learn_stages_keeps_every_stage_and_times_it():
    demos = [_robot_demo(seed) for seed in range(3)]
    stages = learn_stages(demos, ROBOT)
    assert set(stages.timings) == {"preprocess", "conversion", "alignment", "clustering", "statistics"}
    assert len(stages.demonstrations) == len(stages.keyframe_sequences) == len(stages.conversion_traces) == 3
    assert all(d.velocity is not None for d in stages.demonstrations)
    assert [len(path) > 0 for path in stages.alignment.paths] == [True] * 3
    assert sum(len(c.members) for c in stages.clusters) == sum(s.n_keyframes for s in stages.keyframe_sequences)
    assert len(stages.clusters) == stages.spd.n_clusters
    # the alignment saw the weighted keyframes: its seed average is one of them
    seed = stages.alignment.order[0]
    np.testing.assert_allclose(stages.alignment.steps[0].average,
                               stages.keyframe_sequences[seed].x * np.asarray(ROBOT.weights))


def test_a_single_demonstration_gives_one_member_clusters_that_are_valid():
    spd = learn([_robot_demo(1)], ROBOT)
    np.testing.assert_array_equal(spd.member_counts, 1)
    assert np.all(np.linalg.eigvalsh(spd.covariances) > 0)
    assert np.all(np.isfinite(spd.reproduce().x))


def test_an_outlying_keyframe_split_off_by_distance_forms_a_valid_one_member_cluster():
    outlier = np.insert(KEYFRAMES, 2, [2.0, -1.0, 0.5], axis=0)
    demos = [_keyframe_demo(KEYFRAMES), _keyframe_demo(KEYFRAMES + 0.01), _keyframe_demo(outlier)]
    spd = learn(demos, cluster_distance_threshold=0.2)
    assert 1 in spd.member_counts.tolist()
    lonely = int(np.flatnonzero(spd.member_counts == 1)[0])
    np.testing.assert_allclose(spd.means[lonely], [2.0, -1.0, 0.5])
    assert np.all(np.linalg.eigvalsh(spd.covariances) > 0)
    assert np.all(np.isfinite(spd.reproduce().x))


def test_duplicated_keyframes_give_positive_durations_and_a_finite_reproduction():
    doubled = np.repeat(KEYFRAMES, [1, 2, 1, 1], axis=0)  # keyframe 1 marked twice in one place
    demos = [_keyframe_demo(doubled) for _ in range(3)]
    spd = learn(demos)
    assert np.all(spd.durations >= LearningConfig().min_keyframe_duration)
    np.testing.assert_allclose(spd.means[[0, -1]], KEYFRAMES[[0, -1]])
    trajectory = spd.reproduce()
    assert np.all(np.isfinite(trajectory.x))
    assert np.max(np.abs(trajectory.x)) <= np.max(np.abs(KEYFRAMES)) + 1e-9  # rest-to-rest: no overshoot


def test_one_demonstration_far_longer_than_the_others():
    demos = [_robot_demo(0), _robot_demo(1), _robot_demo(2, samples=720 * 5)]  # 3 s, 3 s, 15 s of one path
    stages = learn_stages(demos, ROBOT)
    spd = stages.spd
    # The slow demo needs more keyframes (its longer intervals magnify derivative
    # noise), so several of them share the first and last clusters: the means
    # there move a little inwards and the durations, between the members' mean
    # times, shorten a little.
    assert stages.keyframe_sequences[2].n_keyframes > stages.keyframe_sequences[0].n_keyframes
    assert spd.duration == pytest.approx((3 + 3 + 15) / 3, rel=0.15)
    np.testing.assert_allclose(spd.means[0, :3], [0, 0, 0], atol=0.04)
    np.testing.assert_allclose(spd.means[-1, :3], [0.3, 0.0, 0.1], atol=0.04)
    assert np.all(np.isfinite(spd.reproduce().x))
    # §4.2.1's distance threshold splits those coarse clusters
    split = learn(demos, ROBOT.replace(cluster_distance_threshold=0.03))
    assert split.n_clusters > spd.n_clusters
    np.testing.assert_allclose(split.means[0, :3], [0, 0, 0], atol=0.002)
    np.testing.assert_allclose(split.means[-1, :3], [0.3, 0.0, 0.1], atol=0.002)
    assert np.all(np.linalg.eigvalsh(split.covariances) > 0)


def test_quaternions_flipping_sign_mid_demo_learn_the_same_skill():
    clean = [_robot_demo(seed) for seed in range(3)]
    flipped = [_robot_demo(0, flip_from=300), _robot_demo(1), _robot_demo(2, flip_from=0)]
    a, b = learn(clean, ROBOT), learn(flipped, ROBOT)
    assert a.n_clusters == b.n_clusters
    sign = np.sign(a.means[0, 3:] @ b.means[0, 3:])
    np.testing.assert_allclose(b.means[:, :3], a.means[:, :3], atol=1e-9)
    np.testing.assert_allclose(sign * b.means[:, 3:], a.means[:, 3:], atol=1e-9)
    assert np.all(np.einsum("ij,ij->i", b.means[1:, 3:], b.means[:-1, 3:]) > 0)
    np.testing.assert_allclose(b.durations, a.durations, atol=1e-9)


def test_keyframe_and_trajectory_demos_mix_with_durations_from_the_trajectories():
    trajectory_demo = _robot_demo(0)
    keyframe_demo = _keyframe_demo(trajectory_demo.x[[0, 240, 480, 719]])
    spd = learn([trajectory_demo, _robot_demo(1), keyframe_demo], ROBOT)
    assert "demonstrated" in spd.metadata["duration_sources"]
    assert spd.duration == pytest.approx(3.0, rel=0.1)


def test_config_rejects_bad_values_naming_the_field():
    for field, value in [
        ("threshold", 0.0),
        ("threshold", float("nan")),
        ("cutoff_hz", -2.0),
        ("keyframe_speed", 0),
        ("covariance_regularization", 0.0),
        ("quaternion_start", -1),
        ("quaternion_start", 1.5),
        ("weights", (1.0, -1.0)),
        ("weights", ()),
        ("reproduction_rate_hz", float("inf")),
        ("cluster_distance_threshold", -1.0),
    ]:
        with pytest.raises(ValueError, match=f"LearningConfig.{field}"):
            LearningConfig(**{field: value})
    with pytest.raises(ValueError, match="unknown field 'treshold'"):
        LearningConfig().replace(treshold=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        LearningConfig().threshold = 2.0


def test_config_and_demonstrations_must_agree():
    demos = [_keyframe_demo(KEYFRAMES)] * 2
    with pytest.raises(ValueError, match="LearningConfig.weights: expected 3 weights"):
        learn(demos, weights=(1.0, 1.0))
    with pytest.raises(ValueError, match="quaternion_start"):
        learn(demos, quaternion_start=0)
    with pytest.raises(ValueError, match=r"demonstrations\[1\]: 2-D states"):
        learn([_keyframe_demo(KEYFRAMES), _keyframe_demo(KEYFRAMES[:, :2])])
    with pytest.raises(ValueError, match="at least one demonstration"):
        learn([])


def test_learn_is_reachable_from_the_top_level_and_accepts_overrides():
    spd = klfd.learn([_keyframe_demo(KEYFRAMES)] * 2, threshold=0.5, keyframe_speed=1.0)
    assert spd.metadata["config"]["keyframe_speed"] == 1.0
    assert isinstance(spd, klfd.SPD)
