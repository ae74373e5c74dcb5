"""Multi-sequence alignment step by step (§4.2) on the ``alignment_step``
timeline.

Step s (0 = the seed: one sequence of the cheapest pair starts the pool and
the average; then one sequence joins per step) shows:

- ``P/alignment/joined``: the keyframes of the sequence that joined;
- ``P/alignment/pool``: every keyframe of the pool so far, coloured by
  demonstration;
- ``P/alignment/links``: the DTW pairs between the joined sequence and the
  average after the step (``AlignmentStep.path``), as two-point segments;
- ``P/alignment/average``: the average after the step (points and strip);
- ``P/alignment/cost``: the pairwise DTW cost that chose the newcomer;
  ``P/alignment/log`` says which sequence joined, its nearest pool member,
  both costs and the pool.

One more step (s = number of steps) shows the end result: the final average
and every sequence's links to it (``MultiSequenceAlignment.paths``), which
is what clustering connects.

The learner aligns weighted keyframe states (``LearningConfig.weights``);
averages are divided by the weights again for display, so they lie among
the keyframes (a zero weight leaves that coordinate as it is).
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from viewer_blueprints.display_geometry import embed_3d
from viewer_blueprints.learning_layout import AVERAGE_COLOR, LearningPaths, demo_color


def _segments(a: np.ndarray, b: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Segments (L, 2, 3) from ``a[pairs[:, 0]]`` to ``b[pairs[:, 1]]`` (3D points)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return np.stack([a[pairs[:, 0]], b[pairs[:, 1]]], axis=1)


def _unweight(x: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    if weights is None:
        return x
    scale = np.where(weights > 0, weights, 1.0)
    return x / scale


def log_alignment(rec: rr.RecordingStream, paths: LearningPaths, sequences, alignment, radius: float,
                  weights=None) -> int:
    """Log the alignment of keyframe ``sequences`` (list of (k_i, d) arrays or
    ``KeyframeSequence``s, unweighted) given ``alignment``
    (``klfd.MultiSequenceAlignment`` of the sequences times ``weights`` (d,)).
    Returns the number of ``alignment_step`` values logged."""
    states = [np.asarray(getattr(s, "x", s), dtype=float) for s in sequences]
    w = None if weights is None else np.asarray(weights, dtype=float)
    points = [embed_3d(x) for x in states]
    for i, p in enumerate(points):
        rec.log(paths("alignment", "sequences", LearningPaths.demo(i)),
                rr.Points3D(p, colors=[demo_color(i)], radii=[2 * radius]),
                rr.LineStrips3D([p], colors=[demo_color(i)], radii=[0.5 * radius]), static=True)
    cost = np.asarray(alignment.pairwise_cost, dtype=float)
    rec.log(paths("alignment", "pairwise_cost"), rr.Tensor(cost, dim_names=["sequence", "sequence"]), static=True)

    steps = list(alignment.steps)
    joined_pts, joined_len, pool_pts, pool_colors, pool_len = [], [], [], [], []
    link_strips, link_len, average_pts, average_len, texts, costs = [], [], [], [], [], []
    for s, step in enumerate(steps):
        j, k = int(step.joined), int(step.nearest)
        average = embed_3d(_unweight(np.asarray(step.average, dtype=float), w))
        joined_pts.append(points[j])
        joined_len.append(len(points[j]))
        members = [int(m) for m in step.pool]
        pool_pts.append(np.concatenate([points[m] for m in members]))
        pool_colors.append(np.concatenate([np.tile(demo_color(m), (len(points[m]), 1)) for m in members]))
        pool_len.append(sum(len(points[m]) for m in members))
        segments = _segments(points[j], average, step.path)
        link_strips.extend(segments)
        link_len.append(len(segments))
        average_pts.append(average)
        average_len.append(len(average))
        if k < 0:
            texts.append(f"step {s}: sequence {j} starts the pool and the average ({len(average)} keyframes)")
        else:
            texts.append(f"step {s}: sequence {j} joined (nearest pool member {k}, DTW cost {float(step.cost):.4g}; "
                         f"cost to the average {float(getattr(step, 'average_cost', np.nan)):.4g}); pool {members}; "
                         f"average has {len(average)} keyframes")
        costs.append(float(step.cost))

    final = len(steps)
    final_average = embed_3d(_unweight(np.asarray(alignment.average, dtype=float), w))
    final_links = [_segments(points[i], final_average, alignment.paths[i]) for i in range(len(points))]
    link_strips.extend(np.concatenate(final_links))
    link_len.append(sum(len(f) for f in final_links))
    average_pts.append(final_average)
    average_len.append(len(final_average))
    joined_pts.append(np.zeros((0, 3), dtype=np.float32))
    joined_len.append(0)
    pool_pts.append(np.concatenate(points))
    pool_colors.append(np.concatenate([np.tile(demo_color(i), (len(p), 1)) for i, p in enumerate(points)]))
    pool_len.append(sum(len(p) for p in points))
    texts.append(f"final: joining order {list(alignment.order)}; average of {len(final_average)} keyframes; "
                 f"links from every sequence to it")

    index = [rr.TimeColumn("alignment_step", sequence=np.arange(final + 1))]
    step_index = [rr.TimeColumn("alignment_step", sequence=np.arange(final))]
    rec.log(paths("alignment", "joined"), rr.Points3D.from_fields(radii=[4 * radius], colors=[[255, 255, 255]]),
            static=True)
    rec.send_columns(paths("alignment", "joined"), indexes=index,
                     columns=rr.Points3D.columns(positions=np.concatenate(joined_pts)).partition(joined_len))
    rec.log(paths("alignment", "pool"), rr.Points3D.from_fields(radii=[2.5 * radius]), static=True)
    rec.send_columns(paths("alignment", "pool"), indexes=index,
                     columns=rr.Points3D.columns(positions=np.concatenate(pool_pts),
                                                 colors=np.concatenate(pool_colors)).partition(pool_len))
    rec.log(paths("alignment", "links"), rr.LineStrips3D.from_fields(radii=[0.4 * radius], colors=[[200, 200, 200]]),
            static=True)
    rec.send_columns(paths("alignment", "links"), indexes=index,
                     columns=rr.LineStrips3D.columns(strips=link_strips).partition(link_len))
    rec.log(paths("alignment", "average"), rr.Points3D.from_fields(radii=[3 * radius], colors=[AVERAGE_COLOR]),
            rr.LineStrips3D.from_fields(radii=[radius], colors=[AVERAGE_COLOR]), static=True)
    rec.send_columns(paths("alignment", "average"), indexes=index,
                     columns=[*rr.Points3D.columns(positions=np.concatenate(average_pts)).partition(average_len),
                              *rr.LineStrips3D.columns(strips=average_pts)])
    rec.log(paths("alignment", "cost"), rr.SeriesLines(names=["pairwise DTW cost of the join"]), static=True)
    rec.send_columns(paths("alignment", "cost"), indexes=step_index, columns=rr.Scalars.columns(scalars=costs))
    rec.send_columns(paths("alignment", "log"), indexes=index,
                     columns=rr.TextLog.columns(text=texts, level=["INFO"] * len(texts)))
    return final + 1
