"""The generalisation map's files in a session directory (``klfd evaluate DIR --map``).

``DIR/goal_map/``:

- ``goal_map.csv`` and ``goal_map.parquet``: the map's table
  (``evaluation.goal_map.COLUMNS``), one row per method and goal; for a
  session of several objects one row per method and pair of placements
  (``evaluation.pair_map.pair_columns``);
- ``<method>.png``: the heat map of each learned method
  (``workstation.goal_map_figure``); for a session of several objects
  (``evaluation.pair_map``) one ``pairs.png`` with a panel per method
  (``workstation.pair_map_figure``);
- ``summary.txt``: one line per method (goals completed overall and near the
  teaching goals, the measure's range) and the map's wall time.

A map already in ``DIR/goal_map/`` is never overwritten: ``klfd evaluate``
keeps it with the rest of the earlier evaluation in ``DIR/earlier/N/``
(``recorder.files.earlier_results``) before anything is written. Files are
written under temporary names and renamed when complete.
"""

from __future__ import annotations

from pathlib import Path

MAP_DIRECTORY = "goal_map"
TABLE_NAME = "goal_map"
PAIR_FIGURE = "pairs.png"
"""A pair map's figure (a session of several objects): a panel per method."""


def write_goal_map_outputs(session_dir, plan, frame, summary: list[str], seconds: float) -> list[Path]:
    """Write the table, one PNG per method and the summary into ``session_dir/goal_map/``."""
    from evaluation.pair_map import PairMapPlan
    from workstation.goal_map_figure import plot_goal_map
    from workstation.pair_map_figure import plot_pair_map

    directory = Path(session_dir) / MAP_DIRECTORY
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    csv_path = directory / f"{TABLE_NAME}.csv"
    temporary = csv_path.with_name(csv_path.name + ".partial")
    frame.to_csv(temporary, index=False)
    temporary.replace(csv_path)
    written.append(csv_path)
    parquet_path = directory / f"{TABLE_NAME}.parquet"
    temporary = parquet_path.with_name(parquet_path.name + ".partial")
    frame.to_parquet(temporary, index=False)
    temporary.replace(parquet_path)
    written.append(parquet_path)
    if isinstance(plan, PairMapPlan):
        written.append(plot_pair_map(frame, plan, directory / PAIR_FIGURE))
        counts = " × ".join(f"{len(plan.candidates[name])} {name}" for name in plan.names)
        what = (f"{plan.n_pairs} pairs ({sum(not t for t in plan.taught)} not taught together) of {counts} "
                f"candidate positions (spacing {plan.spacing_m * 100:.0f} cm, each object's teaching positions' "
                f"hull + {plan.margin_m * 100:.0f} cm)")
    else:
        for method in plan.methods:
            written.append(plot_goal_map(frame, plan.skill, method, plan.teaching_goals, plan.held_out_xy,
                                         plan.spacing_m, directory / f"{method}.png"))
        what = (f"{len(plan.goals)} goals (spacing {plan.spacing_m * 100:.0f} cm, teaching goals' hull + "
                f"{plan.margin_m * 100:.0f} cm)")
    text = "\n".join(summary + [f"{len(plan.specs)} map trials, {what} in {seconds:.0f} s"]) + "\n"
    summary_path = directory / "summary.txt"
    summary_path.with_name("summary.txt.partial").write_text(text)
    summary_path.with_name("summary.txt.partial").replace(summary_path)
    written.append(summary_path)
    return written
