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

A skill of two objects (``scoop_pour``) is turned per object: each object's
yaw is a free task parameter of the learned model where the object looks the
same turned (``recorder.world.objects.OBJECT_TURN_SYMMETRY_DEG``: the bowl
by a half turn, the cup by any turn), so the model reproduced for the same
(x, y) placement with an object's frame yawed by ``a`` does the part of the
skill at that object turned by ``a`` about it (TP-KLfD and TP-GMM+GMR: a
re-reproduction; a one-frame model: its path turned rigidly about its
frame's object). The candidates (:func:`candidate_object_turns`) are every
combination of the objects' turns, smallest total turn first; of two equally
large, the one turning the goal object (the first, the bowl) less, so the
cup's turns come first: they leave the scoop and the start pose as taught.
The same rule (:func:`search_candidates`) picks the first of them.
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


def candidate_object_turns(symmetries: dict, step_deg: float = TURN_STEP_DEG) -> list[dict]:
    """Turns {name: deg} of the objects of a skill of several objects to try
    after the placement as it is, in the rule's order: every combination of
    each object's :func:`candidate_turns` (0 included; ``symmetries`` {name:
    symmetry deg or None}, the goal object first), smallest sum of absolute
    turns first; of equal sums, the one turning the earlier objects less
    (the goal object last); then the single-object order (+ before -)."""
    names = list(symmetries)
    per_object = [[0.0] + candidate_turns(symmetries[name], step_deg) for name in names]
    combinations = [()]
    for turns in per_object:
        combinations = [done + (turn,) for done in combinations for turn in turns]
    combinations = [c for c in combinations if any(turn != 0 for turn in c)]
    combinations.sort(key=lambda c: (round(sum(abs(turn) for turn in c), 9), tuple(abs(turn) for turn in c)))
    return [dict(zip(names, c)) for c in combinations]


def describe_object_turns(symmetries: dict, step_deg: float = TURN_STEP_DEG) -> str:
    """'the bowl turned by +180°, the cup every 10° to ±180° about their vertical axes' or the like."""
    parts = []
    for name, symmetry in symmetries.items():
        if symmetry is None:
            parts.append(f"the {name} not turned")
        elif symmetry == 0:
            parts.append(f"the {name} every {step_deg:g}° to ±180°")
        else:
            parts.append(f"the {name} by " + ", ".join(f"{t:+g}°" for t in candidate_turns(symmetry, step_deg)))
    return "turned about the objects' vertical axes: " + ", ".join(parts)


def describe_candidate(turns: dict) -> str:
    """'bowl +180°, cup -10°' (the objects turned; 'as placed' where none is)."""
    turned = [f"{name} {turn:+g}°" for name, turn in turns.items() if turn]
    return ", ".join(turned) if turned else "as placed"


def search_candidates(reasons_at, candidates) -> tuple[object, object, int]:
    """The rule's steps 1 and 2 over ``candidates`` in order (turns in deg, or
    {name: deg} of :func:`candidate_object_turns`): (the first whose plan is
    reachable and inside the stops or None, the first reachable one or None,
    how many were tried). ``reasons_at(candidate) -> (unreachable,
    past_stops)`` as in :func:`search_turns`."""
    inside_stops = reachable = None
    tried = 0
    for candidate in candidates:
        tried += 1
        unreachable, past_stops = reasons_at(candidate)
        if not unreachable and reachable is None:
            reachable = candidate
        if not unreachable and not past_stops:
            inside_stops = candidate
            break
    return inside_stops, reachable, tried


def search_turns(reasons_at, symmetry_deg: float | None,
                 step_deg: float = TURN_STEP_DEG) -> tuple[float | None, float | None, int]:
    """The allowed turns (deg) after the taught one, nearest first, until one
    is reachable with its plan inside the stops (the rule's steps 1 and 2):
    (that turn or None, the nearest reachable turn or None, how many turns
    were tried).

    ``reasons_at(turn_deg) -> (unreachable, past_stops)``: why the skill
    turned by that angle is unreachable or '', and why its plan is past a
    stop or '' (``evaluation.trials.turned_reasons``)."""
    return search_candidates(reasons_at, candidate_turns(symmetry_deg, step_deg))


def describe_turns(symmetry_deg: float | None, step_deg: float = TURN_STEP_DEG) -> str:
    """'turned about the object's vertical axis every 10° to ±180°' or the like, for reasons and reports."""
    if symmetry_deg is None:
        return "the object allows no turn"
    if symmetry_deg == 0:
        return f"turned about the object's vertical axis every {step_deg:g}° to ±180°"
    turns = candidate_turns(symmetry_deg, step_deg)
    return "turned about the object's vertical axis by " + ", ".join(f"{t:+g}°" for t in turns)

