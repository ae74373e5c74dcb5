"""Candidate frames of task-parameterised skills: poses, and robot states
expressed in them (Calinon 2016 §2: x^(j) = A_j⁻¹ (x − b_j); the project's
facts in ``docs/task-parameters.md``).

A frame pose is ``(position (3,) m, quaternion (4,) x-y-z-w)`` of the frame
in the robot base frame. A demonstration may carry a fixed pose per frame
or one pose per sample (positions (n, 3), quaternions (n, 4) or (4,)).

States are robot states: columns 0:3 a position in metres; the x-y-z-w
quaternion at ``quaternion_start`` (if any); every other column (e.g. a
gripper opening) is the same in every frame. For a pose with rotation R,
quaternion p and origin b, the state map from the frame to the base is
affine, ``x_base = T x_frame + c`` with ``T = blockdiag(R, L(p), I)``
(L(p) q = p ⊗ q, an orthogonal 4×4 map) and ``c = (b, 0, …)``. Velocities
and accelerations map with T alone: a frame is taken to be at rest at the
instant of each keyframe (objects stand still while the tool works on
them).

A pose equal to the identity leaves states exactly as they are (no
arithmetic), so a skill learned with the base as its only frame is
today's SPD bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from klfd.quaternion import conjugate, make_continuous, normalize


def left_product_matrix(p) -> np.ndarray:
    """L(p) (4, 4) with ``L(p) @ q == klfd.quaternion.multiply(p, q)`` (x-y-z-w)."""
    x, y, z, w = np.asarray(p, dtype=float)
    return np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])


def rotation_matrix(q) -> np.ndarray:
    """R (3, 3) of a unit x-y-z-w quaternion."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass(frozen=True, eq=False)
class FramePose:
    """One frame's pose in the base frame: ``position`` (3,) m and unit
    ``quaternion`` (4,) x-y-z-w."""

    position: np.ndarray
    quaternion: np.ndarray

    def __post_init__(self) -> None:
        position = np.asarray(self.position, dtype=float).reshape(-1)
        quaternion = np.asarray(self.quaternion, dtype=float).reshape(-1)
        if position.shape != (3,) or quaternion.shape != (4,):
            raise ValueError("frame pose: expected a position (3,) and a quaternion (4,), "
                             f"got {position.shape} and {quaternion.shape}")
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))) or np.linalg.norm(quaternion) < 0.5:
            raise ValueError("frame pose: expected finite numbers and a unit quaternion")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quaternion", normalize(quaternion))

    @property
    def is_identity(self) -> bool:
        return bool(np.all(self.position == 0.0) and np.all(self.quaternion[:3] == 0.0) and self.quaternion[3] == 1.0)

    def state_map(self, d: int, quaternion_start: int | None) -> tuple[np.ndarray, np.ndarray]:
        """``(T (d, d), c (d,))`` of ``x_base = T x_frame + c`` (module docstring)."""
        check_state_layout(d, quaternion_start)
        T = np.eye(d)
        T[:3, :3] = rotation_matrix(self.quaternion)
        if quaternion_start is not None:
            q = slice(quaternion_start, quaternion_start + 4)
            T[q, q] = left_product_matrix(self.quaternion)
        c = np.zeros(d)
        c[:3] = self.position
        return T, c

    def inverse_map(self, d: int, quaternion_start: int | None) -> tuple[np.ndarray, np.ndarray]:
        """``(T⁻¹, c)`` of ``x_frame = T⁻¹ (x_base − c)``."""
        T, c = self.state_map(d, quaternion_start)
        inverse = T.T.copy()  # every block is orthogonal
        if quaternion_start is not None:
            q = slice(quaternion_start, quaternion_start + 4)
            inverse[q, q] = left_product_matrix(conjugate(self.quaternion))
        return inverse, c


def check_state_layout(d: int, quaternion_start: int | None) -> None:
    """Raise ValueError unless states of ``d`` columns start with a position (3)
    and the quaternion does not overlap it."""
    if d < 3:
        raise ValueError(f"task frames: states need a position in columns 0:3, got {d} columns")
    if quaternion_start is not None and not 3 <= quaternion_start <= d - 4:
        raise ValueError(f"task frames: the quaternion at column {quaternion_start} must lie after the "
                         "position (columns 0:3)")


def as_frame_pose(value, source: str) -> FramePose:
    """A FramePose from a FramePose or a ``(position, quaternion)`` pair."""
    if isinstance(value, FramePose):
        return value
    try:
        position, quaternion = value
        return FramePose(position, quaternion)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{source}: expected (position (3,), quaternion (4,)): {error}") from None


def frame_poses_at(value, sample_times: np.ndarray, times: np.ndarray, source: str) -> list[FramePose]:
    """A demonstration's pose of one frame at ``times`` (m,) s.

    ``value`` is ``(position, quaternion)``: position (3,) or (n, 3) per
    sample of the demonstration (``sample_times`` (n,)), quaternion (4,) or
    (n, 4). Per-sample poses are interpolated linearly (quaternions
    sign-continuous, then renormalised)."""
    try:
        position, quaternion = value
    except (TypeError, ValueError):
        raise ValueError(f"{source}: expected (positions, quaternions)") from None
    position = np.asarray(position, dtype=float)
    quaternion = np.asarray(quaternion, dtype=float)
    n, m = len(sample_times), len(times)
    if position.shape == (3,) and quaternion.shape == (4,):
        return [FramePose(position, quaternion)] * m  # one object: its maps are built once
    if position.shape == (3,):
        positions = np.broadcast_to(position, (m, 3))
    elif position.shape == (n, 3):
        positions = np.column_stack([np.interp(times, sample_times, position[:, i]) for i in range(3)])
    else:
        raise ValueError(f"{source}: positions: expected shape (3,) or ({n}, 3), got {position.shape}")
    if quaternion.shape == (4,):
        quaternions = np.broadcast_to(quaternion, (m, 4))
    elif quaternion.shape == (n, 4):
        continuous = make_continuous(quaternion)
        quaternions = normalize(np.column_stack([np.interp(times, sample_times, continuous[:, i]) for i in range(4)]))
    else:
        raise ValueError(f"{source}: quaternions: expected shape (4,) or ({n}, 4), got {quaternion.shape}")
    return [FramePose(p, q) for p, q in zip(positions, quaternions)]


def to_frame(x: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, poses: list[FramePose], quaternion_start):
    """States, velocities, accelerations (m, d) given in the base frame,
    expressed in a frame whose pose at row i is ``poses[i]``; rows whose pose
    is the identity are returned unchanged (the same numbers)."""
    x, velocity, acceleration = (np.array(a, dtype=float) for a in (x, velocity, acceleration))
    d = x.shape[1]
    if poses and all(pose is poses[0] for pose in poses):
        if poses[0].is_identity:
            return x, velocity, acceleration
        inverse, c = poses[0].inverse_map(d, quaternion_start)
        return (x - c) @ inverse.T, velocity @ inverse.T, acceleration @ inverse.T
    maps: dict[int, tuple] = {}
    for i, pose in enumerate(poses):
        if pose.is_identity:
            continue
        if id(pose) not in maps:
            maps[id(pose)] = pose.inverse_map(d, quaternion_start)
        inverse, c = maps[id(pose)]
        x[i] = inverse @ (x[i] - c)
        velocity[i] = inverse @ velocity[i]
        acceleration[i] = inverse @ acceleration[i]
    return x, velocity, acceleration


def check_frames(frames, n_demonstrations: int) -> tuple:
    """The frame names shared by every demonstration's frame dict, in the
    first one's order; ValueError naming the demonstration otherwise."""
    frames = list(frames)
    if len(frames) != n_demonstrations:
        raise ValueError(f"frames: expected one dict of frame poses per demonstration ({n_demonstrations}), "
                         f"got {len(frames)}")
    if not frames or not isinstance(frames[0], dict) or not frames[0]:
        raise ValueError("frames[0]: expected a non-empty dict frame name -> (position, quaternion)")
    names = tuple(frames[0])
    for index, poses in enumerate(frames):
        if not isinstance(poses, dict) or set(poses) != set(names):
            got = sorted(poses) if isinstance(poses, dict) else type(poses).__name__
            raise ValueError(f"frames[{index}]: expected the frames {list(names)}, got {got}")
    return names


def demonstration_in_base(demonstration, pose, quaternion_start: int | None = 3):
    """A ``klfd.Demonstration`` recorded in a fixed frame (``pose``: the
    frame's (position (3,), quaternion (4,)) or FramePose in the base frame)
    as the same demonstration in the base frame: states x_base = T x + c
    (module docstring), times and keyframe marks unchanged."""
    from klfd.demonstration import Demonstration

    frame = as_frame_pose(pose, "demonstration frame")
    T, c = frame.state_map(demonstration.n_dims, quaternion_start)
    return Demonstration(demonstration.t, np.asarray(demonstration.x) @ T.T + c, keyframe=demonstration.keyframe)
