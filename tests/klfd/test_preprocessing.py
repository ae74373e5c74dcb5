"""Preparing demonstrations: quaternion sign continuity, smoothing per segment, derivatives."""

import numpy as np
from scipy.spatial.transform import Rotation

from klfd.demonstration import Demonstration
from klfd.filtering import smoothed_derivatives
from klfd.preprocessing import motion_segments, prepare_demonstrations, smooth_demonstration


def _pose_demo(n=480, seed=0, keyframe=None):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 240.0
    q = Rotation.from_rotvec(np.outer(t, [0.0, 0.6, 0.3])).as_quat()
    x = np.column_stack([0.1 * t, np.sin(t), q]) + rng.normal(scale=1e-3, size=(n, 6))
    return Demonstration(t, x, keyframe=keyframe)


def test_trajectory_demo_is_smoothed_with_derivatives_at_every_sample():
    demo = _pose_demo()
    prepared = smooth_demonstration(demo, 2.0)
    x_s, v, a = smoothed_derivatives(demo.t, demo.x[:, :2], 2.0)
    np.testing.assert_allclose(prepared.x[:, :2], x_s)
    np.testing.assert_allclose(prepared.velocity[:, :2], v)
    np.testing.assert_allclose(prepared.acceleration[:, :2], a)
    assert np.std(np.diff(prepared.x[:, 0], 2)) < 0.1 * np.std(np.diff(demo.x[:, 0], 2))


def test_smoothing_never_mixes_samples_across_a_marked_keyframe():
    n = 400
    t = np.arange(n) / 240.0
    x = np.where(t[:, None] < t[200], 0.0, 1.0) * np.ones((1, 2))  # a step at the keyframe
    keyframe = np.zeros(n, bool)
    keyframe[200] = True
    prepared = smooth_demonstration(Demonstration(t, x, keyframe=keyframe), 2.0)
    np.testing.assert_allclose(prepared.x[:200], 0.0, atol=1e-12)
    np.testing.assert_allclose(prepared.x[201:], 1.0, atol=1e-12)
    np.testing.assert_array_equal(prepared.velocity[200], 0.0)
    np.testing.assert_array_equal(prepared.keyframe, keyframe)


def test_marked_keyframes_and_one_sample_segments_keep_their_state_at_rest():
    keyframe = np.ones(5, bool)
    keyframe[2] = False  # a one-sample segment
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    x = np.arange(10.0).reshape(5, 2)
    demo = Demonstration(t, x, keyframe=keyframe)
    segments, fixed = motion_segments(demo)
    assert segments == [] and fixed.tolist() == [0, 1, 2, 3, 4]
    prepared = smooth_demonstration(demo, 2.0)
    np.testing.assert_array_equal(prepared.x, x)
    np.testing.assert_array_equal(prepared.velocity, 0.0)


def test_measured_velocities_are_smoothed_like_the_positions():
    t = np.arange(480) / 240.0
    rng = np.random.default_rng(2)
    x = np.column_stack([np.sin(t), np.cos(t)])
    v = np.column_stack([np.cos(t), -np.sin(t)]) + rng.normal(scale=0.01, size=(480, 2))
    prepared = smooth_demonstration(Demonstration(t, x, velocity=v), 2.0)
    inner = slice(50, -50)
    assert np.max(np.abs(prepared.velocity[inner] - np.column_stack([np.cos(t), -np.sin(t)])[inner])) < 0.005
    assert np.max(np.abs(prepared.acceleration[inner] + x[inner])) < 0.05


def test_no_cutoff_keeps_positions_and_differentiates_them():
    demo = _pose_demo()
    prepared = smooth_demonstration(demo, None)
    np.testing.assert_array_equal(prepared.x[:, :2], demo.x[:, :2])
    np.testing.assert_allclose(prepared.velocity[:, 0], np.gradient(demo.x[:, 0], demo.t, edge_order=2))


def test_quaternions_are_continuous_within_and_across_demos_and_unit_after_smoothing():
    base = _pose_demo(seed=0)
    flipped_mid = base.x.copy()
    flipped_mid[150:, 2:] *= -1.0
    flipped_all = _pose_demo(seed=1).x * np.array([1, 1, -1, -1, -1, -1])
    demos = [base, Demonstration(base.t, flipped_mid), Demonstration(base.t, flipped_all)]
    prepared = prepare_demonstrations(demos, 2.0, quaternion_start=2)
    for demo in prepared:
        q = demo.x[:, 2:]
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.99)
        assert q[0] @ prepared[0].x[0, 2:] > 0.99
        # velocity is tangent to the unit sphere
        np.testing.assert_allclose(np.einsum("ij,ij->i", q, demo.velocity[:, 2:]), 0.0, atol=1e-9)
    np.testing.assert_allclose(prepared[1].x, prepared[0].x, atol=1e-12)
