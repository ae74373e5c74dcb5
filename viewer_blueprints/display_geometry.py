"""Turning learned quantities into things a 3D view can draw.

- :func:`embed_3d`: states of any dimension to 3D points. Robot states
  ``[px, py, pz, qx, qy, qz, qw]`` keep their position; 2D letter states
  ``[u, v]`` are embedded in the plane z = 0 (the letters recording marks that
  plane with image view coordinates, so it reads like the letter).
- :func:`covariance_ellipsoid`: a position covariance to the centre-free
  ellipsoid Rerun draws (``Ellipsoids3D``): half sizes along the principal
  axes and the rotation to them as an x-y-z-w quaternion.
- :func:`quaternion_to_matrix`, :func:`matrix_to_quaternion`: x-y-z-w unit
  quaternions (the order Rerun and the robot states use) to and from proper
  rotation matrices.

Pure numpy; no viewer import, so it can be tested on plain arrays.
"""

from __future__ import annotations

import numpy as np

#: Half sizes are this many standard deviations (about 86 % of a 3D Gaussian
#: lies inside 2 σ along each principal axis; the paper shows no ellipsoid,
#: so this is a display choice).
DEFAULT_SIGMA_SCALE = 2.0


def embed_3d(x: np.ndarray) -> np.ndarray:
    """States (n, d) to points (n, 3).

    d = 1 gives (x, 0, 0); d = 2 gives (u, v, 0); d >= 3 takes the first three
    coordinates (the position of a robot state). Float32 output, the type
    Rerun stores.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] == 0:
        raise ValueError(f"embed_3d: expected states of shape (n, d), got {x.shape}")
    out = np.zeros((x.shape[0], 3), dtype=np.float32)
    k = min(3, x.shape[1])
    out[:, :k] = x[:, :k]
    return out


def position_block(covariance: np.ndarray) -> np.ndarray:
    """The (3, 3) position block of a (d, d) state covariance; d < 3 is padded
    with zeros (a flat ellipsoid in the z = 0 plane for 2D states)."""
    covariance = np.asarray(covariance, dtype=float)
    if covariance.ndim != 2 or covariance.shape[0] != covariance.shape[1]:
        raise ValueError(f"position_block: expected a square (d, d) covariance, got {covariance.shape}")
    out = np.zeros((3, 3))
    k = min(3, covariance.shape[0])
    out[:k, :k] = covariance[:k, :k]
    return out


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Proper rotation matrix (3, 3) to a unit quaternion [x, y, z, w] with w >= 0."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def matrices_to_quaternions(rotations: np.ndarray) -> np.ndarray:
    """Vectorised :func:`matrix_to_quaternion`: rotations (..., 3, 3) to unit
    quaternions [x, y, z, w] (..., 4) with w >= 0. Each uses the best
    conditioned of the four standard formulas (largest diagonal term)."""
    m = np.asarray(rotations, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # 4·q_k² for k = w, x, y, z; the largest picks the formula
    squares = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=-1)
    pick = np.argmax(squares, axis=-1)
    root = np.sqrt(np.maximum(np.take_along_axis(squares, pick[..., None], axis=-1)[..., 0], 1e-300))
    s = 0.5 / root
    d21, d02, d10 = m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]
    s01, s02, s12 = m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]
    candidates = np.stack([
        np.stack([d21 * s, d02 * s, d10 * s, 0.5 * root], axis=-1),
        np.stack([0.5 * root, s01 * s, s02 * s, d21 * s], axis=-1),
        np.stack([s01 * s, 0.5 * root, s12 * s, d02 * s], axis=-1),
        np.stack([s02 * s, s12 * s, 0.5 * root, d10 * s], axis=-1),
    ], axis=-2)
    q = np.take_along_axis(candidates, pick[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
    """Quaternions [x, y, z, w] (..., 4), normalised first, to rotation
    matrices (..., 3, 3)."""
    q = np.asarray(quaternion, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def covariance_ellipsoid(covariance: np.ndarray,
                         sigma_scale: float = DEFAULT_SIGMA_SCALE) -> tuple[np.ndarray, np.ndarray]:
    """Half sizes (3,) and rotation quaternion [x, y, z, w] (4,) of the
    ``sigma_scale``-σ ellipsoid of a position covariance.

    ``covariance`` is (d, d); its position block (first three coordinates,
    zero-padded for d < 3) is eigen-decomposed, Σ = V diag(λ) Vᵀ. The
    eigenvector matrix V is made a proper rotation (det +1, by flipping the
    last axis, which leaves the ellipsoid unchanged) and turned into the
    quaternion; the half sizes are ``sigma_scale · sqrt(λ)`` with tiny
    negative eigenvalues (round-off of a rank-deficient covariance) clipped
    to zero. Units: those of the state (metres for the robot, pixels for
    letters).
    """
    block = position_block(covariance)
    block = 0.5 * (block + block.T)
    eigenvalues, vectors = np.linalg.eigh(block)
    if np.linalg.det(vectors) < 0:
        vectors[:, -1] = -vectors[:, -1]
    half_sizes = sigma_scale * np.sqrt(np.clip(eigenvalues, 0.0, None))
    return half_sizes, matrix_to_quaternion(vectors)


def covariance_ellipsoids(covariances: np.ndarray,
                          sigma_scale: float = DEFAULT_SIGMA_SCALE) -> tuple[np.ndarray, np.ndarray]:
    """:func:`covariance_ellipsoid` for a stack (K, d, d): half sizes (K, 3)
    and quaternions (K, 4)."""
    covariances = np.asarray(covariances, dtype=float)
    if covariances.ndim != 3:
        raise ValueError(f"covariance_ellipsoids: expected shape (K, d, d), got {covariances.shape}")
    pairs = [covariance_ellipsoid(c, sigma_scale) for c in covariances]
    if not pairs:
        return np.zeros((0, 3)), np.zeros((0, 4))
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def orientation_axes(positions: np.ndarray, quaternions: np.ndarray,
                     length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrows drawing the x, y, z axes of frames at ``positions`` (K, 3) with
    orientations ``quaternions`` (K, 4) [x, y, z, w].

    Returns origins (3K, 3), vectors (3K, 3) of ``length`` along each rotated
    axis, and colours (3K, 3) uint8 (x red, y green, z blue), frame by frame.
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    rotations = quaternion_to_matrix(np.asarray(quaternions, dtype=float).reshape(-1, 4))
    origins = np.repeat(positions, 3, axis=0)
    vectors = length * np.transpose(rotations, (0, 2, 1)).reshape(-1, 3)
    colors = np.tile(np.array([[230, 60, 60], [60, 200, 60], [70, 110, 240]], dtype=np.uint8), (positions.shape[0], 1))
    return origins, vectors, colors
