"""How aligned keyframes become clusters (paper §4.2 and the §4.2.1 alternatives).

- :mod:`.clustering`: connected components of the multi-sequence alignment
  (§4.2), the :class:`~klfd.clustering.clustering.Cluster` type and helpers
  the alternatives share;
- :mod:`.cluster_methods`: every clustering by name (``LearningConfig.clustering``);
- :mod:`.ordered_split`: coarse clusters split to at most one keyframe per
  demonstration (§4.2.1);
- :mod:`.graph_cut`: graph-cut splits of coarse components (§4.2.1);
- :mod:`.count_clustering`: clusters initialised from the demonstration with
  the median or maximum number of keyframes (§4.2.1);
- :mod:`.ordered_assignment`: assigning one sequence's keyframes to ordered
  clusters, used by the two above.
"""
