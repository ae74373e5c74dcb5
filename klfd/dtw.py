"""Exact dynamic time warping (DTW) with the warping path (paper §4.2, §5.1).

Definition used throughout the package: the local cost of pairing sample
``a[i]`` with ``b[j]`` is their Euclidean distance ``‖a[i] − b[j]‖``; the DTW
cost is the minimum, over monotone warping paths from ``(0, 0)`` to
``(n − 1, m − 1)`` with steps ``(1, 0)``, ``(0, 1)`` or ``(1, 1)``, of the
*sum* of local costs along the path (each step counted once, diagonals
included). This is not the ``sqrt(Σ‖·‖²)`` variant some libraries use by
default; it equals ``dtaidistance.dtw_cc.warping_path_ndim(...,
inner_dist='euclidean')`` (definitions and speeds measured: ``docs/performance.md``).

Implementation: one compiled kernel (numba) sweeps the cost matrix row by
row, keeping two rows of accumulated cost (O(m) floats) and, when the path
is wanted, one byte of back-pointer per cell (``n·m`` bytes: 24 MiB at
5000×5000 instead of 191 MiB for a float matrix). Each row first computes
all its local costs in a vectorisable pass over ``b`` stored dimension-major,
then runs the sequential recurrence. Ties between predecessors prefer the
diagonal, then ``(i − 1, j)``, then ``(i, j − 1)``. The kernels release the
GIL, so ``pairwise_dtw_costs`` can use threads.

The first call in a process compiles the kernels (or loads them from the
on-disk cache); time calls after that.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

_DIAGONAL, _UP, _LEFT = 0, 1, 2  # back-pointer codes: from (i-1, j-1), (i-1, j), (i, j-1)


@njit(cache=True, nogil=True)
def _workspace(b):
    """One allocation for the float work arrays of a sweep over ``b`` (m, d).

    Returns ``bt`` (d, m), ``b`` stored dimension-major so a row's local
    costs vectorise over j, and four rows of m floats: local costs, previous
    and current accumulated cost, best of diagonal and up.
    """
    m, d = b.shape
    work = np.empty((d + 4, m))
    bt = work[:d]
    for j in range(m):
        for k in range(d):
            bt[k, j] = b[j, k]
    return bt, work[d], work[d + 1], work[d + 2], work[d + 3]


@njit(cache=True, nogil=True)
def _local_costs(ai, bt, out):
    """out[j] = ‖ai − b[j]‖ for all j; components summed in order k = 0..d−1."""
    d, m = bt.shape
    for j in range(m):
        out[j] = 0.0
    for k in range(d):
        x = ai[k]
        row = bt[k]
        for j in range(m):
            t = x - row[j]
            out[j] += t * t
    for j in range(m):
        out[j] = np.sqrt(out[j])


@njit(cache=True, nogil=True)
def _dtw_path_kernel(a, b):
    n = a.shape[0]
    m = b.shape[0]
    if n == 0 or m == 0 or a.shape[1] == 0 or a.shape[1] != b.shape[1]:
        return np.nan, np.empty((0, 2), dtype=np.int64)
    bt, local, prev, cur, best_above = _workspace(b)
    pointer = np.empty((n, m), dtype=np.uint8)

    _local_costs(a[0], bt, local)
    acc = local[0]
    cur[0] = acc
    pointer[0, 0] = _DIAGONAL
    for j in range(1, m):
        acc += local[j]
        cur[j] = acc
        pointer[0, j] = _LEFT

    for i in range(1, n):
        prev, cur = cur, prev
        _local_costs(a[i], bt, local)
        row_pointer = pointer[i]
        left = prev[0] + local[0]
        cur[0] = left
        row_pointer[0] = _UP
        for j in range(1, m):  # vectorisable: better of diagonal and up
            diagonal = prev[j - 1]
            up = prev[j]
            if up < diagonal:
                best_above[j] = up
                row_pointer[j] = _UP
            else:
                best_above[j] = diagonal
                row_pointer[j] = _DIAGONAL
        for j in range(1, m):  # sequential: compare with the left neighbour
            best = best_above[j]
            if left < best:
                best = left
                row_pointer[j] = _LEFT
            left = local[j] + best
            cur[j] = left
    cost = cur[m - 1]

    buffer = np.empty((n + m - 1, 2), dtype=np.int64)
    i = n - 1
    j = m - 1
    k = n + m - 2
    while True:
        buffer[k, 0] = i
        buffer[k, 1] = j
        if i == 0 and j == 0:
            break
        k -= 1
        step = pointer[i, j]
        if step == _DIAGONAL:
            i -= 1
            j -= 1
        elif step == _UP:
            i -= 1
        else:
            j -= 1
    return cost, buffer[k:]


@njit(cache=True, nogil=True)
def _dtw_cost_kernel(a, b):
    n = a.shape[0]
    m = b.shape[0]
    if n == 0 or m == 0 or a.shape[1] == 0 or a.shape[1] != b.shape[1]:
        return np.nan
    bt, local, prev, cur, best_above = _workspace(b)
    # Recording which predecessor won keeps the comparison with the left
    # neighbour a real branch instead of a select. On smooth inputs the CPU
    # predicts it, which breaks the serial add-min chain (about 1.4x faster
    # on trajectories, about 1.3x slower on white noise).
    from_left = np.zeros(m, dtype=np.uint8)

    _local_costs(a[0], bt, local)
    acc = local[0]
    cur[0] = acc
    for j in range(1, m):
        acc += local[j]
        cur[j] = acc
    for i in range(1, n):
        prev, cur = cur, prev
        _local_costs(a[i], bt, local)
        left = prev[0] + local[0]
        cur[0] = left
        for j in range(1, m):
            best_above[j] = min(prev[j - 1], prev[j])
        for j in range(1, m):
            best = best_above[j]
            if left < best:
                best = left
                from_left[j] = 1
            left = local[j] + best
            cur[j] = left
    return cur[m - 1]


_FLOAT64 = np.dtype(np.float64)
_NDARRAY = np.ndarray


def _is_ready(value) -> bool:
    """True when ``value`` can go to a kernel as it is: C-contiguous float64 (n, d)."""
    return type(value) is _NDARRAY and value.dtype is _FLOAT64 and value.ndim == 2 and value.flags.c_contiguous


def _as_sequence(name: str, value) -> np.ndarray:
    """``value`` as a C-contiguous float64 (n, d) array; (n,) becomes (n, 1).

    Copies only when the input is not already one. Raises ValueError naming
    ``name`` for more than two dimensions or an empty sequence.
    """
    if not _is_ready(value):
        value = np.ascontiguousarray(value, dtype=np.float64)
        if value.ndim == 1:
            value = value.reshape(value.shape[0], 1)
        elif value.ndim != 2:
            raise ValueError(f"{name}: expected shape (n,) or (n, d), got {value.shape}")
    if value.shape[0] == 0 or value.shape[1] == 0:
        raise ValueError(f"{name}: expected a non-empty sequence, got shape {value.shape}")
    return value


def _raise_for(a: np.ndarray, b: np.ndarray, cost: float, what: str) -> None:
    """Explain a non-finite kernel result (kernels return NaN for empty or
    mismatched inputs rather than raising, to keep calls cheap)."""
    a = _as_sequence("a", a)
    b = _as_sequence("b", b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"b: expected {a.shape[1]} dimensions like a, got shape {b.shape}")
    # Every warping path visits every row and column, so a NaN or inf sample
    # always reaches the final cost: checking the cost checks the inputs.
    raise ValueError(f"{what}: DTW cost is {cost}; a or b contains NaN or inf (or the sum overflows)")


def dtw(a, b) -> tuple[float, np.ndarray]:
    """Exact DTW cost and warping path between two sequences (§4.2).

    Parameters
    ----------
    a : array-like, shape (n, d) or (n,)
    b : array-like, shape (m, d) or (m,)
        Finite samples in the same units; 1-D input is treated as d = 1.
        C-contiguous float64 (n, d) arrays are used without a copy.

    Returns
    -------
    cost : float
        Sum of Euclidean distances ``‖a[i] − b[j]‖`` along the optimal path
        (units of the samples).
    path : ndarray of int64, shape (L, 2)
        Index pairs ``(i, j)`` from ``(0, 0)`` to ``(n − 1, m − 1)``, each
        step (1, 0), (0, 1) or (1, 1); ``max(n, m) ≤ L ≤ n + m − 1``.

    Raises
    ------
    ValueError
        Empty input, more than two dimensions, different d, or non-finite
        samples; the message names the argument.
    """
    if not _is_ready(a):
        a = _as_sequence("a", a)
    if not _is_ready(b):
        b = _as_sequence("b", b)
    cost, path = _dtw_path_kernel(a, b)
    if not math.isfinite(cost):
        _raise_for(a, b, cost, "dtw")
    return cost, path


def dtw_cost(a, b) -> float:
    """DTW cost only (same definition and inputs as :func:`dtw`), in
    O(min(n, m)) memory besides a dimension-major copy of the shorter input.

    The shorter sequence indexes the kept row; the cost is symmetric, bit
    for bit, so the choice does not change the result.
    """
    if not _is_ready(a):
        a = _as_sequence("a", a)
    if not _is_ready(b):
        b = _as_sequence("b", b)
    cost = _dtw_cost_kernel(a, b) if a.shape[0] >= b.shape[0] else _dtw_cost_kernel(b, a)
    if not math.isfinite(cost):
        _raise_for(a, b, cost, "dtw_cost")
    return cost


def pairwise_dtw_costs(sequences, n_threads: int = 1) -> np.ndarray:
    """DTW costs between all pairs of sequences (§4.2).

    Parameters
    ----------
    sequences : sequence of array-like, each shape (n_i, d) or (n_i,)
        N ≥ 1 sequences with a common d.
    n_threads : int
        Threads computing pairs concurrently (the kernel releases the GIL).
        1 = serial in the calling thread.

    Returns
    -------
    ndarray, shape (N, N)
        Symmetric, zero diagonal; entry (p, q) is ``dtw_cost(sequences[p],
        sequences[q])``.
    """
    if n_threads < 1:
        raise ValueError(f"n_threads: expected a positive integer, got {n_threads}")
    arrays = [_as_sequence(f"sequences[{index}]", s) for index, s in enumerate(sequences)]
    if not arrays:
        raise ValueError("sequences: expected at least one sequence, got none")
    d = arrays[0].shape[1]
    for index, array in enumerate(arrays):
        if array.shape[1] != d:
            raise ValueError(f"sequences[{index}]: expected {d} dimensions like sequences[0], got shape {array.shape}")
    count = len(arrays)
    pairs = [(p, q) for p in range(count) for q in range(p + 1, count)]

    def cost_of(pair):
        a, b = arrays[pair[0]], arrays[pair[1]]
        if b.shape[0] > a.shape[0]:
            a, b = b, a
        return _dtw_cost_kernel(a, b)

    if n_threads == 1 or len(pairs) < 2:
        costs = [cost_of(pair) for pair in pairs]
    else:
        with ThreadPoolExecutor(max_workers=n_threads) as pool:
            costs = list(pool.map(cost_of, pairs))
    matrix = np.zeros((count, count))
    for (p, q), cost in zip(pairs, costs):
        if not math.isfinite(cost):
            raise ValueError(f"sequences[{p}] or sequences[{q}]: DTW cost is {cost}; NaN or inf samples (or overflow)")
        matrix[p, q] = matrix[q, p] = cost
    return matrix
