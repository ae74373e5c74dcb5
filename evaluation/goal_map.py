"""Where does a learned skill work? Trials of the learned methods on a grid of
goal locations over the table (a generalisation map).

The paper tests each skill at one new goal location (§6.2.2); a user moves
the bowl or cup anywhere. :func:`map_goals` lays a square grid of goal
locations (``spacing_m``) over the teaching goals' convex hull expanded by
``margin_m`` (every point within that distance of the hull; decision: 5 cm
spacing and a 10 cm margin give ~30 goals for three teaching goals), and
:func:`plan_goal_map` makes one trial per learned method and goal, seeded
like every trial (:func:`evaluation.trials.trial_seed` of the base seed,
skill, the goal's location label and trial index), so the grid runs on the
same executors (local processes or Dask) as the held-out evaluation.

:func:`goal_map_frame` turns the trial rows into the map's table: one row per
method and goal with ``goal_x``/``goal_y`` (m), ``hull_distance_m`` (0 inside
the teaching goals' hull), ``completed``, ``reason``, ``grams`` (scoop,
pour), ``placement_error_m`` (place), the tracking error and
``skill_turn_deg``: map trials turn a skill the arm cannot do as taught
about the goal object's vertical axis (``evaluation.skill_turn``; 0: as
taught, NaN: no allowed turn was reachable).
:data:`TARGET_MARGIN_M` is the region where every goal should complete.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from evaluation.trials import TrialSpec, trial_seed
from klfd.errors import UserError

DEFAULT_SPACING_M = 0.05
DEFAULT_MARGIN_M = 0.10
TARGET_MARGIN_M = 0.05
"""m: goals this close to the teaching goals' hull are expected to complete."""
LOCATION_PREFIX = "map"
#: Columns of the map's table, in order.
COLUMNS = ("skill", "method", "goal_x", "goal_y", "hull_distance_m", "completed", "reason", "grams",
           "placement_error_m", "tracking_error_m", "tracking_error_max_m", "skill_turn_deg", "seed", "location")


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices (k, 2) of points (n, 2) (monotone chain); 1 or 2 points kept as they are."""
    unique = np.unique(np.round(points, 9), axis=0)
    if len(unique) < 3:
        return unique

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    ordered = sorted(map(tuple, unique))
    lower, upper = [], []
    for point in ordered:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], point) <= 0:
            lower.pop()
        lower.append(point)
    for point in reversed(ordered):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], point) <= 0:
            upper.pop()
        upper.append(point)
    return np.array(lower[:-1] + upper[:-1])


def hull_distance(points, teaching_goals) -> np.ndarray:
    """Distance (m) of each point (n, 2) from the convex hull of the teaching
    goals (k, 2); 0 inside it."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    hull = _convex_hull(np.atleast_2d(np.asarray(teaching_goals, dtype=float)))
    if len(hull) == 1:
        return np.linalg.norm(points - hull[0], axis=1)
    edges = list(zip(hull, np.roll(hull, -1, axis=0))) if len(hull) > 2 else [(hull[0], hull[1])]
    distances = np.full(len(points), np.inf)
    for a, b in edges:
        direction = b - a
        s = np.clip(((points - a) @ direction) / float(direction @ direction), 0.0, 1.0)
        distances = np.minimum(distances, np.linalg.norm(points - (a + s[:, None] * direction), axis=1))
    if len(hull) > 2:
        normals = [(b - a) for a, b in edges]
        inside = np.all([(direction[0] * (points[:, 1] - a[1]) - direction[1] * (points[:, 0] - a[0])) >= 0
                         for (a, _), direction in zip(edges, normals)], axis=0)
        distances[inside] = 0.0
    return distances


def map_goals(teaching_goals, spacing_m: float = DEFAULT_SPACING_M, margin_m: float = DEFAULT_MARGIN_M) -> np.ndarray:
    """Goal locations (n, 2) m, base frame: a square grid of ``spacing_m``
    aligned to the first teaching goal, every point within ``margin_m`` of the
    teaching goals' hull, ordered by x then y."""
    if not spacing_m > 0 or not margin_m >= 0:
        raise UserError(f"goal map: expected a positive spacing and a non-negative margin (m), "
                        f"got {spacing_m} and {margin_m}")
    goals = np.atleast_2d(np.asarray(teaching_goals, dtype=float))
    low, high = goals.min(axis=0) - margin_m, goals.max(axis=0) + margin_m
    origin = goals[0]
    steps = [np.arange(np.ceil((low[k] - origin[k]) / spacing_m - 1e-9),
                       np.floor((high[k] - origin[k]) / spacing_m + 1e-9) + 1) for k in range(2)]
    grid = np.array([(origin[0] + i * spacing_m, origin[1] + j * spacing_m) for i in steps[0] for j in steps[1]])
    keep = hull_distance(grid, goals) <= margin_m + 1e-9
    return np.round(grid[keep], 6)


def location_label(goal_xy) -> str:
    """'map (0.650, 0.100)': a map goal's location label (seeds and table rows)."""
    return f"{LOCATION_PREFIX} ({goal_xy[0]:.3f}, {goal_xy[1]:.3f})"


def is_map_location(location: str) -> bool:
    return str(location).startswith(LOCATION_PREFIX + " (")


@dataclass
class GoalMapPlan:
    """The map's trials and the facts its pictures need."""

    skill: str
    methods: list[str]
    goals: np.ndarray
    teaching_goals: np.ndarray
    held_out_xy: tuple[float, float]
    spacing_m: float
    margin_m: float
    specs: list[TrialSpec]


def plan_goal_map(templates: list[TrialSpec], teaching_goals, held_out_xy, *, spacing_m: float = DEFAULT_SPACING_M,
                  margin_m: float = DEFAULT_MARGIN_M, base_seed: int = 0, turn_skills: bool = True) -> GoalMapPlan:
    """One trial (index 0) per learned method and map goal.

    ``templates``: one trial spec per learned method (e.g. the held-out
    evaluation's trial 0 of each, from :func:`evaluation.session_plan.plan_session`);
    each map trial is that spec moved to the goal and seeded for it, and
    with ``turn_skills`` allowed to turn the skill about the goal object
    where it is out of reach as taught (``TrialSettings.turn_about_object``)."""
    if not templates:
        raise UserError("goal map: no learned method to map (methods klfd, gmm_gmr)")
    goals = map_goals(teaching_goals, spacing_m, margin_m)
    specs = []
    for template in templates:
        for goal in goals:
            location = location_label(goal)
            specs.append(replace(template, location=location, goal_xy=(float(goal[0]), float(goal[1])), trial=0,
                                 seed=trial_seed(base_seed, template.skill, location, 0),
                                 settings=replace(template.settings, turn_about_object=bool(turn_skills))))
    return GoalMapPlan(templates[0].skill, [t.method for t in templates], goals,
                       np.atleast_2d(np.asarray(teaching_goals, dtype=float)), tuple(held_out_xy), float(spacing_m),
                       float(margin_m), specs)


def goal_map_frame(plan: GoalMapPlan, rows: list[dict]):
    """The map's table (pandas DataFrame, :data:`COLUMNS`) from the map trials' rows."""
    import pandas as pd

    records = []
    for row in rows:
        if not is_map_location(row["location"]):
            continue
        x, y = (float(v) for v in str(row["location"])[len(LOCATION_PREFIX) + 2:-1].split(","))
        record = {key: row.get(key) for key in COLUMNS if key in row}
        record.update(goal_x=x, goal_y=y, hull_distance_m=float(hull_distance([(x, y)], plan.teaching_goals)[0]))
        records.append(record)
    frame = pd.DataFrame.from_records(records, columns=list(COLUMNS))
    frame["completed"] = frame["completed"].astype(bool)
    frame["skill_turn_deg"] = frame["skill_turn_deg"].astype(float)
    return frame


def colour_range(values, place: bool) -> tuple[float, float]:
    """The colour scale of a map's measure: from 0 to the largest value (grams),
    or to at least 10 mm (placement error; the target is within 1 cm)."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    high = float(finite.max()) if finite.size else 1.0
    return 0.0, max(high, 10.0 if place else 1e-6)


def short_reason(reason: str) -> str:
    """A few words for a map marker: the blocking joint, 'did not finish', or the error's kind."""
    text = str(reason)
    if "unreachable" in text:
        for token in text.replace(",", " ").split():
            if token.startswith("lbr_iiwa_joint_"):
                where = "start pose" if "start pose" in text else "skill"
                return f"{where}: joint {token.rsplit('_', 1)[-1]} limit"
        return "out of reach"
    if text.startswith("did not finish"):
        return "did not finish"
    return text.split(":", 1)[0][:30] or "failed"


def turned_note(done) -> str:
    """', 3 with the skill turned about the object (+10° at (0.620, 0.230), ...)' for completed rows, or ''."""
    if "skill_turn_deg" not in done:
        return ""
    turned = done[np.isfinite(done["skill_turn_deg"]) & (done["skill_turn_deg"] != 0)]
    if not len(turned):
        return ""
    where = ", ".join(f"{row.skill_turn_deg:+.0f}° at ({row.goal_x:.3f}, {row.goal_y:.3f})"
                      for row in turned.itertuples())
    return f", {len(turned)} with the skill turned about the object ({where})"


def summary_lines(frame, skill: str) -> list[str]:
    """One line per method: goals completed (all, and within :data:`TARGET_MARGIN_M`
    of the hull) and the measure's range over completed goals."""
    lines = []
    for method, part in frame.groupby("method", sort=False):
        near = part[part["hull_distance_m"] <= TARGET_MARGIN_M + 1e-9]
        done = part[part["completed"]]
        if skill == "place":
            values = done["placement_error_m"].to_numpy() * 1000
            unit = "mm placement error"
        else:
            values = done["grams"].to_numpy()
            unit = "g"
        spread = f", {np.nanmin(values):.1f}–{np.nanmax(values):.1f} {unit}" if len(values) else ""
        lines.append(f"{method}: {int(part['completed'].sum())}/{len(part)} goals completed "
                     f"({int(near['completed'].sum())}/{len(near)} within {TARGET_MARGIN_M * 100:.0f} cm of the "
                     f"teaching goals' hull){spread}{turned_note(done)}")
    return lines


def session_teaching_goals(directory) -> np.ndarray:
    """The teaching goals (k, 2) m of the session in ``directory``: its manifest's
    ``teaching_goals`` session fact, else the goals of its recorded demonstrations."""
    from pathlib import Path

    from recorder.files.manifest import SessionManifest

    manifest = SessionManifest.load(Path(directory))
    goals = manifest.session.get("teaching_goals")
    if not goals:
        goals = sorted({tuple(demo.get("goal_xy", ())) for demo in manifest.demos if demo.get("goal_xy")})
    try:
        goals = np.atleast_2d(np.asarray(goals, dtype=float))
    except (TypeError, ValueError):
        goals = np.zeros((0, 0))
    if goals.ndim != 2 or goals.shape[1] != 2 or len(goals) == 0:
        raise UserError(f"{Path(directory) / 'manifest.json'}: no teaching goals ('teaching_goals' [[x, y], ...] "
                        f"in the session facts) to lay the goal map around")
    return goals


def target_lines(frame, skill: str, demonstration_mean: float | None) -> list[str]:
    """The issue's targets per method, within :data:`TARGET_MARGIN_M` of the
    teaching goals' hull: every goal completes, and the learned grams are at
    least 0.9× the demonstrations' mean (``demonstration_mean`` g; None: not
    judged) or the block lands within 1 cm."""
    lines = []
    for method, part in frame.groupby("method", sort=False):
        near = part[part["hull_distance_m"] <= TARGET_MARGIN_M + 1e-9]
        done = near[near["completed"]]
        if skill == "place":
            good = int((done["placement_error_m"] < 0.01).sum())
            measure = "placed within 1 cm"
        elif demonstration_mean is not None and np.isfinite(demonstration_mean):
            good = int((done["grams"] >= 0.9 * demonstration_mean).sum())
            measure = f"≥ 0.9 × the demonstrations' {demonstration_mean:.1f} g"
        else:
            good, measure = None, ""
        text = (f"{method}: within {TARGET_MARGIN_M * 100:.0f} cm of the teaching goals' hull "
                f"{len(done)}/{len(near)} goals completed")
        if good is not None:
            text += f", {good}/{len(near)} {measure}"
        text += turned_note(done)
        failed = near[~near["completed"]]
        if len(failed):
            reasons = sorted({short_reason(r) for r in failed["reason"]})
            text += f" (not completed: {', '.join(reasons)})"
        lines.append(text)
    return lines
