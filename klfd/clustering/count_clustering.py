"""Clusters initialised from the demonstrations with the median or maximum
number of keyframes (paper §4.2.1, last paragraph).

"Choose the median (more generalizability) or maximum (more conservative)
number of keyframes amongst the demonstrated sequences, use the
demonstrations with the selected number to initialize the clusters and map
the keyframes in other demonstrations to the clusters based on distance
while respecting the ordering." Here the clustering does not use the
alignment's components; the alignment only places the clusters on its
average (``Cluster.average_position``, for display).

Decisions where the paper is silent:

- ``"median"`` is the lower median of the keyframe counts (an actual
  count: of 5, 6, 7, 8 it is 6); ``"max"`` is the largest.
- Initialisation: cluster j starts with keyframe j of every demonstration
  that has the selected number m of keyframes; its centre is their mean.
- Mapping: every other demonstration's keyframes go to clusters with
  non-decreasing index, minimising the sum of squared distances to the
  centres (``klfd.clustering.ordered_assignment``, ``one_per_cluster=False``): several
  consecutive keyframes may share a cluster (a demonstration with more
  than m keyframes must), and a cluster may get none of them. The centres
  are not moved while mapping, so the order in which demonstrations are
  mapped does not matter.
- Clusters are in index order, so every demonstration runs through them in
  order. No cluster is empty (the initialising demonstrations fill them).

Distances are in the units of ``sequences`` (``klfd.learn`` passes the
weighted keyframe states).
"""

from __future__ import annotations

import numpy as np

from klfd.clustering.clustering import Cluster, average_position, keyframe_offsets, node_positions
from klfd.clustering.ordered_assignment import ordered_assignment, squared_distances
from klfd.dtw.alignment import MultiSequenceAlignment

KEYFRAME_COUNTS = ("median", "max")


def selected_count(counts, which: str) -> int:
    """The lower median or the maximum of ``counts`` (module docstring)."""
    if which not in KEYFRAME_COUNTS:
        raise ValueError(f"which: expected one of {KEYFRAME_COUNTS}, got {which!r}")
    ordered = sorted(int(c) for c in counts)
    return ordered[-1] if which == "max" else ordered[(len(ordered) - 1) // 2]


def cluster_by_keyframe_count(alignment: MultiSequenceAlignment, sequences, which: str = "median") -> list[Cluster]:
    """Clusters from the demonstrations with the selected keyframe count.

    Parameters
    ----------
    alignment : MultiSequenceAlignment
        Of the same sequences (gives each cluster its ``average_position``).
    sequences : sequence of array-like, each shape (k_i, d)
        Keyframe states; distances are Euclidean in their units.
    which : {"median", "max"}

    Returns
    -------
    list of Cluster
        m clusters in order (m the selected count); every keyframe is in
        exactly one, and each sequence's keyframes appear in non-decreasing
        cluster order.
    """
    counts, offsets = keyframe_offsets(alignment)
    nodes = node_positions(alignment, sequences)
    m = selected_count(counts, which)
    initial = [i for i, count in enumerate(counts) if count == m]
    centres = np.mean([nodes[offsets[i] : offsets[i] + m] for i in initial], axis=0)
    slots = {}
    for i, count in enumerate(counts):
        if count == m:
            slots[i] = np.arange(m)
        else:
            points = nodes[offsets[i] : offsets[i] + count]
            slots[i] = ordered_assignment(squared_distances(points, centres), False)[0]
    clusters = []
    for j in range(m):
        rows = [(i, int(k)) for i in range(len(counts)) for k in np.flatnonzero(slots[i] == j)]
        members = np.array(rows, dtype=np.int64).reshape(-1, 2)
        clusters.append(Cluster(members=members, average_position=average_position(alignment, members)))
    return clusters
