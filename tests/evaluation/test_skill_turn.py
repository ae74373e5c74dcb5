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
        # the last joint may use the allowance, as the teacher's pours do
        replay.plan.q[7, 6] = last_upper + np.radians(3.0)
        assert stops_passed(world, replay) == ""
    finally:
        world.close()


def _quick_pour_poses() -> np.ndarray:
    import klfd

    trajectory = klfd.SPD.load(QUICK_POUR_MODEL).reproduce(rate_hz=100.0)
    return resample_poses(np.asarray(trajectory.t), np.asarray(trajectory.x), 100.0)


def _pour_session(directory: Path, model: Path = QUICK_POUR_MODEL) -> Path:
    """A pour session directory holding only what evaluating its KLfD model needs: the
    manifest's session facts (sessions/pour.toml's, a small spoon load) and the model file."""
    import json
    import shutil

    (directory / "model").mkdir(parents=True)
    shutil.copy(model, directory / "model" / "klfd.spd.json")
    facts = {"skill": "pour", "n_beans": 0, "spoon_load": 20, "settle_time": 0.3, "time_step": 1.0 / 240.0,
             "teaching_goals": [[0.72, 0.08], [0.70, 0.20], [0.64, 0.28]], "evaluation_goal": [0.68, 0.16]}
    (directory / "manifest.json").write_text(json.dumps({"format": "klfd.session_manifest", "version": 1,
                                                         "session": facts, "demos": []}))
    return directory


ONE_MILLIMETRE_OUT = (0.62, 0.24)
"""3.3 cm outside the pour's teaching goals' hull: as taught, the start pose needs
joint 4 at -2.177 rad, the tool 1.3 mm short of it at the soft allowance (-2.164 rad)."""


@pytest.mark.slow
def test_a_single_goal_evaluation_turns_the_pour_its_start_pose_misses_by_a_millimetre(tmp_path, capsys):
    """``klfd evaluate --goal`` runs the goal map's rule: the pour whose start
    pose is out of reach as taught (joint 4, the elbow, is fixed by the tool
    pose, so no elbow swivel reaches it) is turned about the cup and pours."""
    import pandas as pd

    from workstation.cli.main import main

    session = _pour_session(tmp_path / "pour")
    arguments = ["evaluate", str(session), "--methods", "klfd", "--trials", "1", "--workers", "1", "--quiet",
                 "--no-recording", "--goal", f"{ONE_MILLIMETRE_OUT[0]},{ONE_MILLIMETRE_OUT[1]}"]
    assert main(arguments) == 0
    row = pd.read_csv(session / "metrics.csv").iloc[0]
    assert row["completed"], row["reason"]
    assert row["grams"] > 0 and row["skill_turn_deg"] != 0 and abs(row["skill_turn_deg"]) <= 60
    # the same turn as a map trial at that goal: one rule, one code path
    spec = replace(_pour_spec(ONE_MILLIMETRE_OUT), t=_quick_pour_poses()[0], x=_quick_pour_poses()[1])
    assert search_turns(lambda turn: turned_reasons(spec, turn), SKILL_TURN_SYMMETRY_DEG["pour"])[0] == \
        row["skill_turn_deg"]
    # as taught (--no-turn) it is out of reach: joint 4 at the start pose, 1.3 mm short; refused before
    # any trial runs, the turned evaluation's results kept
    before = (session / "metrics.csv").read_bytes()
    capsys.readouterr()
    assert main(arguments + ["--no-turn"]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert "start pose" in error and "lbr_iiwa_joint_4 needs -2.177 rad" in error and "1.3 mm" in error
    assert "nothing was run or moved" in error
    assert (session / "metrics.csv").read_bytes() == before


# ------------------------------------------------ a skill of two objects: turns about each object

SCOOP_POUR_TASK_MODEL = Path(__file__).resolve().parent / "data" / "scoop_pour.klfd.task_spd.json"
"""The TP-KLfD model 'klfd learn' wrote for the full scoop_pour session (sessions/scoop_pour.toml, its 9
demonstrations, seed 4000)."""
EDGE_PAIR = ((0.69, -0.10), (0.62, 0.20))
"""A pair of the full session's map, the cup 5 cm outside its teaching positions' hull: as placed, TP-KLfD's path
needs joint 4 (the elbow) past its limit."""


def test_object_turns_are_tried_smallest_total_first_the_cups_before_the_bowls_half_turn():
    from evaluation.skill_turn import candidate_object_turns, describe_candidate, describe_object_turns
    from recorder.world.objects import OBJECT_TURN_SYMMETRY_DEG

    assert OBJECT_TURN_SYMMETRY_DEG["bowl"] == 180.0 and OBJECT_TURN_SYMMETRY_DEG["cup"] == 0.0
    candidates = candidate_object_turns({"bowl": 180.0, "cup": 0.0})
    assert len(candidates) == 2 * 36 - 1  # every combination once, the placement as it is not among them
    assert candidates[:3] == [{"bowl": 0.0, "cup": 10.0}, {"bowl": 0.0, "cup": -10.0}, {"bowl": 0.0, "cup": 20.0}]
    assert candidates[34:37] == [{"bowl": 0.0, "cup": 180.0}, {"bowl": 180.0, "cup": 0.0},
                                 {"bowl": 180.0, "cup": 10.0}]
    totals = [abs(c["bowl"]) + abs(c["cup"]) for c in candidates]
    assert totals == sorted(totals)
    assert candidate_object_turns({"bowl": 180.0}) == [{"bowl": 180.0}]
    assert describe_candidate({"bowl": 180.0, "cup": -10.0}) == "bowl +180°, cup -10°"
    assert describe_object_turns({"bowl": 180.0, "cup": 0.0}) == ("turned about the objects' vertical axes: the bowl "
                                                                  "by +180°, the cup every 10° to ±180°")
    # the row's columns: each object's turn, the bowl's also the skill frame's; NaN where none was reachable
    from evaluation.trials import _turn_columns

    spec = TrialSpec(skill="scoop_pour", method="klfd_task", location="pair", goal_xy=(0.74, -0.1), trial=0, seed=1,
                     t=np.zeros(2), x=np.zeros((2, 7)),
                     world_options={"object_poses": {"bowl": (0.74, -0.1, 0.0), "cup": (0.72, 0.1, 0.0)}})
    assert _turn_columns(spec, {"bowl": 180.0, "cup": -10.0}) == {"bowl_turn_deg": 180.0, "cup_turn_deg": -10.0,
                                                                 "skill_turn_deg": 180.0}
    assert _turn_columns(spec, 0.0) == {"skill_turn_deg": 0.0, "bowl_turn_deg": 0.0}
    assert all(math.isnan(v) for v in _turn_columns(spec, float("nan")).values())


def _scoop_pour_pair_spec(directory: Path, turn: bool) -> TrialSpec:
    """klfd_task's trial at :data:`EDGE_PAIR` (yaws by the pair map's rule), a session directory holding its model."""
    import shutil

    from evaluation.pair_map import placed_yaw, teaching_positions
    from evaluation.session_plan import PlacementTurns, learned_path
    from recorder.teacher.session_config import load_session

    (directory / "model").mkdir(parents=True, exist_ok=True)
    shutil.copy(SCOOP_POUR_TASK_MODEL, directory / "model" / "klfd.task_spd.json")
    placements = load_session(Path(__file__).resolve().parents[2] / "sessions" / "scoop_pour.toml").teaching_placements
    taught = teaching_positions(placements, ("bowl", "cup"), with_yaw=True)
    placed = {name: (x, y, placed_yaw(x, y, taught[name])) for name, (x, y) in zip(("bowl", "cup"), EDGE_PAIR)}
    path = learned_path(directory, "klfd_task", placed)
    return TrialSpec(skill="scoop_pour", method="klfd_task", location="pair map edge", goal_xy=EDGE_PAIR[0], trial=0,
                     seed=7, t=path.t, x=path.x, n_beans=0,
                     world_options={"settle_time": 0.0, "object_poses": placed},
                     settings=TrialSettings(turn_about_object=turn),
                     placement_turns=PlacementTurns(str(directory), "klfd_task", placed) if turn else None)


@pytest.mark.slow
def test_the_scoop_pour_pair_out_of_reach_as_placed_completes_with_the_cup_turned(tmp_path):
    from evaluation.skill_turn import search_candidates
    from evaluation.trials import _candidate_spec, run_trial

    as_placed = run_trial(_scoop_pour_pair_spec(tmp_path, turn=False)).row
    assert not as_placed["completed"]
    reason = as_placed["reason"]  # the one-line reason, unchanged
    assert "\n" not in reason and reason.startswith("unreachable at goal (0.690, -0.100): ")
    assert "lbr_iiwa_joint_4 needs" in reason and "past its limit -2.094 rad" in reason
    assert as_placed["bowl_turn_deg"] == 0.0 and as_placed["cup_turn_deg"] == 0.0

    spec = _scoop_pour_pair_spec(tmp_path, turn=True)
    candidates = spec.placement_turns.candidates()
    inside, reachable, tried = search_candidates(lambda c: turned_reasons(*_candidate_spec(spec, c)), candidates)
    assert inside is not None and inside["bowl"] == 0.0 and inside["cup"] != 0.0 and tried >= 2
    # each candidate is the model reproduced again: turning the cup moves the pour, not the scoop
    turned, goal_turn = _candidate_spec(spec, inside)
    assert goal_turn == 0.0 and turned.x.shape[1] == 7 and turned.q_reference is None
    assert np.abs(turned.x[-1, :3] - spec.x[-1, :3]).max() > 0.005
    np.testing.assert_allclose(turned.x[0, :3], spec.x[0, :3], atol=0.005)  # the scoop starts where it did
    row = run_trial(spec).row
    assert row["completed"], row["reason"]
    assert row["bowl_turn_deg"] == 0.0 and row["cup_turn_deg"] == inside["cup"] and row["skill_turn_deg"] == 0.0
