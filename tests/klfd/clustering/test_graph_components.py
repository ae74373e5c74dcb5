"""Connected components (klfd.clustering.graph_components): the same labels,
number for number, as scipy.sparse.csgraph.connected_components."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from klfd.clustering.graph_components import strong_components, undirected_components


def _random_graphs():
    rng = np.random.default_rng(11)
    for _ in range(400):
        nodes = int(rng.integers(1, 30))
        edges = int(rng.integers(0, 3 * nodes))
        yield nodes, rng.integers(0, nodes, edges), rng.integers(0, nodes, edges)
    chain = np.arange(40)
    yield 41, chain, chain + 1                                   # a path
    yield 41, np.concatenate([chain, [40]]), np.concatenate([chain + 1, [0]])  # one cycle
    yield 5, np.zeros(0, np.int64), np.zeros(0, np.int64)        # no edges


def _scipy(nodes, sources, targets, **options):
    graph = coo_matrix((np.ones(len(sources)), (sources, targets)), shape=(nodes, nodes)).tocsr()
    return connected_components(graph, **options)


def test_labels_are_scipy_s():
    for nodes, sources, targets in _random_graphs():
        count, labels = undirected_components(nodes, sources, targets)
        expected_count, expected = _scipy(nodes, sources, targets, directed=False)
        assert count == expected_count and np.array_equal(labels, expected), (nodes, sources, targets)
        count, labels = strong_components(nodes, sources, targets)
        expected_count, expected = _scipy(nodes, sources, targets, directed=True, connection="strong")
        assert count == expected_count and np.array_equal(labels, expected), (nodes, sources, targets)


def test_nodes_outside_the_graph_are_rejected():
    with pytest.raises(ValueError, match="sources, targets"):
        undirected_components(3, [0], [3])
    with pytest.raises(ValueError, match="targets"):
        strong_components(3, [0, 1], [2])
