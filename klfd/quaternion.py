"""Unit quaternions in x-y-z-w order, for the orientation part of robot states
(paper §5.2: "coordinates and rotation quaternions of the end-effector").

Choices, where the paper is silent
----------------------------------
- *Sign.* q and -q are the same rotation. Component-wise filtering, DTW,
  means and splines need all quaternions on one hemisphere, so
  :func:`continuity_signs` flips samples so that consecutive samples have a
  non-negative dot product (within a sequence), and the whole sequence so
  that its component-wise mean points the same way as a reference (across
  sequences). Flipping a sample flips its velocity and acceleration too.
- *Average.* Cluster means use :func:`average`, the weighted eigenvector
  method of Markley, Cheng, Crassidis & Oshman (2007): the unit eigenvector of
  the largest eigenvalue of ``Σ w_i q_i q_iᵀ``. It is sign-invariant and is the
  rotation minimising the weighted sum of squared chordal distances. The sign
  of the result is chosen to agree with the members (non-negative weighted
  dot product).
- *Interpolation.* Splines run on the four components and the result is
  renormalised (:func:`normalize`, :func:`normalize_with_derivatives`); for
  keyframes a few tens of degrees apart this stays close to the geodesic.
- *Covariance.* Kept in the component coordinates of the state (a d×d
  covariance of the whole state), after the members are put on the mean's
  hemisphere. :func:`log_map` / :func:`exp_map` give the rotation-vector
  (tangent) coordinates for anyone who wants a 3×3 orientation covariance.
- *Rotation vectors.* :func:`to_rotation_vector` and
  :func:`from_rotation_vector` (axis × angle, radians) are the project's one
  conversion; the teaching side uses them under its own names
  (``recorder.world.poses``).
"""

from __future__ import annotations

import numpy as np


def normalize(q) -> np.ndarray:
    """Unit quaternions, shape (..., 4) -> (..., 4). A zero quaternion raises ValueError."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("quaternion: cannot normalise a zero quaternion")
    return q / norm


def normalize_with_derivatives(q, dq, ddq):
    """Normalise a quaternion path together with its time derivatives.

    For ``n = q/|q|`` with ``r = |q|`` and ``P = I - n nᵀ``:
    ``n' = P q' / r`` and ``n'' = (P q'' - 2 n' (n·q') - n (n'·q')) / r``.

    Parameters
    ----------
    q, dq, ddq : array-like, shape (m, 4)
        Unnormalised path, per second, per second squared.

    Returns
    -------
    n, dn, ddn : ndarray, each shape (m, 4)
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    ddq = np.asarray(ddq, dtype=float)
    r = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(r == 0):
        raise ValueError("quaternion: cannot normalise a zero quaternion")
    n = q / r
    n_dot_dq = np.sum(n * dq, axis=-1, keepdims=True)
    dn = (dq - n * n_dot_dq) / r
    P_ddq = ddq - n * np.sum(n * ddq, axis=-1, keepdims=True)
    ddn = (P_ddq - 2.0 * dn * n_dot_dq - n * np.sum(dn * dq, axis=-1, keepdims=True)) / r
    return n, dn, ddn


def continuity_signs(q, reference=None) -> np.ndarray:
    """Signs (±1) that make a quaternion sequence sign-continuous.

    Parameters
    ----------
    q : array-like, shape (n, 4)
        A sequence, x-y-z-w, unit or nearly so.
    reference : array-like, shape (4,), optional
        If given, the whole sequence is also flipped so that the component-wise
        mean of the sign-corrected sequence has a non-negative dot product with
        it (so sequences of several demonstrations share one hemisphere).

    Returns
    -------
    ndarray, shape (n,), values +1.0 or -1.0; ``signs[:, None] * q`` is continuous.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"quaternion sequence: expected shape (n, 4), got {q.shape}")
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    steps = np.where(dots < 0.0, -1.0, 1.0)
    signs = np.concatenate(([1.0], np.cumprod(steps)))
    if reference is not None:
        reference = np.asarray(reference, dtype=float)
        if reference.shape != (4,):
            raise ValueError(f"reference quaternion: expected shape (4,), got {reference.shape}")
        if float(np.dot(signs @ q, reference)) < 0.0:
            signs = -signs
    return signs


def make_continuous(q, reference=None) -> np.ndarray:
    """``q`` (n, 4) with signs flipped by :func:`continuity_signs`."""
    q = np.asarray(q, dtype=float)
    return continuity_signs(q, reference)[:, None] * q


def average(q, weights=None) -> np.ndarray:
    """Weighted quaternion average (Markley et al. 2007, eigenvector method).

    Parameters
    ----------
    q : array-like, shape (m, 4) or (G, m, 4)
        Quaternions, any signs; normalised before averaging. With a leading
        axis, G groups of m are averaged at once.
    weights : array-like, shape (m,), optional
        Non-negative, not all zero; default equal.

    Returns
    -------
    ndarray, shape (4,) (or (G, 4)), unit, on the hemisphere of the members
    (module docstring).
    """
    q = normalize(q)
    if q.ndim not in (2, 3) or q.shape[-1] != 4 or q.shape[-2] == 0:
        raise ValueError(f"quaternions: expected shape (m, 4) or (G, m, 4) with m >= 1, got {q.shape}")
    m = q.shape[-2]
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (m,) or np.any(w < 0) or not np.any(w > 0):
        raise ValueError(f"weights: expected {m} non-negative weights, not all zero")
    groups = q if q.ndim == 3 else q[None]
    if m == 1:
        means = groups[:, 0].copy()
    else:
        scatter = np.swapaxes(groups * w[:, None], 1, 2) @ groups
        _, vectors = np.linalg.eigh(scatter)
        means = vectors[:, :, -1]
        agreement = np.einsum("m,gmi,gi->g", w, groups, means)
        means = np.where((agreement < 0.0)[:, None], -means, means)
        means = means / np.linalg.norm(means, axis=1, keepdims=True)
    return means if q.ndim == 3 else means[0]


def multiply(p, q) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` of x-y-z-w quaternions, shapes (..., 4)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ),
        axis=-1,
    )


def conjugate(q) -> np.ndarray:
    """Inverse of unit quaternions, shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def to_rotation_vector(q) -> np.ndarray:
    """Rotation vectors (axis × angle, radians, shape (..., 3)) of unit
    quaternions ``q`` (..., 4), the shortest way: angle in [0, π]."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    vector = q[..., :3]
    sin_half = np.linalg.norm(vector, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., 3:4])
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-300), 2.0)
    return vector * scale


def from_rotation_vector(rotation_vector) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation vectors (axis × angle, radians, (..., 3))."""
    rotation_vector = np.asarray(rotation_vector, dtype=float)
    angle = np.linalg.norm(rotation_vector, axis=-1, keepdims=True)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate((rotation_vector * scale, np.cos(half)), axis=-1)


def log_map(q, reference) -> np.ndarray:
    """Rotation vectors (radians, shape (..., 3)) of ``reference⁻¹ ⊗ q`` (shortest way)."""
    return to_rotation_vector(multiply(conjugate(normalize(reference)), normalize(q)))


def exp_map(rotation_vector, reference) -> np.ndarray:
    """Inverse of :func:`log_map`: ``reference ⊗ exp(rotation_vector)``, shape (..., 4)."""
    return multiply(normalize(reference), from_rotation_vector(rotation_vector))
