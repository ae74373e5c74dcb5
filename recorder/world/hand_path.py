"""Timed hand waypoints → one hand target per physics step.

A client guides the arm by streaming timed waypoints for the teacher's
virtual hand (``hand`` requests, ``recorder.daemon.protocol``). The daemon turns
them into one target per physics step: positions linearly interpolated,
orientations by spherical linear interpolation (slerp), starting from the
hand's previous target (or the tool pose when the hand was off) at time 0.
The whole request is interpolated at once with numpy so the per-step cost
is one row lookup.
"""

from __future__ import annotations

import numpy as np


def _normalize(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x-y-z-w).

    q0, q1 : (n, 4); u : (n,) in [0, 1]. Returns (n, 4), shortest arc.
    """
    q0 = _normalize(np.asarray(q0, dtype=float))
    q1 = _normalize(np.asarray(q1, dtype=float))
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    angle = np.arccos(dot)
    sin = np.sin(angle)
    small = sin < 1e-6
    safe = np.where(small, 1.0, sin)
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * angle) / safe)
    w1 = np.where(small, u, np.sin(u * angle) / safe)
    return _normalize(w0[:, None] * q0 + w1[:, None] * q1)


def step_targets(start_pose, waypoints, time_step: float, duration: float | None = None,
                 interpolation: str = "linear") -> np.ndarray:
    """Hand targets at each physics step of a request.

    Parameters
    ----------
    start_pose : array-like, shape (7,)
        [px, py, pz, qx, qy, qz, qw] at request time 0 (base frame): the
        hand's previous target, or the tool pose.
    waypoints : array-like, shape (m, 8)
        Rows [t, px, py, pz, qx, qy, qz, qw]; t in seconds after the request
        begins, strictly increasing, >= 0.
    time_step : float
        Physics step in seconds.
    duration : float, optional
        Seconds to run; default the last waypoint's t. Steps:
        n = max(1, round(duration / time_step)).
    interpolation : "linear" | "hold"
        ``linear``: step ``k`` (1..n) gets the pose interpolated at its end
        time k·dt (positions linear, orientations slerp), after the last
        waypoint its pose. ``hold``: step ``k`` (0..n-1) gets the latest
        waypoint whose time is <= k·dt, the time at the step's start, or the
        start pose before the first (zero-order hold, as
        ``recorder.teacher.script_runner`` plays a teacher script).

    Returns
    -------
    targets : ndarray, shape (n, 7)
    """
    waypoints = np.asarray(waypoints, dtype=float)
    start_pose = np.asarray(start_pose, dtype=float)
    total = waypoints[-1, 0] if duration is None else float(duration)
    n = max(1, int(round(total / time_step)))
    if interpolation == "hold":
        t = np.arange(n) * time_step + 1e-9
        latest = np.searchsorted(waypoints[:, 0], t, side="right") - 1
        poses = np.vstack((start_pose[None, :], waypoints[:, 1:]))
        return poses[latest + 1]
    if interpolation != "linear":
        raise ValueError(f"interpolation: expected 'linear' or 'hold', got {interpolation!r}")
    times = waypoints[:, 0]
    poses = waypoints[:, 1:].copy()
    if times[0] > 0:
        times = np.concatenate(([0.0], times))
        poses = np.vstack((start_pose[None, :], poses))
    # Consecutive orientations on the same hemisphere, so slerp takes the short arc.
    for i in range(1, len(poses)):
        if np.dot(poses[i, 3:], poses[i - 1, 3:]) < 0:
            poses[i, 3:] *= -1.0
    if len(times) == 1:
        return np.tile(poses[0], (n, 1))
    t = np.minimum(np.arange(1, n + 1) * time_step, times[-1])
    segment = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    span = times[segment + 1] - times[segment]
    u = np.clip((t - times[segment]) / span, 0.0, 1.0)
    position = poses[segment, :3] + u[:, None] * (poses[segment + 1, :3] - poses[segment, :3])
    orientation = slerp(poses[segment, 3:], poses[segment + 1, 3:], u)
    return np.hstack((position, orientation))
