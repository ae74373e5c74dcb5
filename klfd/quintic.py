"""Quintic (fifth-order) polynomial segments (paper §4.3, used by §4.1).

A segment runs over local time τ ∈ [0, T] and is

    p(τ) = c0 + c1 τ + c2 τ² + c3 τ³ + c4 τ⁴ + c5 τ⁵,

with its six coefficients fixed by the position, velocity and acceleration at
both ends (x0, v0, a0 at τ = 0; x1, v1, a1 at τ = T). Consecutive segments
that share boundary values join with C² continuity. With zero boundary
velocities and accelerations the segment is the minimum-jerk straight line
from x0 to x1.

Everything is vectorised over S segments and d dimensions: coefficients have
shape (S, 6, d), index 1 being the power of τ.
"""

from __future__ import annotations

import numpy as np


def _as_segments(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != shape:
        try:
            array = np.broadcast_to(array, shape)
        except ValueError:
            raise ValueError(f"{name}: expected shape {shape}, got {np.shape(value)}") from None
    return array


def quintic_coefficients(x0, v0, a0, x1, v1, a1, duration) -> np.ndarray:
    """Coefficients of the quintic segments meeting the boundary conditions.

    Parameters
    ----------
    x0, v0, a0 : array-like, shape (S, d)
        Position, velocity (per s) and acceleration (per s²) at τ = 0.
    x1, v1, a1 : array-like, shape (S, d)
        The same at τ = T.
    duration : array-like, shape (S,)
        T in seconds, each > 0.

    Returns
    -------
    ndarray, shape (S, 6, d)
        ``c[s, i, :]`` multiplies τ**i on segment s.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 2:
        raise ValueError(f"x0: expected shape (S, d), got {x0.shape}")
    shape = x0.shape
    v0, a0, x1, v1, a1 = (
        _as_segments(name, value, shape)
        for name, value in (("v0", v0), ("a0", a0), ("x1", x1), ("v1", v1), ("a1", a1))
    )
    T = np.asarray(duration, dtype=float)
    if T.shape != (shape[0],):
        raise ValueError(f"duration: expected shape ({shape[0]},), got {T.shape}")
    if np.any(~(T > 0)) or not np.all(np.isfinite(T)):
        bad = int(np.flatnonzero(~(T > 0) | ~np.isfinite(T))[0])
        raise ValueError(f"duration: segment {bad} has duration {T[bad]!r}; expected > 0 seconds")
    return unchecked_coefficients(x0, v0, a0, x1, v1, a1, T)


def unchecked_coefficients(x0, v0, a0, x1, v1, a1, T) -> np.ndarray:
    """Unchecked kernel of :func:`quintic_coefficients` (same shapes)."""
    T1 = T[:, None]
    T2 = T1 * T1
    h = x1 - x0
    coefficients = np.empty((x0.shape[0], 6, x0.shape[1]))
    coefficients[:, 0] = x0
    coefficients[:, 1] = v0
    coefficients[:, 2] = 0.5 * a0
    coefficients[:, 3] = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T1 - (3.0 * a0 - a1) * T2) / (2.0 * T2 * T1)
    coefficients[:, 4] = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T1 + (3.0 * a0 - 2.0 * a1) * T2) / (2.0 * T2 * T2)
    coefficients[:, 5] = (12.0 * h - 6.0 * (v1 + v0) * T1 + (a1 - a0) * T2) / (2.0 * T2 * T2 * T1)
    return coefficients


def segment_positions(coefficients: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Positions of ONE segment, ``coefficients`` (6, d), at local times ``tau`` (m,) -> (m, d).

    The same arithmetic as :func:`evaluate_quintic` (so results agree to the
    last bit), without gathering a copy of the coefficients per query."""
    k = coefficients
    s = tau[:, None]
    return ((((k[5] * s + k[4]) * s + k[3]) * s + k[2]) * s + k[1]) * s + k[0]


def evaluate_quintic(coefficients, segment, tau):
    """Position, velocity and acceleration of quintic segments at local times.

    Parameters
    ----------
    coefficients : array-like, shape (S, 6, d)
        From :func:`quintic_coefficients`.
    segment : array-like of int, shape (n,)
        Which segment each query belongs to.
    tau : array-like, shape (n,)
        Local time (s) within that segment, usually in [0, T].

    Returns
    -------
    x, v, a : ndarray, each shape (n, d)
    """
    c = np.asarray(coefficients, dtype=float)
    if c.ndim != 3 or c.shape[1] != 6:
        raise ValueError(f"coefficients: expected shape (S, 6, d), got {c.shape}")
    segment = np.asarray(segment, dtype=np.intp)
    tau = np.asarray(tau, dtype=float)
    if segment.shape != tau.shape or tau.ndim != 1:
        raise ValueError(f"segment, tau: expected matching shapes (n,), got {segment.shape} and {tau.shape}")
    k = c[segment]  # (n, 6, d)
    s = tau[:, None]
    x = ((((k[:, 5] * s + k[:, 4]) * s + k[:, 3]) * s + k[:, 2]) * s + k[:, 1]) * s + k[:, 0]
    v = (((5.0 * k[:, 5] * s + 4.0 * k[:, 4]) * s + 3.0 * k[:, 3]) * s + 2.0 * k[:, 2]) * s + k[:, 1]
    a = ((20.0 * k[:, 5] * s + 12.0 * k[:, 4]) * s + 6.0 * k[:, 3]) * s + 2.0 * k[:, 2]
    return x, v, a


def evaluate_spline(knot_times, coefficients, t):
    """Evaluate a piecewise quintic (segment s spans knot_times[s]..knot_times[s+1]).

    Parameters
    ----------
    knot_times : array-like, shape (S+1,)
        Increasing seconds.
    coefficients : array-like, shape (S, 6, d)
    t : array-like, shape (n,)
        Query times; outside the knots they extrapolate the first or last segment.

    Returns
    -------
    x, v, a : ndarray, each shape (n, d)
    """
    knots = np.asarray(knot_times, dtype=float)
    t = np.asarray(t, dtype=float)
    n_segments = np.shape(coefficients)[0]
    if knots.shape != (n_segments + 1,):
        raise ValueError(f"knot_times: expected shape ({n_segments + 1},), got {knots.shape}")
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n_segments - 1)
    return evaluate_quintic(coefficients, segment, t - knots[segment])
