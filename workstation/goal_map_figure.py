"""The generalisation map as a picture: one heat map per skill and method over
the table (``evaluation.goal_map``).

Each map goal is a square of the grid's spacing, coloured by the outcome
(grams in the spoon or cup, or placement error in mm); a goal that did not
complete is a grey square with a red cross and a number keyed to its reason
below the plot. The teaching goals (black triangles), the held-out goal
(a star), the teaching goals' hull and that hull expanded by
``evaluation.goal_map.TARGET_MARGIN_M`` (dashed; every goal inside should
complete) are drawn over it. A completed goal where the skill was turned
about the goal object's vertical axis (``evaluation.skill_turn``) shows the
turn in degrees under its value. Axes are the robot's base frame (x forward,
y to the left, metres), seen from above.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evaluation.goal_map import TARGET_MARGIN_M, _convex_hull, colour_range, hull_distance, short_reason
from evaluation.metrics_table import SHORT_METHOD_LABELS as METHOD_LABELS


def _outline(teaching_goals: np.ndarray, margin_m: float) -> np.ndarray:
    """Closed outline (k, 2) of the hull expanded by ``margin_m`` (a contour of the distance)."""
    hull = _convex_hull(teaching_goals)
    if margin_m <= 0:
        return np.vstack([hull, hull[:1]])
    angles = np.linspace(0.0, 2 * np.pi, 181)
    centre = hull.mean(axis=0)
    points = []
    for angle in angles:  # walk outwards along each ray until the distance reaches the margin
        direction = np.array([np.cos(angle), np.sin(angle)])
        radii = np.linspace(0.0, 1.0, 2001)
        distance = hull_distance(centre + radii[:, None] * direction, teaching_goals)
        points.append(centre + radii[int(np.argmax(distance >= margin_m))] * direction)
    return np.array(points)


def plot_goal_map(frame, skill: str, method: str, teaching_goals, held_out_xy, spacing_m: float, path) -> Path:
    """Write the heat map of one method's rows of the map table (``frame``) to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    rows = frame[frame["method"] == method]
    teaching_goals = np.atleast_2d(np.asarray(teaching_goals, dtype=float))
    place = skill == "place"
    values = rows["placement_error_m"].to_numpy() * 1000 if place else rows["grams"].to_numpy()
    done = rows["completed"].to_numpy()
    figure, axes = plt.subplots(figsize=(6.4, 6.4), dpi=110)
    low, high = colour_range(values[done], place)
    colormap = plt.get_cmap("viridis_r" if place else "viridis")
    reasons: list[str] = []
    turns = (rows["skill_turn_deg"].to_numpy(dtype=float) if "skill_turn_deg" in rows
             else np.zeros(len(rows)))
    for (x, y, value, ok, reason, turn) in zip(rows["goal_x"], rows["goal_y"], values, done, rows["reason"], turns):
        if ok and np.isfinite(value):
            color = colormap((value - low) / (high - low))
        else:
            color = (0.82, 0.82, 0.82)
        axes.add_patch(Rectangle((x - spacing_m / 2, y - spacing_m / 2), spacing_m, spacing_m, facecolor=color,
                                 edgecolor="white", linewidth=1.0))
        if not ok:
            label = short_reason(reason)
            if label not in reasons:
                reasons.append(label)
            axes.plot(x, y, marker="x", color="#c0392b", markersize=9, markeredgewidth=2)
            axes.annotate(str(reasons.index(label) + 1), (x, y), textcoords="offset points", xytext=(5, 5),
                          fontsize=7, color="#c0392b")
        elif np.isfinite(value):
            dark = ((value - low) / (high - low) < 0.5) != place  # viridis is dark at its low end
            axes.annotate(f"{value:.0f}" if not place else f"{value:.1f}", (x, y), ha="center", va="center",
                          fontsize=7, color="white" if dark else "k")
            if np.isfinite(turn) and turn != 0:
                axes.annotate(f"{turn:+.0f}°", (x, y), textcoords="offset points", xytext=(0, -9), ha="center",
                              va="center", fontsize=6, color="white" if dark else "k")
    outline = _outline(teaching_goals, 0.0)
    axes.plot(outline[:, 0], outline[:, 1], color="k", linewidth=1.0, label="teaching goals' hull")
    expanded = _outline(teaching_goals, TARGET_MARGIN_M)
    axes.plot(np.r_[expanded[:, 0], expanded[:1, 0]], np.r_[expanded[:, 1], expanded[:1, 1]], color="k",
              linestyle="--", linewidth=1.0, label=f"hull + {TARGET_MARGIN_M * 100:.0f} cm")
    axes.plot(teaching_goals[:, 0], teaching_goals[:, 1], "k^", markersize=9, label="teaching goals")
    axes.plot([held_out_xy[0]], [held_out_xy[1]], marker="*", color="#e67e22", markeredgecolor="k", markersize=16,
              linestyle="none", label="held-out goal")
    scalar = plt.cm.ScalarMappable(cmap=colormap, norm=plt.Normalize(low, high))
    figure.colorbar(scalar, ax=axes, shrink=0.75,
                    label="placement error (mm)" if place else ("grams in the spoon" if skill == "scoop"
                                                                else "grams in the cup"))
    xs, ys = rows["goal_x"].to_numpy(), rows["goal_y"].to_numpy()
    if len(xs):
        axes.set_xlim(xs.min() - spacing_m, xs.max() + spacing_m)
        axes.set_ylim(ys.min() - spacing_m, ys.max() + spacing_m)
    axes.set_aspect("equal")
    axes.set_xlabel("x (m, forward from the robot base)")
    axes.set_ylabel("y (m, to the robot's left)")
    completed = int(done.sum())
    axes.set_title(f"{skill}: {METHOD_LABELS.get(method, method)}, {completed}/{len(rows)} goals completed")
    axes.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=7, frameon=False)
    footer = []
    if np.any(np.isfinite(turns) & (turns != 0) & done):
        footer.append("±n°: the skill turned about the object's vertical axis")
    if reasons:
        footer.append("not completed: " + "; ".join(f"{k + 1} {r}" for k, r in enumerate(reasons)))
    if footer:
        figure.text(0.02, 0.01, " — ".join(footer), fontsize=7, color="#c0392b" if reasons else "k", wrap=True)
    figure.tight_layout(rect=(0, 0.03, 1, 1))
    from klfd.atomic_files import replacing

    path = Path(path)
    with replacing(path) as temporary:
        figure.savefig(temporary, format="png")
    plt.close(figure)
    return path
