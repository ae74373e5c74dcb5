"""The generalisation map (``evaluation.goal_map``) in ``DIR/evaluate.rrd``:
goal points on the table in 3D, coloured by outcome, and the views that show them.

Entities (static, base frame, metres; the table is z = 0):

- ``/goal_map/<method>/completed``: a point per completed goal, coloured by
  the measure (viridis: grams; reversed for placement error, so yellow is
  good), labelled with the value (and the skill's turn about the object,
  e.g. "21.7 g, turned +30°", where the map turned it);
- ``/goal_map/<method>/not_completed``: a red point per goal that did not
  complete, labelled with the short reason (e.g. "start pose: joint 4 limit");
- ``/goal_map/teaching_goals`` (black), ``/goal_map/held_out_goal`` (orange),
  ``/goal_map/robot_base`` (the base frame's axes);
- ``/goal_map/<method>/summary``: a text line per method (goals completed,
  the measure's range).

:func:`goal_map_views` gives one 3D view per method looking down on its map.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from evaluation.metrics_table import SHORT_METHOD_LABELS as METHOD_LABELS

FAILED_COLOR = (220, 40, 40)
POINT_HEIGHT_M = 0.002


def _colors(values: np.ndarray, reverse: bool) -> np.ndarray:
    from matplotlib import colormaps

    from evaluation.goal_map import colour_range

    low, high = colour_range(values, reverse)
    scaled = np.clip((values - low) / max(high - low, 1e-9), 0.0, 1.0)
    rgba = colormaps["viridis_r" if reverse else "viridis"](np.nan_to_num(scaled))
    return (rgba[:, :3] * 255).astype(np.uint8)


def log_goal_map(rec: rr.RecordingStream, frame, skill: str, teaching_goals, held_out_xy, spacing_m: float,
                 summary: list[str]) -> None:
    """Log the map table ``frame`` (``evaluation.goal_map.COLUMNS``) into ``rec`` as static entities."""
    from evaluation.goal_map import short_reason

    radius = 0.3 * float(spacing_m)
    place = skill == "place"
    for method, rows in frame.groupby("method", sort=False):
        done = rows["completed"].to_numpy()
        xy = rows[["goal_x", "goal_y"]].to_numpy(dtype=float)
        points = np.column_stack([xy, np.full(len(xy), POINT_HEIGHT_M)])
        values = (rows["placement_error_m"].to_numpy(dtype=float) * 1000 if place
                  else rows["grams"].to_numpy(dtype=float))
        unit = "mm" if place else "g"
        turns = (rows["skill_turn_deg"].to_numpy(dtype=float) if "skill_turn_deg" in rows
                 else np.zeros(len(rows)))
        labels = [f"{v:.1f} {unit}" + (f", turned {turn:+.0f}°" if np.isfinite(turn) and turn != 0 else "")
                  for v, turn in zip(values, turns)]
        if done.any():
            rec.log(f"/goal_map/{method}/completed",
                    rr.Points3D(points[done], colors=_colors(values[done], place), radii=radius,
                                labels=[label for label, ok in zip(labels, done) if ok]), static=True)
        if (~done).any():
            rec.log(f"/goal_map/{method}/not_completed",
                    rr.Points3D(points[~done], colors=[FAILED_COLOR], radii=radius,
                                labels=[short_reason(r) for r in rows["reason"].to_numpy()[~done]]), static=True)
    goals = np.atleast_2d(np.asarray(teaching_goals, dtype=float))
    rec.log("/goal_map/teaching_goals", rr.Points3D(np.column_stack([goals, np.full(len(goals), 2 * POINT_HEIGHT_M)]),
                                                    colors=[(0, 0, 0)], radii=0.4 * radius,
                                                    labels=["teaching goal"] * len(goals)), static=True)
    rec.log("/goal_map/held_out_goal", rr.Points3D([[held_out_xy[0], held_out_xy[1], 2 * POINT_HEIGHT_M]],
                                                   colors=[(240, 140, 20)], radii=0.5 * radius,
                                                   labels=["held-out goal"]), static=True)
    rec.log("/goal_map/robot_base", rr.Arrows3D(origins=np.zeros((3, 3)), vectors=0.1 * np.eye(3),
                                                colors=[(220, 50, 50), (50, 180, 50), (50, 80, 220)]), static=True)
    for method in dict.fromkeys(frame["method"]):
        lines = [line for line in summary if line.startswith(f"{method}:")]
        if lines:
            rec.log(f"/goal_map/{method}/summary", rr.TextDocument("\n".join(lines)), static=True)


def goal_map_views(methods) -> list:
    """One 3D view per method: its map, the goals and the base frame."""
    views = []
    for method in methods:
        views.append(rrb.Spatial3DView(
            name=f"Goal map: {METHOD_LABELS.get(method, method)}", origin="/goal_map",
            contents=[f"/goal_map/{method}/**", "/goal_map/teaching_goals", "/goal_map/held_out_goal",
                      "/goal_map/robot_base", f"- /goal_map/{method}/summary"]))
    return views
