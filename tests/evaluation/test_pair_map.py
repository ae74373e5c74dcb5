"""The goal map over (bowl, cup) pairs of a skill of several objects
(``evaluation.pair_map``): the planner on the repository's scoop_pour session
(counts, untaught pairs, hull distances, one-line refusals), and ``klfd
evaluate DIR --map`` end to end on a small scoop_pour session with a tiny map
(table, figure, evaluate.rrd, the run report's section)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evaluation.goal_map import TARGET_MARGIN_M, hull_distance
from evaluation.pair_map import choose_pairs, pair_order, taught_together
from klfd.errors import ParameterError, UserError

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
NAMES = ("bowl", "cup")


def _placements(small: bool = False) -> list[dict]:
    from recorder.teacher.session_config import load_session

    return list(load_session(SESSIONS / "scoop_pour.toml", small=small).teaching_placements)


def test_the_full_session_default_gives_16_pairs_13_never_taught_together_each_object_within_its_hull():
    placements = _placements()
    candidates, teaching, pairs, taught = choose_pairs(placements, NAMES)
    assert {name: len(teaching[name]) for name in NAMES} == {"bowl": 3, "cup": 3}
    # each object: its 3 teaching positions first, then the 5 cm grid of its hull + 5 cm (none within 1 cm of them)
    assert {name: len(candidates[name]) for name in NAMES} == {"bowl": 10, "cup": 13}
    for name in NAMES:
        np.testing.assert_allclose(candidates[name][:3], teaching[name])
        assert np.all(hull_distance(candidates[name], teaching[name]) <= TARGET_MARGIN_M + 1e-9)
        grid = candidates[name][3:]
        assert np.min(np.linalg.norm(grid[:, None] - teaching[name][None], axis=2)) > 0.01
    assert len(pairs) == 16 and sum(not flag for flag in taught) == 13
    assert len({tuple((p[n][0], p[n][1]) for n in NAMES) for p in pairs}) == 16
    # the taught ones are the teaching positions side by side, each a demonstration's pair
    assert taught[:3] == [True] * 3 and not any(taught[3:])
    # at a teaching position its taught yaw; elsewhere facing the robot turned as its nearest teaching position was
    bowl_b1, cup_c1 = pairs[0]["bowl"], pairs[0]["cup"]
    assert (math.degrees(bowl_b1[2]), math.degrees(cup_c1[2])) == pytest.approx((-14.0, 4.0))
    grid_bowl = pairs[3]["bowl"]  # (0.69, -0.10): nearest to B1 (0.74, -0.10), taught 6.3° clockwise of facing it
    assert grid_bowl[:2] == (0.69, -0.1)
    assert math.degrees(grid_bowl[2]) == pytest.approx(math.degrees(math.atan2(-0.1, 0.69)) - 14.0
                                                       - math.degrees(math.atan2(-0.1, 0.74)))
    # every bowl and cup candidate up to the 10th (the bowl's count) appears in the 16 pairs
    assert len({p["bowl"][:2] for p in pairs}) == 10 and len({p["cup"][:2] for p in pairs}) == 13


def test_taught_together_means_both_objects_within_1_cm_of_one_demonstrations_placement():
    placements = _placements(small=True)
    first = placements[0]
    assert taught_together({"bowl": (first["bowl"][0] + 0.007, first["bowl"][1]),
                            "cup": (first["cup"][0], first["cup"][1] - 0.009)}, placements)
    # each object where it once stood, but never in the same demonstration
    assert not taught_together({"bowl": tuple(placements[0]["bowl"][:2]), "cup": tuple(placements[1]["cup"][:2])},
                               placements)
    assert not taught_together({"bowl": (first["bowl"][0] + 0.02, first["bowl"][1]),
                                "cup": tuple(first["cup"][:2])}, placements)
    # the small session's default: its three taught pairs first, then 13 untaught
    _, _, pairs, taught = choose_pairs(placements, NAMES)
    assert taught[:3] == [True] * 3 and sum(taught) == 3 and len(pairs) == 16


@pytest.mark.parametrize("sizes", [(10, 13), (4, 4), (6, 4), (1, 5), (3, 1)])
def test_the_diagonal_order_is_the_whole_product_once_and_spreads_every_prefix(sizes):
    n_first, n_second = sizes
    order = pair_order(n_first, n_second)
    assert sorted(order) == [(i, j) for i in range(n_first) for j in range(n_second)]
    prefix = order[:max(n_first, n_second)]
    assert {i for i, _ in prefix} == set(range(n_first)) and {j for _, j in prefix} == set(range(n_second))


def test_more_pairs_than_the_product_gives_the_product_and_a_small_grid_fewer_candidates():
    candidates, _, pairs, _ = choose_pairs(_placements(small=True), NAMES, spacing_m=0.10, margin_m=0.05,
                                           n_pairs=1000)
    assert len(pairs) == len(candidates["bowl"]) * len(candidates["cup"]) == 16


@pytest.mark.parametrize(("options", "parameter", "message"), [
    ({"spacing_m": 0.0}, "map_spacing", "expected a positive spacing in metres, got 0.0"),
    ({"spacing_m": float("nan")}, "map_spacing", "expected a positive spacing in metres, got nan"),
    ({"margin_m": -0.01}, "map_margin", "expected a non-negative margin in metres, got -0.01"),
    ({"n_pairs": 0}, "map_pairs", "expected a positive number of pairs, got 0"),
])
def test_bad_options_are_refused_naming_the_parameter(options, parameter, message):
    with pytest.raises(ParameterError) as caught:
        choose_pairs(_placements(), NAMES, **options)
    assert caught.value.parameter == parameter and str(caught.value).endswith(message)
    assert "\n" not in str(caught.value)


def test_a_session_without_placements_of_both_objects_is_refused_in_one_line():
    with pytest.raises(UserError, match=r"^pair map: the session's teaching_placements name no bowl and cup "
                                        r"placement to lay the map around$"):
        choose_pairs([{"bowl": [0.74, -0.1, -14.0]}], NAMES)


# ------------------------------------------------------------- end to end on a small session
@pytest.mark.slow
def test_pair_map_end_to_end(tmp_path, capsys):
    from viewer_blueprints.rrd_contents import blueprint_views, entity_rows
    from workstation.cli.main import main
    from workstation.goal_map_report import goal_map_section
    from workstation.run_report import render_markdown

    session = tmp_path / "scoop_pour"
    assert main(["teach", str(SESSIONS / "scoop_pour.toml"), "--out", str(session), "--small", "--quiet"]) == 0
    assert main(["learn", str(session), "--no-recording"]) == 0
    base = ["evaluate", str(session), "--methods", "demos,klfd_task", "--trials", "1", "--replays", "1",
            "--workers", "2", "--quiet"]
    # one-line refusals before any trial runs
    capsys.readouterr()
    assert main(base + ["--map", "--map-pairs", "0"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "klfd evaluate: --map-pairs: expected a positive number of pairs, got 0")
    assert main(base + ["--map", "--map-spacing", "-1"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "klfd evaluate: --map-spacing: expected a positive spacing in metres, got -1.0")
    assert main(base + ["--map-pairs", "3"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "klfd evaluate: --map-spacing, --map-margin, --map-pairs and --map-no-turn: only with --map")
    assert not (session / "metrics.csv").exists()
    # a tiny map: 10 cm grids, the first 4 pairs (the 3 taught pairs and one never taught together)
    assert main(base + ["--map", "--map-spacing", "0.10", "--map-pairs", "4"]) == 0
    table = pd.read_csv(session / "goal_map" / "goal_map.csv")
    assert list(table.columns[:11]) == ["skill", "method", "bowl_x", "bowl_y", "bowl_yaw_deg", "cup_x", "cup_y",
                                        "cup_yaw_deg", "taught_together", "bowl_hull_distance_m",
                                        "cup_hull_distance_m"]
    assert {"grams", "grams_scooped", "tracking_error_m", "completed", "reason", "bowl_turn_deg",
            "cup_turn_deg"} <= set(table.columns)
    assert len(table) == 4 and set(table["method"]) == {"klfd_task"}
    assert int(table["taught_together"].sum()) == 3
    untaught = table[~table["taught_together"]].iloc[0]
    assert (untaught["bowl_x"], untaught["bowl_y"], untaught["cup_x"], untaught["cup_y"]) == (0.74, -0.2, 0.7, 0.06)
    assert untaught["bowl_hull_distance_m"] > 0.03 and untaught["cup_hull_distance_m"] > 0.03
    assert (table[table["taught_together"]][["bowl_hull_distance_m", "cup_hull_distance_m"]] == 0.0).all().all()
    assert table["completed"].all() and (table["grams_scooped"] > 0).all()
    taught = table[table["taught_together"]].sort_values("bowl_x")
    assert np.allclose(taught["bowl_yaw_deg"], [-14.0, -6.0, -9.0]) and np.allclose(taught["cup_yaw_deg"],
                                                                                   [13.0, 4.0, 24.0])
    assert (session / "goal_map" / "pairs.png").stat().st_size > 20_000
    summary = (session / "goal_map" / "summary.txt").read_text()
    assert "klfd_task: 4/4 pairs completed (1/1 not taught together)" in summary
    assert "× the demonstrations'" in summary
    # metrics.csv (Table 1) holds only the held-out and demonstration trials, each object's turn beside them
    metrics = pd.read_csv(session / "metrics.csv")
    assert len(metrics) == 4 and not metrics["location"].str.startswith("pair map").any()
    assert {"bowl_turn_deg", "cup_turn_deg"} <= set(metrics.columns)
    assert (metrics.loc[metrics["method"] == "demos", ["bowl_turn_deg", "cup_turn_deg"]] == 0.0).all().all()
    # the held-out placement's learned trial may turn about both objects, the demonstrations never; --no-turn: none
    from evaluation.session_plan import plan_session

    specs = plan_session(session, ["demos", "klfd_task"], trials=1, replays=1).specs
    learned = [spec for spec in specs if spec.method == "klfd_task"]
    assert [spec.placement_turns.objects for spec in learned] == [specs[-1].world_options["object_poses"]]
    assert learned[0].placement_turns.symmetries() == {"bowl": 180.0, "cup": 0.0}
    assert all(spec.placement_turns is None for spec in specs if spec.method == "demos")
    assert all(spec.placement_turns is None
               for spec in plan_session(session, ["klfd_task"], trials=1, turn_skills=False).specs)
    entities = entity_rows(session / "evaluate.rrd")
    assert {"/goal_map/klfd_task/completed", "/goal_map/klfd_task/bowl", "/goal_map/klfd_task/cup",
            "/goal_map/teaching_goals", "/goal_map/held_out_goal"} <= set(entities)
    assert "Goal map: TP-KLfD" in [view.get("name") for view in blueprint_views(session / "evaluate.rrd")]
    section = render_markdown(goal_map_section(tmp_path, ["scoop_pour"]))
    assert "![scoop_pour: (bowl, cup) pairs per method](scoop_pour/goal_map/pairs.png)" in section
    assert "| bowl (0.740, -0.200) cup (0.700, 0.060) | no |" in section
    assert "4 pairs with each object within 5 cm of its teaching positions' hull (1 not taught together)" in section
