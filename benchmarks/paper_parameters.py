"""The paper chain's §4.1 threshold scored on a session's own teaching
locations (leave one location out), never on its held-out goal. Not a test.

    python benchmarks/paper_parameters.py DIR/scoop            # 0.01, 0.005, 0.0025, 0.00125; 2 trials a fold
    python benchmarks/paper_parameters.py DIR/pour --thresholds 0.005,0.0025 --trials 1 --workers 1

For every candidate threshold and every teaching location of the session
``DIR`` (``klfd teach``'s folder): the paper's chain
(``workstation.presets.ROBOT_PAPER`` with that threshold, every other field
as the preset's) learns from the demonstrations taught at the *other*
locations, its SPD is reproduced at 100 Hz (as ``klfd evaluate`` does) and
executed ``--trials`` times at the location left out, in the trial worlds of
``klfd evaluate`` (the session's beans, settle time and time step; the bean
seeds of ``evaluation.trials.trial_seed``; turned about the object where out
of reach). The session's held-out goal is not used.

Printed per threshold: keyframes per demonstration and clusters (mean over
the folds), the mean grams at each left-out location, and the mean over the
folds; beside them the grams the teacher's own demonstrations moved at each
location (recorded in the session). The choice (:func:`chosen_threshold`):
the largest threshold whose mean over the folds is within ``--tie`` grams of
the best mean; among equals, the sparser model (fewer keyframes, §4.1's
aim). Place sessions are scored by the block's distance (lowest wins).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

DEFAULT_THRESHOLDS = (0.01, 0.005, 0.0025, 0.00125)
"""Candidates: the preset's former 5 mm, and factors of 2 either side (weighted units, m)."""
REPRODUCTION_RATE_HZ = 100.0


def teaching_folds(recorded) -> list[tuple[tuple[float, float], list, list]]:
    """Per teaching location, in the order first taught: (goal x, y in m; the
    RecordedDemonstrations taught there; those taught elsewhere)."""
    goals: list[tuple[float, float]] = []
    for demo in recorded:
        goal = (round(float(demo.goal_xy[0]), 6), round(float(demo.goal_xy[1]), 6))
        if goal not in goals:
            goals.append(goal)
    if len(goals) < 2:
        raise SystemExit(f"need demonstrations at two teaching locations at least, found {len(goals)}")
    at = lambda demo, goal: np.allclose(demo.goal_xy, goal, atol=1e-6)  # noqa: E731
    return [(goal, [d for d in recorded if at(d, goal)], [d for d in recorded if not at(d, goal)]) for goal in goals]


def demonstration_measure(demo, skill: str) -> float:
    """What a recorded demonstration moved: grams in the spoon (scoop) or cup (pour) at its end; NaN for place."""
    if skill == "scoop" and len(demo.grams_in_spoon):
        return float(demo.grams_in_spoon[-1])
    if skill == "pour" and len(demo.grams_in_cup):
        return float(demo.grams_in_cup[-1])
    return float("nan")


def fold_specs(directory: Path, thresholds, trials: int, base_seed: int = 0, n_beans: int | None = None):
    """The trials of every (threshold, fold) and what each fold learned.

    Returns (skill, recorded, specs, learned): ``recorded`` the session's
    RecordedDemonstrations, ``specs`` a list of
    ``evaluation.trials.TrialSpec`` (method ``klfd_paper``, location
    'left-out (x, y)'), ``learned[(threshold, goal)]`` =
    (keyframes per demonstration, clusters)."""
    from evaluation.session_plan import WORLD_KEYS, location_label
    from evaluation.trials import TrialSettings, TrialSpec, trial_seed
    from klfd.learning import learn_stages
    from recorder.files.manifest import SessionManifest
    from recorder.files.session_reader import read_session
    from workstation.presets import ROBOT_PAPER

    session = SessionManifest.load(directory).session
    skill = session["skill"]
    beans = int(n_beans if n_beans is not None else session.get("n_beans", 450))
    world_options = {key: session[key] for key in WORLD_KEYS if key in session}
    settings = TrialSettings(turn_about_object=True)
    recorded = sorted(read_session(directory), key=lambda r: r.index)
    specs, learned = [], {}
    for threshold in thresholds:
        config = ROBOT_PAPER.replace(threshold=float(threshold))
        for goal, _, others in teaching_folds(recorded):
            stages = learn_stages([d.demonstration for d in others], config)
            learned[(threshold, goal)] = ([s.n_keyframes for s in stages.keyframe_sequences],
                                          stages.spd.n_clusters)
            reproduction = stages.spd.reproduce(rate_hz=REPRODUCTION_RATE_HZ)
            location = location_label("left-out", goal)
            specs.extend(TrialSpec(skill=skill, method="klfd_paper", location=location, goal_xy=goal, trial=k,
                                   seed=trial_seed(base_seed, skill, location, k), t=np.asarray(reproduction.t),
                                   x=np.asarray(reproduction.x), n_beans=beans,
                                   source=fold_source(threshold, goal),
                                   world_options=world_options, settings=settings)
                         for k in range(trials))
    return skill, recorded, specs, learned


def fold_source(threshold: float, goal) -> str:
    """The trial rows' ``source`` of one (threshold, left-out location)."""
    return f"paper chain, threshold {threshold:g}, without ({goal[0]:.3f}, {goal[1]:.3f})"


def chosen_threshold(means: dict[float, float], tie: float, lower_is_better: bool = False) -> float:
    """The largest threshold whose mean is within ``tie`` of the best one (module docstring)."""
    sign = -1.0 if lower_is_better else 1.0
    best = max(sign * value for value in means.values())
    return max(threshold for threshold, value in means.items() if sign * value >= best - tie)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n")[0])
    parser.add_argument("directory", type=Path, help="a taught session (klfd teach --out DIR)")
    parser.add_argument("--thresholds", default=",".join(f"{t:g}" for t in DEFAULT_THRESHOLDS),
                        help="comma-separated §4.1 thresholds, weighted units")
    parser.add_argument("--trials", type=int, default=2, help="trials at each left-out location")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    parser.add_argument("--beans", type=int, default=None, help="beans per trial (default: the session's)")
    parser.add_argument("--tie", type=float, default=1.0,
                        help="grams (metres for place) within which means count as equal")
    args = parser.parse_args(argv)
    try:
        thresholds = [float(text) for text in args.thresholds.split(",") if text.strip()]
    except ValueError:
        parser.error(f"--thresholds: expected comma-separated numbers, got {args.thresholds!r}")
    if not thresholds or min(thresholds) <= 0 or args.trials < 1:
        parser.error("--thresholds: expected positive numbers; --trials: at least 1")

    from evaluation.executors import run_local
    from evaluation.session_plan import location_label

    skill, recorded, specs, learned = fold_specs(args.directory, thresholds, args.trials, n_beans=args.beans)
    measure = "placement_error_m" if skill == "place" else "grams"
    folds = teaching_folds(recorded)
    started = time.perf_counter()
    rows = [result.row for result in run_local(specs, args.workers, progress=False)]
    wall = time.perf_counter() - started

    print(f"{args.directory}: {skill}, {len(recorded)} demonstrations at {len(folds)} locations, "
          f"{len(specs)} trials in {wall:.0f} s wall")
    teacher = [float(np.mean([demonstration_measure(d, skill) for d in there])) for _, there, _ in folds]
    unit = (lambda v: f"{1000 * v:.1f} mm") if skill == "place" else (lambda v: f"{v:.1f}")
    header = " | ".join(f"({g[0]:.2f}, {g[1]:.2f})" for g, _, _ in folds)
    print(f"| threshold | keyframes per demo | clusters | {header} | mean | completed |")
    print("|---" * (len(folds) + 5) + "|")
    print(f"| teacher's demonstrations | | | {' | '.join(unit(v) for v in teacher)} | {unit(np.mean(teacher))} | |")
    means = {}
    for threshold in thresholds:
        per_fold, done, total, keyframes, clusters = [], 0, 0, [], []
        for goal, _, _ in folds:
            fold_rows = [row for row in rows if row["location"] == location_label("left-out", goal)
                         and row["source"] == fold_source(threshold, goal)]
            values = [row[measure] for row in fold_rows if row["completed"]]
            done, total = done + len(values), total + len(fold_rows)
            per_fold.append(float(np.mean(values)) if values else float("nan"))
            keyframes.extend(learned[(threshold, goal)][0])
            clusters.append(learned[(threshold, goal)][1])
        means[threshold] = float(np.mean(per_fold))
        print(f"| {threshold:g} | {np.mean(keyframes):.1f} | {np.mean(clusters):.1f} | "
              f"{' | '.join(unit(v) for v in per_fold)} | {unit(means[threshold])} | {done}/{total} |")
    choice = chosen_threshold({t: m for t, m in means.items() if np.isfinite(m)}, args.tie,
                              lower_is_better=skill == "place")
    print(f"chosen threshold: {choice:g} (the largest within {args.tie:g} of the best mean over the folds)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
