"""The DTW kernels (paper §4.2): the row-by-row sweeps ``klfd.dtw`` calls,
written for numba.

Only these functions are compiled. ``klfd.dtw`` calls them through
``klfd.dtw.compiled.kernels()``, which prefers the ahead-of-time build of
this very file (no numba import at run time; ``docs/cold-start.md``) and
falls back to compiling them here with ``numba.njit`` (``cache=True``: the
first call in a process compiles them or loads numba's on-disk cache).

Algorithm (``klfd.dtw`` gives the definition): two rows of accumulated cost
(O(m) floats) and, when the path is wanted, one byte of back-pointer per cell
(``n·m`` bytes). Each row first computes all its local costs in a
vectorisable pass over ``b`` stored dimension-major, then runs the
sequential recurrence. Ties between predecessors prefer the diagonal, then
``(i − 1, j)``, then ``(i, j − 1)``. Inputs: C-contiguous float64 ``a`` (n, d)
and ``b`` (m, d); empty or mismatched inputs give a NaN cost instead of
raising.
"""

from __future__ import annotations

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
def dtw_path_kernel(a, b):
    """(cost, path (L, 2) int64) of ``a`` (n, d) against ``b`` (m, d)."""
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
def dtw_cost_kernel(a, b):
    """DTW cost of ``a`` (n, d) against ``b`` (m, d); keeps rows of length m."""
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
