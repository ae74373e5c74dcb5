"""Preparing demonstrations for learning (paper §4.1, §5.2.2): quaternion
sign continuity, Gaussian smoothing at a cut-off frequency, and the velocity
and acceleration at every sample.

Rules (choices where the paper is silent):

- Only trajectory segments of at least two samples are smoothed, each on its
  own (smoothing never mixes samples across a marked keyframe). Marked
  keyframes and one-sample segments keep their state, with zero velocity and
  acceleration (§4.3: keyframe demonstrations assume zero velocities and
  accelerations).
- Measured velocities and accelerations, where a demonstration carries them,
  are smoothed with the same filter as the positions (filtering commutes with
  differentiation, so they stay consistent); a missing acceleration is the
  derivative of the smoothed velocity. Otherwise both are derivatives of the
  smoothed positions (``klfd.filtering.smoothed_derivatives``).
- ``cutoff_hz=None`` turns smoothing off: positions as given, derivatives by
  plain finite differences.
- Quaternion parts are made sign-continuous *before* smoothing (within the
  demonstration and towards a reference shared by all demonstrations), and
  renormalised after it, derivatives included (``klfd.quaternion``).
"""

from __future__ import annotations

import numpy as np

from klfd.demonstration import Demonstration
from klfd.filtering import gaussian_smooth, smoothed_derivatives, time_derivative
from klfd.quaternion import continuity_signs, make_continuous, normalize, normalize_with_derivatives


def motion_segments(demo: Demonstration) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Trajectory segments of at least two samples as ``(start, stop)`` pairs,
    and the sample indices that are keyframes as they stand (marked keyframes
    and one-sample segments), shape (m,) int, sorted."""
    segments = [(a, b) for a, b in demo.trajectory_segments if b - a >= 2]
    singles = np.array([a for a, b in demo.trajectory_segments if b - a == 1], dtype=np.int64)
    fixed = np.sort(np.concatenate((demo.keyframe_indices.astype(np.int64), singles)))
    return segments, fixed


def _segment_motion(t, x, v, a, cutoff_hz):
    """Smoothed positions, velocities, accelerations of one segment (module rules)."""
    if v is None:
        if cutoff_hz is None:
            x_s = x.copy()
            v_s = time_derivative(t, x_s)
            a_s = time_derivative(t, v_s)
        else:
            x_s, v_s, a_s = smoothed_derivatives(t, x, cutoff_hz)
        if a is not None:
            a_s = a if cutoff_hz is None else gaussian_smooth(t, a, cutoff_hz)
        return x_s, v_s, a_s
    smooth = (lambda y: y.copy()) if cutoff_hz is None else (lambda y: gaussian_smooth(t, y, cutoff_hz))
    x_s, v_s = smooth(x), smooth(v)
    a_s = smooth(a) if a is not None else time_derivative(t, v_s)
    return x_s, v_s, a_s


def smooth_demonstration(
    demo: Demonstration,
    cutoff_hz: float | None,
    quaternion_start: int | None = None,
) -> Demonstration:
    """The demonstration smoothed per trajectory segment, with velocity and
    acceleration filled in at every sample (module rules).

    Parameters
    ----------
    demo : klfd.Demonstration, n samples × d
    cutoff_hz : float or None
        Gaussian cut-off in Hz (``klfd.LearningConfig.cutoff_hz``); None = no smoothing.
    quaternion_start : int, optional
        Column of an x-y-z-w quaternion to renormalise after smoothing.

    Returns
    -------
    klfd.Demonstration with the same times and marks, smoothed ``x``, and
    ``velocity``, ``acceleration`` of shape (n, d).
    """
    x = demo.x.copy()
    v = np.zeros_like(x)
    a = np.zeros_like(x)
    segments, _ = motion_segments(demo)
    q = None if quaternion_start is None else slice(quaternion_start, quaternion_start + 4)
    for start, stop in segments:
        part = slice(start, stop)
        measured_v = None if demo.velocity is None else demo.velocity[part]
        measured_a = None if demo.acceleration is None else demo.acceleration[part]
        x[part], v[part], a[part] = _segment_motion(demo.t[part], demo.x[part], measured_v, measured_a, cutoff_hz)
        if q is not None:
            x[part, q], v[part, q], a[part, q] = normalize_with_derivatives(x[part, q], v[part, q], a[part, q])
    if q is not None:
        x[:, q] = normalize(x[:, q])
    return Demonstration(t=demo.t, x=x, keyframe=demo.keyframe, velocity=v, acceleration=a)


def quaternion_reference(demo: Demonstration, quaternion_start: int) -> np.ndarray:
    """A reference hemisphere for all demonstrations: the normalised
    component-wise mean of ``demo``'s sign-continuous quaternions, shape (4,)."""
    q = make_continuous(demo.x[:, quaternion_start : quaternion_start + 4])
    return normalize(q.mean(axis=0))


def with_continuous_quaternions(demo: Demonstration, quaternion_start: int, reference=None) -> Demonstration:
    """``demo`` with its quaternion part sign-continuous along the samples and
    on the hemisphere of ``reference`` (4,); measured velocity and acceleration
    are flipped with their samples."""
    q = slice(quaternion_start, quaternion_start + 4)
    signs = continuity_signs(demo.x[:, q], reference)[:, None]
    if np.all(signs > 0):
        return demo

    def flipped(array):
        if array is None:
            return None
        array = array.copy()
        array[:, q] *= signs
        return array

    return Demonstration(
        t=demo.t, x=flipped(demo.x), keyframe=demo.keyframe, velocity=flipped(demo.velocity),
        acceleration=flipped(demo.acceleration)
    )


def prepare_demonstrations(demos, cutoff_hz: float | None, quaternion_start: int | None = None) -> list[Demonstration]:
    """Sign continuity (within and across, reference from the first
    demonstration) then smoothing, for a list of demonstrations."""
    demos = list(demos)
    reference = None if quaternion_start is None else quaternion_reference(demos[0], quaternion_start)
    return [prepare_demonstration(d, cutoff_hz, quaternion_start, reference) for d in demos]


def prepare_demonstration(demo, cutoff_hz=2.0, quaternion_start=None, reference=None) -> Demonstration:
    """One demonstration as :func:`prepare_demonstrations` prepares it, given
    the hemisphere ``reference`` (4,) of the first demonstration
    (:func:`quaternion_reference`; ignored without quaternions). A session
    that grows one demonstration at a time prepares only the new one."""
    if quaternion_start is not None:
        demo = with_continuous_quaternions(demo, quaternion_start, reference)
    return smooth_demonstration(demo, cutoff_hz, quaternion_start)
