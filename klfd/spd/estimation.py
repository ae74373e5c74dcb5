"""Per-cluster statistics that make the SPD (paper §4.2 and §4.3).

Given the keyframe sequences and the clusters (lists of (sequence, keyframe)
members), each cluster k gets:

- μ_k: the mean of its members' states; the quaternion part is the Markley
  average (``klfd.quaternion.average``), not a component-wise mean. Every
  keyframe counts once (a demonstration with two keyframes in a cluster
  counts twice), as in the paper's "keyframe means".
- Σ_k: the maximum-likelihood covariance (divided by M) of the members about
  μ_k, members' quaternions first put on μ_k's hemisphere, plus
  ``covariance_regularization`` on the diagonal, so one- and two-member
  clusters give a symmetric positive definite Σ_k.
- v_k, a_k: mean velocity and acceleration over all members; members that are
  not from a trajectory segment (marked keyframes) contribute zeros (§4.3).

Quaternion means are then made sign-continuous along k (velocity,
acceleration and covariance flipped with them), so the spline between
consecutive means takes the short way.

Durations (§4.3) between clusters k and k+1: for every demonstration with
members in both whose keyframes from its first member in k to its last member
in k+1 are joined by timed intervals (all inside trajectory segments), the
difference of its members' mean times; the duration is the average over such
demonstrations. Mean times (rather than last-to-first) keep the total
duration when a demonstration has several keyframes in one cluster.

Where no demonstration has members in both k and k+1 (split clusters,
§4.2.1: alternatives drawn by different demonstrations, or a keyframe only
some demonstrations have), a trajectory demonstration can still time the
interval: with a its last cluster up to k and b its first from k+1 on, and
timed intervals all the way, its time from a to b is shared among the
intervals a…b in proportion to the distances ‖w ⊙ (μ_{i+1} − μ_i)‖
(equally if they are all zero), and interval k gets its share; the
duration is the mean over such demonstrations ("spanning"). Only where no
trajectory times the interval either is the duration the weighted distance
divided by ``keyframe_speed``, at least ``min_keyframe_duration`` (§4.3:
keyframe demonstrations assume a constant average velocity).
"""

from __future__ import annotations

import numpy as np

from klfd.keyframes import KeyframeSequence
from klfd.quaternion import average, continuity_signs
from klfd.spd.model import SPD


def _group_moments(keyframes, members: np.ndarray, quaternion_start, regularization):
    """Moments of G clusters of M members each, ``members`` (G, M, 2): means,
    covariances, velocities, accelerations, each with a leading G axis.
    ``keyframes`` holds every sequence's keyframes concatenated
    (offsets, x, velocity, acceleration, from_trajectory)."""
    offsets, x_all, v_all, a_all, moving_all = keyframes
    rows = offsets[members[..., 0]] + members[..., 1]
    x, v, acc = x_all[rows], v_all[rows], a_all[rows]
    moving = moving_all[rows]
    v[~moving] = 0.0
    acc[~moving] = 0.0
    mean = x.mean(axis=1)
    if quaternion_start is not None:
        q = slice(quaternion_start, quaternion_start + 4)
        mean[:, q] = average(x[:, :, q])
        signs = np.where(np.einsum("gmi,gi->gm", x[:, :, q], mean[:, q]) < 0.0, -1.0, 1.0)[..., None]
        x[:, :, q] *= signs
        v[:, :, q] *= signs
        acc[:, :, q] *= signs
    centred = x - mean[:, None]
    covariance = np.swapaxes(centred, 1, 2) @ centred / x.shape[1]
    covariance = 0.5 * (covariance + np.swapaxes(covariance, 1, 2)) + np.diag(regularization)
    return mean, covariance, v.mean(axis=1), acc.mean(axis=1)


def _mean_time(sequence: KeyframeSequence, keyframes: np.ndarray) -> float:
    """Mean time (s) of ``keyframes`` (indices into ``sequence``); one keyframe's own time."""
    return float(sequence.t[keyframes[0]]) if len(keyframes) == 1 else float(sequence.t[keyframes].mean())


def _interval_duration(sequences, by_sequence_k, by_sequence_next, times_k, times_next):
    """``times_k`` / ``times_next``: each sequence's mean member time in clusters k and k + 1 (:func:`_mean_time`)."""
    samples = []
    for s, first in by_sequence_k.items():
        following = by_sequence_next.get(s)
        if following is None:
            continue
        lo, hi = int(first.min()), int(following.max())
        if hi <= lo or not sequences[s].timed_interval[lo:hi].all():
            continue
        duration = times_next[s] - times_k[s]
        if duration > 0:
            samples.append(duration)
    return float(np.mean(samples)) if samples else None


def _spanning_duration(sequences, grouped, k, distances):
    """Interval k's share of demonstrations' timed spans over it (module docstring), or None."""
    samples = []
    for s in set().union(*grouped[: k + 1]) & set().union(*grouped[k + 1 :]):
        a = max(i for i in range(k + 1) if s in grouped[i])
        b = min(i for i in range(k + 1, len(grouped)) if s in grouped[i])
        first, following = grouped[a][s], grouped[b][s]
        lo, hi = int(first.min()), int(following.max())
        if hi <= lo or not np.all(sequences[s].timed_interval[lo:hi]):
            continue
        span = float(sequences[s].t[following].mean() - sequences[s].t[first].mean())
        total = float(distances[a:b].sum())
        share = distances[k] / total if total > 0 else 1.0 / (b - a)
        if span > 0:
            samples.append(span * share)
    return float(np.mean(samples)) if samples else None


def cluster_statistics(sequences: list, cluster_members: list[np.ndarray], quaternion_start: int | None = None,
                       covariance_regularization=1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Means (K, d), covariances (K, d, d), velocities and accelerations
    (K, d) of the clusters (module docstring), quaternion means made
    sign-continuous along k; the statistics part of :func:`estimate_spd`.
    ``sequences`` are klfd.KeyframeSequence or anything with their ``x``,
    ``velocity``, ``acceleration``, ``from_trajectory``, ``n_keyframes`` and
    ``n_dims`` (keyframes expressed in a task frame,
    ``klfd.task_learning.FrameKeyframes``)."""
    d = sequences[0].n_dims
    regularization = np.broadcast_to(np.asarray(covariance_regularization, dtype=float), (d,))
    K = len(cluster_members)
    means, covariances = np.empty((K, d)), np.empty((K, d, d))
    velocities, accelerations = np.empty((K, d)), np.empty((K, d))
    members = [np.asarray(m, dtype=np.int64).reshape(-1, 2) for m in cluster_members]
    for k, member in enumerate(members):
        if member.shape[0] == 0:
            raise ValueError(f"clusters: cluster {k} has no members")
        if np.any(member[:, 0] < 0) or np.any(member[:, 0] >= len(sequences)) or np.any(member[:, 1] < 0) or np.any(
                member[:, 1] >= np.array([sequences[s].n_keyframes for s in member[:, 0]])):
            raise IndexError(f"clusters: cluster {k} names a keyframe that does not exist")
    keyframes = (np.cumsum([0] + [s.n_keyframes for s in sequences]), np.concatenate([s.x for s in sequences]),
                 np.concatenate([s.velocity for s in sequences]), np.concatenate([s.acceleration for s in sequences]),
                 np.concatenate([s.from_trajectory for s in sequences]).astype(bool))
    sizes = np.array([len(m) for m in members])
    for size in np.unique(sizes):  # clusters of equal size at once (numbers as one cluster at a time gives them)
        group = np.flatnonzero(sizes == size)
        result = _group_moments(keyframes, np.stack([members[k] for k in group]), quaternion_start, regularization)
        means[group], covariances[group], velocities[group], accelerations[group] = result
    if quaternion_start is not None:
        q = slice(quaternion_start, quaternion_start + 4)
        signs = continuity_signs(means[:, q])
        flip = np.ones((K, d))
        flip[:, q] = signs[:, None]
        means *= flip
        velocities *= flip
        accelerations *= flip
        covariances *= flip[:, :, None] * flip[:, None, :]
    return means, covariances, velocities, accelerations


def estimate_spd(
    sequences: list[KeyframeSequence],
    cluster_members: list[np.ndarray],
    *,
    weights=None,
    quaternion_start: int | None = None,
    covariance_regularization=1e-6,
    keyframe_speed: float = 0.1,
    min_keyframe_duration: float = 0.05,
    metadata: dict | None = None,
) -> SPD:
    """The SPD of clustered keyframes (module docstring).

    Parameters
    ----------
    sequences : list of KeyframeSequence
        N sequences of d dimensions.
    cluster_members : list of ndarray, each shape (M_k, 2) int
        (sequence index, keyframe index) of every member, clusters in order.
    weights : array-like, shape (d,), optional
        For the distance of speed-based durations; default ones.
    quaternion_start : int, optional
    covariance_regularization : float or array-like (d,)
        Added to the covariance diagonal (state units squared), > 0.
    keyframe_speed : float
        Weighted state units per second for untimed intervals.
    min_keyframe_duration : float
        Seconds; lower bound of speed-based durations.
    metadata : dict, optional
        Stored in the SPD; ``duration_sources`` is added (one of
        "demonstrated" / "spanning" / "keyframe_speed" per interval).

    Returns
    -------
    klfd.SPD with K = len(cluster_members) clusters.
    """
    if not cluster_members:
        raise ValueError("clusters: expected at least one cluster")
    d = sequences[0].n_dims
    w = np.ones(d) if weights is None else np.asarray(weights, dtype=float)
    K = len(cluster_members)
    means, covariances, velocities, accelerations = cluster_statistics(sequences, cluster_members, quaternion_start,
                                                                       covariance_regularization)
    grouped, mean_times = [], []
    for members in cluster_members:
        members = np.asarray(members, dtype=np.int64).reshape(-1, 2)
        grouped.append({int(s): members[members[:, 0] == s, 1] for s in np.unique(members[:, 0])})
        mean_times.append({s: _mean_time(sequences[s], keyframes) for s, keyframes in grouped[-1].items()})
    durations = np.empty(K - 1)
    sources = []
    distances = np.linalg.norm(w * np.diff(means, axis=0), axis=1)
    for k in range(K - 1):
        demonstrated = _interval_duration(sequences, grouped[k], grouped[k + 1], mean_times[k], mean_times[k + 1])
        spanning = None if demonstrated is not None else _spanning_duration(sequences, grouped, k, distances)
        if demonstrated is not None:
            durations[k] = demonstrated
            sources.append("demonstrated")
        elif spanning is not None and spanning > 0:
            durations[k] = max(spanning, min_keyframe_duration)
            sources.append("spanning")
        else:
            durations[k] = max(float(distances[k]) / keyframe_speed, min_keyframe_duration)
            sources.append("keyframe_speed")
    info = dict(metadata or {})
    info["duration_sources"] = sources
    return SPD(
        means=means,
        covariances=covariances,
        velocities=velocities,
        accelerations=accelerations,
        durations=durations,
        member_counts=np.array([len(np.asarray(m).reshape(-1, 2)) for m in cluster_members], dtype=np.int64),
        quaternion_start=quaternion_start,
        metadata=info,
    )
