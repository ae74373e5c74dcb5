"""The generalisation maps' section of the run report, beside Table 1.

Per skill with a map (``DIR/<skill>/goal_map/``, written by ``klfd evaluate
--map``): the summary line per method, the targets within 5 cm of the
teaching goals' hull (every goal completes; grams at least 0.9× the
demonstrations' mean from ``metrics.csv``, or placement within 1 cm), the
goals that did not complete with their reasons, and one heat map per method.
A skill of several objects (``evaluation.pair_map``): its summary and targets
over (bowl, cup) pairs, the figure with a panel per method, and a table of the
grams in the cup per pair and method.
"""

from __future__ import annotations

from pathlib import Path


def _pair_blocks(run_dir: Path, directory: Path, frame, skill: str, demonstration_mean) -> list:
    """The pair map of a skill of several objects (``evaluation.pair_map``): its
    targets, its figure and a table per pair of the grams in the cup per method."""
    from evaluation.goal_map import short_reason
    from evaluation.pair_map import pair_target_lines
    from workstation.goal_map_outputs import PAIR_FIGURE

    names = [c[: -len("_hull_distance_m")] for c in frame.columns if c.endswith("_hull_distance_m")]
    blocks = [("p", "Targets: " + "; ".join(pair_target_lines(frame, demonstration_mean)) + ".")]
    image = directory / PAIR_FIGURE
    if image.is_file():
        blocks.append(("image", image.relative_to(run_dir).as_posix(), f"{skill}: (bowl, cup) pairs per method"))
    methods = list(dict.fromkeys(frame["method"]))
    keys = [f"{name}_{axis}" for name in names for axis in ("x", "y")]
    rows = []
    for key, group in frame.groupby(keys, sort=False):
        by_method = {row.method: row for row in group.itertuples()}
        first = group.iloc[0]
        cells = [" ".join(f"{name} ({first[f'{name}_x']:.3f}, {first[f'{name}_y']:.3f})" for name in names),
                 "yes" if first["taught_together"] else "no"]
        for method in methods:
            row = by_method.get(method)
            if row is None:
                cells.append("—")
            elif row.completed:
                turned = ", ".join(f"{name} {getattr(row, f'{name}_turn_deg'):+.0f}°" for name in names
                                   if getattr(row, f"{name}_turn_deg", 0.0) not in (0.0, None))
                cells.append(f"{row.grams:.1f} ({row.grams_scooped:.1f})" + (f", turned: {turned}" if turned else ""))
            else:
                cells.append(f"not completed: {short_reason(row.reason)}")
        rows.append(cells)
    blocks.append(("table", ["placement (m)", "taught together"]
                   + [f"{method}: g in the cup (scooped)" for method in methods], rows))
    return blocks


def goal_map_section(run_dir: Path, skills) -> list:
    """Report blocks (see ``workstation.run_report``); empty if no skill has a map."""
    import pandas as pd

    from evaluation.goal_map import target_lines
    from evaluation.metrics_table import read_metrics
    from evaluation.pair_map import is_pair_frame
    from workstation.goal_map_outputs import MAP_DIRECTORY, TABLE_NAME

    blocks = []
    for skill in skills:
        directory = run_dir / skill / MAP_DIRECTORY
        table = directory / f"{TABLE_NAME}.parquet"
        if not table.is_file():
            continue
        frame = pd.read_parquet(table)
        demonstration_mean = None
        metrics = run_dir / skill / "metrics.csv"
        if skill != "place" and metrics.is_file():
            rows = read_metrics(metrics)
            demos = rows[(rows["method"] == "demos") & rows["completed"]]
            demonstration_mean = float(demos["grams"].mean()) if len(demos) else None
        summary = ((directory / "summary.txt").read_text().strip().splitlines()
                   if (directory / "summary.txt").is_file() else [])
        blocks.append(("p", f"**{skill}**: " + "; ".join(summary)))
        if is_pair_frame(frame):
            blocks += _pair_blocks(run_dir, directory, frame, skill, demonstration_mean)
            continue
        blocks.append(("p", "Targets: " + "; ".join(target_lines(frame, skill, demonstration_mean)) + "."))
        for method in dict.fromkeys(frame["method"]):
            image = directory / f"{method}.png"
            if image.is_file():
                blocks.append(("image", image.relative_to(run_dir).as_posix(), f"{skill}: {method} over the table"))
        failed = frame[~frame["completed"]]
        if len(failed):
            blocks.append(("table", ["method", "goal (m)", "reason"],
                           [[row.method, f"({row.goal_x:.3f}, {row.goal_y:.3f})", row.reason]
                            for row in failed.itertuples()]))
    if not blocks:
        return []
    return [("h2", "Where the learned skills work (goal maps)"),
            ("p", "Each learned method once at every goal of a grid over the table (the teaching goals' hull "
                  "expanded by the margin in each summary); squares are coloured by the outcome, crosses mark "
                  "goals that did not complete, numbered by reason. Where a skill is out of the arm's reach as "
                  "taught, the map turns it about the goal object's vertical axis as far as the object allows "
                  "(any turn about the cup and the place target, only a half turn about the long bowl; "
                  "`docs/goal-map.md`), and the squares show the turn in degrees. "
                  "`klfd view DIR/<skill>/evaluate.rrd --view goal_map` shows the same map "
                  "on the table in 3D. A skill of several objects (`scoop_pour`) is mapped over pairs of "
                  "placements instead: each object at its teaching positions and on a grid over their hull + "
                  "5 cm, pairs taught together and not, the skill turned about the cup, then the bowl, where "
                  "out of reach as placed (`docs/goal-map.md`, \"Pairs of placements\").")] + blocks
