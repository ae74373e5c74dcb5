"""The scripted virtual teacher (recorder/teacher/virtual_teacher.py) and running its scripts
in the real simulation (recorder/teacher/script_runner.py)."""

from __future__ import annotations

import numpy as np
import pytest

from recorder.teacher.goals import EVALUATION_GOAL, TEACHING_GOALS
from recorder.teacher.script_runner import run_script
from recorder.teacher.skill_plans import PLANS
from recorder.teacher.virtual_teacher import EVENTS, Variation, teacher_script
from recorder.world.poses import compose, yaw_quaternion
from recorder.world.world import REST_POSE_OBJECT, TeachingWorld, WorldConfig


def _frame(x, y, yaw=0.0):
    return np.array([x, y, 0.0]), yaw_quaternion(yaw)


def _names(script):
    return [e for _, e in script.events]


def test_trajectory_mode_marks_only_start_and_end():
    s = teacher_script("scoop", "trajectory", _frame(0.76, 0.0), seed=1)
    assert _names(s) == ["start", "end"]


def test_keyframe_mode_marks_the_start_pose_and_every_key_waypoint():
    s = teacher_script("scoop", "KD", _frame(0.76, 0.0), seed=1)
    n_key = sum(w.key for w in PLANS["scoop"].waypoints)
    names = _names(s)
    assert names[0] == "start" and names[-1] == "end"
    assert names.count("keyframe") == n_key
    assert "segment_on" not in names


def test_keyframe_marks_come_after_the_hand_has_settled():
    s = teacher_script("place", "keyframe", _frame(0.64, 0.0), seed=2)
    for t, name in s.events:
        if name == "keyframe":
            k = int(np.searchsorted(s.t, t))
            before = s.position_object[max(0, k - 20):k + 1]
            assert np.ptp(before, axis=0).max() < 0.004  # only tremor while settling


def test_hybrid_mode_has_one_trajectory_segment_between_keyframes():
    for skill in PLANS:
        names = _names(teacher_script(skill, "hybrid", _frame(0.7, 0.1), seed=3))
        assert names.count("segment_on") == names.count("segment_off") == 1
        assert names.index("segment_on") < names.index("segment_off")
        assert "keyframe" in names and set(names) <= set(EVENTS)


def test_place_releases_the_block_at_the_placement_in_every_mode():
    for mode in ("trajectory", "keyframe", "hybrid"):
        s = teacher_script("place", mode, _frame(0.64, -0.05), seed=4)
        (t_release,) = s.event_times("release")
        k = int(np.searchsorted(s.t, t_release))
        assert s.position_object[k, 2] == pytest.approx(PLANS["place"].waypoints[2].position[2], abs=0.01)


def test_same_seed_same_script_other_seed_varies_timing_and_amplitude():
    a = teacher_script("pour", None, _frame(0.7, 0.2), seed=5)
    b = teacher_script("pour", None, _frame(0.7, 0.2), seed=5)
    c = teacher_script("pour", None, _frame(0.7, 0.2), seed=6)
    assert np.array_equal(a.position, b.position) and a.events == b.events
    assert a.duration != c.duration
    n = min(len(a.t), len(c.t))
    assert np.abs(a.position_object[:n] - c.position_object[:n]).max() > 0.002


def test_no_variation_follows_the_nominal_plan_through_the_waypoints():
    s = teacher_script("scoop", "keyframe", _frame(0.76, 0.0), seed=0, variation=Variation.none())
    marks = [t for t, e in s.events if e == "keyframe"]
    key_wps = [w for w in PLANS["scoop"].waypoints if w.key]
    for t, w in zip(marks, key_wps):
        k = int(np.searchsorted(s.t, t))
        np.testing.assert_allclose(s.position_object[k], w.position, atol=1e-9)


def test_script_starts_at_the_rest_pose_and_is_placed_by_the_object_frame():
    frame = _frame(0.7, 0.2, yaw=0.4)
    s = teacher_script("pour", None, frame, seed=7, rate_hz=50.0)
    np.testing.assert_allclose(s.position_object[0], REST_POSE_OBJECT["pour"][0], atol=1e-12)
    p, q = compose(frame, (s.position_object, s.quaternion_object))
    np.testing.assert_allclose(p, s.position)
    np.testing.assert_allclose(np.abs(np.sum(q * s.quaternion, axis=1)), 1.0, atol=1e-12)
    assert np.allclose(np.diff(s.t), 1 / 50)
    assert all(t in set(s.t.tolist()) for t, _ in s.events)
    assert len(s.actions()) == len(s.t) and s.actions()[0].t == 0.0


def test_unknown_skill_or_mode_is_rejected():
    with pytest.raises(ValueError, match="skill"):
        teacher_script("stir", None, _frame(0.7, 0), seed=0)
    with pytest.raises(ValueError, match="mode"):
        teacher_script("scoop", "mixed", _frame(0.7, 0), seed=0)


def test_goal_constants_cover_every_skill_with_three_teaching_goals():
    assert set(TEACHING_GOALS) == set(EVALUATION_GOAL) == set(PLANS)
    for skill, goals in TEACHING_GOALS.items():
        assert len(goals) == 3 and EVALUATION_GOAL[skill] not in goals


@pytest.mark.slow
def test_keyframe_placement_demonstration_puts_the_block_on_the_target():
    goal = TEACHING_GOALS["place"][0]
    with TeachingWorld(WorldConfig(skill="place", goal_xy=goal, n_beans=0)) as w:
        run = run_script(w, teacher_script("place", None, w.object_frame, seed=11))
        assert [e for _, e in run.events].count("release") == 1
        assert not run.final.block_held
        assert np.linalg.norm(run.final.block_position[:2] - np.array(goal)) < 0.01
        lag = np.linalg.norm(run.tool_pose_base[:, :3] - run.hand_target[:, :3], axis=1)
        assert np.nanmax(lag) < 0.03


@pytest.mark.slow
def test_a_short_scoop_gathers_beans_and_keeps_them():
    with TeachingWorld(WorldConfig(skill="scoop", goal_xy=TEACHING_GOALS["scoop"][1], n_beans=250,
                                   settle_time=0.5)) as w:
        run = run_script(w, teacher_script("scoop", None, w.object_frame, seed=1, tempo=1.5), record_every=24)
        assert run.beans_in_spoon[0] == 0
        assert run.final.beans_in_spoon >= 10
        assert run.final.beans_in_cup == 0


@pytest.mark.slow
def test_pour_moves_most_of_the_spoon_load_into_the_cup():
    goal = EVALUATION_GOAL["pour"]
    with TeachingWorld(WorldConfig(skill="pour", goal_xy=goal, spoon_load=24, settle_time=0.3)) as w:
        load = w.state().beans_in_spoon
        run = run_script(w, teacher_script("pour", None, w.object_frame, seed=2, tempo=1.3), record_every=24)
        assert run.final.beans_in_cup >= 0.7 * load
        assert run.final.beans_in_spoon <= 0.2 * load
