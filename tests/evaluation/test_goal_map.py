"""The generalisation map: the grid over the teaching goals' hull, and
``klfd evaluate DIR --map`` end to end on a small placing session (table,
heat map PNG, the map's entities in evaluate.rrd, reasons of failed goals)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evaluation.goal_map import hull_distance, map_goals, short_reason

REPOSITORY_SESSIONS = __import__("pathlib").Path(__file__).resolve().parents[2] / "sessions"


def test_hull_distance_is_zero_inside_and_euclidean_outside():
    triangle = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    distance = hull_distance([(0.2, 0.2), (0.5, -0.3), (-0.3, -0.4), (1.0, 1.0)], triangle)
    np.testing.assert_allclose(distance, [0.0, 0.3, 0.5, np.sqrt(0.5)], atol=1e-12)
    # two teaching goals: the segment between them
    np.testing.assert_allclose(hull_distance([(0.5, 0.2)], [(0.0, 0.0), (1.0, 0.0)]), [0.2], atol=1e-12)


def test_map_goals_cover_the_expanded_hull_on_a_grid():
    teaching = [(0.72, 0.08), (0.70, 0.20), (0.64, 0.28)]
    goals = map_goals(teaching, spacing_m=0.05, margin_m=0.10)
    assert 25 <= len(goals) <= 40
    assert np.all(hull_distance(goals, teaching) <= 0.10 + 1e-9)
    offsets = (goals - np.asarray(teaching[0])) / 0.05  # on the grid through the first teaching goal
    np.testing.assert_allclose(offsets, np.round(offsets), atol=1e-6)
    # every grid point of the expanded hull is there: none missing between the extremes
    dense = map_goals(teaching, spacing_m=0.025, margin_m=0.10)
    assert len(dense) > 3.5 * len(goals)


def test_short_reasons_name_the_joint():
    reason = ("unreachable at goal (0.620, 0.240): 6 of 308 samples unreachable, first sample 302 (t 6.02 s): "
              "lbr_iiwa_joint_4 needs -2.202 rad, past its limit -2.094 rad")
    assert short_reason(reason) == "skill: joint 4 limit"
    assert short_reason("unreachable: the pour's start pose at goal (0.6, 0.2): tool pose [0.6, 0.2, 0.2] is out of "
                        "the arm's reach: lbr_iiwa_joint_4 needs ...") == "start pose: joint 4 limit"
    assert short_reason("did not finish: the tool ended 30 mm from its planned end") == "did not finish"


@pytest.mark.slow
def test_place_map_end_to_end(tmp_path):
    from viewer_blueprints.rrd_contents import blueprint_views, entity_rows
    from workstation.cli.main import main

    session = tmp_path / "place"
    assert main(["teach", str(REPOSITORY_SESSIONS / "place.toml"), "--out", str(session), "--small", "--quiet"]) == 0
    assert main(["learn", str(session), "--no-recording"]) == 0
    # six goals 35 cm apart: the near-base and far ones are out of the arm's reach
    arguments = ["evaluate", str(session), "--methods", "klfd", "--trials", "1", "--workers", "2", "--quiet",
                 "--map", "--map-spacing", "0.35", "--map-margin", "0.4"]
    assert main(arguments) == 0
    table = pd.read_csv(session / "goal_map" / "goal_map.csv")
    assert len(table) == 6 and set(table["method"]) == {"klfd"}
    assert table["completed"].any() and not table["completed"].all()
    failed = table[~table["completed"]]
    assert failed["reason"].str.len().min() > 20 and failed["reason"].str.contains("goal").all()
    # out of reach as taught and turned every 10° about the target: the turns tried are named, no turn recorded
    assert failed["reason"].str.contains("every 10° to ±180° (35 turns): none reachable", regex=False).all()
    assert failed["skill_turn_deg"].isna().all() and table[table["completed"]]["skill_turn_deg"].notna().all()
    near = table[table["hull_distance_m"] == 0.0]
    assert near["completed"].all() and (near["placement_error_m"] < 0.01).all()
    assert (session / "goal_map" / "klfd.png").stat().st_size > 10_000
    entities = entity_rows(session / "evaluate.rrd")
    assert "/goal_map/klfd/completed" in entities and "/goal_map/klfd/not_completed" in entities
    assert "/goal_map/teaching_goals" in entities and "/goal_map/held_out_goal" in entities
    names = [view.get("name") for view in blueprint_views(session / "evaluate.rrd")]
    assert "Goal map: KLfD" in names
    # the run report's section beside Table 1 (the session directory is named after its skill, as in klfd run)
    from workstation.goal_map_report import goal_map_section
    from workstation.run_report import render_markdown

    section = render_markdown(goal_map_section(tmp_path, ["place"]))
    assert "![place: klfd over the table](place/goal_map/klfd.png)" in section
    assert "within 5 cm of the teaching goals' hull" in section and "placed within 1 cm" in section
    assert "lbr_iiwa_joint_" in section or "beyond the arm's reach" in section
    # metrics.csv (Table 1) holds only the held-out trial
    assert len(pd.read_csv(session / "metrics.csv")) == 1
    # a second map (one goal) keeps the first one
    assert main(arguments[:-4] + ["--map-spacing", "1.0", "--map-margin", "0.0", "--no-recording"]) == 0
    assert len(pd.read_csv(session / "goal_map" / "goal_map.csv")) == 1
    assert len(list(session.glob("earlier/*/goal_map/goal_map.csv"))) == 1


def test_turned_goals_show_their_turn_in_the_summary_picture_and_recording(tmp_path):
    """A map table with one goal done as taught, one turned and one out of reach (no simulation)."""
    from evaluation.goal_map import COLUMNS, summary_lines, target_lines
    from viewer_blueprints.evaluate_log import write_evaluation_recording
    from viewer_blueprints.rrd_contents import _recording_chunks
    from workstation.goal_map_figure import plot_goal_map

    rows = [dict(skill="pour", method="klfd", goal_x=0.72, goal_y=0.08, hull_distance_m=0.0, completed=True,
                 reason="", grams=25.0, skill_turn_deg=0.0),
            dict(skill="pour", method="klfd", goal_x=0.62, goal_y=0.23, hull_distance_m=0.037, completed=True,
                 reason="", grams=29.0, skill_turn_deg=20.0),
            dict(skill="pour", method="klfd", goal_x=1.30, goal_y=0.0, hull_distance_m=0.5, completed=False,
                 reason="unreachable: the pour's start pose at goal (1.300, 0.000): no joint at a limit; turned "
                        "about the object's vertical axis every 10° to ±180° (35 turns): none reachable",
                 grams=np.nan, skill_turn_deg=np.nan)]
    frame = pd.DataFrame.from_records(rows, columns=list(COLUMNS))
    assert "1 with the skill turned about the object (+20° at (0.620, 0.230))" in summary_lines(frame, "pour")[0]
    assert "+20° at (0.620, 0.230)" in target_lines(frame, "pour", 25.0)[0]
    goals = [(0.72, 0.08), (0.70, 0.20), (0.64, 0.28)]
    assert plot_goal_map(frame, "pour", "klfd", goals, (0.68, 0.16), 0.05,
                         tmp_path / "klfd.png").stat().st_size > 10_000
    path = write_evaluation_recording(tmp_path / "evaluate.rrd", [], [], goal_map=dict(
        frame=frame, skill="pour", teaching_goals=np.array(goals), held_out_xy=(0.68, 0.16), spacing_m=0.05,
        summary=summary_lines(frame, "pour")))
    labels = [label for chunk in _recording_chunks(path) if chunk.entity_path == "/goal_map/klfd/completed"
              for label in chunk.to_record_batch().column("Points3D:labels").to_pylist()[0]]
    assert labels == ["25.0 g", "29.0 g, turned +20°"]
