"""Dynamic time warping and what the alignment of §4.2 builds on it.

Notation: a sequence is an array (n, d) of states; ``dtw(a, b)`` gives the
cost (sum of Euclidean distances along the warping path) and the path, an
int array (L, 2) of index pairs; the *average* is the sequence the
multi-sequence alignment grows (§4.2).

Modules:

- ``distance``: DTW cost and path of two sequences, pairwise costs
  (``dtw``, ``dtw_cost``, ``pairwise_dtw_costs``, ``compile_kernels``);
- ``kernels``: the numba kernels (imported only to compile or where the
  ahead-of-time module is missing); ``compiled``: the ahead-of-time module
  built from them (``python -m klfd.dtw.compiled``);
- ``alignment``: §4.2's multi-sequence alignment (``align_sequences``);
- ``barycenter``: DTW barycenter averaging (``dtw_barycenter``);
- ``correspondence``: corresponding times along a warping path.

The family's modules import each other by their full names; this package
imports none of them, so importing one module loads no other.
"""
