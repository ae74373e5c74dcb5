"""Hand waypoints to per-step targets (recorder/world/hand_path.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from recorder.world.hand_path import slerp, step_targets

DT = 1.0 / 240.0
START = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0])


def _yaw(angle):
    return [0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)]


def test_linear_targets_run_from_the_start_pose_to_the_last_waypoint():
    waypoints = [[1.0, 0.6, 0.0, 0.3, *_yaw(1.0)]]
    targets = step_targets(START, waypoints, DT)
    assert targets.shape == (240, 7)
    np.testing.assert_allclose(targets[-1], waypoints[0][1:], atol=1e-12)
    np.testing.assert_allclose(targets[119, 0], 0.5 + 0.1 * 120 / 240, atol=1e-12)
    angle = 2 * np.arctan2(targets[119, 5], targets[119, 6])
    assert angle == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(np.linalg.norm(targets[:, 3:], axis=1), 1.0, atol=1e-12)


def test_slerp_takes_the_short_arc():
    q0 = np.array([_yaw(0.1)])
    q1 = -np.array([_yaw(0.3)])  # same rotation, other hemisphere
    mid = slerp(q0, q1, np.array([0.5]))[0]
    assert 2 * np.arctan2(abs(mid[2]), abs(mid[3])) == pytest.approx(0.2, abs=1e-9)


def test_hold_keeps_each_waypoint_until_the_next_one_and_runs_the_duration():
    a, b = [0.0, 0.6, 0, 0.3, *_yaw(0)], [0.5, 0.7, 0, 0.3, *_yaw(0)]
    targets = step_targets(START, [a, b], DT, duration=1.0, interpolation="hold")
    assert targets.shape == (240, 7)
    assert np.all(targets[:120, 0] == 0.6) and np.all(targets[120:, 0] == 0.7)
    later = step_targets(START, [[0.1, *a[1:]]], DT, duration=0.2, interpolation="hold")
    assert np.all(later[:24] == START) and np.all(later[24:, 0] == 0.6)


def test_unknown_interpolation_is_rejected():
    with pytest.raises(ValueError, match="interpolation"):
        step_targets(START, [[1.0, *START]], DT, interpolation="cubic")
