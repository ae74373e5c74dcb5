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
method, summary) and the map's points and views in DIR/evaluate.rrd. On a
session of several objects (scoop_pour) the map is over pairs of placements
(``evaluation.pair_map``: each object at its teaching positions and on a grid
over their hull + 5 cm, ``--map-pairs`` of the pairs, 16 by default), and a
pair out of reach as placed is turned about its objects (the cup, then the
bowl's half turn; the turns are ``bowl_turn_deg`` and ``cup_turn_deg``), as
is the held-out placement's trial.
"""

from __future__ import annotations

HELP = "replay learned skills at a held-out goal and measure them"

EXAMPLES = """examples:
  klfd evaluate runs/scoop                       # demos x3, klfd and gmm_gmr x10, all cores
  klfd evaluate runs/scoop --trials 3 --beans 150 --workers 2
  klfd evaluate runs/pour --methods klfd,gmm_gmr --goal 0.62,-0.25
  klfd evaluate runs/scoop --dask tcp://127.0.0.1:8786   # trials on a Dask cluster
  klfd evaluate runs/place --methods klfd --trials 1 --map   # + a goal map: 5 cm grid, teaching hull + 10 cm
  klfd evaluate runs/scoop_pour --map --map-pairs 16        # + a map over 16 (bowl, cup) pairs
"""

PARAMETER_FLAGS = {"dask_address": "--dask"}
"""The option of each evaluation parameter not named as the option (``workstation.cli.main``)."""


def configure(parser) -> None:
    from workstation.config_options import add_options
    from workstation.stages.evaluate_stage import EvaluateConfig

    add_options(parser, EvaluateConfig)


def run(args) -> int:
    from workstation.config_options import config_from
    from workstation.stages.evaluate_stage import EvaluateConfig, evaluate_main

    return evaluate_main(config_from(EvaluateConfig, args))
