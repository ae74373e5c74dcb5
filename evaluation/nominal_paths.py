"""The teacher's intended path of a skill as an object-frame trajectory.

``recorder.teacher.skill_plans`` lists, per skill, the waypoints the virtual teacher
means to show (tool poses in the object frame with nominal durations and
dwells). :func:`nominal_path` joins them with rest-to-rest minimum-jerk
moves (positions) and slerp (orientations, on the same minimum-jerk clock),
without the teacher's noise or the hand's lag. It is the reference input of
the evaluation tests and benchmark: a realistic skill, known before any
session is recorded.
"""

from __future__ import annotations

import numpy as np

from recorder.teacher.skill_plans import PLANS, REFERENCE_EULER
from recorder.world.hand_path import slerp
from recorder.world.poses import quaternion_from_euler, quaternion_multiply


def nominal_path(skill: str, rate_hz: float = 100.0, speed: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) s from 0 and tool poses (n, 7) [p, q x-y-z-w] in the object frame.

    ``speed`` > 1 shortens every move and dwell by that factor.
    """
    if skill not in PLANS:
        raise ValueError(f"skill: expected one of {sorted(PLANS)}, got {skill!r}")
    reference = quaternion_from_euler(*REFERENCE_EULER[skill])
    poses = []
    for waypoint in PLANS[skill].waypoints:
        local = quaternion_from_euler(waypoint.roll, waypoint.pitch, waypoint.yaw)
        poses.append(np.concatenate([waypoint.position, quaternion_multiply(reference, local)]))
    times, rows = [0.0], [poses[0]]
    clock = 0.0
    for waypoint, start, end in zip(PLANS[skill].waypoints[1:], poses[:-1], poses[1:]):
        duration = waypoint.duration / speed
        tau = np.linspace(0.0, 1.0, max(1, round(duration * rate_hz)) + 1)[1:]
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        position = start[:3] + s[:, None] * (end[:3] - start[:3])
        orientation = slerp(np.tile(start[3:], (len(s), 1)), np.tile(end[3:], (len(s), 1)), s)
        times.extend(clock + tau * duration)
        rows.extend(np.hstack([position, orientation]))
        clock += duration
        if waypoint.dwell > 0:
            dwell = waypoint.dwell / speed
            count = max(1, round(dwell * rate_hz))
            times.extend(clock + np.linspace(0.0, dwell, count + 1)[1:])
            rows.extend(np.tile(rows[-1], (count, 1)))
            clock += dwell
    return np.asarray(times), np.asarray(rows)
