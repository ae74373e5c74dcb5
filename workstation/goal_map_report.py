"""The generalisation maps' section of the run report, beside Table 1.

Per skill with a map (``DIR/<skill>/goal_map/``, written by ``klfd evaluate
--map``): the summary line per method, the targets within 5 cm of the
teaching goals' hull (every goal completes; grams at least 0.9× the
demonstrations' mean from ``metrics.csv``, or placement within 1 cm), the
goals that did not complete with their reasons, and one heat map per method.
"""

from __future__ import annotations

from pathlib import Path


def goal_map_section(run_dir: Path, skills) -> list:
    """Report blocks (see ``workstation.run_report``); empty if no skill has a map."""
    import pandas as pd

    from evaluation.goal_map import target_lines
    from evaluation.metrics_table import read_metrics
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
                  "on the table in 3D.")] + blocks
