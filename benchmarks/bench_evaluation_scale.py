"""The paper profile's evaluation on 2 local workers and on a cluster of
``dask worker`` processes, with the same seeds, beside today's world
(commit ``TODAY``); not a test.

    python benchmarks/bench_evaluation_scale.py                          # scoop and pour, the paper profile (long)
    python benchmarks/bench_evaluation_scale.py --trials 2 --demos 2 --replays 1 --skills scoop
    python benchmarks/bench_evaluation_scale.py --sessions runs/paper/scoop,runs/paper/pour   # learned models

Trials per skill (the paper profile): 6 demonstrations × 3 replays at the
teaching goals ("demos"), 10 trials of "klfd" and 10 of "gmm_gmr" at the
held-out goal, 450 beans, seeds ``trial_seed(0, skill, location, trial)``.
With ``--sessions`` the trials are ``klfd evaluate``'s plan of each session
(``evaluation.session_plan.plan_session``: the recorded demonstrations and
the learned models); without, every method executes the teacher's intended
path (``evaluation.nominal_paths``), which costs the same physics and needs
no recorded session.

Runs, in this order: this checkout on 2 local worker processes
(``run_local``); a ``dask scheduler`` with 1, then 2 ``dask worker``
processes on 127.0.0.1 (``evaluation.dask_processes``); with ``--today``
also today's code on 2 local workers (a child process on a ``git archive``
of ``TODAY``, the same specs). Printed: wall time of each run, mean wall
and CPU seconds per trial, the 1 → 2 worker scaling of the Dask runs,
today / now, whether every table is identical to the local one, and the
Table 1 grams.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TODAY = "0266462"
"""The commit compared with (``bench_beans.TODAY``)."""


def build_specs(skills, trials: int, demos: int, replays: int, sessions=None) -> list:
    """The trials of the profile (module docstring), in table order."""
    from evaluation.nominal_paths import nominal_path
    from evaluation.trials import TrialSpec, trial_seed

    import recorder

    if (Path(recorder.__file__).parent / "files").is_dir():  # by the folders: see bean_run._new_layout
        from recorder.teacher.goals import EVALUATION_GOAL, TEACHING_GOALS
    else:  # today's layout
        from recorder.goals import EVALUATION_GOAL, TEACHING_GOALS
    if sessions:
        from evaluation.session_plan import default_methods, plan_session

        specs = []
        for directory in sessions:
            specs += plan_session(directory, default_methods(directory), trials=trials, replays=replays).specs
        return specs
    specs = []
    for skill in skills:
        t, x = nominal_path(skill)

        def spec(method, location, goal, trial):
            return TrialSpec(skill=skill, method=method, location=location, goal_xy=tuple(goal), trial=trial,
                             seed=trial_seed(0, skill, location, trial), t=t, x=x, n_beans=450,
                             source="nominal path")

        goals = TEACHING_GOALS[skill]
        for k in range(demos * replays):
            goal = goals[(k // replays) // 2 % len(goals)]
            location = f"teach {tuple(goal)}"
            specs.append(spec("demos", location, goal, sum(1 for s in specs if s.location == location)))
        for method in ("klfd", "gmm_gmr"):
            specs += [spec(method, f"held-out {EVALUATION_GOAL[skill]}", EVALUATION_GOAL[skill], k)
                      for k in range(trials)]
    return specs


def _summary(results, wall: float) -> dict:
    rows = [r.row for r in results]
    return {"wall": wall, "trial_wall": [r.timings.get("wall", float("nan")) for r in results],
            "trial_cpu": [r.timings.get("cpu", float("nan")) for r in results], "rows": rows}


def _child(args) -> int:
    """Today's run: specs built and run with the code on sys.path."""
    from evaluation.executors import run_local

    specs = build_specs(args.skills.split(","), args.trials, args.demos, args.replays,
                        args.sessions.split(",") if args.sessions else None)
    start = time.perf_counter()
    results = run_local(specs, workers=2, progress=False)
    with open(args.child, "wb") as f:
        pickle.dump(_summary(results, time.perf_counter() - start), f)
    return 0


def _table(rows):
    from evaluation.report import metrics_frame

    return metrics_frame(rows, versions={})


def _print_run(name: str, summary: dict) -> None:
    import numpy as np

    n = len(summary["rows"])
    print(f"   {name:22s} {summary['wall']:8.1f} s wall for {n} trials; per trial "
          f"{np.mean(summary['trial_wall']):6.1f} s wall, {np.mean(summary['trial_cpu']):6.1f} s CPU")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", default="scoop,pour")
    parser.add_argument("--trials", type=int, default=10, help="trials per learned method")
    parser.add_argument("--demos", type=int, default=6, help="demonstrations replayed (nominal specs)")
    parser.add_argument("--replays", type=int, default=3, help="replays per demonstration")
    parser.add_argument("--sessions", default="", help="comma-separated learned session directories")
    parser.add_argument("--today", action="store_true", help="also run today's code on 2 local workers")
    parser.add_argument("--child", default="", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return _child(args)
    sys.path.insert(0, str(ROOT))
    import numpy as np
    import pandas as pd

    from evaluation.dask_processes import worker_processes
    from evaluation.executors import run_dask, run_local
    from evaluation.report import format_table

    specs = build_specs(args.skills.split(","), args.trials, args.demos, args.replays,
                        args.sessions.split(",") if args.sessions else None)
    print(f"{len(specs)} trials ({', '.join(sorted({s.skill for s in specs}))}); {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}")
    runs = {}
    start = time.perf_counter()
    runs["now, 2 local workers"] = _summary(run_local(specs, workers=2, progress=False), time.perf_counter() - start)
    for n in (1, 2):
        with worker_processes(n) as address:
            start = time.perf_counter()
            results = run_dask(specs, address, progress=False)
            runs[f"now, dask {n} worker{'s' if n > 1 else ''}"] = _summary(results, time.perf_counter() - start)
    if args.today:
        with tempfile.TemporaryDirectory() as scratch:
            sys.path.insert(0, str(ROOT / "benchmarks"))
            from bench_beans import checkout_today

            today = checkout_today(Path(scratch) / "today")
            out = Path(scratch) / "today.pickle"
            command = [sys.executable, str(Path(__file__).resolve()), "--child", str(out), "--skills", args.skills,
                       "--trials", str(args.trials), "--demos", str(args.demos), "--replays", str(args.replays),
                       "--sessions", args.sessions]
            subprocess.run(command, check=True, env={**os.environ, "PYTHONPATH": str(today)}, cwd=str(today))
            with open(out, "rb") as f:
                runs["today, 2 local workers"] = pickle.load(f)
    for name, summary in runs.items():
        _print_run(name, summary)
    reference = _table(runs["now, 2 local workers"]["rows"])
    for name, summary in runs.items():
        if name.startswith("now, dask"):
            try:
                pd.testing.assert_frame_equal(_table(summary["rows"]), reference)
                same = "identical to the local table"
            except AssertionError as error:
                same = f"DIFFERS from the local table: {str(error).splitlines()[0]}"
            print(f"   {name}: {same}")
    one, two = runs["now, dask 1 worker"]["wall"], runs["now, dask 2 workers"]["wall"]
    print(f"   dask scaling 1 -> 2 workers: {one / two:.2f}x ({one:.0f} s -> {two:.0f} s)")
    if "today, 2 local workers" in runs:
        old, new = runs["today, 2 local workers"], runs["now, 2 local workers"]
        print(f"   today / now, 2 local workers: {old['wall'] / new['wall']:.2f}x wall, "
              f"{np.sum(old['trial_cpu']) / np.sum(new['trial_cpu']):.2f}x trial CPU")
        for label, summary in (("today", old), ("now", new)):
            print(f"\n{label}:\n" + format_table(pd.DataFrame(_table(summary["rows"])), with_paper=False))
    else:
        print("\n" + format_table(reference, with_paper=False))
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
