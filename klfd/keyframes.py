"""Keyframe sequences: one demonstration reduced to its keyframes (paper §3, §4.1).

Marked keyframes of a keyframe or hybrid demonstration are kept as they are
(zero velocity and acceleration, §4.3); trajectory segments are converted to
keyframes by ``klfd.conversion`` and keep the demonstration's velocity,
acceleration and timing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class KeyframeSequence:
    """The ``k`` keyframes of one demonstration, in time order.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Seconds, in the demonstration's clock, increasing.
    x : ndarray, shape (k, d)
        Keyframe states.
    velocity, acceleration : ndarray, shape (k, d)
        Per second and per second squared; zero at marked keyframes.
    from_trajectory : ndarray of bool, shape (k,)
        True where the keyframe came from converting a trajectory segment.
    timed_interval : ndarray of bool, shape (k-1,)
        True where the interval from keyframe i to i+1 lies inside one
        trajectory segment, so ``t[i+1] - t[i]`` is a demonstrated duration.
    sample_index : ndarray of int, shape (k,)
        Index of each keyframe in the source demonstration.
    """

    t: np.ndarray
    x: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    from_trajectory: np.ndarray
    timed_interval: np.ndarray
    sample_index: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        x = np.asarray(self.x, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"KeyframeSequence.t: expected shape (k,) with k >= 1, got {t.shape}")
        k = t.size
        if x.ndim != 2 or x.shape[0] != k:
            raise ValueError(f"KeyframeSequence.x: expected shape ({k}, d), got {x.shape}")
        if np.any(np.diff(t) <= 0):
            raise ValueError("KeyframeSequence.t: times must increase (keyframe "
                             f"{int(np.argmax(np.diff(t) <= 0)) + 1})")
        fields = {
            "t": (t, (k,), float),
            "x": (x, x.shape, float),
            "velocity": (self.velocity, x.shape, float),
            "acceleration": (self.acceleration, x.shape, float),
            "from_trajectory": (self.from_trajectory, (k,), bool),
            "timed_interval": (self.timed_interval, (k - 1,), bool),
            "sample_index": (self.sample_index, (k,), np.int64),
        }
        for name, (value, shape, dtype) in fields.items():
            array = np.asarray(value, dtype=dtype)
            if array.shape != shape:
                raise ValueError(f"KeyframeSequence.{name}: expected shape {shape}, got {array.shape}")
            if dtype is float and not np.all(np.isfinite(array)):
                raise ValueError(f"KeyframeSequence.{name}: NaN or infinite value")
            object.__setattr__(self, name, array)

    @property
    def n_keyframes(self) -> int:
        return int(self.t.size)

    @property
    def n_dims(self) -> int:
        return int(self.x.shape[1])

    @property
    def durations(self) -> np.ndarray:
        """Seconds between consecutive keyframes, shape (k-1,)."""
        return np.diff(self.t)

    def __len__(self) -> int:
        return self.n_keyframes
