"""Modes of a set of demonstrations: groups that take clearly different ways
(the ``aligned`` learner, ``klfd.aligned_learning``).

Demonstrations of one skill can take different ways through part of it, for
example start from different places and meet later (LASA's
``Multi_Models`` shapes: three ways into one end point). The mean of such
demonstrations at corresponding phases lies between the ways, near none of
them: a short path through empty space. The ``aligned`` learner then
follows one mode instead of averaging across modes.

Rule (scale-free, so it holds for pixels and metres alike): with D the
symmetrised pairwise DTW costs of the demonstrations, ``(D + Dᵀ) / 2``, and
ν the median over demonstrations of the cost to their nearest other
demonstration, two demonstrations are linked when D_ij ≤ ``gap`` · ν; the
modes are the connected components of these links (single linkage). So a
set splits only where the cheapest way from one group to another costs more
than ``gap`` times what neighbouring demonstrations typically cost; a
chain of gradually varying demonstrations stays one mode.

The followed mode is the one whose representative (its medoid) is the best
centre of all demonstrations by the measure the letters are scored with
(§5.1: DTW cost of the arc-length resampled path per point,
:func:`followed_mode`).

The value of ``gap`` and how it was chosen: ``docs/learning-parameters.md``.
"""

from __future__ import annotations

import numpy as np

from klfd.metrics import normalized_dtw_cost, resample_by_arc_length

CENTRE_POINTS = 200
"""Arc-length resampling of :func:`followed_mode`: the median demonstration
length is this many points."""


def demonstration_modes(pairwise_cost, gap: float | None) -> np.ndarray:
    """Mode label of every demonstration (module docstring).

    Parameters
    ----------
    pairwise_cost : array-like, shape (N, N)
        DTW costs between demonstrations (any non-negative dissimilarity).
    gap : float or None
        Link factor over the median nearest-neighbour cost; None = one mode.

    Returns
    -------
    ndarray of int, shape (N,): labels 0, 1, … in order of each mode's first
    demonstration. All zeros for N ≤ 2, for ``gap`` None, and when the median
    nearest-neighbour cost is zero (identical demonstrations).
    """
    cost = np.asarray(pairwise_cost, dtype=float)
    n = len(cost)
    if gap is None or n <= 2:
        return np.zeros(n, dtype=np.int64)
    symmetric = (cost + cost.T) / 2.0
    nearest = np.min(symmetric + np.diag(np.full(n, np.inf)), axis=1)
    typical = float(np.median(nearest))
    if not typical > 0:
        return np.zeros(n, dtype=np.int64)
    linked = symmetric <= gap * typical
    labels = np.full(n, -1, dtype=np.int64)
    count = 0
    for seed in range(n):  # components in order of their first demonstration
        if labels[seed] >= 0:
            continue
        labels[seed] = count
        frontier = [seed]
        while frontier:
            reached = np.flatnonzero(linked[frontier].any(axis=0) & (labels < 0))
            labels[reached] = count
            frontier = reached.tolist()
        count += 1
    return labels


def mode_medoids(pairwise_cost, labels) -> np.ndarray:
    """Per mode (label order): its member with the lowest summed cost to the
    other members (ties: the lowest index), shape (M,)."""
    cost = np.asarray(pairwise_cost, dtype=float)
    labels = np.asarray(labels, dtype=np.int64)
    medoids = []
    for mode in np.unique(labels):
        members = np.flatnonzero(labels == mode)
        medoids.append(members[int(np.argmin(cost[np.ix_(members, members)].sum(axis=1)))])
    return np.array(medoids, dtype=np.int64)


def centre_cost(path: np.ndarray, others: list[np.ndarray], spacing: float) -> float:
    """Mean over ``others`` of §5.1's measure of ``path`` against each: the
    DTW cost of ``path`` resampled at ``spacing`` of arc length, per
    resampled point (``klfd.metrics.normalized_dtw_cost``)."""
    return float(np.mean([normalized_dtw_cost(path, other, spacing) for other in others]))


def followed_mode(pairwise_cost, labels, paths) -> np.ndarray:
    """Indices (increasing) of the demonstrations of the mode to follow.

    One mode: all demonstrations. Otherwise the mode whose medoid
    (:func:`mode_medoids`) is the best centre of *all* demonstrations by
    the letters' measure (§5.1, :func:`centre_cost`): its path against each
    demonstration's, both resampled at the same arc-length spacing (the
    median demonstration length over 200, so the rule has no unit), lowest
    mean cost; ties to the lower label.

    Parameters
    ----------
    pairwise_cost : array-like, shape (N, N)
    labels : array-like of int, shape (N,), from :func:`demonstration_modes`
    paths : list of ndarray, each (n_i, d)
        The demonstrations' (weighted) positions.
    """
    labels = np.asarray(labels, dtype=np.int64)
    modes = np.unique(labels)
    if len(modes) == 1:
        return np.arange(len(labels))
    lengths = [float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in paths]
    spacing = max(float(np.median(lengths)), 1e-12) / CENTRE_POINTS
    resampled = [resample_by_arc_length(p, spacing) for p in paths]
    scores = [centre_cost(paths[m], resampled, spacing) for m in mode_medoids(pairwise_cost, labels)]
    return np.flatnonzero(labels == modes[int(np.argmin(scores))])
