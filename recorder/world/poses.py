"""Rigid-body pose helpers for the teaching side.

A pose is ``(position (3,) m, quaternion (4,) x-y-z-w)``; a packed pose is one
array ``(7,) = [px, py, pz, qx, qy, qz, qw]``. ``compose(a, b)`` is
``T_a · T_b``: if ``a`` is the object frame in the base frame and ``b`` a tool
pose in the object frame, the result is the tool pose in the base frame.

The ``*_scalar`` functions work on plain tuples of floats: the world calls them
every physics step, where numpy's per-call overhead would dominate; they do
the same arithmetic in the same order as the array versions, so both give
bit-identical results. ``quaternion_multiply``, ``quaternion_conjugate``,
``quaternion_from_rotvec`` and ``rotvec_from_quaternion`` are
``klfd.quaternion.multiply``, ``conjugate``, ``from_rotation_vector`` and
``to_rotation_vector`` under the names the teaching side uses.
"""

from __future__ import annotations

import math

import numpy as np

from klfd.quaternion import conjugate as quaternion_conjugate
from klfd.quaternion import from_rotation_vector as quaternion_from_rotvec
from klfd.quaternion import multiply as quaternion_multiply
from klfd.quaternion import to_rotation_vector as rotvec_from_quaternion

__all__ = [
    "IDENTITY_QUATERNION", "compose", "compose_scalar", "inverse", "inverse_scalar", "matrix_from_quaternion",
    "pack", "quaternion_conjugate", "quaternion_error_scalar", "quaternion_from_euler", "quaternion_from_rotvec",
    "quaternion_multiply", "quaternion_multiply_scalar", "rotate", "rotate_scalar", "rotvec_from_quaternion",
    "unpack", "yaw_quaternion",
]

IDENTITY_QUATERNION = np.array([0.0, 0.0, 0.0, 1.0])


def rotate(q, v) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (4,)."""
    x, y, z, w = np.asarray(q, dtype=float)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion of ``Rz(yaw) · Ry(pitch) · Rx(roll)`` (angles in rad)."""
    qx = np.array([math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)])
    qy = np.array([0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)])
    qz = np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
    return quaternion_multiply(qz, quaternion_multiply(qy, qx))


def compose(a, b) -> tuple[np.ndarray, np.ndarray]:
    """``T_a · T_b`` for poses ``(p (..., 3), q (..., 4))``."""
    pa, qa = a
    pb, qb = b
    return np.asarray(pa) + rotate(qa, pb), quaternion_multiply(qa, qb)


def inverse(a) -> tuple[np.ndarray, np.ndarray]:
    """Inverse ``T_a⁻¹`` of a pose ``(p (3,), q (4,))``."""
    p, q = a
    qi = quaternion_conjugate(q)
    return -rotate(qi, p), qi


def pack(pose) -> np.ndarray:
    """``(p (..., 3), q (..., 4))`` → ``(..., 7)``."""
    return np.concatenate([np.asarray(pose[0], dtype=float), np.asarray(pose[1], dtype=float)], axis=-1)


def unpack(packed) -> tuple[np.ndarray, np.ndarray]:
    """``(..., 7)`` → ``(p (..., 3), q (..., 4))``."""
    packed = np.asarray(packed, dtype=float)
    return packed[..., :3], packed[..., 3:7]


def yaw_quaternion(yaw: float) -> np.ndarray:
    """Rotation by ``yaw`` rad about the vertical axis; (4,)."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


# --- scalar versions for the per-step loop -----------------------------------------


def quaternion_error_scalar(target, current) -> tuple[float, float, float]:
    """Rotation vector (world frame, rad) turning ``current`` into ``target``:
    the vector part of ``target ⊗ current⁻¹`` on the short way round."""
    tx, ty, tz, tw = target
    cx, cy, cz, cw = current
    # target ⊗ conj(current)
    x = -tw * cx + tx * cw - ty * cz + tz * cy
    y = -tw * cy + tx * cz + ty * cw - tz * cx
    z = -tw * cz - tx * cy + ty * cx + tz * cw
    w = tw * cw + tx * cx + ty * cy + tz * cz
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


def quaternion_multiply_scalar(a, b) -> tuple[float, float, float, float]:
    """``a ⊗ b`` of two x-y-z-w quaternions given as 4 floats (the same
    arithmetic as ``quaternion_multiply``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def rotate_scalar(q, v) -> tuple[float, float, float]:
    """Rotate the vector ``v`` (3 floats) by the unit quaternion ``q`` (4
    floats); the same arithmetic as ``rotate``."""
    ux, uy, uz, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return (vx + w * tx + (uy * tz - uz * ty),
            vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx))


def compose_scalar(a, b) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """``T_a · T_b`` for poses ``(p (3 floats), q (4 floats))``."""
    pa, qa = a
    pb, qb = b
    r = rotate_scalar(qa, pb)
    return (pa[0] + r[0], pa[1] + r[1], pa[2] + r[2]), quaternion_multiply_scalar(qa, qb)


def inverse_scalar(a) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """``T_a⁻¹`` of a pose ``(p (3 floats), q (4 floats))``."""
    p, (x, y, z, w) = a
    qi = (-x, -y, -z, w)
    r = rotate_scalar(qi, p)
    return (-r[0], -r[1], -r[2]), qi
