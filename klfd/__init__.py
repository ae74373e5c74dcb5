"""KLfD: Keyframe-based Learning from Demonstration (Akgun et al. 2012).

Notation, used throughout the package:

- demonstration: ``n`` timed samples of a ``d``-dimensional state (§3);
  TD (trajectory), KD (keyframes only) or HD (hybrid).
- keyframe: one pose of a demonstration kept for learning; a trajectory
  segment is turned into keyframes by §4.1's conversion.
- keyframe sequence: the ``k`` keyframes of one demonstration in order,
  with velocity and acceleration at each.
- alignment pool and average (§4.2): the sequences aligned so far and the
  running average sequence every new sequence is aligned to with DTW.
- cluster: a connected component of keyframes aligned together; the ``K``
  clusters, in order, with mean μ_k, covariance Σ_k, mean velocity and
  acceleration, and the durations between them, form the SPD
  (Sequential Pose Distributions).
- reproduction (§4.3): quintic splines between consecutive μ_k.

Modules, by the paper's chain:

- :mod:`klfd.demonstration` (§3), :mod:`klfd.keyframes`,
  :mod:`klfd.trajectory`: the data types;
- :mod:`klfd.filtering`, :mod:`klfd.quaternion`, :mod:`klfd.preprocessing`:
  the 2 Hz Gaussian filter, quaternion sign continuity, derivatives (§4.1,
  §5.2.2);
- :mod:`klfd.quintic` (§4.3) and :mod:`klfd.conversion` (§4.1, trajectory
  segments to keyframes);
- :mod:`klfd.dtw` and :mod:`klfd.alignment` (§4.2, multi-sequence alignment);
- :mod:`klfd.clustering` (§4.2, §4.2.1: connected components and the
  alternatives);
- :mod:`klfd.spd_estimation` and :mod:`klfd.spd` (§4.2, §4.3: the SPD model,
  its reproduction and its file);
- :mod:`klfd.learning`: the whole chain, ``LearningConfig``, ``learn``;
- :mod:`klfd.covariance_reproduction` (§4.3.1): the jerk-minimising,
  covariance-weighted reproduction (``LearningConfig.reproduction``);
- :mod:`klfd.frames`, :mod:`klfd.gaussian_product`,
  :mod:`klfd.task_learning`, :mod:`klfd.task_spd`: task-parameterised SPDs
  (statistics in every candidate frame, fused by a product of Gaussians);
  :mod:`klfd.two_object_demonstrations`: synthetic two-object data with a
  known answer;
- :mod:`klfd.gmm_gmr` (§6): the GMM+GMR baseline, and TP-GMM + GMR
  (:mod:`klfd.gmm_gmr.task_gmm_gmr`);
- :mod:`klfd.metrics` (§5.1) and :mod:`klfd.letters` (§5.1): the letters
  domain's data and scoring;
- :mod:`klfd.atomic_files`, :mod:`klfd.versioned_documents`,
  :mod:`klfd.errors`: writing files whole, file headers, user errors.

The package is pure: it never imports pybullet, rerun, mcap or any package
of the layers above it (``tests/test_layers.py``). Names are loaded lazily
so ``import klfd`` is cheap.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Demonstration": "klfd.demonstration",
    "Trajectory": "klfd.trajectory",
    "KeyframeSequence": "klfd.keyframes",
    "gaussian_smooth": "klfd.filtering",
    "smoothed_derivatives": "klfd.filtering",
    "quintic_coefficients": "klfd.quintic",
    "evaluate_quintic": "klfd.quintic",
    "trajectory_to_keyframes": "klfd.conversion",
    "demonstration_to_keyframes": "klfd.conversion",
    "ConversionTrace": "klfd.conversion",
    "dtw": "klfd.dtw",
    "dtw_cost": "klfd.dtw",
    "pairwise_dtw_costs": "klfd.dtw",
    "align_sequences": "klfd.alignment",
    "MultiSequenceAlignment": "klfd.alignment",
    "cluster_keyframes": "klfd.clustering.clustering",
    "Cluster": "klfd.clustering.clustering",
    "cluster_with": "klfd.clustering.cluster_methods",
    "SPD": "klfd.spd",
    "LearningConfig": "klfd.learning",
    "LearningStages": "klfd.learning",
    "learn": "klfd.learning",
    "learn_stages": "klfd.learning",
    "GMMGMR": "klfd.gmm_gmr.gmm_gmr",
    "TaskGMMGMR": "klfd.gmm_gmr.task_gmm_gmr",
    "TaskParameterisedSPD": "klfd.task_spd",
    "learn_task_parameterised": "klfd.task_learning",
    "learn_task_stages": "klfd.task_learning",
    "FramePose": "klfd.frames",
    "resample_by_arc_length": "klfd.metrics",
    "normalized_dtw_cost": "klfd.metrics",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'klfd' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
