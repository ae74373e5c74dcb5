"""Exact dynamic time warping (DTW) with the warping path (paper §4.2, §5.1).

Definition used throughout the package: the local cost of pairing sample
``a[i]`` with ``b[j]`` is their Euclidean distance ``‖a[i] − b[j]‖``; the DTW
cost is the minimum, over monotone warping paths from ``(0, 0)`` to
``(n − 1, m − 1)`` with steps ``(1, 0)``, ``(0, 1)`` or ``(1, 1)``, of the
*sum* of local costs along the path (each step counted once, diagonals
included). This is not the ``sqrt(Σ‖·‖²)`` variant some libraries use by
default; it equals ``dtaidistance.dtw_cc.warping_path_ndim(...,
inner_dist='euclidean')`` (definitions and speeds measured: ``docs/performance.md``).

Implementation: one compiled kernel (``klfd/dtw/kernels.py``) sweeps the
cost matrix row by row, keeping two rows of accumulated cost (O(m) floats)
and, when the path is wanted, one byte of back-pointer per cell (``n·m``
bytes: 24 MiB at 5000×5000 instead of 191 MiB for a float matrix). Ties
between predecessors prefer the diagonal, then ``(i − 1, j)``, then
``(i, j − 1)``. The kernels come from ``klfd.dtw.compiled.kernels()``: the
build compiled ahead of time at install, else numba's (which release the
GIL, so ``pairwise_dtw_costs`` can use threads).

Without the ahead-of-time build, the first call in a process compiles the
kernels (or loads them from numba's on-disk cache); time calls after that.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from klfd.dtw.compiled import kernels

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
    cost, path = kernels()[0](a, b)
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
    cost_kernel = kernels()[1]
    cost = cost_kernel(a, b) if a.shape[0] >= b.shape[0] else cost_kernel(b, a)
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
    threaded = n_threads > 1 and len(pairs) > 1
    cost_kernel = kernels(threaded=threaded)[1]

    def cost_of(pair):
        a, b = arrays[pair[0]], arrays[pair[1]]
        if b.shape[0] > a.shape[0]:
            a, b = b, a
        return cost_kernel(a, b)

    if not threaded:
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


def compile_kernels() -> None:
    """Make the first DTW of a fresh installation cheap (``install.sh`` runs
    this; ``docs/cold-start.md``): compile the kernels ahead of time
    (``klfd.dtw.compiled.build``) and, for the threaded path and as the
    fallback, into numba's on-disk cache for the inputs every caller passes
    (float64, C-contiguous, (n, d)). Without a C compiler (or a numba
    without ``numba.pycc``) only the cache is filled, with a warning."""
    import warnings

    from klfd.dtw import compiled as compiled_dtw
    from klfd.dtw import kernels as dtw_kernels

    try:
        compiled_dtw.build()
    except Exception as error:  # noqa: BLE001 - any build failure leaves the numba fallback
        warnings.warn(f"the DTW kernels were not compiled ahead of time ({type(error).__name__}: {error}); "
                      "numba's cache is used instead", RuntimeWarning, stacklevel=2)
    a = np.zeros((3, 2))
    b = np.ones((2, 2))
    dtw_kernels.dtw_path_kernel(a, b)
    dtw_kernels.dtw_cost_kernel(a, b)
