"""The clustering step of learning, by name (paper §4.2 and its §4.2.1
alternatives); ``LearningConfig.clustering`` picks one.

- ``"connected"`` (default, the paper's method, §4.2): connected components
  of keyframes aligned together (``klfd.cluster_keyframes``), optionally
  split by ``cluster_distance_threshold``.
- ``"ordered-split"``: those components, each split into the fewest ordered
  sub-clusters holding at most one keyframe per demonstration, at minimum
  within-cluster cost (``klfd.clustering.ordered_split``); the distance threshold, if
  set, applies first.
- ``"graph-cut"``: components cut recursively by normalised cuts of the
  graph with edge weights 1/distance until no part holds two keyframes of
  one demonstration (``klfd.clustering.graph_cut``).
- ``"median-count"`` / ``"max-count"``: clusters initialised from the
  demonstrations with the median / maximum number of keyframes, the other
  demonstrations' keyframes mapped to them by distance in order
  (``klfd.clustering.count_clustering``); the alignment only places them for display.

The distance threshold combines with ``"connected"`` and ``"ordered-split"``
only (the others have their own stopping rule).
"""

from __future__ import annotations

CLUSTERINGS = ("connected", "ordered-split", "graph-cut", "median-count", "max-count")
WITH_DISTANCE_THRESHOLD = ("connected", "ordered-split")


def check_clustering(name, distance_threshold=None, field: str = "clustering") -> str:
    """``name`` if it is a known clustering that fits the threshold, else ValueError naming ``field``."""
    if name not in CLUSTERINGS:
        raise ValueError(f"{field}: expected one of {', '.join(CLUSTERINGS)}, got {name!r}")
    if distance_threshold is not None and name not in WITH_DISTANCE_THRESHOLD:
        raise ValueError(
            f"{field}: {name!r} has its own stopping rule; a cluster distance threshold works with "
            f"{' or '.join(WITH_DISTANCE_THRESHOLD)} only"
        )
    return name


def cluster_with(name: str, alignment, sequences, distance_threshold=None, phases=None) -> list:
    """Ordered clusters (list of ``klfd.Cluster``) of the aligned ``sequences``
    (each (k_i, d), the states the alignment saw) by the clustering ``name``;
    ``phases`` (each (k_i,)) break order ties of split components."""
    check_clustering(name, distance_threshold)
    if name in WITH_DISTANCE_THRESHOLD:
        from klfd.clustering.clustering import cluster_keyframes

        clusters = cluster_keyframes(alignment, distance_threshold=distance_threshold, sequences=sequences,
                                     phases=phases)
        if name == "connected":
            return clusters
        from klfd.clustering.ordered_split import split_to_one_per_sequence

        return split_to_one_per_sequence(alignment, clusters, sequences)
    if name == "graph-cut":
        from klfd.clustering.graph_cut import graph_cut_clusters

        return graph_cut_clusters(alignment, sequences, phases)
    from klfd.clustering.count_clustering import cluster_by_keyframe_count

    return cluster_by_keyframe_count(alignment, sequences, "median" if name == "median-count" else "max")
