"""Graph-cut splits of coarse connected components (paper §4.2.1).

"We can break these coarse connected components (represented as graphs
with edge weights inversely proportional to the distance between
keyframes) down by [...] using graph-cut methods." The graph is the one
``klfd.cluster_keyframes`` takes components of: nodes are keyframes, edges
join keyframes of different sequences mapped to a common average index.

Decisions where the paper is silent:

- Edge weight ``1 / (‖p − q‖ + δ)``, Euclidean in the units of
  ``sequences``; δ = 1e-6 times the component's median edge length (plus
  1e-12), so coincident keyframes get a large finite weight.
- The cut: normalised cut (Shi and Malik 2000) by spectral bisection - the
  nodes sorted by the generalised Fiedler vector ``D^{-1/2} u₂`` of
  ``I − D^{-1/2} W D^{-1/2}``, and the prefix of that order with the
  lowest ``cut/vol(A) + cut/vol(B)`` (ties: the shortest prefix).
- When to stop, without a new parameter: a part is cut again while it holds
  two or more keyframes of one sequence (the coarseness §4.2.1 is about);
  parts that fall apart into connected pieces are split into those first.
- Order: the parts become clusters by ``klfd.clustering.clustering.clusters_from_labels``
  (the same rules as the distance-threshold split: parts that sequences visit
  in contradictory order are merged back, then a topological order with
  ties broken by average index and phase). A merged part can again hold
  two keyframes of one sequence.
"""

from __future__ import annotations

import numpy as np

from klfd.clustering.clustering import Cluster, alignment_edges, clusters_from_labels, keyframe_offsets, node_positions
from klfd.clustering.graph_components import undirected_components
from klfd.dtw.alignment import MultiSequenceAlignment


def _normalized_cut_bisection(weights: np.ndarray) -> np.ndarray:
    """Boolean mask (n,) of one side of the spectral normalised cut of a
    connected graph with symmetric weights (n, n), n ≥ 2."""
    degree = weights.sum(axis=1)
    scale = 1.0 / np.sqrt(degree)
    laplacian = np.eye(len(weights)) - scale[:, None] * weights * scale[None, :]
    _, vectors = np.linalg.eigh(laplacian)
    fiedler = scale * vectors[:, 1]
    order = np.argsort(fiedler, kind="stable")
    sorted_weights = weights[np.ix_(order, order)]
    total_volume = degree.sum()
    best, best_k = np.inf, 1
    cut, volume = 0.0, 0.0
    for k in range(1, len(order)):
        node = k - 1  # node moves into the prefix A
        row = sorted_weights[node]
        cut += row[k:].sum() - row[:node].sum()
        volume += degree[order[node]]
        value = cut / volume + cut / (total_volume - volume)
        if value < best - 1e-12 * max(1.0, abs(best)):
            best, best_k = value, k
    side = np.zeros(len(order), dtype=bool)
    side[order[:best_k]] = True
    return side


def _needs_cut(nodes: np.ndarray, sequence_of_node: np.ndarray) -> bool:
    return len(np.unique(sequence_of_node[nodes])) < len(nodes)


def _cut_parts(nodes: np.ndarray, weights: np.ndarray, sequence_of_node: np.ndarray) -> list[np.ndarray]:
    """Parts of the node set ``nodes`` (global indices) after recursive cuts."""
    done, pending = [], [nodes]
    while pending:
        part = pending.pop()
        local = weights[np.ix_(part, part)]
        count, labels = undirected_components(len(part), *np.nonzero(local > 0))
        if count > 1:
            pending += [part[labels == c] for c in range(count)]
            continue
        if not _needs_cut(part, sequence_of_node):
            done.append(part)
            continue
        side = _normalized_cut_bisection(local)
        pending += [part[side], part[~side]]
    return done


def graph_cut_clusters(alignment: MultiSequenceAlignment, sequences, phases=None) -> list[Cluster]:
    """Clusters from recursive normalised cuts of the alignment graph's
    connected components (module docstring).

    Parameters
    ----------
    alignment : MultiSequenceAlignment
    sequences : sequence of array-like, each shape (k_i, d)
        The aligned keyframe states (edge weights from their distances).
    phases : sequence of array-like, each shape (k_i,), optional
        Order tie-break (``klfd.cluster_keyframes``).

    Returns
    -------
    list of Cluster in order; every keyframe in exactly one, each sequence's
    keyframes in non-decreasing cluster order.
    """
    counts, offsets = keyframe_offsets(alignment)
    points = node_positions(alignment, sequences)
    node_count = int(offsets[-1])
    sequence_of_node = np.repeat(np.arange(len(counts)), counts)
    sources, targets = alignment_edges(alignment)
    pairs = np.unique(np.column_stack([sources, targets]), axis=0) if len(sources) else np.zeros((0, 2), np.int64)
    length = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1)
    _, components = undirected_components(node_count, pairs[:, 0], pairs[:, 1])
    labels = np.empty(node_count, dtype=np.int64)
    next_label = 0
    for component in range(int(components.max()) + 1 if node_count else 0):
        nodes = np.flatnonzero(components == component)
        parts = [nodes]
        if _needs_cut(nodes, sequence_of_node):
            inside = (components[pairs[:, 0]] == component)
            delta = 1e-6 * float(np.median(length[inside])) + 1e-12
            local_index = np.full(node_count, -1)
            local_index[nodes] = np.arange(len(nodes))
            weights = np.zeros((len(nodes), len(nodes)))
            a, b = local_index[pairs[inside, 0]], local_index[pairs[inside, 1]]
            weights[a, b] = weights[b, a] = 1.0 / (length[inside] + delta)
            parts = [nodes[p] for p in _cut_parts(np.arange(len(nodes)), weights, sequence_of_node[nodes])]
        for part in sorted(parts, key=lambda p: int(p.min())):
            labels[part] = next_label
            next_label += 1
    return clusters_from_labels(alignment, labels, phases)
