"""The station's live relearning: the model after each demonstration is the
one ``klfd learn`` learns from the same demonstrations (its per-demonstration
caches change nothing), and GMM+GMR is fitted in a separate, lower-priority
process that a newer demonstration cancels."""

import json
import os
import time

import numpy as np
from scipy.spatial.transform import Rotation

from klfd.demonstration import Demonstration
from klfd.learning import learn_stages
from workstation.learn_session import LearnSettings, baseline_plan, fit_baseline
from workstation.station.live_learning import IncrementalLearner, LiveLearner


def scoops(count: int, samples: int = 600, seed: int = 3) -> list[Demonstration]:
    """Trajectory demonstrations of a dip and a lift in the object frame at 120 Hz, pose (7,) each."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(count):
        t = np.arange(samples) / 120.0
        s = t / t[-1]
        p = np.column_stack([0.02 * np.sin(np.pi * s), -0.15 + 0.25 * s, 0.2 - 0.17 * np.sin(np.pi * s)])
        p += rng.normal(scale=0.004, size=3) + rng.normal(scale=3e-4, size=p.shape)
        q = Rotation.from_rotvec(np.column_stack([0.6 * np.sin(np.pi * s), 0 * s, 0.1 * s])).as_quat()
        demos.append(Demonstration(t, np.column_stack([p, q])))
    return demos


def _document(spd) -> str:
    return json.dumps(spd.to_json_dict(), sort_keys=True)


def test_the_live_model_after_each_demonstration_is_the_batch_model():
    config = LearnSettings().learning
    demos = scoops(6)
    keyed = Demonstration(demos[2].t, demos[2].x, keyframe=np.isin(np.arange(demos[2].n_samples), [200, 400]))
    demos[2] = keyed  # a hybrid demonstration among them: anchors in the alignment
    live = IncrementalLearner(config)
    for count, demo in enumerate(demos, start=1):
        live.add(demo)
        assert _document(live.stages().spd) == _document(learn_stages(demos[:count], config).spd), count
    assert len(live.alignment_inputs._demos) == 6  # one entry per demonstration: only the new one was prepared


def test_gmm_gmr_is_fitted_in_a_lower_priority_process_and_a_newer_demonstration_cancels_it(tmp_path):
    settings = LearnSettings(write_recording=False)
    learned, errors = [], []
    learner = LiveLearner(tmp_path / "model", on_result=lambda r: learned.append((r.demonstrations, r.gmm)),
                          on_error=errors.append, settings=settings)
    try:
        demos = scoops(3)
        process = learner.fitter._process
        assert process.pid != os.getpid()
        deadline = time.monotonic() + 60
        while os.getpriority(os.PRIO_PROCESS, process.pid) == os.getpriority(os.PRIO_PROCESS, 0):
            assert time.monotonic() < deadline, "the fitting process never lowered its priority"
            time.sleep(0.05)
        assert os.getpriority(os.PRIO_PROCESS, process.pid) >= os.getpriority(os.PRIO_PROCESS, 0) + 10

        assert learner.wait_idle(60)
        learner.relearn(demos[0])
        assert learner.baseline_status()["state"] == "skipped"
        assert "at least two trajectory demonstrations" in learner.baseline_status()["message"]
        learner.relearn(demos[1])
        assert learner.baseline_status()["state"] == "fitting"
        learner.relearn(demos[2])  # the fit on two is stale: cancelled, the worker replaced
        assert learner.fitter.cancelled == 1 and learner.fitter._process is not process and process.poll() is not None
        assert learner.wait_idle(180), learner.baseline_status()
        assert errors == []
        status = learner.baseline_status()
        assert status["state"] == "fitted" and "on 3 trajectory demonstration(s)" in status["message"], status
        # published: first the SPD alone for each demonstration, then GMM+GMR for the third only
        assert [(n, gmm is None) for n, gmm in learned] == [(1, True), (2, True), (3, True), (3, False)]
        fitted = learned[-1][1]
        assert fitted.aligned_states.shape[0] == 3
        written = json.loads((tmp_path / "model" / "gmm_gmr.json").read_text())
        assert len(written["aligned_states"]) == 3
        # the same model as the batch fit of klfd learn
        stages = learner.learner.stages()
        batch, skipped = fit_baseline(stages, settings)
        assert skipped is None
        np.testing.assert_array_equal(batch.means, fitted.means)
        np.testing.assert_array_equal(batch.covariances, fitted.covariances)
        assert baseline_plan(stages, settings)[0].options == fitted.options
    finally:
        learner.close()
