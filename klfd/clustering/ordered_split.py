"""Splitting coarse clusters so each holds at most one keyframe per
demonstration (paper §4.2.1: "break these coarse connected components down").

Connected components (``klfd.cluster_keyframes``) chain: a keyframe that
DTW maps onto two average points joins everything aligned to either, so a
component can hold several keyframes of one demonstration - on a curve,
keyframes that conversion (§4.1) put at different places in different
demonstrations all end up in one cluster, and one mean stands for a whole
bowl. This split replaces each such component by an ordered run of
sub-clusters, the minimum-cost one under these rules (choices where the
paper is silent):

- A component in which sequence i has n_i keyframes becomes
  ``m = max_i n_i`` sub-clusters: the fewest that give every keyframe its
  own slot in each sequence.
- Each sequence's keyframes go, in order, to distinct sub-clusters
  (``klfd.clustering.ordered_assignment`` with ``one_per_cluster=True``); the cost is
  the within-cluster sum of squared distances to the sub-cluster means.
- It is minimised like k-means with the order constraint: start from the
  keyframes of one sequence that has m of them (so none is empty), assign
  every other sequence, move the means, repeat until no assignment changes
  (each round lowers the cost, so this ends; at most ``max_rounds``).
  Every sequence with m keyframes is tried as the start; the lowest final
  cost wins (ties: the lowest sequence index).
- Sub-clusters keep the component's place in the order, and among
  themselves their slot order, so every sequence still runs through the
  clusters in order.

Distances are in the units of ``sequences`` (``klfd.learn`` passes the
weighted keyframe states).
"""

from __future__ import annotations

import numpy as np

from klfd.clustering.clustering import Cluster, average_position, keyframe_offsets, node_positions
from klfd.clustering.ordered_assignment import ordered_assignment, squared_distances
from klfd.dtw.alignment import MultiSequenceAlignment

MAX_ROUNDS = 50


def _split_members(members: np.ndarray, nodes: np.ndarray, offsets: np.ndarray, max_rounds: int) -> list[np.ndarray]:
    """Sub-cluster member lists (each (M_j, 2)) of one component, in slot order."""
    sequences = np.unique(members[:, 0])
    keyframes = {int(s): np.sort(members[members[:, 0] == s, 1]) for s in sequences}
    points = {s: nodes[offsets[s] + k] for s, k in keyframes.items()}
    m = max(len(k) for k in keyframes.values())
    best: tuple[float, dict[int, np.ndarray]] | None = None
    for start in (s for s in keyframes if len(keyframes[s]) == m):
        centres = points[start]
        slots: dict[int, np.ndarray] = {}
        for _ in range(max_rounds):
            new_slots = {s: ordered_assignment(squared_distances(p, centres), True)[0] for s, p in points.items()}
            if slots and all(np.array_equal(slots[s], new_slots[s]) for s in points):
                break
            slots = new_slots
            sums = np.zeros_like(centres)
            counts = np.zeros(m)
            for s, p in points.items():
                np.add.at(sums, slots[s], p)
                np.add.at(counts, slots[s], 1.0)
            centres = sums / counts[:, None]
        cost = sum(float(squared_distances(p, centres)[np.arange(len(p)), slots[s]].sum()) for s, p in points.items())
        if best is None or cost < best[0]:
            best = (cost, slots)
    slots = best[1]  # type: ignore[index]  # m >= 1 sequence has m keyframes
    parts = []
    for j in range(m):
        rows = [(s, int(k[slots[s] == j][0])) for s, k in keyframes.items() if np.any(slots[s] == j)]
        parts.append(np.array(sorted(rows), dtype=np.int64).reshape(-1, 2))
    return parts


def split_to_one_per_sequence(
    alignment: MultiSequenceAlignment, clusters: list[Cluster], sequences, max_rounds: int = MAX_ROUNDS
) -> list[Cluster]:
    """Split every cluster holding two or more keyframes of one sequence
    (module docstring).

    Parameters
    ----------
    alignment : MultiSequenceAlignment
        The alignment ``clusters`` came from (for ``average_position``).
    clusters : list of Cluster
        Ordered clusters, e.g. from ``klfd.cluster_keyframes``.
    sequences : sequence of array-like, each shape (k_i, d)
        The aligned keyframe states; distances are Euclidean in their units.
    max_rounds : int
        Bound on assignment rounds per start (≥ 1).

    Returns
    -------
    list of Cluster
        In order; each holds at most one keyframe of each sequence, every
        keyframe is in exactly one, and each sequence's keyframes appear in
        increasing cluster order.
    """
    if int(max_rounds) < 1:
        raise ValueError(f"max_rounds: expected at least 1, got {max_rounds!r}")
    _, offsets = keyframe_offsets(alignment)
    nodes = node_positions(alignment, sequences)
    result = []
    for cluster in clusters:
        members = np.asarray(cluster.members, dtype=np.int64).reshape(-1, 2)
        if len(np.unique(members[:, 0])) == len(members):
            result.append(cluster)
            continue
        for part in _split_members(members, nodes, offsets, int(max_rounds)):
            result.append(Cluster(members=part, average_position=average_position(alignment, part)))
    return result
