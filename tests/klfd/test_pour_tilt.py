"""Regression: the learned pour keeps the demonstrations' tilt.

``tests/data/pour_demonstrations.npz`` holds the six tool-pose
demonstrations of a ``klfd teach sessions/pour.toml`` session (seed 2000),
every second sample (120 Hz), ``t{i}`` seconds and ``x{i}`` [p (m), q
(x-y-z-w)] in the cup's frame. Their tilt (the spoon's z axis from
vertical) peaks at 101-110°. The paper's chain averages keyframes of
different phases into its clusters and reproduces a 94° peak, which leaves
beans in the spoon; the aligned learner must keep the peak and the time
spent tilted.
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


def test_the_aligned_learner_keeps_the_pour_tilt_the_paper_chain_clips():
    demos = pour_demonstrations()
    peaks = [tilt_deg(d.x).max() for d in demos]
    dwell = [seconds_above(d.t, d.x, 95.0) for d in demos]
    aligned = learn_stages(demos, ROBOT).spd.reproduce()
    paper = learn_stages(demos, ROBOT_PAPER).spd.reproduce()
    assert min(peaks) - 1.0 <= tilt_deg(aligned.x).max() <= max(peaks)
    assert min(dwell) <= seconds_above(aligned.t, aligned.x, 95.0) <= max(dwell)
    # the failure this guards against, as the paper's chain still shows it
    assert tilt_deg(paper.x).max() < min(peaks) - 5.0
