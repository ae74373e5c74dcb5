"""Velocities and accelerations at keyframe clusters, estimated from the
neighbouring cluster means and the durations (``LearningConfig.keyframe_velocities``).

§4.3 gives marked keyframes zero velocity and acceleration, so a skill
taught by keyframes stops at every keyframe (a keyframe-taught O is a
polygon). With this option, each interior cluster whose members are all
marked keyframes (no member from a trajectory segment) gets, from its
neighbours k−1, k+1 and the durations T_{k−1}, T_k:

- the derivatives at k of the parabola through the three means at their knot
  times: with the interval velocities d₋ = (μ_k − μ_{k−1}) / T_{k−1} and
  d₊ = (μ_{k+1} − μ_k) / T_k, velocity (T_k d₋ + T_{k−1} d₊) / (T_{k−1} + T_k)
  and acceleration 2 (d₊ − d₋) / (T_{k−1} + T_k);
- both scaled by clip(cos φ / cos 45°, 0, 1), φ the turn between d₋ and d₊
  (weighted distance): a run of keyframes turning by at most 45° each (a
  circle clicked every 45° or finer) is passed through at full speed, a
  corner of 90° or sharper is still a stop, as §4.3's zeros make it, and
  turns in between slow down in proportion (a single global spline through
  the means would overshoot corners by far).

The first and last cluster keep zero velocity and acceleration (the skill
starts and ends at rest); clusters with trajectory members keep their
demonstrated velocities and accelerations.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from klfd.spd.model import SPD

FULL_SPEED_TURN_DEG = 45.0
"""Turns up to this angle keep the full estimated velocity (module docstring)."""


def keyframe_clusters(sequences, cluster_members) -> np.ndarray:
    """Per cluster: True when no member comes from a trajectory segment; shape (K,)."""
    return np.array([not any(sequences[s].from_trajectory[k] for s, k in np.asarray(m).reshape(-1, 2))
                     for m in cluster_members], dtype=bool)


def neighbour_derivatives(spd: SPD, weights=None) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (K, d) at every interior cluster from its
    neighbours (module docstring); zero rows at the first and last."""
    means, T = spd.means, spd.durations
    w = np.ones(spd.n_dims) if weights is None else np.asarray(weights, dtype=float)
    velocity, acceleration = np.zeros_like(means), np.zeros_like(means)
    if spd.n_clusters < 3:
        return velocity, acceleration
    before, after = T[:-1, None], T[1:, None]
    incoming = (means[1:-1] - means[:-2]) / before
    outgoing = (means[2:] - means[1:-1]) / after
    norms = np.linalg.norm(incoming * w, axis=1) * np.linalg.norm(outgoing * w, axis=1)
    cosine = np.divide(np.sum(incoming * w * outgoing * w, axis=1), norms, out=np.zeros(len(norms)), where=norms > 0)
    factor = np.clip(cosine / np.cos(np.radians(FULL_SPEED_TURN_DEG)), 0.0, 1.0)[:, None]
    velocity[1:-1] = factor * (after * incoming + before * outgoing) / (before + after)
    acceleration[1:-1] = factor * 2.0 * (outgoing - incoming) / (before + after)
    return velocity, acceleration


def with_keyframe_velocities(spd: SPD, sequences, cluster_members, weights=None) -> SPD:
    """``spd`` with estimated derivatives at its keyframe clusters (module docstring).

    Parameters
    ----------
    spd : klfd.SPD with K clusters
    sequences : list of klfd.KeyframeSequence
    cluster_members : list of ndarray (M_k, 2)
        (sequence, keyframe) members of each cluster, as the SPD was estimated from.
    weights : array-like (d,), optional
        Of the distance the turn angle is measured in; default ones.

    Returns
    -------
    klfd.SPD; ``metadata["estimated_keyframe_velocities"]`` lists the clusters changed.
    """
    chosen = keyframe_clusters(sequences, cluster_members)
    chosen[[0, -1]] = False
    velocities, accelerations = spd.velocities.copy(), spd.accelerations.copy()
    if np.any(chosen):
        v, a = neighbour_derivatives(spd, weights)
        velocities[chosen], accelerations[chosen] = v[chosen], a[chosen]
    metadata = dict(spd.metadata)
    metadata["estimated_keyframe_velocities"] = np.flatnonzero(chosen).tolist()
    return dataclasses.replace(spd, velocities=velocities, accelerations=accelerations, metadata=metadata)
