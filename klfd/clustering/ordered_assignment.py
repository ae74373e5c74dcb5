"""Assigning a sequence's keyframes to ordered clusters (paper §4.2.1).

Both §4.2.1 alternatives that give each keyframe a cluster "based on
distance while respecting the ordering" (``klfd.clustering.ordered_split`` and
``klfd.clustering.count_clustering``) solve the same small problem: keyframes
``p_0 … p_{n−1}`` of one sequence, in time order, and ordered cluster
centres ``c_0 … c_{m−1}``; find cluster indices ``s_0 ≤ s_1 ≤ … ≤ s_{n−1}``
minimising ``Σ_i ‖p_i − c_{s_i}‖²`` (squared Euclidean distance, the
within-cluster sum of squares that the cluster means minimise).

- ``one_per_cluster=True``: ``s_0 < s_1 < …`` (at most one keyframe of the
  sequence per cluster; needs n ≤ m).
- ``one_per_cluster=False``: several consecutive keyframes may share a
  cluster, and clusters may get none.

Exact dynamic programming, O(n·m) time and memory; ties go to the lowest
cluster index for the latest keyframe (deterministic).
"""

from __future__ import annotations

import numpy as np


def squared_distances(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """‖p_i − c_j‖², shape (n, m), for points (n, d) and centres (m, d)."""
    difference = points[:, None, :] - centres[None, :, :]
    return np.einsum("ijk,ijk->ij", difference, difference)


def ordered_assignment(cost, one_per_cluster: bool) -> tuple[np.ndarray, float]:
    """Cluster index of each keyframe (module docstring) for a cost matrix.

    Parameters
    ----------
    cost : array-like, shape (n, m)
        ``cost[i, j]``: cost of keyframe i in cluster j, finite, n ≥ 1, m ≥ 1.
    one_per_cluster : bool
        Strictly increasing indices (n ≤ m required) or non-decreasing.

    Returns
    -------
    (indices (n,) int64, total cost float)
    """
    cost = np.asarray(cost, dtype=float)
    if cost.ndim != 2 or cost.shape[0] < 1 or cost.shape[1] < 1 or not np.all(np.isfinite(cost)):
        raise ValueError(f"cost: expected a finite (n, m) matrix with n, m >= 1, got shape {cost.shape}")
    n, m = cost.shape
    if one_per_cluster and n > m:
        raise ValueError(f"cost: {n} keyframes cannot take one cluster each among {m}")
    total = np.full((n, m), np.inf)
    total[0] = cost[0]
    for i in range(1, n):
        best_before = np.minimum.accumulate(total[i - 1])  # min over j' <= j
        if one_per_cluster:
            best_before = np.concatenate(([np.inf], best_before[:-1]))  # min over j' < j
        total[i] = cost[i] + best_before
    if one_per_cluster:  # keyframe i needs room for the n-1-i after it
        for i in range(n):
            total[i, m - (n - 1 - i):] = np.inf
    indices = np.empty(n, dtype=np.int64)
    limit = m - 1
    for i in range(n - 1, -1, -1):
        row = total[i, : limit + 1]
        indices[i] = int(np.argmin(row))
        limit = indices[i] - 1 if one_per_cluster else indices[i]
    return indices, float(total[n - 1, indices[n - 1]])
