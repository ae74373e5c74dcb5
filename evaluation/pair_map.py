"""The goal map of a skill of several objects (``scoop_pour``): trials of the
learned methods over pairs of placements, including pairs never taught together.

The rule (``docs/goal-map.md``, "Pairs of placements"):

1. **Each object's candidate positions** (:func:`object_candidates`): its
   own teaching positions (the distinct ``teaching_placements`` of the
   session, in the session's order), then the points of a square grid of
   ``spacing_m`` over those positions' convex hull expanded by
   ``margin_m`` (:func:`evaluation.goal_map.map_goals`, the one-object
   map's grid) that lie farther than :data:`TAUGHT_RADIUS_M` from every
   teaching position. Defaults: 5 cm spacing and a 5 cm margin, the region
   where every placement should complete (the one-object map's 10 cm margin
   would give several hundred pairs).
2. **The pairs** (:func:`pair_order`): the product of the objects'
   candidates in diagonal order: pair ``k`` takes candidate ``k mod n_a``
   of the first object and ``(k + k // L) mod n_b`` of the second (``L``
   the least common multiple of ``n_a`` and ``n_b``), so every prefix uses
   each object's candidates as evenly as it can, never repeats a pair, and
   the whole order is the product. The map takes the first ``n_pairs``
   (default :data:`DEFAULT_PAIRS`; all of them where the product is
   smaller). With the teaching positions first, the first pairs are the
   teaching positions side by side (for ``sessions/scoop_pour.toml``, 3
   bowls × 3 cups each taught together, pairs 0-2 are taught, the other 13
   of the default 16 are not).
3. **Yaw** (:func:`placed_yaw`): each object faces the robot, ``atan2(y,
   x)``, turned by as much as its nearest teaching position was turned from
   facing the robot when taught; at a teaching position, its taught yaw.
   The teacher's placements differ from facing by up to 6° in
   ``sessions/scoop_pour.toml``, and that matters: facing the robot, the
   taught pair bowl (0.74, −0.10), cup (0.72, 0.10) is out of reach for the
   pour (joint 7 0.9° past its allowance), at its taught yaws (−14°, 4°)
   it is reached (``docs/goal-map.md``, "Pairs of placements").
4. **Taught together** (:func:`taught_together`): every object within
   :data:`TAUGHT_RADIUS_M` of its position in one demonstration's placement.
5. **Trials**: one (trial index 0) per learned method and pair, the path of
   :func:`evaluation.session_plan.learned_path` for that method and
   placement, with the teacher's joints of the nearest demonstration
   (:func:`evaluation.session_plan.reference_joints`) and the held-out
   trials' settings, seeded by :func:`evaluation.trials.trial_seed` of the
   base seed, skill, the pair's location label and 0. Where the path is
   out of reach as placed, the trial turns the skill about its objects
   (``evaluation.session_plan.PlacementTurns``, the rule of
   ``evaluation.skill_turn``: the cup's turns, then the bowl's half turn
   with them, smallest total turn first, each a re-reproduction of the
   method's model) and runs the first reachable one; the table's
   ``bowl_turn_deg`` and ``cup_turn_deg`` say by how much
   (``turn_skills=False``, ``--map-no-turn``: as placed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from evaluation.goal_map import DEFAULT_SPACING_M, TARGET_MARGIN_M, hull_distance, map_goals
from evaluation.trials import TrialSpec, trial_seed
from klfd.errors import ParameterError, UserError

DEFAULT_PAIR_MARGIN_M = TARGET_MARGIN_M
"""m: each object's candidates lie within this distance of its teaching positions' hull."""
DEFAULT_PAIRS = 16
"""Pairs in a map by default (the issue's target: ≥ 16 pairs, ≥ 8 never taught together)."""
TAUGHT_RADIUS_M = 0.01
"""m: an object this close to a teaching position stands there (candidates, taught pairs)."""
LOCATION_PREFIX = "pair map"


def teaching_positions(placements, names, with_yaw: bool = False) -> dict[str, np.ndarray]:
    """{name: (k, 2) m} the distinct teaching positions of each object, in the
    order of ``placements`` (the session's ``teaching_placements``: one dict
    per demonstration location, ``{name: [x m, y m, yaw deg]}``); with
    ``with_yaw`` (k, 3): x m, y m and the yaw (rad) it was first taught at."""
    out = {}
    for name in names:
        seen: list[tuple[float, float, float]] = []
        for placement in placements:
            x, y = (float(v) for v in placement[name][:2])
            if not any(math.hypot(x - a, y - b) <= 1e-9 for a, b, _ in seen):
                seen.append((x, y, math.radians(float(placement[name][2]))))
        out[name] = np.array(seen, dtype=float).reshape(-1, 3)[:, :3 if with_yaw else 2]
    return out


def placed_yaw(x: float, y: float, taught: np.ndarray) -> float:
    """Yaw (rad) of an object placed at (x, y) m (rule, step 3): facing the
    robot, ``atan2(y, x)``, plus the offset from facing of its nearest
    teaching position ``taught`` (k, 3: x m, y m, taught yaw rad)."""
    nearest = taught[int(np.argmin(np.hypot(taught[:, 0] - x, taught[:, 1] - y)))]
    offset = math.remainder(float(nearest[2]) - math.atan2(nearest[1], nearest[0]), 2 * math.pi)
    return math.atan2(y, x) + offset


def object_candidates(positions: np.ndarray, spacing_m: float, margin_m: float) -> np.ndarray:
    """Candidate positions (n, 2) m of one object: its teaching positions
    (k, 2), then the grid points of :func:`evaluation.goal_map.map_goals`
    farther than :data:`TAUGHT_RADIUS_M` from each of them (rule, step 1)."""
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    grid = map_goals(positions, spacing_m, margin_m)
    far = np.min(np.linalg.norm(grid[:, None, :] - positions[None, :, :], axis=2), axis=1) > TAUGHT_RADIUS_M
    return np.vstack([positions, grid[far]])


def pair_order(n_first: int, n_second: int) -> list[tuple[int, int]]:
    """Every (i, j) of ``range(n_first)`` × ``range(n_second)`` in diagonal
    order (rule, step 2): pair k is (k mod n_first, (k + k // L) mod n_second),
    L = lcm(n_first, n_second)."""
    period = math.lcm(n_first, n_second)
    return [(k % n_first, (k + k // period) % n_second) for k in range(n_first * n_second)]


def taught_together(placed: dict, placements) -> bool:
    """Whether each object of ``placed`` ({name: (x, y, ...)}) stands within
    :data:`TAUGHT_RADIUS_M` of its position in one of ``placements``."""
    return any(all(math.hypot(float(placement[name][0]) - float(x), float(placement[name][1]) - float(y))
                   <= TAUGHT_RADIUS_M + 1e-9 for name, (x, y, *_) in placed.items())
               for placement in placements)


def location_label(placed: dict) -> str:
    """'pair map bowl (0.740, -0.100) cup (0.720, 0.100)': a pair's location label (seeds and rows)."""
    return LOCATION_PREFIX + " " + " ".join(f"{name} ({p[0]:.3f}, {p[1]:.3f})" for name, p in placed.items())


def is_pair_location(location: str) -> bool:
    return str(location).startswith(LOCATION_PREFIX + " ")


@dataclass
class PairMapPlan:
    """The pair map's trials and the facts its table and pictures need.

    names: the skill's objects, the goal object first; candidates and
    teaching: {name: (n, 2) m}; placements: [{name: (x m, y m, yaw rad)}]
    per pair; taught: whether each pair was taught together; held_out:
    {name: (x, y, yaw rad)} of the held-out placement."""

    skill: str
    methods: list[str]
    names: tuple[str, ...]
    candidates: dict
    teaching: dict
    placements: list[dict]
    taught: list[bool]
    held_out: dict
    spacing_m: float
    margin_m: float
    specs: list[TrialSpec]

    @property
    def n_pairs(self) -> int:
        return len(self.placements)


def choose_pairs(teaching_placements, names, *, spacing_m: float = DEFAULT_SPACING_M,
                 margin_m: float = DEFAULT_PAIR_MARGIN_M, n_pairs: int = DEFAULT_PAIRS):
    """(candidates {name: (n, 2)}, teaching {name: (k, 2)}, placements [{name:
    (x, y, yaw rad)}], taught [bool]) of the rule's steps 1-4, for a skill of
    two objects ``names``. Bad values raise ParameterError naming
    ``map_spacing``, ``map_margin`` or ``map_pairs``."""
    if len(names) != 2:
        raise UserError(f"pair map: expected a skill of two objects, got {len(names)}: {', '.join(names)}")
    if not (isinstance(spacing_m, (int, float)) and math.isfinite(spacing_m) and spacing_m > 0):
        raise ParameterError("map_spacing", f"expected a positive spacing in metres, got {spacing_m}")
    if not (isinstance(margin_m, (int, float)) and math.isfinite(margin_m) and margin_m >= 0):
        raise ParameterError("map_margin", f"expected a non-negative margin in metres, got {margin_m}")
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, int) or n_pairs < 1:
        raise ParameterError("map_pairs", f"expected a positive number of pairs, got {n_pairs}")
    placements = list(teaching_placements or ())
    if not placements or any(not isinstance(p, dict) or any(name not in p for name in names) for p in placements):
        raise UserError(f"pair map: the session's teaching_placements name no {' and '.join(names)} placement "
                        "to lay the map around")
    taught_yaws = teaching_positions(placements, names, with_yaw=True)
    teaching = {name: positions[:, :2] for name, positions in taught_yaws.items()}
    candidates = {name: object_candidates(teaching[name], spacing_m, margin_m) for name in names}
    chosen = []
    for i, j in pair_order(len(candidates[names[0]]), len(candidates[names[1]]))[:n_pairs]:
        placed = {}
        for name, index in zip(names, (i, j)):
            x, y = (float(v) for v in candidates[name][index])
            placed[name] = (x, y, placed_yaw(x, y, taught_yaws[name]))
        chosen.append(placed)
    return candidates, teaching, chosen, [taught_together(p, placements) for p in chosen]


def plan_pair_map(templates: list[TrialSpec], directory, teaching_placements, held_out: dict, *,
                  spacing_m: float = DEFAULT_SPACING_M, margin_m: float = DEFAULT_PAIR_MARGIN_M,
                  n_pairs: int = DEFAULT_PAIRS, base_seed: int = 0, turn_skills: bool = True) -> PairMapPlan:
    """One trial (index 0) per learned method and pair (rule, step 5),
    turned about its objects where out of reach as placed (``turn_skills``).

    ``templates``: one trial spec per learned method of the held-out
    evaluation (:func:`evaluation.session_plan.plan_session`), whose
    settings, bean count and world options each map trial keeps;
    ``directory``: the session (its model files and demonstrations)."""
    from pathlib import Path

    from evaluation.session_plan import PlacementTurns, learned_path, read_demonstrations, reference_joints
    from recorder.world.skills import SKILL_OBJECTS

    if not templates:
        raise UserError("pair map: no learned method to map (methods klfd, klfd_task)")
    skill = templates[0].skill
    names = SKILL_OBJECTS[skill]
    candidates, teaching, placements, taught = choose_pairs(teaching_placements, names, spacing_m=spacing_m,
                                                            margin_m=margin_m, n_pairs=n_pairs)
    directory = Path(directory)
    demos = read_demonstrations(directory)
    specs = []
    for template in templates:
        for placed in placements:
            location = location_label(placed)
            path = learned_path(directory, template.method, placed)
            t, x, source = path.t, path.x, path.source
            first = placed[names[0]]
            specs.append(replace(template, location=location, goal_xy=(first[0], first[1]), trial=0,
                                 seed=trial_seed(base_seed, skill, location, 0), t=t, x=x, source=source,
                                 world_options=dict(template.world_options, object_poses=dict(placed)),
                                 q_reference=reference_joints(t, x, placed, demos),
                                 settings=replace(template.settings, turn_about_object=bool(turn_skills)),
                                 placement_turns=(PlacementTurns(str(directory), template.method, dict(placed))
                                                  if turn_skills else None)))
    return PairMapPlan(skill, [t.method for t in templates], tuple(names), candidates, teaching, placements, taught,
                       dict(held_out), float(spacing_m), float(margin_m), specs)


def pair_columns(names) -> tuple[str, ...]:
    """Columns of the pair map's table, in order."""
    where = tuple(f"{name}_{part}" for name in names for part in ("x", "y", "yaw_deg"))
    return (("skill", "method") + where + ("taught_together",) + tuple(f"{name}_hull_distance_m" for name in names)
            + ("completed", "reason", "grams", "grams_scooped", "tracking_error_m", "tracking_error_max_m",
               "skill_turn_deg") + tuple(f"{name}_turn_deg" for name in names) + ("seed", "location"))


def pair_map_frame(plan: PairMapPlan, rows: list[dict]):
    """The pair map's table (pandas DataFrame, :func:`pair_columns`) from the map trials' rows:
    one row per method and pair, each object's distance (m) from its teaching positions' hull."""
    import pandas as pd

    columns = pair_columns(plan.names)
    taught = {location_label(placed): flag for placed, flag in zip(plan.placements, plan.taught)}
    records = []
    for row in rows:
        if not is_pair_location(row["location"]):
            continue
        record = {key: row.get(key) for key in columns if key in row}
        record["taught_together"] = bool(taught.get(row["location"], False))
        for name in plan.names:
            record[f"{name}_hull_distance_m"] = float(hull_distance([(row[f"{name}_x"], row[f"{name}_y"])],
                                                                    plan.teaching[name])[0])
        records.append(record)
    frame = pd.DataFrame.from_records(records, columns=list(columns))
    frame["completed"] = frame["completed"].astype(bool)
    frame["taught_together"] = frame["taught_together"].astype(bool)
    for column in ("grams", "grams_scooped", "skill_turn_deg") + tuple(f"{name}_turn_deg" for name in plan.names):
        frame[column] = frame[column].astype(float)
    return frame


def is_pair_frame(frame) -> bool:
    """Whether a goal map table is a pair map's (it has ``taught_together``)."""
    return "taught_together" in frame


def _near(frame):
    distances = [c for c in frame.columns if c.endswith("_hull_distance_m")]
    keep = np.ones(len(frame), dtype=bool)
    for column in distances:
        keep &= frame[column].to_numpy(dtype=float) <= TARGET_MARGIN_M + 1e-9
    return frame[keep]


def _mean(values) -> str:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return f"{values.mean():.1f} g" if values.size else "–"


def pair_summary_lines(frame, demonstration_mean: float | None = None) -> list[str]:
    """One line per method: pairs completed (all, untaught), the mean grams in
    the cup over the completed pairs, over the completed untaught ones, and
    against the demonstrations' mean (``demonstration_mean`` g; None: not given)."""
    lines = []
    for method, part in frame.groupby("method", sort=False):
        done = part[part["completed"]]
        untaught = part[~part["taught_together"]]
        untaught_done = untaught[untaught["completed"]]
        text = (f"{method}: {len(done)}/{len(part)} pairs completed ({len(untaught_done)}/{len(untaught)} not "
                f"taught together); grams in the cup, mean {_mean(done['grams'])} over the completed pairs, "
                f"{_mean(untaught_done['grams'])} over the untaught ones")
        if demonstration_mean is not None and np.isfinite(demonstration_mean) and len(done):
            ratio = float(np.nanmean(done["grams"].to_numpy(dtype=float))) / demonstration_mean \
                if demonstration_mean > 0 else float("nan")
            text += f"; over the completed pairs {ratio:.2f}× the demonstrations' {demonstration_mean:.1f} g"
        if len(done) and "grams_scooped" in done:
            text += f"; scooped {_mean(done['grams_scooped'])}"
        turned = _turned_pairs(done)
        if turned:
            text += f"; turned at {turned}"
        lines.append(text)
    return lines


def _turned_pairs(done) -> str:
    """'2 pairs (cup +40°; bowl +180°, cup -10°)': the completed pairs of one
    method whose skill was turned about its objects, or ''."""
    from evaluation.skill_turn import describe_candidate

    columns = [c for c in done.columns if c.endswith("_turn_deg") and c != "skill_turn_deg"]
    turns = [describe_candidate({c[: -len("_turn_deg")]: float(row[c]) for c in columns})
             for _, row in done.iterrows()]
    turns = [t for t in turns if t != "as placed"]
    if not turns:
        return ""
    return f"{len(turns)} pair{'' if len(turns) == 1 else 's'} ({'; '.join(turns)})"


def pair_target_lines(frame, demonstration_mean: float | None) -> list[str]:
    """The issue's targets per method over the pairs with every object within
    :data:`evaluation.goal_map.TARGET_MARGIN_M` of its teaching positions'
    hull: every pair completes, and the mean grams in the cup is at least
    0.9× the demonstrations' mean (None: not judged)."""
    from evaluation.goal_map import short_reason

    lines = []
    for method, part in frame.groupby("method", sort=False):
        near = _near(part)
        done = near[near["completed"]]
        untaught = near[~near["taught_together"]]
        text = (f"{method}: {len(near)} pairs with each object within {TARGET_MARGIN_M * 100:.0f} cm of its teaching "
                f"positions' hull ({len(untaught)} not taught together), {len(done)}/{len(near)} completed")
        if demonstration_mean is not None and np.isfinite(demonstration_mean) and len(done):
            mean = float(np.nanmean(done["grams"].to_numpy(dtype=float)))
            good = int((done["grams"] >= 0.9 * demonstration_mean).sum())
            verdict = "at least" if mean >= 0.9 * demonstration_mean else "below"
            text += (f", mean {mean:.1f} g in the cup, {verdict} 0.9 × the demonstrations' {demonstration_mean:.1f} g"
                     f" ({good}/{len(near)} pairs at least that)")
        failed = near[~near["completed"]]
        if len(failed):
            text += f" (not completed: {', '.join(sorted({short_reason(r) for r in failed['reason']}))})"
        lines.append(text)
    return lines
