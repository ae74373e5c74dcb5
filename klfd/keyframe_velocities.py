"""Velocities and accelerations at keyframe clusters, estimated from the
neighbouring cluster means and the durations (``LearningConfig.keyframe_velocities``).

§4.3 gives marked keyframes zero velocity and acceleration, so a skill
taught by keyframes stops at every keyframe (a keyframe-taught O is a
polygon). With this option, the clusters whose members are all marked
keyframes (no member from a trajectory segment) take the first and second
derivative, at their knot, of the C² cubic spline through all the cluster
means at the SPD's knot times, clamped to zero velocity at the first and
last cluster (the skill still starts and ends at rest). Where every cluster
is such a keyframe cluster the reproduction is that cubic spline exactly (a
quintic with a cubic's end values is the cubic); clusters with trajectory
members keep their demonstrated velocities and accelerations.

The first and last cluster keep zero velocity and acceleration when they
are keyframe clusters.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline

from klfd.spd import SPD


def keyframe_clusters(sequences, cluster_members) -> np.ndarray:
    """Per cluster: True when no member comes from a trajectory segment; shape (K,)."""
    return np.array([not any(sequences[s].from_trajectory[k] for s, k in np.asarray(m).reshape(-1, 2))
                     for m in cluster_members], dtype=bool)


def spline_derivatives(spd: SPD) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration (K, d) at the knots of the clamped C² cubic
    spline through ``spd.means`` at ``spd.knot_times``."""
    if spd.n_clusters < 2:
        return np.zeros_like(spd.means), np.zeros_like(spd.means)
    spline = CubicSpline(spd.knot_times, spd.means, axis=0, bc_type="clamped")
    return spline(spd.knot_times, 1), spline(spd.knot_times, 2)


def with_keyframe_velocities(spd: SPD, sequences, cluster_members) -> SPD:
    """``spd`` with estimated derivatives at its keyframe clusters (module docstring).

    Parameters
    ----------
    spd : klfd.SPD with K clusters
    sequences : list of klfd.KeyframeSequence
    cluster_members : list of ndarray (M_k, 2)
        (sequence, keyframe) members of each cluster, as the SPD was estimated from.

    Returns
    -------
    klfd.SPD; ``metadata["estimated_keyframe_velocities"]`` lists the clusters changed.
    """
    chosen = keyframe_clusters(sequences, cluster_members)
    chosen[[0, -1]] = False
    velocities, accelerations = spd.velocities.copy(), spd.accelerations.copy()
    if np.any(chosen):
        v, a = spline_derivatives(spd)
        velocities[chosen], accelerations[chosen] = v[chosen], a[chosen]
    metadata = dict(spd.metadata)
    metadata["estimated_keyframe_velocities"] = np.flatnonzero(chosen).tolist()
    return dataclasses.replace(spd, velocities=velocities, accelerations=accelerations, metadata=metadata)
