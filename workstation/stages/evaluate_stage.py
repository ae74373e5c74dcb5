"""``klfd evaluate`` as a function: the learned skills and the demonstrations
replayed in the simulated world and measured (``evaluation``), the table
printed, the metrics, the goal map and the recording written."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from evaluation.goal_map import DEFAULT_MARGIN_M, DEFAULT_SPACING_M
from evaluation.pair_map import DEFAULT_PAIR_MARGIN_M, DEFAULT_PAIRS
from workstation.config_options import option


@dataclass(frozen=True)
class EvaluateConfig:
    """One session's evaluation (the goal map: ``map`` and its ``map_*`` fields)."""

    directory: Path = option(help="session directory (manifest.json, demos/, model/)", positional=True,
                             metavar="DIR")
    trials: int = option(10, always=True, help="trials per learned method")
    replays: int = option(3, always=True, help="replays of each demonstration at its own location")
    seed: int = option(0, always=True, help="base seed of every trial's beans")
    beans: int | None = option(None, help="beans per trial (default: the session's)")
    map: bool = option(False, help="also run each learned method once at every goal of a grid over the table "
                                   "(DIR/goal_map/: table, heat maps; the map in evaluate.rrd)")
    map_spacing: float | None = option(None, metavar="M",
                                       help=f"goal map grid spacing in metres (default {DEFAULT_SPACING_M:g})")
    methods: str | None = option(None, help="comma-separated methods: demos, klfd, klfd_paper, gmm_gmr, klfd_cup, "
                                            "klfd_task, gmm_task, klfd_cov (klfd's model reproduced "
                                            "covariance-aware, §4.3.1; default: demos, klfd, and the others but "
                                            "klfd_cov where "
                                            "their model files exist, as 'klfd learn' writes them: gmm_gmr for "
                                            "trajectory sessions; klfd_cup, klfd_task, gmm_task for sessions of "
                                            "several objects)")
    workers: int | None = option(None, help="local worker processes (default: cores)")
    dask: str | None = option(None, metavar="ADDRESS",
                              help="run trials on the Dask scheduler at ADDRESS instead of local processes")
    goal: tuple[str, ...] | None = option(None, metavar="X,Y", repeatable=True,
                                          help="held-out goal location in metres (default: from the session "
                                               "manifest); a session of several objects names each: --goal "
                                               "bowl=X,Y --goal cup=X,Y (each then faces the robot)")
    map_margin: float | None = option(None, metavar="M", help="goal map: how far beyond the teaching goals' hull, "
                                                              f"metres (default {DEFAULT_MARGIN_M:g}; for each "
                                                              "object of a session of several objects "
                                                              f"{DEFAULT_PAIR_MARGIN_M:g})")
    no_turn: bool = option(False, help="keep every learned skill as taught, at the held-out goal and in the map (no "
                                       "turn about the goal object where it is out of reach; evaluation.skill_turn)")
    map_pairs: int | None = option(None, metavar="N",
                                   help="goal map of a session of several objects: how many (bowl, cup) pairs of the "
                                        "objects' candidate positions (default "
                                        f"{DEFAULT_PAIRS}; evaluation.pair_map)")
    map_no_turn: bool = option(False, help="goal map: keep every skill as taught (no turn about the goal object "
                                           "where it is out of reach; evaluation.skill_turn)")
    no_recording: bool = option(False, help="do not write evaluate.rrd")
    quiet: bool = option(False, help="no progress bar")


def _parse_goal(goals):
    """``--goal`` values: None, (x, y) for one ``X,Y``, or {name: (x, y)} for
    ``NAME=X,Y`` given once per object; one-line errors naming ``--goal``."""
    if goals is None:
        return None
    from klfd.errors import UserError

    if isinstance(goals, str):
        goals = (goals,)

    def point(text: str, what: str):
        try:
            x, y = (float(part) for part in text.split(","))
        except ValueError:
            raise UserError(f"--goal: expected {what} in metres (e.g. 0.62,-0.25), got {text!r}") from None
        return (x, y)

    named = [text for text in goals if "=" in text]
    if not named:
        if len(goals) != 1:
            raise UserError(f"--goal: one X,Y for a session of one object (or NAME=X,Y per object), "
                            f"got {len(goals)}: {', '.join(goals)}"[:300])
        return point(goals[0], "X,Y")
    if len(named) != len(goals):
        raise UserError(f"--goal: either one X,Y or NAME=X,Y for every object, got {', '.join(goals)}"[:300])
    out = {}
    for text in goals:
        name, _, value = text.partition("=")
        name = name.strip()
        if name in out:
            raise UserError(f"--goal: {name} given twice")
        out[name] = point(value, f"{name}=X,Y")
    return out


def evaluate_main(config: EvaluateConfig) -> int:
    """Evaluate ``config``'s session and print the table; returns the exit
    code (0 when some trial completed, else 1).

    The outputs are written whole into a staging folder first; only then are
    the results of an earlier evaluation moved into DIR/earlier/N/ and the
    new ones swapped in (``recorder.files.earlier_results``), one learn or
    evaluate per directory at a time (``recorder.files.results_lock``). A
    held-out goal the arm cannot reach is refused before any trial runs."""
    from klfd.errors import UserError
    from recorder.files.results_lock import results_lock

    directory = Path(config.directory)
    if not directory.is_dir():
        what = "a file" if directory.exists() else "not found"
        raise UserError(f"{directory}: not a directory ({what}); expected a session directory "
                        "(manifest.json, demos/, model/)")
    with results_lock(directory, "klfd evaluate"):
        return _evaluate(config)


def _evaluate(config: EvaluateConfig) -> int:
    import time

    import numpy as np

    from evaluation.executors import run_trials
    from evaluation.metrics_table import metrics_frame
    from evaluation.session_plan import default_methods, held_out_problem, parse_methods, plan_session
    from klfd.errors import UserError
    from recorder.files.earlier_results import describe_kept, staged_results
    from recorder.files.result_names import EVALUATE_OUTPUTS

    methods = parse_methods(config.methods) if config.methods else default_methods(config.directory)
    if config.beans is not None and config.beans < 0:
        raise UserError(f"--beans: expected a non-negative number, got {config.beans}")
    started = time.perf_counter()
    plan = plan_session(config.directory, methods, trials=config.trials, replays=config.replays, n_beans=config.beans,
                        base_seed=config.seed, goal_xy=_parse_goal(config.goal),
                        turn_skills=not config.no_turn)
    problem = held_out_problem(plan)
    if problem:
        where = (f"--goal {' --goal '.join(config.goal)}" if config.goal is not None
                 else "the session's held-out goal ('evaluation_goal')")
        raise UserError(f"{where}: {problem}; nothing was run or moved")
    held_out = (f"({plan.held_out_xy[0]:.3f}, {plan.held_out_xy[1]:.3f})" if plan.held_out_objects is None else
                ", ".join(f"{name} ({x:.3f}, {y:.3f}) yaw {np.degrees(yaw):.1f}°"
                          for name, (x, y, yaw) in plan.held_out_objects.items()))
    print(f"klfd evaluate: {plan.skill}, {len(plan.specs)} trials ({', '.join(methods)}), held-out goal "
          f"{held_out}, {plan.n_beans} beans", file=sys.stderr)
    from evaluation.session_plan import followed_summary

    for record in plan.frame_weights:
        print(f"klfd evaluate: {followed_summary(record)}", file=sys.stderr)
    goal_map = _plan_map(config, plan)
    specs = plan.specs + (goal_map.specs if goal_map else [])
    results = run_trials(specs, workers=config.workers, dask_address=config.dask, progress=not config.quiet)
    if goal_map:
        from evaluation.goal_map import is_map_location
        from evaluation.pair_map import is_pair_location

        def on_map(result) -> bool:
            return is_map_location(result.row["location"]) or is_pair_location(result.row["location"])

        map_results = [r for r in results if on_map(r)]
        results = [r for r in results if not on_map(r)]
    frame = metrics_frame([r.row for r in results])
    with staged_results(plan.directory, "evaluate", EVALUATE_OUTPUTS) as staging:
        _write_outputs(config, plan, frame, results, goal_map, map_results if goal_map else None, staging.path,
                       started)
    kept = describe_kept(plan.directory, staging.kept)
    if kept:
        print(f"klfd evaluate: {kept}", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in staging.written), file=sys.stderr)
    return 0 if frame["completed"].any() else 1


def _write_outputs(config, plan, frame, results, goal_map, map_results, out, started) -> None:
    """Print the table and write every output of the evaluation into ``out`` (the staging folder)."""
    import time

    from evaluation.metrics_table import format_table, turned_lines, write_metrics

    write_metrics(frame, out)
    if plan.frame_weights:
        from evaluation.session_plan import write_frame_weights

        write_frame_weights(plan.frame_weights, out)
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
        demos = frame[(frame["method"] == "demos") & frame["completed"]]
        demonstration_mean = float(demos["grams"].mean()) if len(demos) else None
        recorded_map, _ = _write_map(goal_map, map_results, out, time.perf_counter() - started, demonstration_mean)
    if not config.no_recording:
        from recorder.world.assets import robot_urdf_path
        from recorder.world.world import WorldConfig
        from viewer_blueprints.evaluate_log import write_evaluation_recording

        urdf = robot_urdf_path(WorldConfig(skill=plan.skill).tool)
        write_evaluation_recording(out / "evaluate.rrd", [r.row for r in results], [r.series for r in results],
                                   str(urdf), goal_map=recorded_map, frame_weights=plan.frame_weights)


def _plan_map(config, plan):
    """The goal map's trials (``--map``), one per learned method and goal (a
    session of several objects: per learned method and pair of placements,
    :func:`_plan_pair_map`), or None."""
    from evaluation.trials import METHODS
    from klfd.errors import UserError

    if not config.map:
        if (config.map_spacing is not None or config.map_margin is not None or config.map_no_turn
                or config.map_pairs is not None):
            raise UserError("--map-spacing, --map-margin, --map-pairs and --map-no-turn: only with --map")
        return None
    from evaluation.goal_map import DEFAULT_MARGIN_M, DEFAULT_SPACING_M, plan_goal_map, session_teaching_goals

    templates = {}
    for spec in plan.specs:
        if spec.method != "demos" and spec.method not in templates:
            templates[spec.method] = spec
    if not templates:
        raise UserError("--map: maps the learned methods; --methods names none of "
                        + ", ".join(m for m in METHODS if m != "demos"))
    if plan.held_out_objects is not None:
        return _plan_pair_map(config, plan, list(templates.values()))
    if config.map_pairs is not None:
        raise UserError(f"--map-pairs: only for a session of several objects, not {plan.skill}")
    spacing = DEFAULT_SPACING_M if config.map_spacing is None else config.map_spacing
    margin = DEFAULT_MARGIN_M if config.map_margin is None else config.map_margin
    turn = not (config.map_no_turn or config.no_turn)
    goal_map = plan_goal_map(list(templates.values()), session_teaching_goals(plan.directory), plan.held_out_xy,
                             spacing_m=spacing, margin_m=margin, base_seed=config.seed, turn_skills=turn)
    print(f"klfd evaluate: goal map, {len(goal_map.goals)} goals ({spacing * 100:g} cm grid, teaching goals' hull "
          f"+ {margin * 100:g} cm) x {', '.join(goal_map.methods)}"
          + (", skills turned about the goal object where out of reach as taught" if turn else ""),
          file=sys.stderr)
    return goal_map


def _plan_pair_map(config, plan, templates):
    """The pair map's trials (``evaluation.pair_map``) of a session of several objects."""
    from evaluation.goal_map import DEFAULT_SPACING_M
    from evaluation.pair_map import DEFAULT_PAIR_MARGIN_M, DEFAULT_PAIRS, plan_pair_map
    from evaluation.session_plan import session_facts

    turn = not (config.map_no_turn or config.no_turn)
    spacing = DEFAULT_SPACING_M if config.map_spacing is None else config.map_spacing
    margin = DEFAULT_PAIR_MARGIN_M if config.map_margin is None else config.map_margin
    pairs = DEFAULT_PAIRS if config.map_pairs is None else config.map_pairs
    session = session_facts(plan.directory)
    pair_map = plan_pair_map(templates, plan.directory, session.get("teaching_placements"), plan.held_out_objects,
                             spacing_m=spacing, margin_m=margin, n_pairs=pairs, base_seed=config.seed,
                             turn_skills=turn)
    counts = ", ".join(f"{len(pair_map.candidates[name])} {name} positions" for name in pair_map.names)
    untaught = sum(not flag for flag in pair_map.taught)
    print(f"klfd evaluate: goal map, {pair_map.n_pairs} pairs ({untaught} not taught together) of {counts} "
          f"({spacing * 100:g} cm grid, each object's teaching positions' hull + {margin * 100:g} cm) x "
          f"{', '.join(pair_map.methods)}"
          + (", skills turned about their objects where out of reach as placed" if turn else ""), file=sys.stderr)
    return pair_map


def _write_map(goal_map, map_results, directory, seconds, demonstration_mean=None):
    """Write DIR/goal_map/ and print its summary; returns (the map for evaluate.rrd, paths written)."""
    from evaluation.goal_map import goal_map_frame, summary_lines
    from evaluation.pair_map import PairMapPlan, pair_map_frame, pair_summary_lines
    from workstation.goal_map_outputs import write_goal_map_outputs

    pairs = isinstance(goal_map, PairMapPlan)
    if pairs:
        frame = pair_map_frame(goal_map, [r.row for r in map_results])
        summary = pair_summary_lines(frame, demonstration_mean)
    else:
        frame = goal_map_frame(goal_map, [r.row for r in map_results])
        summary = summary_lines(frame, goal_map.skill)
    timings = [r.timings for r in map_results if r.timings]
    if timings:
        summary.append("per map trial: " + ", ".join(
            f"{key} {sum(t.get(key, 0.0) for t in timings) / len(timings):.2f} s" for key in ("wall", "cpu")))
    for line in summary:
        print(f"klfd evaluate: goal map: {line}", file=sys.stderr)
    paths = write_goal_map_outputs(directory, goal_map, frame, summary, seconds)
    if pairs:
        recorded = dict(frame=frame, skill=goal_map.skill, teaching_goals=goal_map.teaching,
                        held_out_xy=goal_map.held_out, spacing_m=goal_map.spacing_m, summary=summary)
    else:
        recorded = dict(frame=frame, skill=goal_map.skill, teaching_goals=goal_map.teaching_goals,
                        held_out_xy=goal_map.held_out_xy, spacing_m=goal_map.spacing_m, summary=summary)
    return recorded, paths
