"""Synthetic hybrid demonstrations of a two-object skill with a known
answer, for tests and benchmarks of task-parameterised learning
(``docs/task-parameters.md``).

A scoop-and-pour in the robot base frame, states [px, py, pz, qx, qy, qz, qw]
(m, unit x-y-z-w): a keyframe at a start pose fixed in the base; a keyframe
above object A ("bowl"); a trajectory segment that scoops through A (in
A's frame); a keyframe at a carry pose fixed in the base; a keyframe above
object B ("cup"); a trajectory segment that tilts the tool over B (in B's
frame); a keyframe back at the start. A and B stand on the ground (z = 0)
at independent places and headings (their yaw), so every phase sits in
exactly one frame: the base, A or B.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from klfd.demonstration import Demonstration
from klfd.quaternion import multiply

START = np.array([0.35, 0.0, 0.45])
CARRY = np.array([0.5, 0.0, 0.35])
DOWN = np.array([1.0, 0.0, 0.0, 0.0])  # tool pointing down: π about x
ABOVE = np.array([0.0, 0.0, 0.15])
SCOOP = np.array([[-0.05, 0.0, 0.06], [0.0, 0.0, 0.02], [0.05, 0.0, 0.07]])  # in A's frame
SCOOP_TILT = np.array([0.5, 0.0, -0.4])  # rad about the frame's y axis
POUR_AT = np.array([0.0, -0.04, 0.12])  # in B's frame
POUR_TILT = np.array([0.0, 1.2])  # rad about the frame's x axis
RATE_HZ = 100.0
SEGMENT_SECONDS = 1.5


def yaw_pose(x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """An object's frame on the ground: position (3,) m, quaternion (4,)."""
    return np.array([x, y, 0.0]), Rotation.from_rotvec([0.0, 0.0, yaw]).as_quat()


def in_base(pose, positions: np.ndarray, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tool positions (n, 3) and quaternions (n, 4) given in ``pose``'s frame, in the base frame."""
    origin, turn = pose
    return (origin + Rotation.from_quat(turn).apply(positions),
            multiply(np.broadcast_to(turn, quaternions.shape), quaternions))


def _tilted(axis: int, angles: np.ndarray) -> np.ndarray:
    rotation_vectors = np.zeros((len(angles), 3))
    rotation_vectors[:, axis] = angles
    return multiply(np.broadcast_to(DOWN, (len(angles), 4)), Rotation.from_rotvec(rotation_vectors).as_quat())


def _smooth_step(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _through(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Minimum-jerk pieces through ``points`` (m, k) at phases s (n,) in [0, 1]."""
    pieces = len(points) - 1
    piece = np.minimum((s * pieces).astype(int), pieces - 1)
    local = _smooth_step(s * pieces - piece)
    return points[piece] + local[:, None] * (points[piece + 1] - points[piece])


def two_object_demonstration(bowl, cup, rng: np.random.Generator | None = None, noise: float = 5e-4) -> Demonstration:
    """One hybrid demonstration for object poses ``bowl`` and ``cup``
    (``(position (3,), quaternion (4,))`` each; module docstring)."""
    rng = np.random.default_rng(0) if rng is None else rng
    n = int(SEGMENT_SECONDS * RATE_HZ)
    s = np.linspace(0.0, 1.0, n)
    scoop_p, scoop_q = in_base(bowl, _through(SCOOP, s), _tilted(1, _through(SCOOP_TILT[:, None], s)[:, 0]))
    pour_p, pour_q = in_base(cup, np.tile(POUR_AT, (n, 1)), _tilted(0, _through(POUR_TILT[:, None], s)[:, 0]))
    above_bowl = in_base(bowl, ABOVE[None], DOWN[None])
    above_cup = in_base(cup, ABOVE[None], DOWN[None])
    pieces = [
        (START[None], DOWN[None], True), (above_bowl[0], above_bowl[1], True), (scoop_p, scoop_q, False),
        (CARRY[None], DOWN[None], True), (above_cup[0], above_cup[1], True), (pour_p, pour_q, False),
        (START[None], DOWN[None], True),
    ]
    times, states, marks, clock = [], [], [], 0.0
    for positions, quaternions, marked in pieces:
        count = len(positions)
        times.append(clock + np.arange(count) / RATE_HZ)
        clock = times[-1][-1] + 1.0
        states.append(np.column_stack((positions, quaternions)))
        marks.append(np.full(count, marked))
    x = np.concatenate(states)
    x[:, :3] += rng.normal(scale=noise, size=(len(x), 3))
    x[:, 3:] += rng.normal(scale=2 * noise, size=(len(x), 4))
    x[:, 3:] /= np.linalg.norm(x[:, 3:], axis=1, keepdims=True)
    return Demonstration(np.concatenate(times), x, keyframe=np.concatenate(marks))


def two_object_set(bowls, cups, seed: int = 0):
    """Demonstrations for every (bowl, cup) pair of placements given as
    (x, y, yaw) triples, with their frames ``{"base", "bowl", "cup"}``:
    ``(demonstrations, frames)``, one dict of poses per demonstration."""
    rng = np.random.default_rng(seed)
    demos, frames = [], []
    identity = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    for bowl in bowls:
        for cup in cups:
            bowl_pose, cup_pose = yaw_pose(*bowl), yaw_pose(*cup)
            demos.append(two_object_demonstration(bowl_pose, cup_pose, rng))
            frames.append({"base": identity, "bowl": bowl_pose, "cup": cup_pose})
    return demos, frames


TEACHING_BOWLS = ((0.45, -0.25, -0.3), (0.55, -0.18, 0.0), (0.5, -0.32, 0.3))
TEACHING_CUPS = ((0.42, 0.22, 0.25), (0.58, 0.3, -0.2), (0.5, 0.16, 0.0))
"""3 × 3 placements (x m, y m, yaw rad), bowl and cup varied independently."""
