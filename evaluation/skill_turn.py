"""Turning a skill about its goal object's vertical axis where the arm cannot
do it as taught (the goal map's rule).

A learned skill lives in the object frame (§5.2). The world turns that frame
to face the robot base at every goal (``recorder.world.world``), which is
how it was taught; near the edge of the arm's reach a skill taught that way
can need a joint past its limit (the pour near the iiwa's elbow limit,
``docs/goal-map.md``). If the goal object looks the same after a turn about
its vertical axis, the skill turned by that angle about the axis does the
same to the object, and the arm approaches it from another side.

The rule (:func:`search_turns`), per trial:

1. the taught frame (turn 0) if the start pose and the whole trajectory are
   reachable inside the joint limits on one branch (what every trial does)
   and the plan keeps every joint but the last inside its URDF stop; a plan
   reached only through the solver's soft allowance past another joint's
   stop is not followed by the replayed arm (``evaluation.trials.stops_passed``),
   so the nearest allowed turn whose plan stays inside the stops is taken
   instead, and the taught frame only where no turn does;
2. else the nearest turn that is, among the turns the goal object allows
   (:data:`recorder.world.objects.SKILL_TURN_SYMMETRY_DEG`): multiples of
   the object's symmetry angle, or, for an object whose measure does not
   see the turn, every :data:`TURN_STEP_DEG` degrees up to ±180°, nearest
   first, the positive turn first of two equally near; a turn whose plan
   stays inside the stops first, else the nearest reachable one;
3. else not completed, with the taught frame's reason (goal, sample, joint,
   limit) and the turns tried.

Each candidate turn is checked by inverse kinematics only, on a world
without beans and without settling (``evaluation.trials.turned_reasons``);
the trial then runs at the chosen turn in the full world. At a goal the arm reaches as
taught nothing changes, so the teaching and held-out goals give the same
trials as without the rule.
"""

from __future__ import annotations

import math

TURN_STEP_DEG = 10.0
"""Grid (deg) of the turns tried for an object whose measure does not see a turn."""


def candidate_turns(symmetry_deg: float | None, step_deg: float = TURN_STEP_DEG) -> list[float]:
    """Turns (deg) to try after the taught frame, nearest first (+ before -).

    ``symmetry_deg``: the object's symmetry angle (multiples of it are tried;
    0: any turn, on a ``step_deg`` grid; None: the object allows no turn)."""
    if symmetry_deg is None:
        return []
    step = float(step_deg) if symmetry_deg == 0 else float(symmetry_deg)
    turns = []
    for k in range(1, int(math.floor(180.0 / step + 1e-9)) + 1):
        angle = k * step
        turns.append(angle)
        if angle < 180.0 - 1e-9:
            turns.append(-angle)
    return turns


def search_turns(reasons_at, symmetry_deg: float | None,
                 step_deg: float = TURN_STEP_DEG) -> tuple[float | None, float | None, int]:
    """The allowed turns (deg) after the taught one, nearest first, until one
    is reachable with its plan inside the stops (the rule's steps 1 and 2):
    (that turn or None, the nearest reachable turn or None, how many turns
    were tried).

    ``reasons_at(turn_deg) -> (unreachable, past_stops)``: why the skill
    turned by that angle is unreachable or '', and why its plan is past a
    stop or '' (``evaluation.trials.turned_reasons``)."""
    inside_stops = reachable = None
    tried = 0
    for turn in candidate_turns(symmetry_deg, step_deg):
        tried += 1
        unreachable, past_stops = reasons_at(turn)
        if not unreachable and reachable is None:
            reachable = turn
        if not unreachable and not past_stops:
            inside_stops = turn
            break
    return inside_stops, reachable, tried


def describe_turns(symmetry_deg: float | None, step_deg: float = TURN_STEP_DEG) -> str:
    """'turned about the object's vertical axis every 10° to ±180°' or the like, for reasons and reports."""
    if symmetry_deg is None:
        return "the object allows no turn"
    if symmetry_deg == 0:
        return f"turned about the object's vertical axis every {step_deg:g}° to ±180°"
    turns = candidate_turns(symmetry_deg, step_deg)
    return "turned about the object's vertical axis by " + ", ".join(f"{t:+g}°" for t in turns)

