"""The learning configuration of each domain: one ``klfd.LearningConfig``
preset per domain, read by the command line, the chain and the stage
runners (``klfd learn`` starts from :data:`ROBOT`, ``klfd letters`` from
:data:`LETTERS`); an option given on the command line replaces one field.

Each domain has two presets: the default, learner ``aligned`` (joint
keyframes after a dense alignment, ``klfd.aligned_learning``), and the
paper's chain, learner ``paper`` (§4.1-§4.3 as published), which every
stage runs beside the default so its results are reported under the name
``paper``. The aligned learner's threshold is a quarter of the paper
chain's: 1 px against 4 px was chosen on the synthetic letters teacher and
the same ratio set the robot's 1.25 mm against the paper chain's 5 mm then
(the paper chain's robot threshold has since been chosen on scooping,
below; ``docs/learning-parameters.md``).

Both domains keep ``klfd.LearningConfig``'s ``mode_gap`` (5.2, chosen on
half of LASA: demonstrations that take clearly different ways are not
averaged across, ``klfd.modes``); on the robot benchmark's scoops it never
splits them (``docs/learning-parameters.md``).

The paper gives no numbers for these ("determined empirically", §4.1); the
choices:

Robot (:data:`ROBOT`), state ``[px, py, pz, qx, qy, qz, qw]`` in the goal
object's frame (§5.2.2), ``quaternion_start`` = 3:

- weights 1 on positions (metres) and :data:`ROBOT_QUATERNION_WEIGHT` = 0.1
  on each quaternion component; a rotation by θ changes the quaternion by
  |Δq| = 2 sin(θ/4) ≈ θ/2, so it counts 0.05 m per radian: 1 cm ≈ 11.5°;
- ``threshold`` = 0.0025 for the paper's chain: conversion stops when the
  spline through the keyframes stays within 2.5 mm (or ≈ 2.9° of tool
  orientation, or a mix) of the smoothed demonstration. Chosen once, on
  scooping only, as the paper chose its robot parameters (§4.1
  "determined empirically"): among 10, 5, 2.5 and 1.25 mm, the largest
  threshold within 1 g of the best mean grams when the chain learns from
  two teaching locations' demonstrations and scoops at the third (every
  location left out in turn; ``benchmarks/paper_parameters.py``), never at
  the held-out goal; checked, unchanged, on pouring
  (``docs/learning-parameters.md``, "The paper chain's robot threshold").
  It replaced 5 mm, at which §4.2's connected components join every
  pour's tilt up, peak and tilt back into one cluster and the pour is
  reproduced 13-22° short of the demonstrations' tilt;
- ``threshold`` = 0.00125 for the aligned learner (on the aligned mean): a
  quarter of the paper chain's former 5 mm, the letters' ratio;
- ``keyframe_speed`` = 0.1 m/s (weighted units) for intervals no trajectory
  times (keyframe demonstrations, §4.3);
- the paper's 2 Hz filter; no cluster distance threshold (the paper's plain
  connected components).

Letters (:data:`LETTERS`), state ``[x, y]`` in pixels (§5.1):

- ``threshold`` = 4 px for the paper's chain, about a tenth of the 38-px
  stroke; 1 px for the aligned learner;
- ``keyframe_speed`` = 250 px/s, a typical speed of careful mouse drawing;
- the Gaussian filter at :data:`LETTERS_CUTOFF_HZ` = 3.5 Hz (the paper
  names 2 Hz for the robot, §5.2.2, and no cut-off for the letters, whose
  §4.1 asks only for smoothed derivatives), for every method of the letters
  experiment alike, GMM+GMR included; connected components.
"""

from __future__ import annotations

from klfd.learning import LearningConfig

ROBOT_QUATERNION_WEIGHT = 0.1
"""Weight of each quaternion component against metres in the robot's state."""


def robot_weights(quaternion_weight: float = ROBOT_QUATERNION_WEIGHT) -> tuple[float, ...]:
    """Per-dimension weights of the 7-D robot state: 1 on the position (m),
    ``quaternion_weight`` on each of the four quaternion components."""
    w = float(quaternion_weight)
    return (1.0, 1.0, 1.0, w, w, w, w)


ALIGNED_THRESHOLD_RATIO = 0.25
"""The aligned learner's threshold over the paper chain's (module docstring)."""

ROBOT_PAPER = LearningConfig(threshold=0.0025, weights=robot_weights(), keyframe_speed=0.1, quaternion_start=3,
                             learner="paper")
"""Robot skills by the paper's chain (its threshold chosen on scooping, module docstring)."""

ROBOT_ALIGNED_THRESHOLD = 0.005 * ALIGNED_THRESHOLD_RATIO
"""The aligned learner's robot threshold, 1.25 mm: the letters' ratio to the
paper chain's threshold as it was when the ratio was set (5 mm); the paper
chain's later choice on scooping did not move it (module docstring)."""

ROBOT = ROBOT_PAPER.replace(learner="aligned", threshold=ROBOT_ALIGNED_THRESHOLD)
"""Robot skills (scoop, pour, place) from 7-D tool poses in the object frame (default learner)."""

LETTERS_CUTOFF_HZ = 3.5
"""Gaussian cut-off of the letters domain, Hz. Chosen on the synthetic mouse
teacher (seeds 0-2, trajectory input) among 2, 2.5, 3, 3.5, 4 and 6 Hz as
the lowest geometric-mean cost of the default learner (also its lowest
ratio to GMM+GMR); checked on the teacher's seeds 3-7 and on LASA
(``docs/learning-parameters.md``)."""

LETTERS_PAPER = LearningConfig(threshold=4.0, keyframe_speed=250.0, cutoff_hz=LETTERS_CUTOFF_HZ, learner="paper")
"""2D letters by the paper's chain."""

LETTERS = LETTERS_PAPER.replace(learner="aligned", threshold=LETTERS_PAPER.threshold * ALIGNED_THRESHOLD_RATIO)
"""2D letters from mouse positions in pixels (default learner)."""

PRESETS = {"robot": ROBOT, "letters": LETTERS}
"""Every preset by domain name."""

PAPER_PRESETS = {"robot": ROBOT_PAPER, "letters": LETTERS_PAPER}
"""The paper chain's preset of every domain."""


def paper_variant(config: LearningConfig, domain: str) -> LearningConfig:
    """``config`` learned by the paper's chain: itself when its learner is
    "paper", else with the learner and threshold of the domain's paper
    preset (the other fields, e.g. the clustering, as given)."""
    if config.learner == "paper":
        return config
    return config.replace(learner="paper", threshold=PAPER_PRESETS[domain].threshold)
