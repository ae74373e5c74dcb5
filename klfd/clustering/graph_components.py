"""Connected components of the small keyframe graphs of clustering (§4.2).

The labels are those of ``scipy.sparse.csgraph.connected_components`` on the
graph ``coo_matrix((ones, (sources, targets)), shape=(n, n))``, number for
number (``tests/klfd/clustering/test_graph_components.py`` compares them), so
clusters and their tie-breaks stay as they were; the graphs have tens to
hundreds of nodes, where plain Python is fast and importing ``scipy.sparse``
cost a command about half a CPU second (``docs/cold-start.md``).

- :func:`undirected_components`: components numbered in the order of their
  lowest node.
- :func:`strong_components`: strongly connected components of the directed
  graph, numbered in the order a depth-first search completes them (roots
  taken in increasing node order, the successors of a node in decreasing
  order), which is the order scipy's iterative Pearce algorithm gives.
"""

from __future__ import annotations

import numpy as np


def _checked(node_count: int, sources, targets) -> tuple[list[int], list[int]]:
    sources = np.asarray(sources, dtype=np.int64).ravel()
    targets = np.asarray(targets, dtype=np.int64).ravel()
    if sources.shape != targets.shape:
        raise ValueError(f"targets: expected {sources.size} nodes like sources, got {targets.size}")
    if sources.size and (min(sources.min(), targets.min()) < 0 or max(sources.max(), targets.max()) >= node_count):
        raise ValueError(f"sources, targets: expected nodes in 0..{node_count - 1}")
    return sources.tolist(), targets.tolist()


def undirected_components(node_count: int, sources, targets) -> tuple[int, np.ndarray]:
    """(count, labels (node_count,) int32) of the graph with edges
    ``sources[e] — targets[e]`` (each (E,) node indices), direction ignored."""
    sources, targets = _checked(node_count, sources, targets)
    parent = list(range(node_count))

    def root(node: int) -> int:
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    for a, b in zip(sources, targets):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)  # every root is its component's lowest node
    labels = np.empty(node_count, dtype=np.int32)
    number: dict[int, int] = {}
    for node in range(node_count):
        labels[node] = number.setdefault(root(node), len(number))
    return len(number), labels


def strong_components(node_count: int, sources, targets) -> tuple[int, np.ndarray]:
    """(count, labels (node_count,) int32) of the strongly connected components
    of the directed graph with edges ``sources[e] → targets[e]`` (module
    docstring for the numbering); iterative Tarjan, O(nodes + edges)."""
    sources, targets = _checked(node_count, sources, targets)
    successors: list[set[int]] = [set() for _ in range(node_count)]
    for a, b in zip(sources, targets):
        successors[a].add(b)
    ordered = [sorted(nodes, reverse=True) for nodes in successors]
    visit = [-1] * node_count      # discovery number, -1 = not yet visited
    low = [0] * node_count
    on_stack = [False] * node_count
    labels = np.full(node_count, -1, dtype=np.int32)
    stack: list[int] = []
    counter = 0
    count = 0
    for start in range(node_count):
        if visit[start] >= 0:
            continue
        visit[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack[start] = True
        path = [(start, iter(ordered[start]))]
        while path:
            node, pending = path[-1]
            for successor in pending:
                if visit[successor] < 0:
                    visit[successor] = low[successor] = counter
                    counter += 1
                    stack.append(successor)
                    on_stack[successor] = True
                    path.append((successor, iter(ordered[successor])))
                    break
                if on_stack[successor]:
                    low[node] = min(low[node], visit[successor])
            else:
                path.pop()
                if path:
                    parent = path[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == visit[node]:
                    while True:
                        member = stack.pop()
                        on_stack[member] = False
                        labels[member] = count
                        if member == node:
                            break
                    count += 1
    return count, labels
