"""Which trials an evaluation runs: learned models at the held-out goal,
each demonstration replayed at its own teaching location, seeds shared by
methods for a paired comparison, and errors that name what is missing."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from evaluation.session_plan import default_methods, parse_methods, plan_session, recorded_path
from klfd.errors import ParameterError, UserError


@pytest.fixture(scope="module")
def session(learned_small_scoop):
    return learned_small_scoop


def test_parse_methods_keeps_table_order_and_names_unknown_ones():
    assert parse_methods("gmm_gmr, demos") == ["demos", "gmm_gmr"]
    with pytest.raises(UserError, match="'spline'"):
        parse_methods("klfd,spline")
    with pytest.raises(UserError, match="none given"):
        parse_methods(" , ")


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_plan_places_models_at_the_held_out_goal_and_demos_at_their_own(session):
    facts = json.loads((session / "manifest.json").read_text())["session"]
    plan = plan_session(session, ["demos", "klfd", "gmm_gmr"], trials=3, replays=2)
    demos = [s for s in plan.specs if s.method == "demos"]
    learned = [s for s in plan.specs if s.method != "demos"]
    assert len(demos) == 2 * len(facts["teaching_goals"]) * facts["demos_per_location"]
    assert len(learned) == 6 and {s.goal_xy for s in learned} == {tuple(facts["evaluation_goal"])}
    assert {s.goal_xy for s in demos} == {tuple(g) for g in facts["teaching_goals"]}
    assert all(s.n_beans == facts["n_beans"] for s in plan.specs)
    assert all(s.world_options["settle_time"] == facts["settle_time"] for s in plan.specs)
    # paired seeds: trial k of both learned methods sees the same beans; trials differ from one another
    klfd = {s.trial: s.seed for s in learned if s.method == "klfd"}
    gmm = {s.trial: s.seed for s in learned if s.method == "gmm_gmr"}
    assert klfd == gmm and len(set(klfd.values())) == 3
    for spec in plan.specs:
        assert spec.x.shape == (spec.t.shape[0], 7) and spec.t[0] == 0.0
    assert {s.source for s in learned} == {"model/klfd.spd.json", "model/gmm_gmr.json"}
    # the learned skills at the held-out goal turn where out of reach, as the goal map's do; the demos as taught
    assert all(s.settings.turn_about_object for s in learned) and not any(s.settings.turn_about_object for s in demos)
    taught = plan_session(session, ["klfd"], trials=1, turn_skills=False)
    assert not taught.specs[0].settings.turn_about_object


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_a_demo_replays_its_whole_recording_from_start_to_end(session):
    from recorder.files.session_reader import read_session

    demo = read_session(session)[0]
    t, x = recorded_path(demo)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    end = next(e for e in demo.events if e["event"] == "end")
    assert t[-1] == pytest.approx(end["time_ns"] * 1e-9 - demo.start_time, abs=demo.times[1] - demo.times[0])
    np.testing.assert_allclose(np.linalg.norm(x[:, 3:], axis=1), 1.0, atol=1e-6)


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_default_methods_follow_the_model_files(session, tmp_path):
    assert default_methods(session) == ["demos", "klfd", "klfd_paper", "gmm_gmr"]
    copy = tmp_path / "copy"
    shutil.copytree(session, copy)
    (copy / "model/gmm_gmr.json").unlink()
    assert default_methods(copy) == ["demos", "klfd", "klfd_paper"]
    (copy / "model/klfd_paper.spd.json").unlink()
    assert default_methods(copy) == ["demos", "klfd"]


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_missing_held_out_goal_is_named(session, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(session, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    del manifest["session"]["evaluation_goal"]
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UserError, match="evaluation_goal"):
        plan_session(copy, ["klfd"])
    assert plan_session(copy, ["klfd"], trials=1, goal_xy=(0.75, 0.0)).held_out_xy == (0.75, 0.0)


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_bad_counts_and_missing_session_are_named(session, tmp_path):
    with pytest.raises(ParameterError, match="^trials: "):
        plan_session(session, ["klfd"], trials=0)
    with pytest.raises(UserError, match="manifest.json"):
        plan_session(tmp_path, ["klfd"])


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once) and learns it once more
def test_klfd_cov_reproduces_klfd_s_file_covariance_aware_and_a_trial_of_it_completes(session, tmp_path):
    """``klfd_cov``: the default learner's file reproduced covariance-aware (§4.3.1). Learned with a
    regularisation below the exact-variance threshold, each cluster of three demonstrations has directions
    of zero variance, which the path passes exactly while it leaves the means elsewhere; a real trial of
    it completes and measures grams."""
    from evaluation.trials import run_trial
    from klfd.covariance_reproduction import EXACT_VARIANCE, covariance_aware_knots
    from klfd.spd.model import SPD
    from workstation.cli.main import main

    copy = tmp_path / "exact"
    shutil.copytree(session, copy, ignore=shutil.ignore_patterns("model", "learn.*"))
    assert main(["learn", str(copy), "--no-recording", "--covariance-regularization", "1e-15"]) == 0
    plan = plan_session(copy, ["klfd", "klfd_cov"], trials=1)
    quintic, covariance = plan.specs
    assert (quintic.method, covariance.method) == ("klfd", "klfd_cov")
    assert quintic.source == covariance.source == "model/klfd.spd.json"
    assert covariance.x.shape == (covariance.t.size, 7) and np.all(np.isfinite(covariance.x))
    n = min(quintic.t.size, covariance.t.size)
    apart = np.linalg.norm(covariance.x[:n, :3] - quintic.x[:n, :3], axis=1)
    assert 1e-4 < apart.max() < 0.02  # another path (0.1 mm to 2 cm away), not another skill
    spd = SPD.load(copy / "model/klfd.spd.json")
    np.testing.assert_allclose(covariance.x, spd.reproduce(rate_hz=100.0, method="covariance").x)
    knots, _, _ = covariance_aware_knots(spd)
    exact, off_mean = 0, 0.0
    for k in range(spd.n_clusters):
        variances, vectors = np.linalg.eigh(spd.covariances[k])
        null, soft = vectors[:, variances <= EXACT_VARIANCE], vectors[:, variances > EXACT_VARIANCE]
        exact += null.shape[1]
        # exact to 0.1 µm (m, quaternion units): the soft directions' precisions reach 1e8 and limit the LU
        assert np.max(np.abs(null.T @ (knots[k] - spd.means[k])), initial=0.0) < 1e-7
        off_mean = max(off_mean, float(np.max(np.abs(soft.T @ (knots[k] - spd.means[k])))))
    assert exact >= spd.n_clusters  # every cluster has a zero-variance direction to pass exactly
    assert off_mean > 1e-5  # and leaves the means where the demonstrations vary, 100 times more
    from dataclasses import replace

    from evaluation.trials import TrialSettings

    row = run_trial(replace(covariance, n_beans=60, settings=TrialSettings(approach_min_s=0.3, hold_s=0.3),
                            world_options=dict(covariance.world_options, settle_time=0.3))).row
    assert row["method"] == "klfd_cov" and row["completed"], row["reason"]
    assert np.isfinite(row["grams"]) and row["grams"] >= 0.0
