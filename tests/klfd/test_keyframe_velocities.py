"""Estimated velocities at keyframe clusters (klfd.keyframe_velocities)."""

from __future__ import annotations

import numpy as np

from klfd.demonstration import Demonstration
from klfd.learning import LearningConfig, learn_stages


def circle_clicks(n=9, seconds=4.0, offset=0.0):
    angle = np.linspace(0.0, 2 * np.pi, n)
    x = np.column_stack([100 + 50 * np.cos(angle) + offset, 100 + 50 * np.sin(angle)])
    return Demonstration(np.linspace(0.0, seconds, n), x, keyframe=np.ones(n, dtype=bool))


def test_without_the_option_keyframes_have_zero_velocity_and_with_it_interior_ones_move():
    demos = [circle_clicks(offset=k) for k in range(3)]
    config = LearningConfig(threshold=1.0, keyframe_speed=250.0)
    plain = learn_stages(demos, config).spd
    moving = learn_stages(demos, config.replace(keyframe_velocities=True)).spd
    assert np.all(plain.velocities == 0)
    assert np.all(moving.velocities[[0, -1]] == 0)
    assert np.all(np.linalg.norm(moving.velocities[1:-1], axis=1) > 10.0)  # px/s around the circle
    np.testing.assert_allclose(moving.means, plain.means)
    np.testing.assert_allclose(moving.durations, plain.durations)
    assert moving.metadata["estimated_keyframe_velocities"] == list(range(1, moving.n_clusters - 1))


def test_a_keyframe_circle_reproduced_with_velocities_is_rounder():
    demos = [circle_clicks(offset=k) for k in range(3)]
    config = LearningConfig(threshold=1.0, keyframe_speed=250.0)
    centre = np.array([101.0, 100.0])
    worst = {}
    for option in (False, True):
        spd = learn_stages(demos, config.replace(keyframe_velocities=option)).spd
        path = spd.reproduce()
        error = np.abs(np.linalg.norm(path.x - centre, axis=1) - 50.0)
        interval = np.clip(np.searchsorted(spd.knot_times, path.t, side="right") - 1, 0, spd.n_clusters - 2)
        worst[option] = np.array([error[interval == k].max() for k in range(spd.n_clusters - 1)])
    # straight chords between 45-degree clicks sag 50 (1 - cos 22.5°) ≈ 3.8 px inside the circle
    assert np.all(worst[False] > 3.0)
    # with velocities every interval is closer; away from the ends (which start and stop at rest) much closer
    assert np.all(worst[True] < worst[False])
    assert np.all(worst[True][2:-2] < 1.0)


def test_trajectory_clusters_keep_their_demonstrated_velocities():
    t = np.linspace(0.0, 2.0, 121)
    x = np.column_stack([100 + 60 * t, 100 + 20 * np.sin(2 * t)])
    demos = [Demonstration(t, x + k) for k in range(3)]
    config = LearningConfig(threshold=1.0, keyframe_speed=250.0, learner="aligned")
    plain = learn_stages(demos, config).spd
    option = learn_stages(demos, config.replace(keyframe_velocities=True)).spd
    np.testing.assert_allclose(option.velocities, plain.velocities)
    assert option.metadata["estimated_keyframe_velocities"] == []
