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
  the measure's range);
- a pair map (a skill of several objects, ``evaluation.pair_map``): a line
  per pair between the objects' positions instead of a point per goal
  (:func:`log_pair_map`), in the same entities and views.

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
    """Log the map table ``frame`` (``evaluation.goal_map.COLUMNS``) into ``rec`` as static entities.

    A pair map's table (``evaluation.pair_map.pair_map_frame``; ``teaching_goals``
    then {name: (k, 2) m} and ``held_out_xy`` {name: (x, y, yaw rad)}) is
    logged by :func:`log_pair_map`."""
    from evaluation.goal_map import short_reason
    from evaluation.pair_map import is_pair_frame

    if is_pair_frame(frame):
        log_pair_map(rec, frame, teaching_goals, held_out_xy, summary)
        return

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
    _log_base_and_summaries(rec, frame, summary)


def log_pair_map(rec: rr.RecordingStream, frame, teaching: dict, held_out: dict, summary: list[str]) -> None:
    """Log a pair map's table into ``rec`` (static, base frame, the table at z = 0):

    - ``/goal_map/<method>/completed``: a line per completed pair from the
      first object's position to the second's, coloured by the grams in the
      cup (viridis, one scale for all methods), labelled "27.1 g in the cup"
      (and ", taught together");
    - ``/goal_map/<method>/not_completed``: a red line per pair that did not
      complete, labelled with the short reason;
    - ``/goal_map/<method>/<object>``: the object's positions in that method's pairs;
    - ``/goal_map/teaching_goals``: every object's teaching positions (black),
      ``/goal_map/held_out_goal``: the held-out placement (orange),
      ``/goal_map/robot_base``, ``/goal_map/<method>/summary``."""
    from matplotlib import colormaps

    from evaluation.goal_map import colour_range, short_reason

    names = list(teaching)
    first, second = names[:2]
    done_all = frame["completed"].to_numpy(dtype=bool)
    grams_all = frame["grams"].to_numpy(dtype=float)

    low, high = colour_range(grams_all[done_all], False)
    for method, rows in frame.groupby("method", sort=False):
        done = rows["completed"].to_numpy(dtype=bool)
        a = np.column_stack([rows[f"{first}_x"], rows[f"{first}_y"], np.full(len(rows), POINT_HEIGHT_M)])
        b = np.column_stack([rows[f"{second}_x"], rows[f"{second}_y"], np.full(len(rows), POINT_HEIGHT_M)])
        strips = [np.array([p, q], dtype=float) for p, q in zip(a, b)]
        grams = rows["grams"].to_numpy(dtype=float)
        taught = rows["taught_together"].to_numpy(dtype=bool)
        if done.any():
            scaled = np.clip((grams[done] - low) / max(high - low, 1e-9), 0.0, 1.0)
            colors = (colormaps["viridis"](np.nan_to_num(scaled))[:, :3] * 255).astype(np.uint8)
            labels = [f"{g:.1f} g in the cup" + (", taught together" if t else "")
                      for g, t in zip(grams[done], taught[done])]
            rec.log(f"/goal_map/{method}/completed",
                    rr.LineStrips3D([s for s, ok in zip(strips, done) if ok], colors=colors, radii=0.003,
                                    labels=labels), static=True)
        if (~done).any():
            rec.log(f"/goal_map/{method}/not_completed",
                    rr.LineStrips3D([s for s, ok in zip(strips, done) if not ok], colors=[FAILED_COLOR],
                                    radii=0.0015,
                                    labels=[short_reason(r) for r in rows["reason"].to_numpy()[~done]]), static=True)
        for name, points in ((first, a), (second, b)):
            rec.log(f"/goal_map/{method}/{name}", rr.Points3D(np.unique(points, axis=0), colors=[(120, 120, 120)],
                                                              radii=0.006), static=True)
    every = [np.column_stack([np.asarray(teaching[name], dtype=float).reshape(-1, 2),
                              np.full(len(np.asarray(teaching[name]).reshape(-1, 2)), 2 * POINT_HEIGHT_M)])
             for name in names]
    labels = [f"teaching {name}" for name in names for _ in range(len(np.asarray(teaching[name]).reshape(-1, 2)))]
    rec.log("/goal_map/teaching_goals", rr.Points3D(np.vstack(every), colors=[(0, 0, 0)], radii=0.008,
                                                    labels=labels), static=True)
    held = [name for name in names if name in (held_out or {})]
    if held:
        rec.log("/goal_map/held_out_goal",
                rr.Points3D([[held_out[name][0], held_out[name][1], 2 * POINT_HEIGHT_M] for name in held],
                            colors=[(240, 140, 20)], radii=0.01, labels=[f"held-out {name}" for name in held]),
                static=True)
    _log_base_and_summaries(rec, frame, summary)


def _log_base_and_summaries(rec: rr.RecordingStream, frame, summary: list[str]) -> None:
    """The robot base's axes and each method's summary lines, for both maps."""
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
