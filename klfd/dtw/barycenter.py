"""DTW barycenter averaging (DBA): a dense average of N sequences and each
sequence's warping path onto it (Petitjean, Ketterlin & Gançarski 2011).

The ``aligned`` learner (``klfd.aligned_learning``) aligns whole
demonstrations through this average instead of the paper's pool of keyframe
sequences (§4.2).

Procedure:

1. start from the medoid, the sequence with the lowest summed DTW cost to
   the others (ties: the lowest index), so the average has the medoid's
   length L;
2. align every sequence to the average with DTW (``klfd.dtw``, Euclidean
   local cost);
3. new average point j: over the sequences, the mean of each sequence's
   mean of the samples paired with j (every sequence weighs the same, however
   many of its samples meet j);
4. repeat 2-3 ``n_iterations`` times or until no point moves by more than
   ``tolerance``; the returned paths are those against the returned average.

A single sequence is its own average (identity path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from klfd.dtw.distance import dtw, pairwise_dtw_costs


@dataclass(frozen=True, eq=False)
class Barycenter:
    """Result of :func:`dtw_barycenter`.

    Attributes
    ----------
    average : ndarray, shape (L, f)
    paths : list of ndarray of int64, each shape (P_i, 2)
        (index on ``average``, sample index in sequence i), a warping path
        from (0, 0) to (L − 1, n_i − 1).
    costs : ndarray, shape (N,)
        DTW cost of each sequence against ``average``.
    medoid : int
        The sequence the average started from.
    pairwise_cost : ndarray, shape (N, N)
        DTW costs between the input sequences.
    iterations : int
        Average updates made.
    """

    average: np.ndarray
    paths: list
    costs: np.ndarray
    medoid: int
    pairwise_cost: np.ndarray
    iterations: int


def _paths_to(average: np.ndarray, sequences: list[np.ndarray]) -> tuple[list[np.ndarray], np.ndarray]:
    results = [dtw(average, s) for s in sequences]
    return [path for _, path in results], np.array([cost for cost, _ in results])


def _updated_average(average: np.ndarray, sequences: list[np.ndarray], paths: list[np.ndarray]) -> np.ndarray:
    total = np.zeros_like(average)
    for sequence, path in zip(sequences, paths):
        # path[:, 0] runs through every average point in order: one run per point
        starts = np.flatnonzero(np.diff(path[:, 0], prepend=-1))
        sums = np.add.reduceat(sequence[path[:, 1]], starts, axis=0)
        counts = np.diff(np.append(starts, len(path))).astype(float)
        total += sums / counts[:, None]
    return total / len(sequences)


def dtw_barycenter(sequences, n_iterations: int = 5, tolerance: float = 0.0, pairwise_cost=None) -> Barycenter:
    """The DBA average of ``sequences`` (module docstring).

    Parameters
    ----------
    sequences : list of array-like, each shape (n_i, f)
        Finite samples of one feature dimension f, n_i ≥ 1.
    n_iterations : int
        Average updates at most (≥ 0; 0 keeps the medoid).
    tolerance : float
        Stop early when no average point moved by more than this (units of
        the samples).
    pairwise_cost : array-like, shape (N, N), optional
        The DTW costs between ``sequences`` when already known
        (``klfd.dtw.pairwise_dtw_costs``); computed when None.

    Returns
    -------
    Barycenter
    """
    arrays = [np.ascontiguousarray(np.asarray(s, dtype=float)) for s in sequences]
    if not arrays:
        raise ValueError("sequences: expected at least one sequence")
    if n_iterations < 0:
        raise ValueError(f"n_iterations: expected a non-negative integer, got {n_iterations!r}")
    pairwise = pairwise_dtw_costs(arrays) if pairwise_cost is None else np.asarray(pairwise_cost, dtype=float)
    if pairwise.shape != (len(arrays), len(arrays)):
        raise ValueError(f"pairwise_cost: expected shape ({len(arrays)}, {len(arrays)}), got {pairwise.shape}")
    medoid = int(np.argmin(pairwise.sum(axis=1)))
    average = arrays[medoid].copy()
    paths, costs = _paths_to(average, arrays)
    done = 0
    for _ in range(n_iterations):
        updated = _updated_average(average, arrays, paths)
        moved = float(np.max(np.linalg.norm(updated - average, axis=1)))
        average = updated
        done += 1
        paths, costs = _paths_to(average, arrays)
        if moved <= tolerance:
            break
    return Barycenter(average=average, paths=paths, costs=costs, medoid=medoid, pairwise_cost=pairwise, iterations=done)
