"""Covariance-aware reproduction of an SPD (the paper's §4.3.1 proposal):
minimise jerk, penalise deviation from each cluster mean by its precision.

Problem (batch linear-quadratic tracking with a triple integrator and
u = jerk, in continuous time): over the path x(t) (d columns) with the SPD's
knot times t_k (``SPD.knot_times``, the §4.3 durations),

    minimise  Σ_k (x(t_k) − μ_k)ᵀ Σ_k⁻¹ (x(t_k) − μ_k)  +  Σ_i r_i ∫ x_i'''(t)² dt

with the first and last knot's velocity and acceleration fixed to the
SPD's (the skill starts and ends as demonstrated, at rest when so) and every
other knot velocity and acceleration free. Between knots the optimum has
x⁽⁶⁾ = 0: it is piecewise quintic, so it is solved exactly in the knot
states (x_k, v_k, a_k), 3·d·K unknowns, with the jerk integral of each
quintic a closed-form 6×6 quadratic form of its end states. The system is
block-banded (each interval couples two knots); it is solved by a sparse LU
(``scipy.sparse.linalg``). The path is then the ordinary quintic spline
through the optimal knot states (``klfd.SPD.reproduce``), C² everywhere.

Tight clusters are passed closely, wide ones loosely. Directions in which a
cluster's covariance has a variance ≤ :data:`EXACT_VARIANCE` (state units²)
are *equality constraints* (the mean is passed exactly in them, Lagrange
multipliers in the same sparse system); elsewhere Σ_k⁻¹ is the inverse over
the remaining eigen-directions. Learned SPDs carry
``LearningConfig.covariance_regularization`` on the diagonal, so their
clusters are exact only when that regularisation is below the threshold.

Jerk weight (the stated rule, the same for every skill and domain): r_i =
ρ · T̄⁵ / e_i², with T̄ the mean interval duration and e_i² the variance
of the cluster means in column i (the skill's extent there; 1 where the
means do not vary); ρ = ``LearningConfig.covariance_jerk_weight``
(dimensionless). So the trade-off does not depend on the state's units or
the skill's size: a rest-to-rest move across the skill's extent over one
typical interval costs 720·ρ, as much as missing a mean by √(720ρ) of its
standard deviations; a cluster is "tight" when its standard deviation is
small against the extent.

Orientation: the quaternion components are treated like the other columns
(the same coordinates the quintics spline in), with the SPD's component
covariance, and renormalised with their derivatives afterwards, exactly as
the quintic reproduction does.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from klfd.quintic import quintic_coefficients

EXACT_VARIANCE = 1e-12
"""Variance (state units²) at or below which a direction is passed exactly."""

DEFAULT_JERK_WEIGHT = 1e-5
"""Default ρ of the module docstring, chosen by one rule for every domain:
the lowest geometric-mean §5.1 cost of the covariance-aware reproduction
learned from all but one of the synthetic mouse teacher's training
demonstrations against the one left out (letters B, D, G, M, O, P, seeds
0-2, trajectory input, 72 folds; ρ among 1e-5 … 1; the skeleton and held-out
human data never looked at; ``benchmarks/letters_covariance.py choose``,
``docs/task-parameters.md`` §2). 1e-5 to 1e-3 lie within 0.05 % of each
other there; applied unchanged to LASA and the robot skills."""


def jerk_forms(durations: np.ndarray) -> np.ndarray:
    """Per interval, H (6, 6) with ∫₀ᵀ x'''(τ)² dτ = sᵀ H s for the quintic of
    end states s = (x0, v0, a0, x1, v1, a1); shape (K-1, 6, 6)."""
    T = np.asarray(durations, dtype=float)
    S = T.size
    basis = np.eye(6)
    e = [np.broadcast_to(basis[i], (S, 6)) for i in range(6)]
    coefficients = quintic_coefficients(e[0], e[1], e[2], e[3], e[4], e[5], T)  # (S, 6 powers, 6 basis)
    upper = coefficients[:, 3:6, :]
    T1, T2, T3, T4, T5 = T, T**2, T**3, T**4, T**5
    G = np.stack([np.stack([36 * T1, 72 * T2, 120 * T3], -1),
                  np.stack([72 * T2, 192 * T3, 360 * T4], -1),
                  np.stack([120 * T3, 360 * T4, 720 * T5], -1)], -2)
    return np.swapaxes(upper, 1, 2) @ G @ upper


def jerk_weights(spd, rho: float) -> np.ndarray:
    """r (d,) of the module docstring."""
    extent = np.var(spd.means, axis=0)
    typical = float(np.mean(spd.durations))
    return rho * typical**5 / np.where(extent > EXACT_VARIANCE, extent, 1.0)


def covariance_aware_knots(spd, rho: float = DEFAULT_JERK_WEIGHT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Optimal knot positions, velocities, accelerations, each (K, d)
    (module docstring)."""
    K, d = spd.means.shape
    if K == 1:
        return spd.means.copy(), spd.velocities.copy(), spd.accelerations.copy()
    if not (rho > 0 and np.isfinite(rho)):
        raise ValueError(f"covariance_jerk_weight: expected a positive number, got {rho!r}")
    n = 3 * d * K

    def index(k: int, part: int, i: int) -> int:
        return k * 3 * d + part * d + i

    forms = jerk_forms(spd.durations)
    r = jerk_weights(spd, rho)
    rows, cols, values = [], [], []
    # (x0, v0, a0, x1, v1, a1) offsets of dimension 0
    ends = np.array([[index(0, p, 0), index(1, p, 0)] for p in range(3)]).T.reshape(-1)
    for k in range(K - 1):
        base = ends + k * 3 * d
        for i in range(d):
            positions = base + i
            rows.append(np.repeat(positions, 6))
            cols.append(np.tile(positions, 6))
            values.append((r[i] * forms[k]).reshape(-1))
    rhs = np.zeros(n)
    constraint_rows, constraint_values = [], []
    for k in range(K):
        variances, vectors = np.linalg.eigh(0.5 * (spd.covariances[k] + spd.covariances[k].T))
        exact = variances <= EXACT_VARIANCE
        soft = vectors[:, ~exact]
        precision = (soft / variances[~exact]) @ soft.T
        block = np.arange(d) + index(k, 0, 0)
        rows.append(np.repeat(block, d))
        cols.append(np.tile(block, d))
        values.append(precision.reshape(-1))
        rhs[block] += precision @ spd.means[k]
        for vector in vectors[:, exact].T:
            constraint_rows.append((block, vector))
            constraint_values.append(float(vector @ spd.means[k]))
    for k in (0, K - 1):
        for part, target in ((1, spd.velocities[k]), (2, spd.accelerations[k])):
            for i in range(d):
                constraint_rows.append((np.array([index(k, part, i)]), np.ones(1)))
                constraint_values.append(float(target[i]))
    m = len(constraint_rows)
    for c, (columns, coefficients) in enumerate(constraint_rows):
        rows.extend([np.full(len(columns), n + c), columns])
        cols.extend([columns, np.full(len(columns), n + c)])
        values.extend([coefficients, coefficients])
    matrix = sparse.csc_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
                               shape=(n + m, n + m))
    solution = splu(matrix).solve(np.concatenate((rhs, constraint_values)))[:n].reshape(K, 3, d)
    return solution[:, 0], solution[:, 1], solution[:, 2]


def covariance_aware_spd(spd, rho: float = DEFAULT_JERK_WEIGHT):
    """``spd`` (a klfd.SPD) with its means, velocities and accelerations
    replaced by the optimal knot states (covariances, durations and metadata
    kept); its quintic reproduction is the covariance-aware path."""
    means, velocities, accelerations = covariance_aware_knots(spd, rho)
    return dataclasses.replace(spd, means=means, velocities=velocities, accelerations=accelerations)
