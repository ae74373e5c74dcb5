"""Regression: the learned pour keeps the demonstrations' tilt.

``tests/data/pour_demonstrations.npz`` holds the six tool-pose
demonstrations of a ``klfd teach sessions/pour.toml`` session (seed 2000),
every second sample (120 Hz), ``t{i}`` seconds and ``x{i}`` [p (m), q
(x-y-z-w)] in the cup's frame. Their tilt (the spoon's z axis from
vertical) peaks at 101-110°. The aligned learner must keep the peak and the
time spent tilted, and so must the paper's chain at its preset's threshold
(2.5 mm, chosen on scooping, ``docs/learning-parameters.md``). At the
preset's former 5 mm the paper's chain reproduces a 94° peak, which leaves
beans in the spoon: §4.2's connected components put every demonstration's
tilt up, peak and tilt back into one cluster, whose mean is none of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from klfd.demonstration import Demonstration
from klfd.learning import learn_stages
from workstation.presets import ROBOT, ROBOT_PAPER

DATA = Path(__file__).resolve().parents[1] / "data" / "pour_demonstrations.npz"


def tilt_deg(x: np.ndarray) -> np.ndarray:
    z = Rotation.from_quat(x[:, 3:7]).apply([0.0, 0.0, 1.0])
    return np.degrees(np.arccos(np.clip(z[:, 2], -1.0, 1.0)))


def seconds_above(t, x, degrees: float) -> float:
    return float(np.sum(np.gradient(t)[tilt_deg(x) > degrees]))


def pour_demonstrations() -> list[Demonstration]:
    with np.load(DATA) as data:
        return [Demonstration(data[f"t{i}"], data[f"x{i}"].astype(float)) for i in range(6)]


def test_both_learners_keep_the_pour_tilt_at_their_presets():
    demos = pour_demonstrations()
    peaks = [tilt_deg(d.x).max() for d in demos]
    dwell = [seconds_above(d.t, d.x, 95.0) for d in demos]
    for config in (ROBOT, ROBOT_PAPER):
        reproduction = learn_stages(demos, config).spd.reproduce()
        assert min(peaks) - 1.0 <= tilt_deg(reproduction.x).max() <= max(peaks), config.learner
        assert min(dwell) <= seconds_above(reproduction.t, reproduction.x, 95.0) <= max(dwell), config.learner


def test_the_paper_chain_at_the_former_threshold_clips_the_tilt_in_one_coarse_cluster():
    demos = pour_demonstrations()
    peaks = [tilt_deg(d.x).max() for d in demos]
    former = learn_stages(demos, ROBOT_PAPER.replace(threshold=0.005))
    # the failure the preset's threshold avoids
    assert tilt_deg(former.spd.reproduce().x).max() < min(peaks) - 5.0
    # why: one cluster holds several keyframes of every demonstration, from the tilt up to the peak
    widest = max(former.cluster_members, key=len)
    tilts = [tilt_deg(former.keyframe_sequences[demo].x[k:k + 1])[0] for demo, k in widest]
    assert np.bincount(widest[:, 0], minlength=len(demos)).min() >= 3
    assert min(tilts) < 60.0 and max(tilts) > 100.0
