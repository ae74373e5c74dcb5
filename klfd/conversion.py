"""Trajectory → keyframe conversion (paper §4.1).

Each trajectory segment starts with its two end points as keyframes. The
segment is reproduced with quintics (§4.3) through the current keyframes,
using the demonstration's velocity and acceleration at the keyframes and its
sample times as durations. The sample with the largest (weighted) Euclidean
discrepancy becomes a keyframe, and this repeats until every sample is within
the threshold.

Cost. Adding keyframe k between keyframes i and j changes only the interval
(i, j); so each interval's maximum error is kept in a max-heap and only the
two new intervals (i, k) and (k, j) are evaluated per iteration. Every level
of splitting touches each sample at most once, so the cost grows about
linearly with the trajectory's length (times the log of the keyframe count).

Error. ``e_s = ‖w ⊙ (x̂_s − x_s)‖`` for sample s, with per-dimension weights
``w`` (default ones) so metres and quaternion components can be mixed; the
threshold is in those weighted units. Conversion always ends under the
threshold: in the worst case every sample becomes a keyframe and the error
is zero.

Velocities and accelerations. The demonstration's own ``velocity`` and
``acceleration`` where it carries them, else smoothed derivatives of each
trajectory segment (``klfd.preprocessing``, cut-off ``cutoff_hz``). The
target positions are the demonstration's ``x`` as given (``klfd.learn``
passes demonstrations it has already smoothed).

Hybrid demonstrations (choices where the paper is silent):

- Marked keyframes stay as they are, with zero velocity and acceleration
  (§4.3), ``from_trajectory`` False.
- A trajectory segment is converted on its own; its end points are keyframes
  with the demonstration's velocity and acceleration. The interval joining it
  to a neighbouring marked keyframe is *not* timed (the time between a mark
  and the start of a segment includes the teacher's pause and setup, not a
  demonstrated motion), so learning takes its duration from the keyframe
  speed. ``reproduce_through`` uses the demonstration clock there, for display.
- A one-sample trajectory segment carries no motion: it becomes a keyframe
  like a marked one (zero velocity and acceleration, ``from_trajectory``
  False).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import cast

import numpy as np

from klfd.keyframes import KeyframeSequence
from klfd.preprocessing import motion_segments, smooth_demonstration
from klfd.quintic import evaluate_spline, quintic_coefficients, segment_positions, unchecked_coefficients
from klfd.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class ConversionTrace:
    """How one demonstration's keyframes were chosen.

    Attributes
    ----------
    initial_indices : ndarray of int, shape (k0,)
        Sample indices that are keyframes before the first iteration: marked
        keyframes, one-sample segments and the end points of every trajectory
        segment.
    added_indices : ndarray of int, shape (I,)
        The sample added at iteration 1..I (the worst one at that point).
    max_errors : ndarray, shape (I+1,)
        Largest weighted error of the reproduction through the keyframes of
        iteration 0..I; the last one is ≤ ``threshold``.
    threshold : float
    """

    initial_indices: np.ndarray
    added_indices: np.ndarray
    max_errors: np.ndarray
    threshold: float

    @property
    def n_iterations(self) -> int:
        return int(self.added_indices.size)

    def indices_at(self, iteration: int) -> np.ndarray:
        """Sorted keyframe sample indices after ``iteration`` additions (0..I)."""
        if not 0 <= iteration <= self.n_iterations:
            raise ValueError(f"iteration: expected 0..{self.n_iterations}, got {iteration}")
        return np.sort(np.concatenate((self.initial_indices, self.added_indices[:iteration])))

    @property
    def iterations(self) -> list[tuple[np.ndarray, float]]:
        """Per iteration: (keyframe sample indices chosen so far, max error)."""
        return [(self.indices_at(i), float(self.max_errors[i])) for i in range(self.n_iterations + 1)]

    @property
    def final_indices(self) -> np.ndarray:
        return self.indices_at(self.n_iterations)


def _interval_positions(t, x, v, a, i: int, j: int) -> np.ndarray:
    """Quintic reproduction from keyframe i to keyframe j at samples i+1..j-1, shape (j-i-1, d)."""
    c = unchecked_coefficients(x[i : i + 1], v[i : i + 1], a[i : i + 1], x[j : j + 1], v[j : j + 1], a[j : j + 1],
                               np.array([t[j] - t[i]]))
    return segment_positions(c[0], t[i + 1 : j] - t[i])


def _worst_sample(t, x, v, a, w2, i: int, j: int) -> tuple[float, int]:
    """(largest squared weighted error, its sample index) on the open interval (i, j)."""
    if j - i < 2:
        return 0.0, -1
    diff = _interval_positions(t, x, v, a, i, j) - x[i + 1 : j]
    squared = (diff * diff) @ w2
    k = int(np.argmax(squared))
    return float(squared[k]), i + 1 + k


def _convert(t, x, v, a, weights, threshold: float, segments, fixed=()) -> ConversionTrace:
    w2 = weights * weights
    limit = threshold * threshold
    initial = set(int(i) for i in fixed)
    heap: list[tuple[float, int, int, int]] = []
    for start, stop in segments:
        first, last = start, stop - 1
        initial.update((first, last))
        error, k = _worst_sample(t, x, v, a, w2, first, last)
        if k >= 0:
            heapq.heappush(heap, (-error, first, last, k))
    added: list[int] = []
    errors: list[float] = []
    while True:
        worst = -heap[0][0] if heap else 0.0
        errors.append(np.sqrt(worst))
        if worst <= limit:
            break
        _, i, j, k = heapq.heappop(heap)
        added.append(k)
        for lo, hi in ((i, k), (k, j)):
            error, m = _worst_sample(t, x, v, a, w2, lo, hi)
            if m >= 0:
                heapq.heappush(heap, (-error, lo, hi, m))
    return ConversionTrace(
        initial_indices=np.array(sorted(initial), dtype=np.int64),
        added_indices=np.array(added, dtype=np.int64),
        max_errors=np.array(errors, dtype=float),
        threshold=float(threshold),
    )


def _weights(weights, d: int) -> np.ndarray:
    if weights is None:
        return np.ones(d)
    w = np.asarray(weights, dtype=float)
    if w.shape != (d,) or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights: expected {d} non-negative finite numbers, got {np.shape(weights)}")
    return w


def _check_threshold(threshold) -> float:
    threshold = float(threshold)
    if not (threshold >= 0 and np.isfinite(threshold)):
        raise ValueError(f"threshold: expected a non-negative finite number, got {threshold!r}")
    return threshold


def trajectory_to_keyframes(t, x, velocity, acceleration, threshold: float, weights=None, fixed=()) -> ConversionTrace:
    """Convert one trajectory to keyframes (§4.1).

    Parameters
    ----------
    t : array-like, shape (n,)
        Seconds, increasing, n ≥ 2.
    x, velocity, acceleration : array-like, shape (n, d)
        Target positions and the derivatives used at keyframes.
    threshold : float
        Stop when every sample's weighted error is ≤ this (weighted state units).
    weights : array-like, shape (d,), optional
    fixed : array-like of int, optional
        Sample indices that are keyframes from the start (besides the first
        and last), e.g. marked keyframes used as anchors; the trajectory is
        reproduced piecewise between them.

    Returns
    -------
    ConversionTrace; ``trace.final_indices`` are the keyframe sample indices.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[0] != t.size or t.size < 2:
        raise ValueError(f"x: expected shape (n, d) with n = {t.size} >= 2, got {x.shape}")
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    for name, array in (("velocity", v), ("acceleration", a)):
        if array.shape != x.shape:
            raise ValueError(f"{name}: expected shape {x.shape}, got {array.shape}")
    cuts = np.unique(np.concatenate(([0, t.size - 1], np.asarray(fixed, dtype=np.int64).reshape(-1))))
    if cuts[0] < 0 or cuts[-1] > t.size - 1:
        raise ValueError(f"fixed: expected sample indices in 0..{t.size - 1}, got {np.asarray(fixed).tolist()}")
    segments = [(int(lo), int(hi) + 1) for lo, hi in zip(cuts[:-1], cuts[1:])]
    return _convert(t, x, v, a, _weights(weights, x.shape[1]), _check_threshold(threshold), segments)


def conversion_derivatives(demo, cutoff_hz: float | None,
                           quaternion_start: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (n, d) the conversion uses: the demonstration's
    own where it carries both, else smoothed derivatives per trajectory segment
    (``klfd.preprocessing.smooth_demonstration`` at ``cutoff_hz``, None = no
    smoothing, with the quaternion at column ``quaternion_start``, None = none);
    zero at marked keyframes and one-sample segments."""
    if demo.velocity is not None and demo.acceleration is not None:
        v = demo.velocity.copy()
        a = demo.acceleration.copy()
        _, fixed = motion_segments(demo)
        v[fixed] = 0.0
        a[fixed] = 0.0
        return v, a
    smoothed = smooth_demonstration(demo, cutoff_hz, quaternion_start)
    return cast(np.ndarray, smoothed.velocity), cast(np.ndarray, smoothed.acceleration)


def demonstration_to_keyframes(demo, threshold: float, weights: np.ndarray, cutoff_hz: float | None,
                               quaternion_start: int | None) -> tuple[KeyframeSequence, ConversionTrace]:
    """Keyframes of one demonstration (§4.1; hybrid rules in the module docstring).

    The parameters are the fields of a ``klfd.LearningConfig`` of the same
    names, already checked by it (``weights`` as ``config.weight_vector(d)``);
    they are not checked again here.

    Parameters
    ----------
    demo : klfd.Demonstration, ``d``-dimensional states
    threshold : float
        Weighted state units (``LearningConfig.threshold``).
    weights : ndarray, shape (d,)
        Per-dimension factors of the error.
    cutoff_hz : float or None
        Cut-off of the derivatives' smoothing when the demonstration carries none.
    quaternion_start : int or None
        Column of the x-y-z-w quaternion in the state.

    Returns
    -------
    (KeyframeSequence, ConversionTrace)
    """
    segments, fixed = motion_segments(demo)
    v, a = conversion_derivatives(demo, cutoff_hz, quaternion_start)
    trace = _convert(demo.t, demo.x, v, a, np.asarray(weights, dtype=float), float(threshold), segments, fixed)
    index = trace.final_indices
    segment_of = np.full(demo.n_samples, -1, dtype=np.int64)
    for number, (start, stop) in enumerate(segments):
        segment_of[start:stop] = number
    owner = segment_of[index]
    sequence = KeyframeSequence(
        t=demo.t[index],
        x=demo.x[index],
        velocity=v[index],
        acceleration=a[index],
        from_trajectory=owner >= 0,
        timed_interval=(owner[1:] >= 0) & (owner[1:] == owner[:-1]),
        sample_index=index,
    )
    return sequence, trace


def reproduce_through(demo, indices, velocity, acceleration) -> Trajectory:
    """The quintic reproduction of ``demo`` through the keyframes at ``indices``
    (any step of a :class:`ConversionTrace`), on the demonstration's sample times.

    Parameters
    ----------
    demo : klfd.Demonstration
    indices : array-like of int, shape (k,)
        Keyframe sample indices including the first and last sample (as every
        ``trace.indices_at(i)`` does).
    velocity, acceleration : array-like, shape (n, d)
        The derivatives the conversion used (:func:`conversion_derivatives`).

    Returns
    -------
    klfd.Trajectory at ``demo.t`` (demonstration clock).
    """
    index = np.unique(np.asarray(indices, dtype=np.int64))
    if index.size < 2 or index[0] != 0 or index[-1] != demo.n_samples - 1:
        raise ValueError(f"indices: expected at least the first (0) and last ({demo.n_samples - 1}) sample")
    velocity = np.asarray(velocity, dtype=float)
    acceleration = np.asarray(acceleration, dtype=float)
    i, j = index[:-1], index[1:]
    coefficients = quintic_coefficients(
        demo.x[i], velocity[i], acceleration[i], demo.x[j], velocity[j], acceleration[j], demo.t[j] - demo.t[i]
    )
    x, v, a = evaluate_spline(demo.t[index], coefficients, demo.t)
    # Keyframe samples are exact by construction; pin them against rounding.
    x[index], v[index], a[index] = demo.x[index], velocity[index], acceleration[index]
    return Trajectory(t=demo.t.copy(), x=x, velocity=v, acceleration=a)
