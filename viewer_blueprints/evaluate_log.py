"""``DIR/evaluate.rrd``: every evaluation trial, played back one after another.

Timelines:

- ``trial`` (sequence): the trial's row number in ``metrics.csv``;
- ``sim_time`` (duration): an evaluation clock on which the trials follow
  one another (trial k starts ``GAP_S`` after trial k−1 ended), so scrubbing
  it replays the whole evaluation.

Entities (base frame = the recording's root, metres):

- the robot (URDF, static) and its joints over ``sim_time``
  (:class:`viewer_blueprints.robot_model.RobotModel`);
- ``/beans/grams_in_spoon``, ``/beans/grams_in_cup``: grams over ``sim_time``;
- ``/world/beans``: bean positions over ``sim_time`` (a few frames a second)
  and at the end of each trial (also on ``trial``);
- ``/world/tool``: the tool position over ``sim_time``; ``/world/planned_path``
  (the skill placed at the goal) and ``/world/object_frame`` (the goal
  object's frame) per trial, on both timelines;
- ``/outcome/<skill>/<method>``: each trial's measure (grams, or mm for
  placing) and ``/tracking_error_mm/<method>``, on both timelines;
- ``/trials``: one text line per trial (method, location, seed, result, reason);
- with the task-parameterised SPD (``klfd_task``, a skill of several
  objects): ``/world/knots/<method>``, its reproduction's knots (the fused
  cluster means, base frame) coloured by the frame of the largest position
  weight (:data:`FRAME_COLORS`: base grey, bowl blue, cup red), labelled
  "cluster frame", during that method's trials (cleared in the others); and
  ``/frame_weights/<method>/position/<frame>`` and ``.../orientation/<frame>``,
  bar charts of each frame's weight per cluster (bar k of frame j at
  k + (j − (F − 1) / 2) · 0.8 / F, one group per cluster, clusters from 1),
  in a "Frame weights" tab and in the ``frame_weights`` view's blueprint
  (``evaluate.frame_weights.rbl``, ``klfd view evaluate.rrd --view
  frame_weights``); both on the ``trial`` timeline of that method's trials;
- with a goal map (``klfd evaluate --map``): ``/goal_map/...``
  (:mod:`viewer_blueprints.goal_map_log`), in a "Goal map" tab and in the
  ``goal_map`` view's blueprint (``evaluate.goal_map.rbl``).

Everything over time is sent as columns; the blueprint shows the 3D scene,
beans over time, outcomes per trial and the trial log.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from viewer_blueprints.goal_map_log import goal_map_views, log_goal_map
from viewer_blueprints.recording_files import (
    finish,
    new_recording,
    partial_path,
    save_blueprints,
    session_application_id,
)
from viewer_blueprints.robot_model import RobotModel

GAP_S = 0.5
"""Seconds of evaluation clock between two trials."""
METHOD_COLORS = {"demos": (150, 150, 150), "klfd": (230, 120, 30), "klfd_paper": (200, 60, 160),
                 "gmm_gmr": (40, 120, 220), "klfd_cup": (220, 180, 30), "klfd_task": (30, 170, 120),
                 "gmm_task": (110, 70, 200)}
FRAME_COLORS = {"base": (140, 140, 140), "bowl": (40, 110, 230), "cup": (220, 40, 40)}
"""Colour of each task frame in the frame weights and the knots; another frame gets :data:`OTHER_FRAME_COLOR`."""
OTHER_FRAME_COLOR = (40, 180, 60)


def evaluation_blueprint(robot: RobotModel | None = None, map_methods=(), weight_methods=()) -> rrb.Blueprint:
    """3D scene + beans over time + outcome per trial + trial log; ``sim_time``
    selected. With ``map_methods``, a tab holds the goal map's views
    (``viewer_blueprints.goal_map_log``); with ``weight_methods``, a tab
    holds each method's frame weights per cluster (position, orientation)."""
    hidden = [f"- {robot.collision_paths}"] if robot is not None else []
    scene = rrb.Spatial3DView(name="Robot and beans", origin="/", contents=["/**"] + hidden +
                              ["- /beans/**", "- /outcome/**", "- /tracking_error_mm/**", "- /trials",
                               "- /goal_map/**", "- /frame_weights/**"])
    beans = rrb.TimeSeriesView(name="Beans over time (g)", origin="/beans")
    outcome = rrb.TimeSeriesView(name="Outcome per trial", origin="/outcome")
    tracking = rrb.TimeSeriesView(name="Tracking error (mm)", origin="/tracking_error_mm")
    log = rrb.TextLogView(name="Trials", origin="/trials")
    trials = rrb.Horizontal(scene, rrb.Vertical(beans, outcome, tracking, log), column_shares=[3, 2], name="Trials")
    tabs = []
    if map_methods:
        tabs.append(rrb.Horizontal(*goal_map_views(map_methods), name="Goal map"))
    if weight_methods:
        tabs.append(rrb.Vertical(*frame_weight_views(weight_methods), name="Frame weights"))
    if tabs:
        trials = rrb.Tabs(trials, *tabs)
    return rrb.Blueprint(
        trials,
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


def frame_weight_views(methods) -> list:
    """A bar chart per method and part (position, orientation) of the frame weights per cluster."""
    return [rrb.BarChartView(name=f"{method}: frame weight per cluster ({part})",
                             origin=f"/frame_weights/{method}/{part}")
            for method in methods for part in ("position", "orientation")]


def _columns(rec, entity: str, trial: int, times: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(entity, indexes=[rr.TimeColumn("trial", sequence=np.full(len(times), trial)),
                                      rr.TimeColumn("sim_time", duration=times)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))


def _frame_color(name: str) -> tuple:
    return FRAME_COLORS.get(name, OTHER_FRAME_COLOR)


def log_frame_weights(rec, record) -> None:
    """One placement's frame weights and knots (module docstring) at the current time.

    ``record``: ``evaluation.session_plan.FrameWeights`` (method, location,
    reproduction with ``position_weights``, ``orientation_weights`` (K, F),
    ``frame_names`` and the fused ``spd``, means (K, 7) in the base frame, m)."""
    reproduction = record.reproduction
    names = list(reproduction.frame_names)
    followed = record.followed()
    knots = np.asarray(reproduction.spd.means, dtype=float)[:, :3]
    rec.log(f"/world/knots/{record.method}",
            rr.Points3D(knots, colors=[_frame_color(name) for name in followed], radii=[0.008],
                        labels=[f"{k} {name}" for k, name in enumerate(followed, start=1)]))
    K, F = reproduction.position_weights.shape
    width = 0.8 / F
    clusters = np.arange(1, K + 1, dtype=float)
    for part, weights in (("position", reproduction.position_weights),
                          ("orientation", reproduction.orientation_weights)):
        for j, name in enumerate(names):
            rec.log(f"/frame_weights/{record.method}/{part}/{name}",
                    rr.BarChart(np.asarray(weights[:, j], dtype=float), color=_frame_color(name),
                                abscissa=clusters + (j - (F - 1) / 2) * width, widths=np.full(K, width)))


def write_evaluation_recording(path, rows: list[dict], series: list[dict], urdf_path: str | None = None,
                               joint_names=None, goal_map: dict | None = None, frame_weights=()) -> Path:
    """Write ``path`` (an ``.rrd``) and its blueprint from trial rows and series.

    Parameters
    ----------
    rows : list of dict
        Table rows (``evaluation.metrics_table.COLUMNS``), in table order.
    series : list of dict
        Per row, :class:`evaluation.trials.TrialResult.series` ("t" (k,) s,
        "q" (k, 7) rad, "grams_in_spoon"/"grams_in_cup" (k,), "bean_positions"
        (N, 3) m, "goal_xy" (2,)); empty for trials that did not run.
    urdf_path : str, optional
        The world's arm + tool URDF; without it no robot is drawn.
    goal_map : dict, optional
        Keyword arguments of :func:`viewer_blueprints.goal_map_log.log_goal_map`
        (``frame``, ``skill``, ``teaching_goals``, ``held_out_xy``,
        ``spacing_m``, ``summary``): the map is logged and gets its tab and
        its own blueprint ``evaluate.goal_map.rbl``. Map trials are not
        played back (their rows are in the map's table).
    frame_weights : sequence of evaluation.session_plan.FrameWeights
        Per (method, location) of the task-parameterised SPD: logged with
        that method's trials at that location (:func:`log_frame_weights`).
    """
    path = Path(path)
    app = session_application_id("evaluate", path.parent)
    rec = new_recording("evaluate", app_id=app)
    temporary = partial_path(path)
    robot = RobotModel(urdf_path, joint_names) if urdf_path else None
    map_methods = list(dict.fromkeys(goal_map["frame"]["method"])) if goal_map else []
    weights = {(record.method, record.location): record for record in frame_weights}
    blueprint = evaluation_blueprint(robot, map_methods, list(dict.fromkeys(r.method for r in frame_weights)))
    rec.save(str(temporary), default_blueprint=blueprint)
    if robot is not None:
        robot.log_static(rec)
    for method, color in METHOD_COLORS.items():
        rec.log(f"/tracking_error_mm/{method}", rr.SeriesLines(colors=[color], names=[method]), static=True)
    rec.log("/world/beans", rr.Points3D.from_fields(radii=[0.005], colors=[(110, 70, 40)]), static=True)
    rec.log("/world/goal", rr.Points3D.from_fields(radii=[0.01], colors=[(220, 30, 30)]), static=True)
    rec.log("/world/tool", rr.Points3D.from_fields(radii=[0.006], colors=[(250, 170, 40)]), static=True)
    rec.log("/world/planned_path", rr.LineStrips3D.from_fields(colors=[(40, 200, 90)], radii=[0.002]), static=True)
    skills = {row["skill"] for row in rows}
    for skill in skills:
        for method, color in METHOD_COLORS.items():
            rec.log(f"/outcome/{skill}/{method}", rr.SeriesPoints(colors=[color], names=[f"{skill} {method}"],
                                                                   markers=["circle"], marker_sizes=[4.0]),
                    static=True)
    offset = 0.0
    shown = set()  # methods whose knots are drawn
    for number, (row, data) in enumerate(zip(rows, series)):
        end = offset
        rec.set_time("trial", sequence=number)
        rec.set_time("sim_time", duration=offset)
        record = weights.get((row["method"], row["location"]))
        for method in sorted(shown - ({record.method} if record is not None else set())):
            rec.log(f"/world/knots/{method}", rr.Clear(recursive=False))
        shown = set() if record is None else {record.method}
        if record is not None:
            log_frame_weights(rec, record)
        if data:
            t = offset + np.asarray(data["t"], dtype=float)
            end = float(t[-1])
            if robot is not None and len(t):
                robot.log_joint_positions(rec, rr.TimeColumn("sim_time", duration=t), data["q"])
            _columns(rec, "/beans/grams_in_spoon", number, t, data["grams_in_spoon"])
            _columns(rec, "/beans/grams_in_cup", number, t, data["grams_in_cup"])
            rec.send_columns("/world/tool", indexes=[rr.TimeColumn("sim_time", duration=t)],
                             columns=rr.Points3D.columns(positions=np.asarray(data["tool_position"])))
            rec.set_time("trial", sequence=number)
            for bean_t, frame in zip(data["bean_t"], data["bean_frames"]):
                rec.set_time("sim_time", duration=offset + float(bean_t))
                rec.log("/world/beans", rr.Points3D(frame))
            rec.set_time("sim_time", duration=offset)
            rec.log("/world/planned_path", rr.LineStrips3D([np.asarray(data["planned_path"])]))
            frame = np.asarray(data["object_frame"], dtype=float)
            rec.log("/world/object_frame", rr.Transform3D(translation=frame[:3], quaternion=frame[3:]),
                    rr.TransformAxes3D(0.05))
        rec.set_time("trial", sequence=number)
        rec.set_time("sim_time", duration=end)
        if data:
            rec.log("/world/beans", rr.Points3D(np.asarray(data["bean_positions"])))
            goal = np.asarray(data["goal_xy"], dtype=float)
            rec.log("/world/goal", rr.Points3D([[goal[0], goal[1], 0.0]], labels=[row["location"]]))
        measure = row["placement_error_m"] * 1000 if row["skill"] == "place" else row["grams"]
        if np.isfinite(measure):
            rec.log(f"/outcome/{row['skill']}/{row['method']}", rr.Scalars([measure]))
        if np.isfinite(row["tracking_error_m"]):
            rec.log(f"/tracking_error_mm/{row['method']}", rr.Scalars([row["tracking_error_m"] * 1000]))
        unit = "mm" if row["skill"] == "place" else "g"
        text = (f"trial {number}: {row['skill']} {row['method']} at {row['location']} #{row['trial']} "
                f"seed {row['seed']}: {measure:.1f} {unit}, tracking {row['tracking_error_m'] * 1000:.2f} mm"
                + ("" if row["completed"] else f" — not completed: {row['reason']}"))
        rec.log("/trials", rr.TextLog(text, level="INFO" if row["completed"] else "WARN"))
        offset = end + GAP_S
    views = {}
    if goal_map:
        log_goal_map(rec, **goal_map)
        views["goal_map"] = rrb.Blueprint(rrb.Horizontal(*goal_map_views(map_methods)), collapse_panels=True)
    if frame_weights:
        views["frame_weights"] = rrb.Blueprint(rrb.Vertical(*frame_weight_views(list(dict.fromkeys(
            r.method for r in frame_weights)))), rrb.TimePanel(timeline="trial"), collapse_panels=True)
    finish(rec, temporary, path)
    save_blueprints(path, app, blueprint, views)
    return path
