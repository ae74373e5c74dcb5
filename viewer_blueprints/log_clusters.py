"""Clusters and the SPD they give (§4.2), and GMM components (§6), as
static 3D geometry.

- ``P/clusters/members``: every clustered keyframe, coloured by cluster
  (``class_ids`` = cluster number in sequence order);
- ``P/clusters/means``: μ_k labelled 1..K in order; ``P/clusters/order`` the
  strip μ_1 → μ_K;
- ``P/clusters/covariance``: the 2σ ellipsoid of each Σ_k's position block
  (``display_geometry.covariance_ellipsoid``: eigen-decomposition, proper
  rotation, x-y-z-w quaternion). A single-member cluster has Σ_k ≈ 0 and
  shows as a point;
- ``P/clusters/orientation``: for robot states, the tool frame of each μ_k
  (quaternion at ``quaternion_start``) as red/green/blue axis arrows;
- ``P/reproduction/gmm_gmr/components``: the GMM's Gaussians, position
  block of their state part (the first coordinate of a GMM mean is time).
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from viewer_blueprints.display_geometry import covariance_ellipsoids, embed_3d, orientation_axes
from viewer_blueprints.learning_layout import GMM_COLOR, LearningPaths, demo_color


def log_clusters(rec: rr.RecordingStream, paths: LearningPaths, clusters, sequences, spd, radius: float,
                 axis_length: float | None = None) -> None:
    """Log ``clusters`` (list of ``klfd.Cluster``), the keyframe ``sequences``
    their members index, and the ``spd`` (``klfd.SPD``) built from them.
    ``axis_length`` (state units) of the orientation frames; default 0.05."""
    states = [np.asarray(getattr(s, "x", s), dtype=float) for s in sequences]
    member_points, member_ids = [], []
    for number, cluster in enumerate(clusters):
        members = np.asarray(cluster.members, dtype=np.int64).reshape(-1, 2)
        member_points.append(embed_3d(np.array([states[s][k] for s, k in members])))
        member_ids.append(np.full(len(members), number, dtype=np.uint16))
    if member_points:
        ids = np.concatenate(member_ids)
        rec.log(paths("clusters", "members"),
                rr.Points3D(np.concatenate(member_points), class_ids=ids,
                            colors=np.array([demo_color(int(i)) for i in ids]), radii=[2 * radius]),
                static=True)
    means = embed_3d(np.asarray(spd.means, dtype=float))
    labels = [str(k + 1) for k in range(len(means))]
    colors = np.array([demo_color(k) for k in range(len(means))]).reshape(-1, 3)
    rec.log(paths("clusters", "means"), rr.Points3D(means, labels=labels, colors=colors, radii=[3 * radius]),
            static=True)
    rec.log(paths("clusters", "order"), rr.LineStrips3D([means], radii=[0.5 * radius], colors=[[220, 220, 220]]),
            static=True)
    half_sizes, quaternions = covariance_ellipsoids(np.asarray(spd.covariances, dtype=float))
    rec.log(paths("clusters", "covariance"),
            rr.Ellipsoids3D(centers=means, half_sizes=half_sizes, quaternions=quaternions, colors=colors,
                            line_radii=[0.3 * radius], fill_mode="MajorWireframe", labels=labels, show_labels=False),
            static=True)
    start = getattr(spd, "quaternion_start", None)
    if start is not None and np.asarray(spd.means).shape[1] >= start + 4:
        q = np.asarray(spd.means, dtype=float)[:, start:start + 4]
        origins, vectors, axis_colors = orientation_axes(means, q, 0.05 if axis_length is None else axis_length)
        rec.log(paths("clusters", "orientation"),
                rr.Arrows3D(origins=origins, vectors=vectors, colors=axis_colors, radii=[0.3 * radius]), static=True)


def log_gmm_components(rec: rr.RecordingStream, paths: LearningPaths, gmm, radius: float) -> None:
    """The fitted GMM's components (``GMMGMR.means`` (K, 1+d),
    ``.covariances`` (K, 1+d, 1+d), time first) as 2σ ellipsoids of their
    state position block, labelled with their mean time."""
    means = np.asarray(gmm.means, dtype=float)
    covariances = np.asarray(gmm.covariances, dtype=float)
    centers = embed_3d(means[:, 1:])
    half_sizes, quaternions = covariance_ellipsoids(covariances[:, 1:, 1:])
    labels = [f"t={m[0]:.2f}s" for m in means]
    rec.log(paths("reproduction", "gmm_gmr", "components"),
            rr.Ellipsoids3D(centers=centers, half_sizes=half_sizes, quaternions=quaternions, colors=[GMM_COLOR],
                            line_radii=[0.3 * radius], fill_mode="MajorWireframe", labels=labels, show_labels=False),
            static=True)
