"""One trial end to end in the real world (few beans, short paths): it
completes and measures, is a pure function of its spec (same seed, same row),
places the block near its target, and turns unreachable goals into
not-completed rows with their reason instead of raising."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evaluation.nominal_paths import nominal_path
from evaluation.trials import TrialSettings, TrialSpec, resample_poses, run_trial, trial_seed

FAST = TrialSettings(approach_min_s=0.3, hold_s=0.3)
WORLD = {"settle_time": 0.3}


def _spec(skill="place", goal=(0.66, 0.05), n_beans=0, seed=3, x=None, speed=2.0, **overrides):
    t, path = nominal_path(skill, speed=speed)
    values = dict(skill=skill, method="klfd", location="test", goal_xy=goal, trial=0, seed=seed, t=t,
                  x=path if x is None else x, n_beans=n_beans, world_options=WORLD, settings=FAST,
                  source="model/klfd.spd.json")
    values.update(overrides)
    return TrialSpec(**values)


def test_trial_seed_is_stable_and_independent_of_method():
    assert trial_seed(0, "scoop", "held-out (0.760, 0.030)", 2) == trial_seed(0, "scoop", "held-out (0.760, 0.030)", 2)
    seeds = {trial_seed(0, "scoop", "held-out", k) for k in range(10)}
    assert len(seeds) == 10
    assert trial_seed(1, "scoop", "held-out", 0) != trial_seed(0, "scoop", "held-out", 0)


def test_resample_keeps_end_points_and_unit_quaternions():
    t, x = nominal_path("scoop")
    grid, samples = resample_poses(t, x, 20.0)
    assert grid[0] == 0.0 and grid[-1] == pytest.approx(t[-1])
    np.testing.assert_allclose(samples[[0, -1]], x[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(samples[:, 3:], axis=1), 1.0)


def test_place_trial_releases_the_block_on_its_target():
    result = run_trial(_spec())
    row = result.row
    assert row["completed"], row["reason"]
    assert row["placement_error_m"] < 0.01
    assert np.isnan(row["grams"])
    assert row["tracking_error_m"] < 1e-3
    assert row["source"] == "model/klfd.spd.json"
    assert result.series["q"].shape == (len(result.series["t"]), 7)
    assert {"world", "ik", "physics", "control"} <= set(result.timings)


def test_place_measure_responds_to_where_the_block_goes():
    t, x = nominal_path("place", speed=2.0)
    shifted = x.copy()
    shifted[:, 1] += 0.03  # the whole placement 3 cm to the side
    row = run_trial(_spec(x=shifted)).row
    assert row["completed"], row["reason"]
    assert 0.02 < row["placement_error_m"] < 0.04


@pytest.mark.slow
def test_scoop_trial_with_few_beans_is_a_pure_function_of_its_spec():
    spec = _spec("scoop", goal=(0.76, 0.0), n_beans=60, speed=2.0)
    first, second = run_trial(spec), run_trial(spec)
    assert first.row["completed"], first.row["reason"]
    assert first.row == second.row
    np.testing.assert_array_equal(first.series["bean_positions"], second.series["bean_positions"])
    grams = first.row["grams"]
    assert grams >= 0 and abs(grams / 0.35 - round(grams / 0.35)) < 1e-9
    assert first.series["grams_in_spoon"].shape == first.series["t"].shape
    other = run_trial(_spec("scoop", goal=(0.76, 0.0), n_beans=60, speed=2.0, seed=4))
    assert not np.array_equal(other.series["bean_positions"], first.series["bean_positions"])


def test_unreachable_samples_make_a_not_completed_row_naming_the_goal():
    t, x = nominal_path("place", speed=2.0)
    far = x.copy()
    far[len(far) // 2:, 2] += 1.5  # 1.5 m above the target: out of reach
    row = run_trial(_spec(x=far)).row
    assert not row["completed"]
    assert row["reason"].startswith("unreachable at goal (0.660, 0.050)") and "\n" not in row["reason"]
    assert "the first unreachable of" in row["reason"] and " s): " in row["reason"]  # its index and time


def test_goal_out_of_the_world_is_a_not_completed_row_not_an_exception():
    row = run_trial(_spec(goal=(1.8, 0.0))).row
    assert not row["completed"]
    assert "reach" in row["reason"]


def test_a_demonstration_the_solver_cannot_follow_on_its_own_branch_is_planned_on_the_teachers():
    # demo 004 of the pour session (goal (0.64, 0.28)), resampled at 50 Hz with its recorded joints: from
    # the world's start pose the solver's own branch needs joint 2 past its stop at sample 138
    from evaluation.trials import UnreachableReplay, plan_replay
    from recorder.world.inverse_kinematics import SOFT_LIMIT_MARGIN_RAD
    from recorder.world.world import TeachingWorld, WorldConfig

    data = np.load(Path(__file__).parent / "data" / "pour_demo_off_branch.npz")
    settings = TrialSettings()
    with TeachingWorld(WorldConfig(skill="pour", goal_xy=tuple(data["goal_xy"]), n_beans=0, spoon_load=0,
                                   settle_time=0.0, mode="replay")) as world:
        with pytest.raises(UnreachableReplay, match="lbr_iiwa_joint_2"):
            plan_replay(world, data["t"], data["x"], settings)
        replay = plan_replay(world, data["t"], data["x"], settings, q_reference=data["q"])
        plan, targets, planned_end = replay.plan, replay.targets, replay.planned_end
        lower, upper = world.joint_limits()
        margin = SOFT_LIMIT_MARGIN_RAD + 1e-9
        assert np.all(plan.q >= lower - margin) and np.all(plan.q <= upper + margin)
        assert np.max(np.abs(np.diff(plan.q, axis=0))) < 0.25  # one branch
        np.testing.assert_allclose(planned_end, targets[-1, :3], atol=2e-3)
