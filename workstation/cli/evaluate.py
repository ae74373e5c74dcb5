"""Replay learned skills (and the demonstrations) in the simulated world and measure them.

Per method the skill, a tool-pose trajectory in the object frame, is placed at
the held-out goal location, turned into joint targets by iterative inverse
kinematics and executed under computed-torque control (§6.2.2). Where the
arm cannot do a learned skill as taught there, it is turned about the goal
object's vertical axis as far as the object allows, by the goal map's rule
(``evaluation.skill_turn``; ``--no-turn`` keeps it as taught; the turn is
``skill_turn_deg`` in metrics.csv). The
demonstrations are replayed at their own teaching locations, three times
each (the paper's 18-sample reference row). Every trial resets the beans
with its own seed. Writes DIR/metrics.csv, DIR/metrics.parquet and
DIR/evaluate.rrd (+ .rbl), and prints a table like the paper's Table 1.
Results of an earlier evaluation are moved into DIR/earlier/N/ first.

``--map`` also runs the learned methods once at every goal of a grid over the
table (``evaluation.goal_map``; where a skill is out of reach as taught it is
turned about the goal object as far as the object allows,
``evaluation.skill_turn``, ``--map-no-turn`` keeps it as taught): DIR/goal_map/ (table, one heat map PNG per
method, summary) and the map's points and views in DIR/evaluate.rrd.
"""

from __future__ import annotations

import sys

HELP = "replay learned skills at a held-out goal and measure them"

EVALUATE_OUTPUTS = ("metrics.csv", "metrics.parquet", "evaluate.rrd", "evaluate.rbl", "evaluate.*.rbl", "goal_map/*")
"""Files ``klfd evaluate`` writes; earlier ones are kept in DIR/earlier/N/ (recorder.files.earlier_results)."""

EXAMPLES = """examples:
  klfd evaluate runs/scoop                       # demos x3, klfd and gmm_gmr x10, all cores
  klfd evaluate runs/scoop --trials 3 --beans 150 --workers 2
  klfd evaluate runs/pour --methods klfd,gmm_gmr --goal 0.62,-0.25
  klfd evaluate runs/scoop --dask tcp://127.0.0.1:8786   # trials on a Dask cluster
  klfd evaluate runs/place --methods klfd --trials 1 --map   # + a goal map: 5 cm grid, teaching hull + 10 cm
"""


def configure(parser) -> None:
    from evaluation.goal_map import DEFAULT_MARGIN_M, DEFAULT_SPACING_M

    parser.add_argument("directory", metavar="DIR", help="session directory (manifest.json, demos/, model/)")
    parser.add_argument("--trials", type=int, default=10, help="trials per learned method (default 10)")
    parser.add_argument("--methods", default=None,
                        help="comma-separated methods: demos, klfd, klfd_paper, gmm_gmr (default: demos, klfd, and klfd_paper and gmm_gmr "
                             "when DIR/model/gmm_gmr.json exists, as 'klfd learn' writes it for trajectory sessions)")
    parser.add_argument("--replays", type=int, default=3,
                        help="replays of each demonstration at its own location (default 3)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    parser.add_argument("--dask", metavar="ADDRESS", default=None,
                        help="run trials on the Dask scheduler at ADDRESS instead of local processes")
    parser.add_argument("--beans", type=int, default=None, help="beans per trial (default: the session's)")
    parser.add_argument("--seed", type=int, default=0, help="base seed of every trial's beans (default 0)")
    parser.add_argument("--goal", default=None, metavar="X,Y",
                        help="held-out goal location in metres (default: from the session manifest)")
    parser.add_argument("--map", action="store_true",
                        help="also run each learned method once at every goal of a grid over the table "
                             "(DIR/goal_map/: table, heat maps; the map in evaluate.rrd)")
    parser.add_argument("--map-spacing", type=float, default=None, metavar="M",
                        help=f"goal map grid spacing in metres (default {DEFAULT_SPACING_M:g})")
    parser.add_argument("--map-margin", type=float, default=None, metavar="M",
                        help=f"goal map: how far beyond the teaching goals' hull, metres (default {DEFAULT_MARGIN_M:g})")
    parser.add_argument("--no-turn", action="store_true",
                        help="keep every learned skill as taught, at the held-out goal and in the map (no turn about "
                             "the goal object where it is out of reach; evaluation.skill_turn)")
    parser.add_argument("--map-no-turn", action="store_true",
                        help="goal map: keep every skill as taught (no turn about the goal object where it is out of "
                             "reach; evaluation.skill_turn)")
    parser.add_argument("--no-recording", action="store_true", help="do not write evaluate.rrd")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _parse_goal(text):
    if text is None:
        return None
    from klfd.errors import UserError

    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise UserError(f"--goal: expected X,Y in metres (e.g. 0.62,-0.25), got {text!r}") from None
    return (x, y)


def run(args) -> int:
    import sys
    import time

    from evaluation.executors import run_trials
    from evaluation.report import format_table, metrics_frame, turned_lines, write_metrics
    from evaluation.session_plan import default_methods, parse_methods, plan_session
    from klfd.errors import UserError
    from recorder.files.earlier_results import describe_kept, keep_earlier

    methods = parse_methods(args.methods) if args.methods else default_methods(args.directory)
    if args.beans is not None and args.beans < 0:
        raise UserError(f"--beans: expected a non-negative number, got {args.beans}")
    started = time.perf_counter()
    plan = plan_session(args.directory, methods, trials=args.trials, replays=args.replays, n_beans=args.beans,
                        base_seed=args.seed, goal_xy=_parse_goal(args.goal), turn_skills=not args.no_turn)
    print(f"klfd evaluate: {plan.skill}, {len(plan.specs)} trials ({', '.join(methods)}), held-out goal "
          f"({plan.held_out_xy[0]:.3f}, {plan.held_out_xy[1]:.3f}), {plan.n_beans} beans", file=sys.stderr)
    goal_map = _plan_map(args, plan)
    specs = plan.specs + (goal_map.specs if goal_map else [])
    results = run_trials(specs, workers=args.workers, dask_address=args.dask, progress=not args.quiet)
    if goal_map:
        from evaluation.goal_map import is_map_location

        map_results = [r for r in results if is_map_location(r.row["location"])]
        results = [r for r in results if not is_map_location(r.row["location"])]
    frame = metrics_frame([r.row for r in results])
    kept = describe_kept(plan.directory, keep_earlier(plan.directory, EVALUATE_OUTPUTS))
    if kept:
        print(f"klfd evaluate: {kept}", file=sys.stderr)
    written = list(write_metrics(frame, plan.directory))
    print(format_table(frame))
    for _, row in frame[~frame["completed"]].iterrows():
        print(f"klfd evaluate: not completed: {row['method']} at {row['location']} trial {row['trial']}: "
              f"{row['reason']}", file=sys.stderr)
    for line in turned_lines(frame):
        print(f"klfd evaluate: {line}", file=sys.stderr)
    timings = [r.timings for r in results if r.timings]
    if timings:
        parts = {key: sum(t.get(key, 0.0) for t in timings) / len(timings)
                 for key in ("wall", "cpu", "world", "ik", "physics", "control")}
        print("mean seconds per trial: " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
              + f"; evaluation {time.perf_counter() - started:.1f} s", file=sys.stderr)
    recorded_map = None
    if goal_map:
        recorded_map, paths = _write_map(goal_map, map_results, plan.directory, time.perf_counter() - started)
        written.extend(paths)
    if not args.no_recording:
        from recorder.world.assets import robot_urdf_path
        from recorder.world.world import WorldConfig
        from viewer_blueprints.evaluate_log import write_evaluation_recording

        urdf = robot_urdf_path(WorldConfig(skill=plan.skill).tool)
        written.append(write_evaluation_recording(plan.directory / "evaluate.rrd", [r.row for r in results],
                                                  [r.series for r in results], str(urdf), goal_map=recorded_map))
    print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    return 0 if frame["completed"].any() else 1


def _plan_map(args, plan):
    """The goal map's trials (``--map``), one per learned method and goal, or None."""
    from klfd.errors import UserError

    if not args.map:
        if args.map_spacing is not None or args.map_margin is not None or args.map_no_turn:
            raise UserError("--map-spacing, --map-margin and --map-no-turn: only with --map")
        return None
    from evaluation.goal_map import DEFAULT_MARGIN_M, DEFAULT_SPACING_M, plan_goal_map, session_teaching_goals

    templates = {}
    for spec in plan.specs:
        if spec.method != "demos" and spec.method not in templates:
            templates[spec.method] = spec
    if not templates:
        raise UserError("--map: maps the learned methods; --methods names none of klfd, gmm_gmr")
    spacing = DEFAULT_SPACING_M if args.map_spacing is None else args.map_spacing
    margin = DEFAULT_MARGIN_M if args.map_margin is None else args.map_margin
    turn = not (args.map_no_turn or args.no_turn)
    goal_map = plan_goal_map(list(templates.values()), session_teaching_goals(plan.directory), plan.held_out_xy,
                             spacing_m=spacing, margin_m=margin, base_seed=args.seed, turn_skills=turn)
    print(f"klfd evaluate: goal map, {len(goal_map.goals)} goals ({spacing * 100:g} cm grid, teaching goals' hull "
          f"+ {margin * 100:g} cm) x {', '.join(goal_map.methods)}"
          + (", skills turned about the goal object where out of reach as taught" if turn else ""),
          file=sys.stderr)
    return goal_map


def _write_map(goal_map, map_results, directory, seconds):
    """Write DIR/goal_map/ and print its summary; returns (the map for evaluate.rrd, paths written)."""
    from evaluation.goal_map import goal_map_frame, summary_lines
    from workstation.goal_map_outputs import write_goal_map_outputs

    frame = goal_map_frame(goal_map, [r.row for r in map_results])
    summary = summary_lines(frame, goal_map.skill)
    timings = [r.timings for r in map_results if r.timings]
    if timings:
        summary.append("per map trial: " + ", ".join(
            f"{key} {sum(t.get(key, 0.0) for t in timings) / len(timings):.2f} s" for key in ("wall", "cpu")))
    for line in summary:
        print(f"klfd evaluate: goal map: {line}", file=sys.stderr)
    paths = write_goal_map_outputs(directory, goal_map, frame, summary, seconds)
    recorded = dict(frame=frame, skill=goal_map.skill, teaching_goals=goal_map.teaching_goals,
                    held_out_xy=goal_map.held_out_xy, spacing_m=goal_map.spacing_m, summary=summary)
    return recorded, paths
