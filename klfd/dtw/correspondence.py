"""Corresponding times: where each demonstration is at every point of a dense
average (the ``aligned`` learner, ``klfd.aligned_learning``).

A DTW path pairs average points with samples in steps, so read as a time
warp it is a staircase: runs of average points on one sample, runs of
samples on one average point. ``corresponding_times`` turns it into a
strictly increasing clock reading τ(j) of the demonstration for every
average point j:

1. τ(j) = the mean time of the samples paired with j;
2. a Gaussian filter of ``smoothing`` average points (σ) rounds the stairs
   (applied to the difference from the straight line between the end
   times, so an evenly paced clock stays exactly as it is);
3. ``pinned`` points (marked keyframes of a hybrid demonstration, at the
   average point their sample meets) get their sample's time exactly; the
   first and last average points get the first and last sample time, so
   every demonstration's start and end correspond to the average's;
4. between pins the clock is made non-decreasing (running maximum, clipped
   to the pins) and then strictly increasing by blending in 10⁻⁴ of the
   straight line between the pins.

``states_at`` interpolates a demonstration's rows linearly at such times.
"""

from __future__ import annotations

import numpy as np

from klfd.filtering import gaussian_filter_nearest

STRICTNESS = 1e-4
"""Share of the straight line between pins blended into the clock (step 4)."""


def mean_paired_times(path: np.ndarray, times: np.ndarray, length: int) -> np.ndarray:
    """Step 1: for each of ``length`` average points, the mean of ``times``
    (n,) over the samples ``path`` (P, 2) (average index, sample index)
    pairs it with; shape (length,)."""
    sums = np.bincount(path[:, 0], weights=times[path[:, 1]], minlength=length)
    counts = np.bincount(path[:, 0], minlength=length)
    return sums / counts


def corresponding_times(path, times, length: int, smoothing: float = 2.0, pinned=None) -> np.ndarray:
    """The demonstration's clock at every average point (module docstring).

    Parameters
    ----------
    path : ndarray of int, shape (P, 2)
        (average index, sample index) warping path from (0, 0) to
        (length − 1, n − 1).
    times : ndarray, shape (n,)
        Times (s) of the samples the path indexes, increasing.
    length : int
        Points of the average, L ≥ 1.
    smoothing : float
        σ of step 2 in average points (0 = none).
    pinned : dict of int -> float, optional
        Average index -> time it must read exactly (step 3).

    Returns
    -------
    ndarray, shape (L,): strictly increasing when L ≥ 2 and the times span
    more than zero seconds; τ(0) = times[0], τ(L − 1) = times[-1].
    """
    path = np.asarray(path, dtype=np.int64)
    times = np.asarray(times, dtype=float)
    tau = mean_paired_times(path, times, length)
    if smoothing > 0 and length > 1:
        line = np.linspace(tau[0], tau[-1], length)
        tau = line + gaussian_filter_nearest((tau - line)[:, None], smoothing)[:, 0]
    pins = {0: float(times[0]), length - 1: float(times[-1])}
    for index, value in (pinned or {}).items():
        pins[int(index)] = float(value)
    anchors = np.array(sorted(pins), dtype=np.int64)
    values = np.maximum.accumulate(np.array([pins[a] for a in anchors]))
    tau[anchors] = values
    for lo, hi, t_lo, t_hi in zip(anchors[:-1], anchors[1:], values[:-1], values[1:]):
        inner = np.clip(tau[lo : hi + 1], t_lo, t_hi)
        inner = np.maximum.accumulate(inner)
        line = np.linspace(t_lo, t_hi, hi - lo + 1)
        tau[lo : hi + 1] = (1.0 - STRICTNESS) * inner + STRICTNESS * line
    tau[anchors] = values  # exactly, without the blend's rounding
    return tau


def interpolation_weights(times: np.ndarray, sample_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For :func:`states_at`: per time (m,), the sample before it and the
    fraction (m, 1) of the way to the next one (clipped to [0, 1])."""
    if len(sample_times) == 1:
        return np.zeros(len(times), dtype=np.int64), np.zeros((len(times), 1))
    index = np.clip(np.searchsorted(sample_times, times, side="right") - 1, 0, len(sample_times) - 2)
    span = sample_times[index + 1] - sample_times[index]
    return index, np.clip((times - sample_times[index]) / span, 0.0, 1.0)[:, None]


def interpolated(rows: np.ndarray, weights: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``rows`` (n, d) at the times ``weights`` (:func:`interpolation_weights`) stand for; (m, d)."""
    index, fraction = weights
    if len(rows) == 1:
        return np.repeat(rows[:1], len(index), axis=0)
    return rows[index] + fraction * (rows[index + 1] - rows[index])


def states_at(times: np.ndarray, sample_times: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``rows`` (n, d) sampled at ``sample_times`` (n,), linearly interpolated
    at ``times`` (m,) inside their span; shape (m, d)."""
    return interpolated(rows, interpolation_weights(times, sample_times))
