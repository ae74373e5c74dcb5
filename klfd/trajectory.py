"""A reproduced trajectory: times with positions, velocities and accelerations.

The value every learner returns (``SPD.reproduce``, ``GMMGMR.reproduce``) and
every executor consumes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed trajectory.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Seconds, increasing, starting at 0 for reproductions.
    x : ndarray, shape (n, d)
        States (units of the demonstrations).
    velocity, acceleration : ndarray, shape (n, d)
        Time derivatives of ``x`` (per second, per second squared).
    covariance : ndarray, shape (n, d, d), optional
        Predicted covariance (GMR gives one; splines do not).
    """

    t: np.ndarray
    x: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    covariance: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0]
        for name in ("x", "velocity", "acceleration"):
            if np.shape(getattr(self, name))[0] != n:
                raise ValueError(f"Trajectory.{name}: expected {n} rows, got {np.shape(getattr(self, name))[0]}")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])
