"""Keyframe clusters from a multi-sequence alignment (paper §4.2, §4.2.1).

A *cluster* is a connected component of the graph whose nodes are all
keyframes (sequence i, keyframe k) and whose edges join keyframes of
*different* sequences that the alignment maps to a common index on the
average (``MultiSequenceAlignment.paths``): "keyframes that are aligned to
the same keyframe from another demonstration". Clusters are returned in
order along the average (by their mean average index).

Decisions where the paper is silent:

- Two keyframes of one sequence are never joined directly; they share a
  cluster when a keyframe of another sequence is aligned to both (e.g. a
  duplicated keyframe). That is allowed: both are members, and the
  sequence's keyframes still appear in non-decreasing cluster order.
  A single sequence therefore gives one cluster per keyframe.
- ``distance_threshold`` (§4.2.1, off by default): edges whose keyframes
  are farther apart than the threshold (Euclidean, in the units of
  ``sequences``; scale mixed units beforehand) are dropped before taking
  components, which splits coarse components.
- Order is a guarantee, not a hope. Without a threshold the components
  occupy disjoint intervals of the average, so they are totally ordered
  and every sequence runs through them in order. After a threshold split
  two components could be ordered differently by two sequences; such
  components (a cycle of "comes before" between them) are merged again,
  and the remaining order is a topological order of "comes before",
  ties broken by mean average index, then by the members' mean *phase*
  when ``phases`` are given (``klfd.learn`` passes each keyframe's time
  as a fraction of its demonstration's duration). Split components that
  no sequence orders (alternatives for one stretch of the average, each
  from other demonstrations) often share one mean average index; without
  the phase their order was their component number, which could send the
  reproduction back and forth along a stroke.

:func:`clusters_from_labels` turns any labelling of the keyframes into
ordered clusters by these rules; the §4.2.1 graph-cut split
(``klfd.clustering.graph_cut``) uses it too.
"""

from __future__ import annotations

import heapq
import math
import numbers
from dataclasses import dataclass
from typing import cast

import numpy as np

from klfd.clustering.graph_components import strong_components, undirected_components
from klfd.dtw.alignment import MultiSequenceAlignment


@dataclass(frozen=True, eq=False)
class Cluster:
    """Keyframes aligned together (§4.2).

    Attributes
    ----------
    members : ndarray of int64, shape (M, 2)
        (sequence index, keyframe index) pairs, sorted.
    average_position : float
        Mean index on the alignment's average over the members'
        (keyframe, average index) pairs.
    """

    members: np.ndarray
    average_position: float

    @property
    def sequences(self) -> np.ndarray:
        """Distinct sequence indices among the members, ascending."""
        return np.unique(self.members[:, 0])

    def __len__(self) -> int:
        return len(self.members)


def _edges_between(path_s: np.ndarray, path_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keyframe pairs (k_s, k_t) mapped to a common average index."""
    first = np.searchsorted(path_t[:, 1], path_s[:, 1], side="left")
    last = np.searchsorted(path_t[:, 1], path_s[:, 1], side="right")
    counts = last - first
    starts = np.cumsum(counts) - counts
    rows_of_t = np.repeat(first, counts) + np.arange(int(counts.sum())) - np.repeat(starts, counts)
    return np.repeat(path_s[:, 0], counts), path_t[rows_of_t, 0]


def _checked_sequences(sequences, keyframe_counts: list[int]) -> list[np.ndarray]:
    if len(sequences) != len(keyframe_counts):
        raise ValueError(
            f"sequences: expected {len(keyframe_counts)} sequences like the alignment, got {len(sequences)}"
        )
    arrays = []
    for index, (sequence, count) in enumerate(zip(sequences, keyframe_counts)):
        array = np.asarray(sequence, dtype=float)
        if array.ndim == 1:
            array = array[:, None]
        if array.ndim != 2 or len(array) != count:
            raise ValueError(f"sequences[{index}]: expected shape ({count}, d) like the alignment, got {array.shape}")
        arrays.append(array)
    return arrays


def _precedence(labels: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(earlier, later) component pairs of consecutive keyframes of each sequence."""
    keep = np.ones(len(labels) - 1, dtype=bool)
    keep[offsets[1:-1] - 1] = False  # no pair across two sequences
    earlier, later = labels[:-1][keep], labels[1:][keep]
    changed = earlier != later
    return earlier[changed], later[changed]


def _merge_order_cycles(labels: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Dense labels 0..C−1 after merging components that sequences visit in
    contradictory order (strongly connected under "comes before")."""
    count = int(labels.max()) + 1
    earlier, later = _precedence(labels, offsets)
    _, strong = strong_components(count, earlier, later)
    return np.unique(strong[labels], return_inverse=True)[1].ravel()


def _topological_order(count: int, before: np.ndarray, after: np.ndarray, position: np.ndarray,
                       phase: np.ndarray) -> list[int]:
    """Kahn's algorithm over "comes before" edges, lowest (position, phase) first."""
    successors: list[set[int]] = [set() for _ in range(count)]
    for b, a in zip(before.tolist(), after.tolist()):
        successors[b].add(a)
    indegree = np.zeros(count, dtype=int)
    for targets in successors:
        for a in targets:
            indegree[a] += 1
    ready = [(position[c], phase[c], c) for c in range(count) if indegree[c] == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        _, _, component = heapq.heappop(ready)
        order.append(component)
        for a in successors[component]:
            indegree[a] -= 1
            if indegree[a] == 0:
                heapq.heappush(ready, (position[a], phase[a], a))
    return order


def keyframe_offsets(alignment: MultiSequenceAlignment) -> tuple[list[int], np.ndarray]:
    """Keyframe counts k_i of the aligned sequences and the node offsets
    (N+1,) int64: node ``offsets[i] + k`` is keyframe k of sequence i."""
    keyframe_counts = [int(path[-1, 0]) + 1 for path in alignment.paths]
    return keyframe_counts, np.concatenate([[0], np.cumsum(keyframe_counts)]).astype(np.int64)


def _checked_phases(phases, keyframe_counts: list[int]) -> np.ndarray:
    """Phases of every node, shape (sum k_i,); zeros when ``phases`` is None."""
    if phases is None:
        return np.zeros(int(sum(keyframe_counts)))
    if len(phases) != len(keyframe_counts):
        raise ValueError(f"phases: expected {len(keyframe_counts)} arrays like the alignment, got {len(phases)}")
    arrays = []
    for index, (phase, count) in enumerate(zip(phases, keyframe_counts)):
        array = np.asarray(phase, dtype=float).reshape(-1)
        if array.size != count or not np.all(np.isfinite(array)):
            raise ValueError(f"phases[{index}]: expected {count} finite numbers, got shape {np.shape(phase)}")
        arrays.append(array)
    return np.concatenate(arrays)


def average_position(alignment: MultiSequenceAlignment, members) -> float:
    """Mean index on ``alignment.average`` over the (keyframe, average index)
    pairs of ``members`` (M, 2) (sequence, keyframe)."""
    total, count = 0.0, 0
    for sequence, keyframe in np.asarray(members, dtype=np.int64).reshape(-1, 2):
        path = alignment.paths[int(sequence)]
        on_average = path[path[:, 0] == keyframe, 1]
        total += float(on_average.sum())
        count += on_average.size
    return total / count


def clusters_from_labels(alignment: MultiSequenceAlignment, labels, phases=None) -> list[Cluster]:
    """Ordered clusters from component labels of every keyframe.

    Parameters
    ----------
    alignment : MultiSequenceAlignment
    labels : array-like of int, shape (sum k_i,)
        Component of node ``offsets[i] + k`` (:func:`keyframe_offsets`).
    phases : sequence of array-like, each shape (k_i,), optional
        Tie-break of the order (module docstring).

    Returns
    -------
    list of Cluster in order; components that sequences visit in
    contradictory order are merged first (module docstring).
    """
    paths = alignment.paths
    keyframe_counts, offsets = keyframe_offsets(alignment)
    node_phase = _checked_phases(phases, keyframe_counts)
    labels = np.unique(np.asarray(labels, dtype=np.int64), return_inverse=True)[1].ravel()
    labels = _merge_order_cycles(labels, offsets)
    component_count = int(labels.max()) + 1
    pair_labels = labels[np.concatenate([offsets[i] + path[:, 0] for i, path in enumerate(paths)])]
    pair_positions = np.concatenate([path[:, 1] for path in paths]).astype(float)
    pair_counts = np.bincount(pair_labels, None, component_count)
    position = np.bincount(pair_labels, pair_positions, component_count) / pair_counts
    phase = np.bincount(labels, node_phase, component_count) / np.bincount(labels, None, component_count)
    order = _topological_order(component_count, *_precedence(labels, offsets), position, phase)

    node_count = int(offsets[-1])
    sequence_of_node = np.repeat(np.arange(len(paths)), keyframe_counts)
    keyframe_of_node = np.arange(node_count) - np.repeat(offsets[:-1], keyframe_counts)
    clusters = []
    for component in order:
        nodes = np.flatnonzero(labels == component)
        members = np.column_stack([sequence_of_node[nodes], keyframe_of_node[nodes]]).astype(np.int64)
        clusters.append(Cluster(members=members, average_position=float(position[component])))
    return clusters


def alignment_edges(alignment: MultiSequenceAlignment) -> tuple[np.ndarray, np.ndarray]:
    """Graph edges (source node, target node), each (E,) int64: keyframes of
    different sequences mapped to a common average index (nodes as in
    :func:`keyframe_offsets`)."""
    paths = alignment.paths
    _, offsets = keyframe_offsets(alignment)
    sources, targets = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for s in range(len(paths)):
        for t in range(s + 1, len(paths)):
            keyframe_s, keyframe_t = _edges_between(paths[s], paths[t])
            sources.append(offsets[s] + keyframe_s)
            targets.append(offsets[t] + keyframe_t)
    return np.concatenate(sources), np.concatenate(targets)


def node_positions(alignment: MultiSequenceAlignment, sequences) -> np.ndarray:
    """The checked ``sequences`` stacked as node states, shape (sum k_i, d)."""
    keyframe_counts, _ = keyframe_offsets(alignment)
    return np.concatenate(_checked_sequences(sequences, keyframe_counts))


def cluster_keyframes(
    alignment: MultiSequenceAlignment, distance_threshold: float | None = None, sequences=None, phases=None
) -> list[Cluster]:
    """Connected components of keyframes aligned together, in order (§4.2).

    Parameters
    ----------
    alignment : MultiSequenceAlignment
        From ``klfd.align_sequences``.
    distance_threshold : float, optional
        Drop edges between keyframes farther apart than this (§4.2.1); None
        keeps every edge.
    sequences : sequence of array-like, each shape (k_i, d), optional
        The aligned sequences; required with ``distance_threshold``.
    phases : sequence of array-like, each shape (k_i,), optional
        Each keyframe's time as a fraction of its sequence's duration; breaks
        ties in the order of split components (module docstring).

    Returns
    -------
    list of Cluster
        Ordered along the average; every keyframe is in exactly one cluster,
        and each sequence's keyframes appear in non-decreasing cluster order.
    """
    keyframe_counts, offsets = keyframe_offsets(alignment)
    if distance_threshold is not None:
        valid = isinstance(distance_threshold, numbers.Real) and math.isfinite(distance_threshold)
        if not (valid and distance_threshold >= 0):
            raise ValueError(f"distance_threshold: expected a finite number >= 0 or None, got {distance_threshold!r}")
        if sequences is None:
            raise ValueError("sequences: required with distance_threshold (edge lengths are keyframe distances)")
    nodes = node_positions(alignment, sequences) if sequences is not None else None

    sources, targets = alignment_edges(alignment)
    if distance_threshold is not None:
        positions = cast(np.ndarray, nodes)  # checked above: sequences given with a threshold
        keep = np.linalg.norm(positions[sources] - positions[targets], axis=1) <= distance_threshold
        sources, targets = sources[keep], targets[keep]
    node_count = int(offsets[-1])
    _, labels = undirected_components(node_count, sources, targets)
    return clusters_from_labels(alignment, labels, phases)
