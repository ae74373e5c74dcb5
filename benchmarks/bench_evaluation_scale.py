"""The paper profile's evaluation on 2 local workers and on a cluster of
``dask worker`` processes, with the same seeds: per-trial CPU and wall
time, whether the tables are identical, and the 1 -> 2 worker scaling; not
a test.

    python benchmarks/bench_evaluation_scale.py --sessions runs/paper/scoop,runs/paper/pour --out /tmp/scale
    python benchmarks/bench_evaluation_scale.py                          # nominal paths, paper sizes (long)
    python benchmarks/bench_evaluation_scale.py --trials 1 --demos 1 --replays 1 --skills pour --runs local:2,dask:2

Trials per skill (the paper profile, ``workstation.chain.PROFILES["paper"]``):
with ``--sessions``, ``klfd evaluate``'s plan of each session
(``evaluation.session_plan.plan_session`` with its default methods, or
``--methods``: the 6 recorded demonstrations replayed 3 times at their teaching goals, 10 trials
of every learned model at the held-out goal; the session's 450 beans, base
seed 0, so seeds ``trial_seed(0, skill, location, trial)`` as ``klfd run
--profile paper`` has them). Without ``--sessions`` every method executes
the teacher's intended path (``evaluation.nominal_paths``): the same physics
and no recorded session needed.

Runs (``--runs``, default ``local:2,dask:2,dask:1``), one after another:
``local:N`` is ``run_local`` with N worker processes, ``dask:N`` a
``dask scheduler`` with N ``dask worker`` processes on 127.0.0.1
(``evaluation.dask_processes``) and ``run_dask``; ``--today`` adds today's
code (commit ``TODAY``) on 2 local workers. Printed per run: wall time,
mean CPU and wall seconds per trial and skill (CPU seconds are the
worker's own, load-independent), the cores the run obtained (trial CPU
seconds over wall seconds) and the load average sampled through the run
(the machine is shared); then whether every table is identical to the first
run's (rows and every trial's final bean positions), the 1 -> 2 worker
scaling of the Dask runs as ratios, and the Table 1 grams. ``--out DIR``
keeps each run's ``NAME.metrics.csv`` and ``NAME.timings.json`` as it ends.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TODAY = "0266462"
"""The commit compared with (``bench_beans.TODAY``)."""
LOAD_SAMPLE_S = 5.0
"""Seconds between load-average samples during a run."""


def build_specs(skills, trials: int, demos: int, replays: int, sessions=None, methods: str = "") -> list:
    """The trials of the profile (module docstring), in table order; ``methods``
    (comma-separated) replaces each session's default methods."""
    import recorder
    from evaluation.nominal_paths import nominal_path
    from evaluation.trials import TrialSpec, trial_seed

    if (Path(recorder.__file__).parent / "files").is_dir():  # by the folders: see bean_run._new_layout
        from recorder.teacher.goals import EVALUATION_GOAL, TEACHING_GOALS
    else:  # today's layout
        from recorder.goals import EVALUATION_GOAL, TEACHING_GOALS
    if sessions:
        from evaluation.session_plan import default_methods, parse_methods, plan_session

        specs = []
        for directory in sessions:
            chosen = parse_methods(methods) if methods else default_methods(directory)
            specs += plan_session(directory, chosen, trials=trials, replays=replays).specs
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


class LoadSampler:
    """The 1-minute load average sampled every :data:`LOAD_SAMPLE_S` s
    while the ``with`` block runs (``samples``: floats, first at entry)."""

    def __init__(self):
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        while True:
            self.samples.append(os.getloadavg()[0])
            if self._stop.wait(LOAD_SAMPLE_S):
                return

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def _summary(specs, results, wall: float, load: list[float]) -> dict:
    """What a run leaves for the report: rows, per-trial timings, final bean positions."""
    return {"wall": wall, "load": load, "skills": [s.skill for s in specs],
            "trial_wall": [r.timings.get("wall", float("nan")) for r in results],
            "trial_cpu": [r.timings.get("cpu", float("nan")) for r in results],
            "rows": [r.row for r in results],
            "bean_positions": [r.series.get("bean_positions") for r in results]}


def _timed(specs, run) -> dict:
    with LoadSampler() as load:
        start = time.perf_counter()
        results = run(specs)
        wall = time.perf_counter() - start
    return _summary(specs, results, wall, load.samples)


def run_once(kind: str, workers: int, specs) -> dict:
    """One run (``kind`` "local" or "dask", ``workers`` processes) of ``specs``."""
    from evaluation.executors import run_dask, run_local

    if kind == "local":
        return _timed(specs, lambda s: run_local(s, workers=workers, progress=False))
    from evaluation.dask_processes import worker_processes

    with worker_processes(workers) as address:
        return _timed(specs, lambda s: run_dask(s, address, progress=False))


def _child(args) -> int:
    """Today's run: specs built and run with the code on sys.path."""
    from evaluation.executors import run_local

    specs = build_specs(args.skills.split(","), args.trials, args.demos, args.replays,
                        args.sessions.split(",") if args.sessions else None, args.methods)
    with LoadSampler() as load:
        start = time.perf_counter()
        results = run_local(specs, workers=2, progress=False)
        wall = time.perf_counter() - start
    with open(args.child, "wb") as f:
        pickle.dump(_summary(specs, results, wall, load.samples), f)
    return 0


def _run_today(args) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from bench_beans import checkout_today

        today = checkout_today(Path(scratch) / "today")
        out = Path(scratch) / "today.pickle"
        command = [sys.executable, str(Path(__file__).resolve()), "--child", str(out), "--skills", args.skills,
                   "--trials", str(args.trials), "--demos", str(args.demos), "--replays", str(args.replays),
                   "--sessions", args.sessions, "--methods", args.methods]
        subprocess.run(command, check=True, env={**os.environ, "PYTHONPATH": str(today)}, cwd=str(today))
        with open(out, "rb") as f:
            return pickle.load(f)


def parse_runs(text: str) -> list[tuple[str, int]]:
    """'local:2,dask:1' -> [("local", 2), ("dask", 1)]; SystemExit naming --runs otherwise."""
    runs = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        kind, _, count = item.partition(":")
        if kind not in ("local", "dask") or not count.isdigit() or int(count) < 1:
            raise SystemExit(f"--runs: expected KIND:N with KIND local or dask and N >= 1, got {item!r}")
        runs.append((kind, int(count)))
    if not runs:
        raise SystemExit("--runs: expected at least one KIND:N")
    return runs


def run_name(kind: str, workers: int) -> str:
    return f"{kind} {workers} worker{'s' if workers > 1 else ''}"


def _table(rows):
    from evaluation.metrics_table import metrics_frame

    return metrics_frame(rows, versions={})


def _keep(out: Path | None, name: str, summary: dict) -> None:
    if out is None:
        return
    stem = name.replace(" ", "_")
    _table(summary["rows"]).to_csv(out / f"{stem}.metrics.csv", index=False)
    timings = {key: summary[key] for key in ("wall", "load", "skills", "trial_wall", "trial_cpu")}
    (out / f"{stem}.timings.json").write_text(json.dumps(timings, indent=1) + "\n")


def cores_used(summary: dict) -> float:
    """Trial CPU seconds per wall second of the run."""
    import numpy as np

    return float(np.nansum(summary["trial_cpu"]) / summary["wall"])


def _print_run(name: str, summary: dict) -> None:
    import numpy as np

    skills = np.asarray(summary["skills"])
    cpu, wall = np.asarray(summary["trial_cpu"]), np.asarray(summary["trial_wall"])
    per_skill = ", ".join(f"{skill} {cpu[skills == skill].mean():.1f} CPU s / {wall[skills == skill].mean():.1f} s"
                          for skill in dict.fromkeys(summary["skills"]))
    load = summary["load"]
    print(f"   {name:18s} {summary['wall']:7.0f} s wall for {len(cpu)} trials; per trial {np.nanmean(cpu):5.1f} CPU s, "
          f"{np.nanmean(wall):5.1f} s wall ({per_skill}); {cores_used(summary):.2f} cores used; "
          f"load average {np.mean(load):.1f} (min {min(load):.1f}, max {max(load):.1f})")


def compare(summary: dict, reference: dict) -> str:
    """Whether ``summary``'s table and every trial's final bean positions equal ``reference``'s."""
    import numpy as np
    import pandas as pd

    try:
        pd.testing.assert_frame_equal(_table(summary["rows"]), _table(reference["rows"]))
    except AssertionError as error:
        return f"DIFFERS from the table of the first run: {' '.join(str(error).split())[:200]}"
    same_beans = sum(1 for a, b in zip(summary["bean_positions"], reference["bean_positions"])
                     if (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b)))
    n = len(summary["rows"])
    return (f"table identical ({n} rows); final bean positions identical in {same_beans}/{n} trials"
            + ("" if same_beans == n else " (DIFFER)"))


def _print_scaling(one: dict, two: dict, label: str) -> None:
    import numpy as np

    print(f"   {label} 1 -> 2 workers: {one['wall'] / two['wall']:.2f}x wall "
          f"({one['wall']:.0f} s -> {two['wall']:.0f} s); "
          f"cores used {cores_used(one):.2f} -> {cores_used(two):.2f}; CPU s per trial "
          f"{np.nanmean(one['trial_cpu']):.1f} -> {np.nanmean(two['trial_cpu']):.1f} "
          f"({np.nanmean(two['trial_cpu']) / np.nanmean(one['trial_cpu']):.2f}x); load average "
          f"{np.mean(one['load']):.1f} and {np.mean(two['load']):.1f}")


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", default="scoop,pour", help="skills of the nominal-path trials")
    parser.add_argument("--trials", type=int, default=10, help="trials per learned method")
    parser.add_argument("--demos", type=int, default=6, help="demonstrations replayed (nominal specs)")
    parser.add_argument("--replays", type=int, default=3, help="replays per demonstration")
    parser.add_argument("--sessions", default="", help="comma-separated learned session directories")
    parser.add_argument("--methods", default="", help="with --sessions: methods instead of the sessions' defaults")
    parser.add_argument("--runs", default="local:2,dask:2,dask:1", help="runs in order, KIND:N (local or dask)")
    parser.add_argument("--today", action="store_true", help="also run today's code on 2 local workers")
    parser.add_argument("--out", default="", help="directory for each run's table and timings")
    parser.add_argument("--child", default="", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return _child(args)
    sys.path.insert(0, str(ROOT))
    import pandas as pd

    from evaluation.metrics_table import format_table

    runs_asked = parse_runs(args.runs)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    specs = build_specs(args.skills.split(","), args.trials, args.demos, args.replays,
                        args.sessions.split(",") if args.sessions else None, args.methods)
    counts = pd.Series([(s.skill, s.method) for s in specs]).value_counts(sort=False)
    print(f"{len(specs)} trials ({', '.join(f'{k[0]} {k[1]} {v}' for k, v in counts.items())}); "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
    runs = {}
    for kind, workers in runs_asked:
        name = run_name(kind, workers)
        runs[name] = run_once(kind, workers, specs)
        _keep(out, name, runs[name])
        _print_run(name, runs[name])
        sys.stdout.flush()
    if args.today:
        runs["today local 2 workers"] = _run_today(args)
        _keep(out, "today local 2 workers", runs["today local 2 workers"])
        _print_run("today local 2 workers", runs["today local 2 workers"])
    first_name = next(iter(runs))
    for name, summary in list(runs.items())[1:]:
        if not name.startswith("today"):
            print(f"   {name} against {first_name}: {compare(summary, runs[first_name])}")
    for kind in ("dask", "local"):
        if run_name(kind, 1) in runs and run_name(kind, 2) in runs:
            _print_scaling(runs[run_name(kind, 1)], runs[run_name(kind, 2)], kind)
    if "today local 2 workers" in runs and "local 2 workers" in runs:
        import numpy as np

        old, new = runs["today local 2 workers"], runs["local 2 workers"]
        print(f"   today / now, 2 local workers: {old['wall'] / new['wall']:.2f}x wall, "
              f"{np.nansum(old['trial_cpu']) / np.nansum(new['trial_cpu']):.2f}x trial CPU")
        print("\ntoday:\n" + format_table(pd.DataFrame(_table(old["rows"])), with_paper=False))
    print(f"\n{first_name}:\n" + format_table(_table(runs[first_name]["rows"])))
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
