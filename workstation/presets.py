"""The learning configuration of each domain: one ``klfd.LearningConfig``
preset per domain, read by the command line, the chain and the stage
runners (``klfd learn`` starts from :data:`ROBOT`, ``klfd letters`` from
:data:`LETTERS`); an option given on the command line replaces one field.

The paper gives no numbers for these ("determined empirically", §4.1); the
choices:

Robot (:data:`ROBOT`), state ``[px, py, pz, qx, qy, qz, qw]`` in the goal
object's frame (§5.2.2), ``quaternion_start`` = 3:

- weights 1 on positions (metres) and :data:`ROBOT_QUATERNION_WEIGHT` = 0.1
  on each quaternion component; a rotation by θ changes the quaternion by
  |Δq| = 2 sin(θ/4) ≈ θ/2, so it counts 0.05 m per radian: 1 cm ≈ 11.5°;
- ``threshold`` = 0.005: conversion stops when the spline through the
  keyframes stays within 5 mm (or ≈ 5.7° of tool orientation, or a mix) of
  the smoothed demonstration;
- ``keyframe_speed`` = 0.1 m/s (weighted units) for intervals no trajectory
  times (keyframe demonstrations, §4.3);
- the paper's 2 Hz filter; no cluster distance threshold (the paper's plain
  connected components).

Letters (:data:`LETTERS`), state ``[x, y]`` in pixels (§5.1):

- ``threshold`` = 4 px, about a tenth of the 38-px stroke;
- ``keyframe_speed`` = 250 px/s, a typical speed of careful mouse drawing;
- the paper's 2 Hz filter and connected components.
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


ROBOT = LearningConfig(threshold=0.005, weights=robot_weights(), keyframe_speed=0.1, quaternion_start=3)
"""Robot skills (scoop, pour, place) from 7-D tool poses in the object frame."""

LETTERS = LearningConfig(threshold=4.0, keyframe_speed=250.0)
"""2D letters from mouse positions in pixels."""

PRESETS = {"robot": ROBOT, "letters": LETTERS}
"""Every preset by domain name."""
