"""Multi-sequence alignment through a running average (paper §4.2).

Symbols: N sequences ``S_0 … S_{N−1}``, ``S_i`` of shape (k_i, d) (keyframe
sequences, or whole trajectories for the baseline); the *alignment pool* P,
the sequences aligned so far; the *average* A, shape (m, d), the sequence
every newcomer is aligned to with DTW (``klfd.dtw``, Euclidean local cost).

Procedure, as the paper gives it:

1. all pairwise DTW costs ``C[p, q]``;
2. the pool and the average start with the cheapest pair (p, q), p < q;
3. next comes the sequence outside the pool with the lowest cost to any
   pool member (ties: the lower sequence index, then the pool member
   that joined first); it is aligned to the current average with DTW and
   the average is updated; repeat until every sequence is in the pool.

Where the paper is silent (decided here):

- Bookkeeping. Every pool member ``i`` keeps a warping path ``paths[i]``
  (L_i, 2) of pairs (keyframe index in S_i, index on A): monotone, from
  (0, 0) to (k_i − 1, m − 1). The seed p starts alone with A = S_p and the
  identity path; q then joins like every later sequence. So ``steps`` has
  one entry per sequence, ``steps[0]`` being the seed (``nearest = −1``).
- Average update. The newcomer's DTW path against A has L steps; step l
  pairs A-index ``o(l)`` with newcomer index ``j(l)``. The new average has
  length L (it grows where the newcomer has extra points, never shrinks).
  The newcomer maps to l through ``j(l)``; every earlier member's path is
  composed through the new path: its keyframes at A-index o map to the run
  of new indices l with ``o(l) = o``. When several of its keyframes meet a
  run of several new indices (a block), they are paired corner to corner,
  diagonal first, so the composed path stays a warping path (this never
  changes which keyframes are connected, only how many pairs there are).
  The new average point l is then the mean over pool members of the mean
  of that member's keyframes mapped to l, so each sequence weighs the same
  (for the first pair this is the per-path-step mean of the matched
  points). This is ``average_update="member-mean"`` (default). The
  alternative ``"running-mean"`` sets new point l to
  ``(n·A[o(l)] + S_new[j(l)]) / (n + 1)`` with n the pool size before the
  step; the two agree whenever no member has two keyframes on one average
  point.
- ``AlignmentStep.cost`` is the selection cost (pairwise cost to
  ``nearest``); ``average_cost`` is the DTW cost against the average.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from klfd.dtw.distance import _as_sequence, dtw, pairwise_dtw_costs


@dataclass(frozen=True, eq=False)
class AlignmentStep:
    """One sequence joining the pool (§4.2).

    Attributes
    ----------
    joined : int
        Index of the sequence that joined.
    nearest : int
        Pool member it was cheapest to (−1 for the seed, the first member).
    cost : float
        Pairwise DTW cost between ``joined`` and ``nearest`` (0 for the seed).
    average_cost : float
        DTW cost between ``joined`` and the average before this step
        (0 for the seed).
    average : ndarray, shape (m_s, d)
        The average after this step.
    path : ndarray of int64, shape (L, 2)
        (index in ``joined``, index on this step's ``average``).
    pool : list of int
        Pool members after this step, in joining order.
    """

    joined: int
    nearest: int
    cost: float
    average_cost: float
    average: np.ndarray
    path: np.ndarray
    pool: list[int]


@dataclass(frozen=True, eq=False)
class MultiSequenceAlignment:
    """Result of :func:`align_sequences`.

    Attributes
    ----------
    pairwise_cost : ndarray, shape (N, N)
        Symmetric DTW costs between the input sequences.
    order : list of int
        Sequence indices in the order they joined the pool.
    steps : list of AlignmentStep
        One per sequence, in joining order.
    average : ndarray, shape (m, d)
        The final average.
    paths : list of ndarray of int64, each shape (L_i, 2)
        Indexed by sequence: pairs (keyframe index in sequence i, index on
        ``average``); a warping path from (0, 0) to (k_i − 1, m − 1).
    """

    pairwise_cost: np.ndarray
    order: list[int]
    steps: list[AlignmentStep]
    average: np.ndarray
    paths: list[np.ndarray]

    def average_indices_of(self, sequence: int) -> list[np.ndarray]:
        """For each keyframe of ``sequence``, the indices on the average it maps to."""
        path = self.paths[sequence]
        cuts = np.flatnonzero(np.diff(path[:, 0])) + 1
        return np.split(path[:, 1], cuts)


def _compose(member_path: np.ndarray, step_path: np.ndarray) -> np.ndarray:
    """A member's path onto the old average, carried onto the new one.

    ``member_path`` (L_q, 2): (keyframe, old average index); ``step_path``
    (L, 2): (old average index, newcomer index), whose row l is the new
    average index l. Returns (keyframe, new average index) pairs.
    """
    old_count = int(step_path[-1, 0]) + 1
    old = np.arange(old_count)
    new_first = np.searchsorted(step_path[:, 0], old, side="left")
    new_last = np.searchsorted(step_path[:, 0], old, side="right") - 1
    keyframe_first = member_path[np.searchsorted(member_path[:, 1], old, side="left"), 0]
    keyframe_last = member_path[np.searchsorted(member_path[:, 1], old, side="right") - 1, 0]
    keyframe_span = keyframe_last - keyframe_first
    new_span = new_last - new_first
    lengths = np.maximum(keyframe_span, new_span) + 1
    starts = np.cumsum(lengths) - lengths
    offset = np.arange(int(lengths.sum())) - np.repeat(starts, lengths)
    keyframe = np.repeat(keyframe_first, lengths) + np.minimum(offset, np.repeat(keyframe_span, lengths))
    new = np.repeat(new_first, lengths) + np.minimum(offset, np.repeat(new_span, lengths))
    return np.column_stack([keyframe, new]).astype(np.int64)


def _member_mean_average(sequences: list[np.ndarray], paths: dict[int, np.ndarray], length: int) -> np.ndarray:
    """Average point l = mean over members of the mean of their points mapped to l."""
    total = np.zeros((length, sequences[0].shape[1]))
    for member, path in paths.items():
        points = sequences[member][path[:, 0]]
        run_starts = np.searchsorted(path[:, 1], np.arange(length), side="left")
        counts = np.diff(np.append(run_starts, len(path)))
        total += np.add.reduceat(points, run_starts, axis=0) / counts[:, None]
    return total / len(paths)


def _cheapest_pair(cost: np.ndarray) -> tuple[int, int]:
    count = len(cost)
    upper = np.triu_indices(count, k=1)
    best = int(np.argmin(cost[upper]))  # first minimum: lowest (p, q) in row-major order
    return int(upper[0][best]), int(upper[1][best])


def _next_to_join(cost: np.ndarray, pool: list[int], outside: list[int]) -> tuple[int, int]:
    block = cost[np.ix_(outside, pool)]
    row, column = np.unravel_index(int(np.argmin(block)), block.shape)
    return outside[row], pool[column]


AVERAGE_UPDATES = ("member-mean", "running-mean")


def align_sequences(sequences, average_update: str = "member-mean", n_threads: int = 1) -> MultiSequenceAlignment:
    """Align N sequences onto one average, pool-growing as in §4.2.

    Parameters
    ----------
    sequences : sequence of array-like, each shape (k_i, d) or (k_i,)
        N ≥ 1 finite sequences with a common d (keyframe positions, or whole
        trajectories). A single sequence is its own average.
    average_update : {"member-mean", "running-mean"}
        How the average is updated after each newcomer (module docstring).
    n_threads : int
        Threads for the pairwise DTW costs (see ``pairwise_dtw_costs``).

    Returns
    -------
    MultiSequenceAlignment
        See the module docstring for the average update rule.

    Raises
    ------
    ValueError
        No sequences, an empty one, NaN/inf samples, mismatched d or an
        unknown ``average_update``; the message names the argument.
    """
    if average_update not in AVERAGE_UPDATES:
        raise ValueError(f"average_update: expected one of {AVERAGE_UPDATES}, got {average_update!r}")
    arrays = [_as_sequence(f"sequences[{index}]", s) for index, s in enumerate(sequences)]
    if not arrays:
        raise ValueError("sequences: expected at least one sequence, got none")
    for index, array in enumerate(arrays):
        if not np.isfinite(array).all():
            raise ValueError(f"sequences[{index}]: contains NaN or inf")
    cost = pairwise_dtw_costs(arrays, n_threads=n_threads)
    count = len(arrays)

    seed, first_partner = _cheapest_pair(cost) if count > 1 else (0, -1)
    average = arrays[seed].copy()
    identity = np.repeat(np.arange(len(average), dtype=np.int64)[:, None], 2, axis=1)
    paths: dict[int, np.ndarray] = {seed: identity}
    pool = [seed]
    steps = [AlignmentStep(seed, -1, 0.0, 0.0, average, identity, list(pool))]

    while len(pool) < count:
        outside = [index for index in range(count) if index not in paths]
        joined, nearest = (first_partner, seed) if len(pool) == 1 else _next_to_join(cost, pool, outside)
        average_cost, step_path = dtw(average, arrays[joined])
        for member in pool:
            paths[member] = _compose(paths[member], step_path)
        paths[joined] = np.column_stack([step_path[:, 1], np.arange(len(step_path))]).astype(np.int64)
        if average_update == "member-mean":
            average = _member_mean_average(arrays, paths, len(step_path))
        else:
            weight = len(pool)
            average = (weight * average[step_path[:, 0]] + arrays[joined][step_path[:, 1]]) / (weight + 1)
        pool.append(joined)
        steps.append(
            AlignmentStep(
                joined, nearest, float(cost[joined, nearest]), average_cost, average, paths[joined], list(pool)
            )
        )

    return MultiSequenceAlignment(
        pairwise_cost=cost,
        order=list(pool),
        steps=steps,
        average=average,
        paths=[paths[index] for index in range(count)],
    )
