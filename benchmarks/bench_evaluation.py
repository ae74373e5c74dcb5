"""Wall time of evaluation trials and where it goes; estimate of a full evaluation.

A trial (``evaluation.trials.run_trial``) spends its time in four places:

- world: building the replay world and letting the beans settle (physics too);
- ik: iterative inverse kinematics of the whole trajectory (§ IK module);
- physics: ``TeachingWorld.step`` (pybullet ``stepSimulation`` with the beans);
- control: joint-state reads, inverse dynamics, tool-error measurement.

The skill executed is the teacher's intended path (``evaluation.nominal_paths``)
at each session's held-out goal, with the session's default bean count, or the
demonstrations of a recorded session (``--session DIR``: its first demo).
The estimate of a full default evaluation (scoop and pour, 18 demo replays +
10 KLfD + 10 GMM+GMR trials each) divides the measured per-trial wall time by
the measured parallel speed-up of ``--workers`` processes.

Usage::

    python benchmarks/bench_evaluation.py                      # scoop and pour, 2 trials each + a 2-worker run
    python benchmarks/bench_evaluation.py --skills scoop --trials 3 --no-parallel
    python benchmarks/bench_evaluation.py --session runs/scoop --skills scoop
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.executors import run_local  # noqa: E402
from evaluation.nominal_paths import nominal_path  # noqa: E402
from evaluation.trials import TrialSpec, run_trial, trial_seed  # noqa: E402
from recorder.teacher.session_config import load_session  # noqa: E402

SESSIONS = Path(__file__).resolve().parents[1] / "sessions"
PARTS = ("world", "ik", "physics", "control", "measure")
FULL_TRIALS_PER_SKILL = 18 + 10 + 10


def _specs(skill: str, trials: int, session_dir: str | None, beans: int | None) -> list[TrialSpec]:
    config = load_session(SESSIONS / f"{skill}.toml")
    facts = config.to_dict()
    world_options = {key: facts[key] for key in ("time_step", "settle_time", "spoon_load") if key in facts}
    if session_dir:
        from recorder.files.session_reader import read_session

        demo = read_session(session_dir)[0]
        t, x, source = np.asarray(demo.demonstration.t), np.asarray(demo.demonstration.x), str(demo.path)
    else:
        t, x = nominal_path(skill)
        source = "nominal path"
    location = f"held-out {config.evaluation_goal}"
    return [TrialSpec(skill=skill, method="klfd", location=location, goal_xy=config.evaluation_goal, trial=k,
                      seed=trial_seed(0, skill, location, k), t=t, x=x,
                      n_beans=config.n_beans if beans is None else beans, source=source,
                      world_options=world_options) for k in range(trials)]


def _sim_seconds(result) -> float:
    return float(result.series["t"][-1]) if result.series else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", default="scoop,pour")
    parser.add_argument("--trials", type=int, default=2, help="sequential trials per skill")
    parser.add_argument("--beans", type=int, default=None, help="default: the session file's")
    parser.add_argument("--session", default=None, help="replay this session's first demo instead of the nominal path")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--no-parallel", action="store_true", help="skip the parallel run")
    args = parser.parse_args()

    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    per_trial, per_trial_cpu = {}, {}
    for skill in args.skills.split(","):
        specs = _specs(skill, args.trials, args.session, args.beans)
        print(f"\n{skill}: {specs[0].n_beans} beans, skill {specs[0].t[-1]:.1f} s ({specs[0].source}), "
              f"goal {specs[0].goal_xy}")
        walls, cpus, sims, parts = [], [], [], {p: [] for p in PARTS}
        for spec in specs:
            result = run_trial(spec)
            walls.append(result.timings["wall"])
            cpus.append(result.timings["cpu"])
            sims.append(_sim_seconds(result))
            for part in PARTS:
                parts[part].append(result.timings.get(part, 0.0))
            print(f"  trial {spec.trial}: {walls[-1]:6.1f} s wall, {cpus[-1]:6.1f} s CPU, {sims[-1]:.2f} s simulated, "
                  f"{result.row['grams']:.1f} g, tracking {result.row['tracking_error_m'] * 1000:.2f} mm"
                  + ("" if result.row["completed"] else f"  NOT COMPLETED: {result.row['reason']}"))
        wall = float(np.mean(walls))
        other = wall - sum(np.mean(parts[p]) for p in PARTS)
        print(f"  mean per trial: wall {wall:.1f} s, CPU {np.mean(cpus):.1f} s; " + ", ".join(
            f"{p} {np.mean(parts[p]):.2f} s ({100 * np.mean(parts[p]) / wall:.0f} %)" for p in PARTS)
            + f", other {other:.2f} s")
        print(f"  physics per simulated second {np.mean(parts['physics']) / np.mean(sims):.2f} s "
              f"(replay, settle excluded)")
        per_trial[skill] = wall
        per_trial_cpu[skill] = float(np.mean(cpus))

    speedup = 1.0
    if not args.no_parallel and args.workers > 1:
        skill = next(iter(per_trial))
        specs = _specs(skill, 2 * args.workers, args.session, args.beans)
        start = time.perf_counter()
        run_local(specs, workers=args.workers, progress=False)
        wall = time.perf_counter() - start
        speedup = per_trial[skill] * len(specs) / wall
        print(f"\nparallel: {len(specs)} {skill} trials on {args.workers} workers in {wall:.1f} s "
              f"({wall / len(specs):.1f} s per trial, speed-up {speedup:.2f}x over sequential)")

    total = sum(FULL_TRIALS_PER_SKILL * wall for wall in per_trial.values()) / speedup
    ideal = sum(FULL_TRIALS_PER_SKILL * cpu for cpu in per_trial_cpu.values()) / max(1, args.workers)
    print(f"\nestimate, full default evaluation of {', '.join(per_trial)} ({FULL_TRIALS_PER_SKILL} trials each): "
          f"{total / 60:.1f} min from measured wall time at speed-up {speedup:.2f}x "
          f"-> {'under' if total < 1200 else 'OVER'} 20 min; "
          f"{ideal / 60:.1f} min from CPU time on {args.workers} otherwise idle cores")
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
