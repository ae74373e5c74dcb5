"""Turning a skill about its goal object's vertical axis where the arm cannot
do it as taught (``evaluation.skill_turn``): the turns tried, the turned
world, and the learned pour at (0.62, 0.23), out of reach as taught (joint 4,
the elbow, past its limit) and done turned."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evaluation.skill_turn import candidate_turns, describe_turns, search_turns
from evaluation.trials import TrialSettings, TrialSpec, resample_poses, turned_reasons
from recorder.world.objects import SKILL_TURN_SYMMETRY_DEG

POUR_MODEL = Path(__file__).resolve().parents[1] / "recorder" / "world" / "data" / "pour.klfd.spd.json"
"""The KLfD model 'klfd teach sessions/pour.toml && klfd learn' wrote (session seed 2000)."""
OUT_OF_REACH_AS_TAUGHT = (0.62, 0.23)


def _pour_spec(goal_xy, spoon_load=1, turn=False) -> TrialSpec:
    import klfd

    trajectory = klfd.SPD.load(POUR_MODEL).reproduce(rate_hz=100.0)
    t, x = resample_poses(np.asarray(trajectory.t), np.asarray(trajectory.x), 100.0)
    return TrialSpec(skill="pour", method="klfd", location=f"map ({goal_xy[0]:.3f}, {goal_xy[1]:.3f})",
                     goal_xy=tuple(goal_xy), trial=0, seed=7, t=t, x=x, n_beans=0,
                     world_options={"spoon_load": spoon_load, "settle_time": 0.0},
                     settings=TrialSettings(turn_about_object=turn))


def test_turns_are_tried_nearest_first_within_the_objects_symmetry():
    assert candidate_turns(0.0, 10.0)[:4] == [10.0, -10.0, 20.0, -20.0]
    assert candidate_turns(0.0, 10.0)[-1] == 180.0 and len(candidate_turns(0.0, 10.0)) == 35
    assert candidate_turns(90.0) == [90.0, -90.0, 180.0]
    assert candidate_turns(180.0) == [180.0]
    assert candidate_turns(None) == []
    assert "every 10°" in describe_turns(0.0) and describe_turns(180.0).endswith("+180°")
    # the bowl is long and narrow: only a half turn; the cup and the place target: any turn
    assert SKILL_TURN_SYMMETRY_DEG == {"scoop": 180.0, "pour": 0.0, "place": 0.0}


def test_a_turned_world_turns_the_start_pose_about_the_object_and_leaves_the_object():
    from recorder.world.world import REST_POSE_OBJECT, TeachingWorld, WorldConfig

    config = WorldConfig(skill="place", goal_xy=(0.64, -0.05), mode="replay", settle_time=0.0)
    with TeachingWorld(config) as taught:
        np.testing.assert_allclose(taught.skill_frame[1], taught.object_frame[1])
        taught_frame, taught_rest = taught.object_frame, taught.rest_pose
    with TeachingWorld(replace(config, skill_turn=math.radians(30.0))) as turned:
        np.testing.assert_allclose(turned.object_frame[0], taught_frame[0])
        np.testing.assert_allclose(turned.object_frame[1], taught_frame[1])
        yaw = turned.object_yaw + math.radians(30.0)
        local = REST_POSE_OBJECT["place"][0]
        expected = taught_frame[0] + [math.cos(yaw) * local[0] - math.sin(yaw) * local[1],
                                      math.sin(yaw) * local[0] + math.cos(yaw) * local[1], local[2]]
        np.testing.assert_allclose(turned.rest_pose[0], expected, atol=1e-12)
        assert np.linalg.norm(turned.rest_pose[0][:2] - taught_rest[0][:2]) > 0.04
        np.testing.assert_allclose(turned.state().tool_pose_base[:3], expected, atol=1e-3)


def test_the_pour_out_of_reach_as_taught_is_reachable_turned_about_the_cup():
    spec = _pour_spec(OUT_OF_REACH_AS_TAUGHT)
    reason = turned_reasons(spec, 0.0)[0]
    assert "\n" not in reason and "goal (0.620, 0.230)" in reason
    assert "lbr_iiwa_joint_4" in reason and "-2.094 rad" in reason
    reasons_at = lambda turn: turned_reasons(spec, turn)  # noqa: E731
    _, turn, tried = search_turns(reasons_at, SKILL_TURN_SYMMETRY_DEG["pour"])  # the nearest reachable turn
    assert turn is not None and abs(turn) <= 60.0 and tried >= 1
    assert turned_reasons(spec, turn)[0] == ""
    # the cup's exact symmetry alone (quarter turns) does not bring it into reach
    assert search_turns(reasons_at, 90.0)[1:] == (None, 3)


@pytest.mark.slow
def test_a_map_trial_turns_the_pour_and_names_turn_joint_and_limit_where_none_reaches():
    from evaluation.trials import run_trial

    spec = _pour_spec(OUT_OF_REACH_AS_TAUGHT, turn=True)
    row = run_trial(spec).row
    assert row["completed"], row["reason"]
    # the nearest turn whose plan stays inside the stops, not the nearest reachable one past them
    inside, nearest, _ = search_turns(lambda turn: turned_reasons(spec, turn), 0.0)
    assert row["skill_turn_deg"] == inside != 0
    assert nearest == inside or turned_reasons(spec, nearest)[1] != ""
    assert not run_trial(replace(spec, settings=TrialSettings())).row["completed"]
    # at a teaching goal the rule changes nothing: the same trial, bean for bean
    taught = _pour_spec((0.72, 0.08), spoon_load=12)
    with_rule, without = run_trial(replace(taught, settings=TrialSettings(turn_about_object=True))), run_trial(taught)
    assert with_rule.row["completed"] and with_rule.row["skill_turn_deg"] == 0.0
    assert with_rule.row["grams"] == without.row["grams"]
    np.testing.assert_array_equal(with_rule.series["bean_positions"], without.series["bean_positions"])
    # beyond the arm's reach whichever way the skill is turned: the taught frame's reason and the turns tried
    hopeless = run_trial(_pour_spec((1.30, 0.0), turn=True)).row
    assert not hopeless["completed"] and np.isnan(hopeless["skill_turn_deg"])
    reason = hopeless["reason"]
    assert "\n" not in reason and "goal (1.300, 0.000)" in reason and "beyond the arm's reach" in reason
    assert "every 10° to ±180° (35 turns): none reachable" in reason


QUICK_POUR_MODEL = Path(__file__).resolve().parent / "data" / "pour.quick.klfd.spd.json"
"""A KLfD pour model of a quick-profile session (sessions/pour.toml) whose plan
at (0.77, 0.08) reaches as taught only 4.1° past joint 2's stop (inside the
solver's soft allowance), which the replayed arm does not follow; at (0.72,
0.03) its branch needs joint 2 past the allowance (the answers inside the
limits flip the wrist between two samples, which the solver used to take)."""


def test_a_plan_past_a_stop_the_arm_stops_at_is_turned_to_one_inside_the_stops():
    import pybullet

    from evaluation.trials import plan_replay, stops_passed
    from recorder.world.world import TeachingWorld, WorldConfig

    t, x = _quick_pour_poses()
    spec = replace(_pour_spec((0.77, 0.08)), t=t, x=x)
    unreachable, past = turned_reasons(spec, 0.0)
    assert unreachable == ""  # reached, through the allowance
    assert past.startswith("lbr_iiwa_joint_2 planned") and "past its stop" in past
    assert float(past.split("planned ")[1].split("°")[0]) > 1.0  # the replayed arm reaches 0.4° past at most
    turn = search_turns(lambda t: turned_reasons(spec, t), SKILL_TURN_SYMMETRY_DEG["pour"])[0]
    assert turn == 10.0
    # off its branch as taught: unreachable, named by joint 2; the nearest turn inside the stops is found the same way
    spec = replace(_pour_spec((0.72, 0.03)), t=t, x=x)
    off_branch = turned_reasons(spec, 0.0)[0]
    assert "lbr_iiwa_joint_2 needs" in off_branch and "leaves the branch" in off_branch
    turn = search_turns(lambda t: turned_reasons(spec, t), SKILL_TURN_SYMMETRY_DEG["pour"])[0]
    assert turn == 10.0
    # the check reads the plan: a plan inside every stop passes, one moved past joint 2's upper stop does not
    world = TeachingWorld(WorldConfig(skill="pour", goal_xy=(0.72, 0.03), mode="replay", n_beans=0, spoon_load=0,
                                      settle_time=0.0, resting_beans=False,
                                      skill_turn=float(np.radians(turn))))
    try:
        replay = plan_replay(world, spec.t, spec.x, spec.settings)
        assert stops_passed(world, replay) == ""
        upper = float(pybullet.getJointInfo(world.arm, replay.joint_indices[1], physicsClientId=world.client)[9])
        replay.plan.q[5, 1] = upper + np.radians(2.0)
        assert stops_passed(world, replay).startswith("lbr_iiwa_joint_2 planned 2.0° past its stop")
        replay.plan.q[5, 1] = upper
        last_upper = float(pybullet.getJointInfo(world.arm, replay.joint_indices[6], physicsClientId=world.client)[9])
        replay.plan.q[7, 6] = last_upper + np.radians(3.0)  # the last joint may use the allowance, as the teacher's pours do
        assert stops_passed(world, replay) == ""
    finally:
        world.close()


def _quick_pour_poses() -> np.ndarray:
    import klfd

    trajectory = klfd.SPD.load(QUICK_POUR_MODEL).reproduce(rate_hz=100.0)
    return resample_poses(np.asarray(trajectory.t), np.asarray(trajectory.x), 100.0)
