"""Sequential Pose Distributions (§4.2, §4.3): the skill model and its estimation.

Notation: cluster k of the aligned keyframes has the pose mean μ_k and
covariance Σ_k, a mean velocity and acceleration, and the duration to the
next cluster; the SPD is the ordered list of clusters.

Modules:

- ``model``: the :class:`SPD` value (its versioned JSON file, format
  ``klfd.spd``) and its reproduction (§4.3);
- ``estimation``: the per-cluster statistics of aligned keyframes
  (``cluster_statistics``, ``estimate_spd``).
"""
