"""Demonstrations: timed state sequences with keyframe marks (paper §3).

A demonstration holds ``n`` samples of a ``d``-dimensional state. Each sample
either is a *keyframe* (an isolated pose the teacher marked) or belongs to a
*trajectory segment* (a run of consecutive unmarked samples). That gives the
paper's three kinds:

- TD, trajectory demonstration: no sample marked (one trajectory segment);
- KD, keyframe demonstration: every sample marked;
- HD, hybrid demonstration: a mix.

Robot states are ``[px, py, pz, qx, qy, qz, qw]`` (metres, unit quaternion in
x-y-z-w order, in the object frame); letter states are ``[u, v]`` pixels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

KINDS = ("TD", "KD", "HD")


def _as_float_array(name: str, value, ndim: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim != ndim:
        raise ValueError(f"Demonstration.{name}: expected a {ndim}-D array, got shape {array.shape}")
    return array


def _first_bad_index(array: np.ndarray) -> int | None:
    bad = ~np.isfinite(array)
    if array.ndim > 1:
        bad = bad.any(axis=tuple(range(1, array.ndim)))
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size else None


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstration (§3).

    Parameters
    ----------
    t : array-like, shape (n,)
        Sample times in seconds, strictly increasing.
    x : array-like, shape (n, d)
        States at those times.
    keyframe : array-like of bool, shape (n,), optional
        True where the sample is a marked keyframe. None means a trajectory
        demonstration (no keyframes).
    velocity, acceleration : array-like, shape (n, d), optional
        Measured first and second derivatives of ``x`` (units of x per second
        and per second squared). When absent, learning estimates them by
        Gaussian smoothing (``klfd.filtering``).

    Raises
    ------
    ValueError
        On empty input, wrong shapes, NaN or infinite values, non-increasing
        or duplicate times, or a keyframe demonstration with fewer than two
        keyframes; the message names the field and the sample index.
    """

    t: np.ndarray
    x: np.ndarray
    keyframe: np.ndarray | None = None
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = _as_float_array("t", self.t, 1)
        x = np.asarray(self.x, dtype=float)
        if x.ndim == 1 and t.size and x.size == t.size:
            x = x[:, None]
        if x.ndim != 2:
            raise ValueError(f"Demonstration.x: expected shape (n, d), got {x.shape}")
        if t.size == 0:
            raise ValueError("Demonstration: empty input (no samples)")
        if x.shape[0] != t.size:
            raise ValueError(f"Demonstration.x: {x.shape[0]} samples but t has {t.size}")
        if x.shape[1] == 0:
            raise ValueError("Demonstration.x: zero state dimensions")
        for name, array in (("t", t), ("x", x)):
            bad = _first_bad_index(array)
            if bad is not None:
                raise ValueError(f"Demonstration.{name}: NaN or infinite value at sample {bad}")
        steps = np.diff(t)
        if steps.size and np.any(steps <= 0):
            index = int(np.flatnonzero(steps <= 0)[0]) + 1
            what = "duplicate" if steps[index - 1] == 0 else "decreasing"
            raise ValueError(f"Demonstration.t: {what} time at sample {index} ({t[index]!r} after {t[index - 1]!r})")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)

        if self.keyframe is not None:
            mask = np.asarray(self.keyframe)
            if mask.shape != t.shape:
                raise ValueError(f"Demonstration.keyframe: expected shape {t.shape}, got {mask.shape}")
            if mask.dtype != bool:
                if not np.all((mask == 0) | (mask == 1)):
                    raise ValueError("Demonstration.keyframe: expected booleans")
                mask = mask.astype(bool)
            object.__setattr__(self, "keyframe", mask)
        else:
            object.__setattr__(self, "keyframe", np.zeros(t.size, dtype=bool))

        for name in ("velocity", "acceleration"):
            value = getattr(self, name)
            if value is None:
                continue
            array = np.asarray(value, dtype=float)
            if array.shape != x.shape:
                raise ValueError(f"Demonstration.{name}: expected shape {x.shape}, got {array.shape}")
            bad = _first_bad_index(array)
            if bad is not None:
                raise ValueError(f"Demonstration.{name}: NaN or infinite value at sample {bad}")
            object.__setattr__(self, name, array)

        if self.kind == "KD" and t.size < 2:
            raise ValueError("Demonstration.keyframe: a keyframe demonstration needs at least two keyframes, "
                             f"got {t.size}")
        if self.kind == "TD" and t.size < 2:
            raise ValueError("Demonstration.t: a trajectory demonstration needs at least two samples")

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    @property
    def n_dims(self) -> int:
        return int(self.x.shape[1])

    @property
    def marks(self) -> np.ndarray:
        """The keyframe marks, shape (n,), bool (all False for a trajectory
        demonstration: ``__post_init__`` fills a missing ``keyframe``)."""
        return cast(np.ndarray, self.keyframe)

    @property
    def kind(self) -> str:
        """``"TD"``, ``"KD"`` or ``"HD"`` (§3)."""
        marked = int(np.count_nonzero(self.marks))
        if marked == 0:
            return "TD"
        if marked == self.n_samples:
            return "KD"
        return "HD"

    @property
    def keyframe_indices(self) -> np.ndarray:
        """Indices of the marked keyframes, shape (k,), int."""
        return np.flatnonzero(self.marks)

    @property
    def trajectory_segments(self) -> list[tuple[int, int]]:
        """Runs of consecutive unmarked samples as ``(start, stop)`` index pairs
        (``stop`` exclusive), in time order."""
        unmarked = ~self.marks
        edges = np.diff(np.concatenate(([0], unmarked.view(np.int8), [0])))
        starts = np.flatnonzero(edges == 1)
        stops = np.flatnonzero(edges == -1)
        return [(int(a), int(b)) for a, b in zip(starts, stops)]

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.t[-1] - self.t[0])
