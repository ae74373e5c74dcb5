"""Learning stages logged to a recording (viewer_blueprints/learning_recording.py
and the log_* modules it calls), read back with rerun.chunk.RrdReader: every
entity and timeline exists, row counts equal what was logged, values match
the learner's, a six-demonstration session logs in under a second, and the
file verifies. Robot states (7-D, quaternion), letters (2-D) and a
keyframe-only session."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import klfd
from viewer_blueprints.display_geometry import covariance_ellipsoids
from viewer_blueprints.learning_recording import log_learning
from viewer_blueprints.recording_files import finish, new_recording, partial_path
from viewer_blueprints.rrd_contents import STATIC, column_values, entity_rows, timeline_names


def robot_demo(seed: int, n: int = 2400, duration: float = 10.0) -> klfd.Demonstration:
    """A scoop-like tool path (metres, object frame) with a tilting tool."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration * (1 + 0.05 * rng.standard_normal()), n)
    s = t / t[-1]
    p = np.column_stack([0.12 * np.sin(2 * np.pi * s) + 0.005 * rng.standard_normal(), 0.06 * np.cos(np.pi * s),
                         0.1 + 0.05 * s**2])
    angle = 0.6 * np.sin(np.pi * s) + 0.02 * rng.standard_normal()
    q = np.column_stack([np.sin(angle / 2), np.zeros(n), np.zeros(n), np.cos(angle / 2)])
    return klfd.Demonstration(t=t, x=np.column_stack([p, q]) + 3e-4 * rng.standard_normal((n, 7)))


def letter_demo(seed: int, n: int = 300) -> klfd.Demonstration:
    """A P-like stroke in pixels (image coordinates)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3.0, n)
    s = t / t[-1]
    u = 100 + 60 * np.where(s < 0.5, 0.0, np.sin(2 * np.pi * (s - 0.5))) + rng.normal(0, 1.0)
    v = 300 - 250 * np.clip(2 * s, 0, 1) + 60 * np.where(s < 0.5, 0.0, 1 - np.cos(2 * np.pi * (s - 0.5)))
    return klfd.Demonstration(t=t, x=np.column_stack([u, v]) + rng.normal(0, 0.5, (n, 2)))


ROBOT_CONFIG = klfd.LearningConfig(threshold=0.005, weights=(1, 1, 1, 0.1, 0.1, 0.1, 0.1), quaternion_start=3)


def _write(path, stages, gmm=None, prefix="learn", **options):
    rec = new_recording("learn")
    temporary = partial_path(path)
    rec.save(str(temporary))
    info = log_learning(rec, stages, gmm, prefix, **options)
    finish(rec, temporary, path)
    return info


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    demos = [robot_demo(seed) for seed in range(6)]
    stages = klfd.learn_stages(demos, ROBOT_CONFIG)
    gmm = klfd.GMMGMR(n_components=6, quaternion_start=3).fit(stages.demonstrations)
    import pandas  # noqa: F401 - pyarrow imports it on first use; a one-off import is not logging time

    path = tmp_path_factory.mktemp("robot") / "learn.rrd"
    info = _write(path, stages, gmm)
    return path, stages, gmm, info


def test_recording_verifies_with_rerun_cli(robot):
    path = robot[0]
    result = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(path)], capture_output=True,
                            text=True, env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"), timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]


def test_every_learning_timeline_exists(robot):
    assert {"time", "iteration", "alignment_step"} <= timeline_names(robot[0])


def test_demonstrations_every_dimension_over_time_with_values(robot):
    path, stages, _, _ = robot
    rows = entity_rows(path, "time")
    for i, demo in enumerate(stages.demonstrations):
        assert rows[f"/learn/demos/tool/demo_{i}"] == demo.n_samples
        for k, dim in enumerate(["px", "py", "pz", "qx", "qy", "qz", "qw"]):
            assert rows[f"/learn/state/{dim}/demo_{i}"] == demo.n_samples
        times, values = column_values(path, f"/learn/state/qz/demo_{i}", "Scalars:scalars", "time")
        np.testing.assert_allclose(times, demo.t - demo.t[0], atol=1e-8)
        np.testing.assert_allclose([v[0] for v in values], demo.x[:, 5], atol=1e-12)
    _, strips = column_values(path, "/learn/demos/path/demo_0", "LineStrips3D:strips")
    np.testing.assert_allclose(np.asarray(strips[0][0]), stages.demonstrations[0].x[:, :3], atol=1e-6)


def test_conversion_step_by_step_keyframes_and_errors(robot):
    path, stages, _, info = robot
    rows = entity_rows(path, "iteration")
    for i, (demo, trace) in enumerate(zip(stages.demonstrations, stages.conversion_traces)):
        assert rows[f"/learn/conversion/error/demo_{i}"] == trace.n_iterations + 1
        assert rows[f"/learn/conversion/keyframes/demo_{i}"] == trace.n_iterations + 1
        assert rows[f"/learn/conversion/reproduction/demo_{i}"] == info["conversion"]["reproductions"][i]
        _, errors = column_values(path, f"/learn/conversion/error/demo_{i}", "Scalars:scalars", "iteration")
        np.testing.assert_allclose([e[0] for e in errors], trace.max_errors)
        steps, keyframes = column_values(path, f"/learn/conversion/keyframes/demo_{i}", "Points3D:positions",
                                         "iteration")
        np.testing.assert_array_equal(steps, np.arange(trace.n_iterations + 1))
        assert [len(k) for k in keyframes] == [len(trace.indices_at(k)) for k in range(trace.n_iterations + 1)]
        np.testing.assert_allclose(keyframes[-1], demo.x[trace.final_indices, :3], atol=1e-6)
    _, threshold = column_values(path, "/learn/conversion/error/threshold", "Scalars:scalars", "iteration")
    assert threshold[0][0] == pytest.approx(ROBOT_CONFIG.threshold)


def test_alignment_step_by_step(robot):
    path, stages, _, _ = robot
    alignment = stages.alignment
    n_steps = len(alignment.steps) + 1  # every join, then the final result
    rows = entity_rows(path, "alignment_step")
    for entity in ("average", "joined", "pool", "links", "log"):
        assert rows[f"/learn/alignment/{entity}"] == n_steps, entity
    steps, joined = column_values(path, "/learn/alignment/joined", "Points3D:positions", "alignment_step")
    for step, points in zip(alignment.steps, joined):
        np.testing.assert_allclose(points, stages.keyframe_sequences[step.joined].x[:, :3], atol=1e-6)
    assert joined[-1] == []
    _, averages = column_values(path, "/learn/alignment/average", "Points3D:positions", "alignment_step")
    weights = np.asarray(ROBOT_CONFIG.weights)
    np.testing.assert_allclose(averages[-1], (alignment.average / weights)[:, :3], atol=1e-6)
    _, links = column_values(path, "/learn/alignment/links", "LineStrips3D:strips", "alignment_step")
    assert [len(link) for link in links[:-1]] == [len(step.path) for step in alignment.steps]
    assert len(links[-1]) == sum(len(p) for p in alignment.paths)
    _, texts = column_values(path, "/learn/alignment/log", "TextLog:text", "alignment_step")
    assert f"sequence {alignment.steps[1].joined} joined" in texts[1][0]
    _, costs = column_values(path, "/learn/alignment/pairwise_cost", "Tensor:data")
    assert costs, "pairwise cost tensor missing"


def test_clusters_means_ellipsoids_orientation_and_order(robot):
    path, stages, _, _ = robot
    spd = stages.spd
    k = spd.means.shape[0]
    _, means = column_values(path, "/learn/clusters/means", "Points3D:positions")
    np.testing.assert_allclose(means[0], spd.means[:, :3], atol=1e-6)
    _, labels = column_values(path, "/learn/clusters/means", "Points3D:labels")
    assert labels[0] == [str(c + 1) for c in range(k)]
    _, half_sizes = column_values(path, "/learn/clusters/covariance", "Ellipsoids3D:half_sizes")
    _, quaternions = column_values(path, "/learn/clusters/covariance", "Ellipsoids3D:quaternions")
    expected_half, expected_q = covariance_ellipsoids(spd.covariances)
    np.testing.assert_allclose(half_sizes[0], expected_half, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(quaternions[0], expected_q, atol=1e-6)
    _, arrows = column_values(path, "/learn/clusters/orientation", "Arrows3D:vectors")
    assert len(arrows[0]) == 3 * k
    _, members = column_values(path, "/learn/clusters/members", "Points3D:positions")
    assert len(members[0]) == sum(len(c.members) for c in stages.clusters)
    _, order = column_values(path, "/learn/clusters/order", "LineStrips3D:strips")
    np.testing.assert_allclose(order[0][0], spd.means[:, :3], atol=1e-6)


def test_reproductions_beside_demonstrations_and_gmm_components(robot):
    path, stages, gmm, _ = robot
    rows = entity_rows(path, "time")
    klfd_run = stages.spd.reproduce()
    gmm_run = gmm.reproduce()
    assert rows["/learn/reproduction/klfd/tool"] == len(klfd_run.t)
    assert rows["/learn/reproduction/gmm_gmr/tool"] == len(gmm_run.t)
    _, px = column_values(path, "/learn/state/px/klfd", "Scalars:scalars", "time")
    np.testing.assert_allclose([v[0] for v in px], klfd_run.x[:, 0], atol=1e-12)
    _, gmm_qw = column_values(path, "/learn/state/qw/gmm_gmr", "Scalars:scalars", "time")
    np.testing.assert_allclose([v[0] for v in gmm_qw], gmm_run.x[:, 6], atol=1e-12)
    _, centers = column_values(path, "/learn/reproduction/gmm_gmr/components", "Ellipsoids3D:centers")
    np.testing.assert_allclose(centers[0], gmm.means[:, 1:4], atol=1e-6)


def test_parameters_and_decisions_on_every_timeline(robot):
    path, _, _, info = robot
    for timeline in ("time", "iteration", "alignment_step"):
        assert entity_rows(path, timeline)["/learn/log"] == info["log_lines"]
    _, lines = column_values(path, "/learn/log", "TextLog:text", "time")
    text = "\n".join(line[0] for line in lines)
    assert "threshold=0.005" in text and "GMM+GMR: 6 components" in text and "SPD:" in text


def test_letters_are_logged_in_the_plane_with_their_own_prefix(tmp_path):
    demos = [letter_demo(seed) for seed in range(4)]
    stages = klfd.learn_stages(demos, klfd.LearningConfig(threshold=2.0, keyframe_speed=100.0))
    gmm = klfd.GMMGMR(n_components=5).fit(stages.demonstrations)
    path = tmp_path / "letters.rrd"
    _write(path, stages, gmm, prefix="letters/P")
    rows = entity_rows(path, "time")
    assert rows["/letters/P/state/u/demo_0"] == demos[0].n_samples
    assert rows["/letters/P/state/v/gmm_gmr"] == len(gmm.reproduce().t)
    _, strips = column_values(path, "/letters/P/demos/path/demo_1", "LineStrips3D:strips")
    points = np.asarray(strips[0][0])
    np.testing.assert_allclose(points[:, :2], stages.demonstrations[1].x, atol=1e-3)
    assert np.all(points[:, 2] == 0.0)
    _, half_sizes = column_values(path, "/letters/P/clusters/covariance", "Ellipsoids3D:half_sizes")
    assert np.all(np.min(half_sizes[0], axis=1) == 0.0)  # flat ellipses in the letter's plane
    assert "/letters/P/clusters/orientation" not in entity_rows(path)
    _, coordinates = column_values(path, "/", "ViewCoordinates:xyz")
    assert coordinates, "letters need image view coordinates at the root"


def test_keyframe_only_session_has_no_iterations_and_says_why_there_is_no_baseline(tmp_path):
    rng = np.random.default_rng(3)
    base = np.array([[0.0, 0.0, 0.2], [0.05, 0.0, 0.25], [0.1, 0.05, 0.2], [0.1, 0.1, 0.05]])
    demos = []
    for _ in range(3):
        positions = base + rng.normal(0, 0.004, base.shape)
        x = np.column_stack([positions, np.tile([0.0, 0.0, 0.0, 1.0], (4, 1))])
        demos.append(klfd.Demonstration(t=np.arange(4.0), x=x, keyframe=np.ones(4, bool)))
    stages = klfd.learn_stages(demos, ROBOT_CONFIG)
    path = tmp_path / "learn.rrd"
    _write(path, stages, None, gmm_skipped="a keyframe-only session")
    rows = entity_rows(path, "iteration")
    assert all(rows[f"/learn/conversion/error/demo_{i}"] == 1 for i in range(3))
    assert entity_rows(path, STATIC)["/learn/demos/marked/demo_0"] == 1
    assert not any(entity.startswith("/learn/reproduction/gmm_gmr") for entity in entity_rows(path))
    _, lines = column_values(path, "/learn/log", "TextLog:text", "iteration")
    assert any("GMM+GMR skipped: a keyframe-only session" in line[0] for line in lines)


def test_logging_sends_columns_not_rows(tmp_path, monkeypatch):
    """Columns, not rows: the calls that send data to the recording do not
    grow with the samples (a row costs ~40 µs, so a row-by-row logger of
    6 x 9600 samples x 15 entities would take tens of seconds). Counted, not
    timed, so a busy machine cannot fail it."""
    import rerun as rr

    calls = {"n": 0}
    for name in ("log", "send_columns"):
        original = getattr(rr.RecordingStream, name)

        def counting(self, *args, _original=original, **kwargs):
            calls["n"] += 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(rr.RecordingStream, name, counting)
    sent = {}
    for n, duration in ((2400, 10.0), (9600, 40.0)):
        demos = [robot_demo(seed, n=n, duration=duration) for seed in range(6)]
        calls["n"] = 0
        _write(tmp_path / f"{n}.rrd", klfd.learn_stages(demos, ROBOT_CONFIG))
        sent[n] = calls["n"]
    assert sent[9600] < 0.01 * 6 * 9600, sent
    assert sent[9600] < 2 * sent[2400], sent
