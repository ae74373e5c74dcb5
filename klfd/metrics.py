"""The letters success metric (paper §5.1).

A generated path may move at varying speed while the goal path (the letter's
skeleton) has one point per pixel, so the generated path is first resampled
at equal arc-length spacing (one pixel in the paper); the metric is then the
DTW alignment cost (``klfd.dtw``: sum of Euclidean distances along the
optimal warping path) between the resampled path and the goal path,
normalised by the length of the generated path.

Decision where the paper is silent: "length" is the number of resampled
points (``normalization="points"``, default), so the metric is the DTW cost
per generated point, in the units of the path (pixels), and does not change
scale with ``spacing``. ``normalization="arc_length"`` divides by the
resampled path's arc length instead (the two differ by about one point at a
spacing of one).
"""

from __future__ import annotations

import math

import numpy as np

from klfd.dtw.distance import dtw_cost

NORMALIZATIONS = ("points", "arc_length")


def _checked_path(name: str, path) -> np.ndarray:
    array = np.asarray(path, dtype=float)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"{name}: expected a non-empty (n, d) array, got shape {np.shape(path)}")
    bad = np.flatnonzero(~np.isfinite(array).all(axis=1))
    if bad.size:
        raise ValueError(f"{name}: NaN or inf at sample {int(bad[0])}")
    return array


def _checked_spacing(spacing) -> float:
    if not (isinstance(spacing, (int, float, np.floating, np.integer)) and math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: expected a finite number > 0, got {spacing!r}")
    return float(spacing)


def resample_by_arc_length(path, spacing: float = 1.0) -> np.ndarray:
    """Points at equal arc-length spacing along a polyline (§5.1).

    Parameters
    ----------
    path : array-like, shape (n, d)
        Polyline vertices in order (e.g. pixels); consecutive repeats are
        allowed (they add no length).
    spacing : float
        Arc length between consecutive output points, in the units of
        ``path``.

    Returns
    -------
    ndarray, shape (m, d)
        Linear interpolation of ``path`` at arc lengths 0, spacing,
        2·spacing, … and at the total length L (the end point is kept even
        when L is not a multiple of ``spacing``; the last gap is then
        shorter). ``m = floor(L / spacing) + 1``, plus one when L is not a
        multiple. A path of zero length gives its first point only.
    """
    points = _checked_path("path", path)
    step = _checked_spacing(spacing)
    segment = np.linalg.norm(np.diff(points, axis=0), axis=1)
    moving = np.concatenate([[True], segment > 0])
    points = points[moving]
    arc = np.concatenate([[0.0], np.cumsum(segment[segment > 0])])
    total = float(arc[-1])
    if total == 0.0:
        return points[:1].copy()
    # A tolerance keeps an end that is a multiple of spacing up to rounding
    # from producing a near-duplicate last point.
    count = int(math.floor(total / step * (1 + 1e-12)))
    targets = np.arange(count + 1) * step
    if total - targets[-1] > 1e-9 * step:
        targets = np.append(targets, total)
    else:
        targets[-1] = total
    return np.column_stack([np.interp(targets, arc, points[:, k]) for k in range(points.shape[1])])


def normalized_dtw_cost(path, reference, spacing: float = 1.0, normalization: str = "points") -> float:
    """DTW cost of a resampled path against a goal path, per unit length (§5.1).

    Parameters
    ----------
    path : array-like, shape (n, d)
        Generated path (e.g. a reproduced letter, pixels).
    reference : array-like, shape (r, d)
        Goal path (e.g. the skeleton traversal, one point per pixel); used
        as given.
    spacing : float
        Arc-length spacing for resampling ``path`` (1 pixel in the paper).
    normalization : {"points", "arc_length"}
        Divide by the number of resampled points (default) or by the
        resampled path's arc length (module docstring).

    Returns
    -------
    float
        ``dtw_cost(resample_by_arc_length(path, spacing), reference) /
        length``, in the units of the paths.
    """
    if normalization not in NORMALIZATIONS:
        raise ValueError(f"normalization: expected one of {NORMALIZATIONS}, got {normalization!r}")
    resampled = resample_by_arc_length(path, spacing)
    goal = _checked_path("reference", reference)
    if goal.shape[1] != resampled.shape[1]:
        raise ValueError(f"reference: expected {resampled.shape[1]} dimensions like path, got shape {goal.shape}")
    cost = dtw_cost(resampled, goal)
    if normalization == "points":
        return cost / len(resampled)
    length = float(np.linalg.norm(np.diff(resampled, axis=0), axis=1).sum())
    if length == 0.0:
        raise ValueError("path: has zero arc length, so normalization='arc_length' is undefined")
    return cost / length
