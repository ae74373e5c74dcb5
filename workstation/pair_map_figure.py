"""The pair map as a picture (``evaluation.pair_map``): one panel per learned
method over the table, seen from above (robot base frame, x forward, y to
the left, metres).

In each panel every object's candidate positions are drawn (bowl: squares,
cup: circles, hollow), its teaching positions filled black and its teaching
positions' hull + 5 cm dashed; every pair is a line from the bowl's
position to the cup's, coloured by the grams that ended in the cup (viridis,
one scale for all panels), solid for a pair never taught together, dotted
for a taught one; a pair that did not complete is a thin red line with a
red cross at its middle. The held-out placement is an orange star per
object.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evaluation.goal_map import TARGET_MARGIN_M, colour_range
from evaluation.metrics_table import SHORT_METHOD_LABELS
from workstation.goal_map_figure import _outline

MARKERS = ("s", "o", "D", "^")


def plot_pair_map(frame, plan, path) -> Path:
    """Write the pair map of every method of ``frame`` (``evaluation.pair_map.pair_map_frame``)
    to ``path`` (PNG); ``plan``: its ``evaluation.pair_map.PairMapPlan``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    methods = list(dict.fromkeys(frame["method"])) or list(plan.methods)
    first, second = plan.names[:2]
    done_all = frame["completed"].to_numpy(dtype=bool)
    low, high = colour_range(frame["grams"].to_numpy(dtype=float)[done_all], False)
    colormap = plt.get_cmap("viridis")
    columns = min(len(methods), 3)
    rows_n = int(np.ceil(len(methods) / columns))
    figure, axes_grid = plt.subplots(rows_n, columns, figsize=(1.0 + 4.0 * columns, 5.8 * rows_n), dpi=100,
                                     squeeze=False)
    every = np.vstack([plan.candidates[name] for name in plan.names])
    for index, method in enumerate(methods):
        axes = axes_grid[index // columns][index % columns]
        rows = frame[frame["method"] == method]
        for name, marker in zip(plan.names, MARKERS):
            candidates, teaching = plan.candidates[name], plan.teaching[name]
            axes.plot(candidates[:, 0], candidates[:, 1], marker, markerfacecolor="none", markeredgecolor="0.45",
                      markersize=7, linestyle="none")
            axes.plot(teaching[:, 0], teaching[:, 1], marker, color="k", markersize=7, linestyle="none")
            outline = _outline(teaching, TARGET_MARGIN_M) if len(teaching) > 0 else np.zeros((0, 2))
            if len(outline):
                axes.plot(np.r_[outline[:, 0], outline[:1, 0]], np.r_[outline[:, 1], outline[:1, 1]], color="0.3",
                          linestyle="--", linewidth=0.8)
            held = plan.held_out.get(name)
            if held is not None:
                axes.plot([held[0]], [held[1]], marker="*", color="#e67e22", markeredgecolor="k", markersize=14,
                          linestyle="none")
        for row in rows.itertuples():
            a = (getattr(row, f"{first}_x"), getattr(row, f"{first}_y"))
            b = (getattr(row, f"{second}_x"), getattr(row, f"{second}_y"))
            if row.completed and np.isfinite(row.grams):
                axes.plot([a[0], b[0]], [a[1], b[1]], color=colormap((row.grams - low) / max(high - low, 1e-9)),
                          linewidth=2.0, linestyle=":" if row.taught_together else "-", alpha=0.9)
            else:
                axes.plot([a[0], b[0]], [a[1], b[1]], color="#c0392b", linewidth=0.8, alpha=0.8)
                axes.plot([(a[0] + b[0]) / 2], [(a[1] + b[1]) / 2], marker="x", color="#c0392b", markersize=8,
                          markeredgewidth=2)
        completed = int(rows["completed"].sum())
        untaught = rows[~rows["taught_together"]]
        axes.set_title(f"{plan.skill}: {SHORT_METHOD_LABELS.get(method, method)}, {completed}/{len(rows)} pairs "
                       f"completed\n({int(untaught['completed'].sum())}/{len(untaught)} not taught together)",
                       fontsize=9)
        axes.set_xlim(every[:, 0].min() - 0.06, every[:, 0].max() + 0.06)
        axes.set_ylim(every[:, 1].min() - 0.06, every[:, 1].max() + 0.06)
        axes.set_aspect("equal")
        axes.set_xlabel("x (m, forward from the robot base)", fontsize=8)
        axes.set_ylabel("y (m, to the robot's left)", fontsize=8)
        axes.tick_params(labelsize=7)
    for index in range(len(methods), rows_n * columns):
        axes_grid[index // columns][index % columns].set_visible(False)
    figure.subplots_adjust(left=0.08, right=0.86, bottom=0.17, top=0.9, wspace=0.35)
    scalar = plt.cm.ScalarMappable(cmap=colormap, norm=plt.Normalize(low, high))
    figure.colorbar(scalar, cax=figure.add_axes((0.89, 0.25, 0.018, 0.55)), label="grams in the cup")
    handles = [Line2D([], [], marker=m, color="0.45", markerfacecolor="none", linestyle="none",
                      label=f"{name} candidates (teaching positions filled)") for name, m in zip(plan.names, MARKERS)]
    handles += [Line2D([], [], color="k", linestyle="-", label="pair never taught together"),
                Line2D([], [], color="k", linestyle=":", label="pair taught together"),
                Line2D([], [], color="#c0392b", marker="x", label="not completed"),
                Line2D([], [], color="0.3", linestyle="--", label=f"teaching positions' hull + "
                                                                  f"{TARGET_MARGIN_M * 100:.0f} cm"),
                Line2D([], [], color="#e67e22", marker="*", markeredgecolor="k", linestyle="none",
                       label="held-out placement")]
    figure.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False)
    from klfd.atomic_files import replacing

    path = Path(path)
    with replacing(path) as temporary:
        figure.savefig(temporary, format="png")
    plt.close(figure)
    return path
