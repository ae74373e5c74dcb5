"""Fusing one Gaussian per frame by their product (Calinon 2016),
orientations included; shared by task-parameterised KLfD
(``klfd.task_spd``) and TP-GMM + GMR (``klfd.gmm_gmr.task_gmm_gmr``).

Input: for each of F frames, already mapped to the base frame, a state
mean μ_j (d,) (its quaternion need not be unit: GMR means are not; it is
normalised here), covariance Σ_j (d, d) in the state's coordinates (a
quaternion as four components), and a velocity and acceleration (d,);
every array carries a leading batch axis (clusters or time steps).

1. *Tangent chart.* Positions and other linear columns stay; the quaternion
   q_j is replaced by a rotation vector (3,) in the tangent space, with the
   body-frame Jacobian J_j = 2 [L(q_j⁻¹)]_{0:3} (ω = 2 vec(q_j⁻¹ ⊗ δq)):
   Σ'_j = P_j Σ_j P_jᵀ (first order; the covariance is not transported
   between tangent spaces, which is exact when the frames agree and first
   order otherwise).
2. *Floor.* Σ'_j's eigenvalues, measured in units of the floor
   (:class:`CovarianceFloor`: 1 mm² in position, (0.01 rad)² in
   orientation, 1e-6 in other columns), are raised to at least 1: no frame
   is ever more certain than the floor, so a near-singular frame (one-member
   clusters, an object that never moved) cannot dominate the product by
   numerical accident. Two frames exactly at the floor share equally.
3. *Product.* Λ_j = Σ'_j⁻¹, Σ = (Σ_j Λ_j)⁻¹, and the mean in the tangent
   space at a reference q̂, u = Σ Σ_j Λ_j u_j with u_j the frame's mean
   (rotation part log(q̂⁻¹ ⊗ q_j), the short way, so signs do not matter).
   q̂ starts at the orientation of the frame with the tightest orientation
   and moves to exp(q̂, u_rot) until the step is below 1e-12 rad (at most
   20 steps; Gauss-Newton on the sum of Mahalanobis distances).
4. *Derivatives.* The fused state is Σ Σ_j Λ_j (frame j's state), so its
   velocity and acceleration are the same combination of the frames'
   (tangent velocities ω̇_j = J_j q̇_j), mapped back to quaternion rates by
   q̇ = ½ q̂ ⊗ (ω̇, 0).
5. *Back to state coordinates.* Σ maps back with B = blockdiag(I, ½ [L(q̂)]_{:, 0:3}),
   plus ``regularization`` on the quaternion diagonal (the radial
   direction, which the tangent chart does not have).

Frame weights: W_j = Σ Λ_j sums to the identity over j; the trace of its
position block / 3 (and of its rotation block / 3) is frame j's share of
the fused position (orientation): 1 when a frame alone decides it.

With one frame nothing is computed: the frame's Gaussian is returned as it
is (weights 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from klfd.quaternion import conjugate, exp_map, log_map, normalize

ITERATIONS = 20
STEP_TOLERANCE = 1e-12


@dataclass(frozen=True)
class CovarianceFloor:
    """Smallest variance a frame may claim, per tangent coordinate (module
    docstring, step 2): ``position`` m², ``orientation`` rad², ``other``
    (state units²)."""

    position: float = 1e-6
    orientation: float = 1e-4
    other: float = 1e-6
    shrinkage: float = 0.5

    def vector(self, d: int, quaternion_start: int | None) -> np.ndarray:
        """Floors of the tangent coordinates, shape (d,) or (d - 1,) with a quaternion."""
        floors = np.full(d, self.other)
        floors[:3] = self.position
        if quaternion_start is None:
            return floors
        q0 = quaternion_start
        return np.concatenate((floors[:q0], np.full(3, self.orientation), floors[q0 + 4 :]))


@dataclass(frozen=True, eq=False)
class FusedGaussians:
    """Outcome of :func:`fuse_gaussians`, batch axis n first.

    Attributes
    ----------
    mean, velocity, acceleration : ndarray (n, d)
    covariance : ndarray (n, d, d)
    position_weights, orientation_weights : ndarray (n, F)
        Each frame's share (module docstring); orientation weights equal the
        position weights' when there is no quaternion.
    """

    mean: np.ndarray
    covariance: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    position_weights: np.ndarray
    orientation_weights: np.ndarray


def left_product_matrices(q: np.ndarray) -> np.ndarray:
    """L(q) (..., 4, 4) with L(q) p = q ⊗ p for x-y-z-w quaternions (..., 4)."""
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    rows = [[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def _to_tangent(d: int, q0: int | None, q: np.ndarray | None, n: int) -> np.ndarray:
    """P (n, D', d): state coordinates -> tangent coordinates at quaternions q (n, 4)."""
    if q0 is None or q is None:
        return np.broadcast_to(np.eye(d), (n, d, d))
    P = np.zeros((n, d - 1, d))
    linear = [i for i in range(d) if not q0 <= i < q0 + 4]
    rows = [i for i in range(d - 1) if not q0 <= i < q0 + 3]
    P[:, rows, linear] = 1.0
    P[:, q0 : q0 + 3, q0 : q0 + 4] = 2.0 * left_product_matrices(conjugate(q))[:, :3, :]
    return P


def _from_tangent(d: int, q0: int | None, q: np.ndarray | None, n: int) -> np.ndarray:
    """B (n, d, D'): tangent coordinates at q (n, 4) -> state coordinates."""
    if q0 is None or q is None:
        return np.broadcast_to(np.eye(d), (n, d, d))
    B = np.zeros((n, d, d - 1))
    linear = [i for i in range(d) if not q0 <= i < q0 + 4]
    columns = [i for i in range(d - 1) if not q0 <= i < q0 + 3]
    B[:, linear, columns] = 1.0
    B[:, q0 : q0 + 4, q0 : q0 + 3] = 0.5 * left_product_matrices(q)[:, :, :3]
    return B


def floored(covariances: np.ndarray, floors: np.ndarray) -> np.ndarray:
    """Covariances (..., D, D) with eigenvalues in units of ``floors`` (D,) raised to at least 1."""
    scale = np.sqrt(floors)
    scaled = covariances / (scale[:, None] * scale[None, :])
    values, vectors = np.linalg.eigh(0.5 * (scaled + np.swapaxes(scaled, -1, -2)))
    values = np.maximum(values, 1.0)
    rebuilt = (vectors * values[..., None, :]) @ np.swapaxes(vectors, -1, -2)
    return rebuilt * (scale[:, None] * scale[None, :])


def fuse_gaussians(means, covariances, velocities, accelerations, quaternion_start: int | None = None,
                   floor: CovarianceFloor | None = None, regularization: float = 1e-6) -> FusedGaussians:
    """Product of F frames' Gaussians (module docstring).

    Parameters
    ----------
    means, velocities, accelerations : array-like (F, n, d)
        Per frame, in the base frame.
    covariances : array-like (F, n, d, d)
    quaternion_start : int or None
    floor : CovarianceFloor, optional
    regularization : float
        Added to the fused covariance's quaternion diagonal (state units²).
    """
    means, velocities, accelerations = (np.asarray(a, dtype=float) for a in (means, velocities, accelerations))
    covariances = np.asarray(covariances, dtype=float)
    F, n, d = means.shape
    if F == 1:
        ones = np.ones((n, 1))
        return FusedGaussians(means[0], covariances[0], velocities[0], accelerations[0], ones, ones)
    floor = CovarianceFloor() if floor is None else floor
    q0 = quaternion_start
    part = None if q0 is None else slice(q0, q0 + 4)
    P = [_to_tangent(d, q0, None if q0 is None else normalize(means[j, :, part]), n) for j in range(F)]
    tangent_covariances = np.stack([P[j] @ covariances[j] @ np.swapaxes(P[j], -1, -2) for j in range(F)])
    diagonal = (np.eye(tangent_covariances.shape[-1])
                * np.diagonal(tangent_covariances, axis1=-2, axis2=-1)[..., None, :])
    shrunk = (1.0 - floor.shrinkage) * tangent_covariances + floor.shrinkage * diagonal
    precisions = np.linalg.inv(floored(shrunk, floor.vector(d, q0)))
    covariance = np.linalg.inv(precisions.sum(axis=0))
    gains = covariance[None] @ precisions  # (F, n, D', D'), summing to I
    linear = [i for i in range(d) if q0 is None or not q0 <= i < q0 + 4]
    rows = [i for i in range(means.shape[2] - (0 if q0 is None else 1)) if q0 is None or not q0 <= i < q0 + 3]

    def combine(tangent_values):  # (F, n, D') -> (n, D')
        return np.einsum("fnij,fnj->ni", gains, tangent_values)

    tangent_means = np.zeros(gains.shape[:3])
    tangent_means[:, :, rows] = means[:, :, linear]
    if q0 is None:
        fused = combine(tangent_means)
        reference = None
    else:
        tightest = np.argmin(np.trace(tangent_covariances[:, :, q0 : q0 + 3, q0 : q0 + 3], axis1=-2, axis2=-1), axis=0)
        reference = means[tightest, np.arange(n), part]
        for _ in range(ITERATIONS):
            tangent_means[:, :, q0 : q0 + 3] = log_map(means[:, :, part], reference[None])
            fused = combine(tangent_means)
            step = fused[:, q0 : q0 + 3]
            reference = exp_map(step, reference)
            if np.max(np.abs(step)) < STEP_TOLERANCE:
                break
        tangent_means[:, :, q0 : q0 + 3] = log_map(means[:, :, part], reference[None])
        fused = combine(tangent_means)
        reference = exp_map(fused[:, q0 : q0 + 3], reference)
    B = _from_tangent(d, q0, reference, n)
    mean = np.zeros((n, d))
    mean[:, linear] = fused[:, rows]
    if q0 is not None:
        mean[:, part] = reference
    rates = [np.einsum("nij,nj->ni", B, combine(np.einsum("fnij,fnj->fni", np.stack(P), derivative)))
             for derivative in (velocities, accelerations)]
    state_covariance = B @ covariance @ np.swapaxes(B, -1, -2)
    if q0 is not None:
        state_covariance[:, part, part] += regularization * np.eye(4)

    def traces(block: slice) -> np.ndarray:
        return np.trace(gains[:, :, block, block], axis1=-2, axis2=-1).T / 3.0

    position_weights = traces(slice(0, 3))
    orientation_weights = position_weights if q0 is None else traces(slice(q0, q0 + 3))
    return FusedGaussians(mean, 0.5 * (state_covariance + np.swapaxes(state_covariance, -1, -2)), rates[0], rates[1],
                          position_weights, orientation_weights)
