"""The bean world beside today's (commit ``TODAY``): speed and grams, not a test.

    python benchmarks/bench_beans.py                       # scoop and pour, 4 demos + 4 trials each, ~30 min loaded
    python benchmarks/bench_beans.py --skills scoop --seeds 2 --kinds demo
    python benchmarks/bench_beans.py --steps 240,120 --seeds 3   # this checkout at 1/240 s beside 1/120 s
    python benchmarks/bench_beans.py --skills scoop --kinds teach,trial --seeds 3 --reference 13b4605   # whole paths

For every seed it runs the same scripted demonstration (``demo_outcomes.py``'s
seeds) and the same evaluation trial (the teacher's intended path at the
held-out goal, ``bench_evaluation.py``'s seeds) once with today's code and
once with this checkout's, each in a fresh process
(``benchmarks/bean_run.py``), alternating which goes first so machine load
hits both alike. Printed per skill and kind:

- speed: CPU seconds per simulated second (one core; wall beside it), the
  real-time factor on one core (simulated / CPU seconds) and the ratio
  today / now;
- behaviour: grams (mean, standard deviation over the seeds) today and now,
  whether now's mean lies within one standard deviation of today's, and
  beans sunk through the bowl's floor (must be 0).

Today's code comes from ``git archive TODAY`` into a temporary directory
(or ``--today DIR``, a checkout of it; ``--reference COMMIT`` another commit
in its place).

Kind ``teach`` is the whole teaching path of one demonstration as ``klfd
teach`` runs it (``bean_run.py --kind teach``: daemon, world build and
settle, ``teach.rrd``, MCAP file; the session file's demonstration k), the
figure to read for teaching; kind ``trial`` is already the whole
``run_trial``. Beside the whole run each row gives the part that must keep
up with the wall clock (``bean_run.py``'s ``loop_cpu_s``): for ``teach``
the process CPU while the demonstration records (start to end command),
for ``trial`` the replay loop; not the world's build and settle or start-up.
Kind ``teach`` needs a reference with the ``recorder.teacher``
layout (not ``TODAY``).

``--steps A,B`` compares instead this checkout's world at a physics step of
1/A s (the reference, in the place of today) and 1/B s, the same seeds,
alternating; the rows then also give the tracking (demonstration: the
tool's distance from the hand's target; trial: the replay controller's
error), mean and largest over the runs, in mm.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TODAY = "0266462"
"""The commit the bean-world work started from."""


def archive(commit: str, directory: Path) -> Path:
    """Extract ``commit`` of this repository (``git archive``) into ``directory``."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(directory)
    return directory


def checkout_today(directory: Path, commit: str = TODAY) -> Path:
    """Extract ``commit`` (default ``TODAY``) into ``directory`` (the code these benchmarks compare with)."""
    return archive(commit, directory)


def one_run(root: Path, kind: str, skill: str, seed: int, time_step: float | None = None) -> dict:
    """Run ``bean_run.py`` against the code in ``root`` (at physics step
    ``time_step`` s, None: the world's own); its JSON result."""
    step = [] if time_step is None else ["--time-step", repr(time_step)]
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bean_run.py"), "--root", str(root),
                          "--kind", kind, "--skill", skill, "--seed", str(seed), *step],
                         check=True, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(root)})
    return json.loads(out.stdout.strip().splitlines()[-1])


def _mean_sd(values) -> tuple[float, float]:
    values = list(values)
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", default="scoop,pour")
    parser.add_argument("--kinds", default="demo,trial")
    parser.add_argument("--seeds", type=int, default=4, help="runs per skill and kind")
    parser.add_argument("--today", default=None, help="a checkout of today's code (default: git archive)")
    parser.add_argument("--reference", default=TODAY, help=f"the commit to compare with (default {TODAY})")
    parser.add_argument("--steps", default=None,
                        help="A,B: this checkout at 1/A s beside 1/B s (physics steps per second) instead of today")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        if args.steps:
            rates = [float(v) for v in args.steps.split(",")]
            if len(rates) != 2 or not all(r > 0 for r in rates):
                parser.error(f"--steps: expected two positive rates A,B (Hz), got {args.steps!r}")
            variants = {f"1/{r:g}": (ROOT, 1.0 / r) for r in rates}
            print(f"this checkout {ROOT} at steps {', '.join(variants)} s; ", end="")
        else:
            today = Path(args.today) if args.today else checkout_today(Path(scratch), args.reference)
            variants = {"today": (today, None), "now": (ROOT, None)}
            print(f"today: {args.today or args.reference} ({today}); now: {ROOT}; ", end="")
        print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
        names = list(variants)
        for skill in args.skills.split(","):
            for kind in args.kinds.split(","):
                runs = {name: [] for name in names}
                for seed in range(args.seeds):
                    order = names if seed % 2 == 0 else names[::-1]
                    for name in order:
                        runs[name].append(one_run(variants[name][0], kind, skill, seed, variants[name][1]))
                    print(f"   {skill} {kind} seed {seed}: " + "   ".join(
                        f"{name} {runs[name][-1]['grams']:5.1f} g {runs[name][-1]['cpu_s']:6.1f} s CPU"
                        f"{_tracking(runs[name][-1:])}" for name in names), flush=True)
                _report(skill, kind, runs)
        print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


def _tracking(rows) -> str:
    """Mean and largest tracking error over ``rows`` (mm), where the runs report it."""
    if not all("tracking_mean_m" in r for r in rows):
        return ""
    mean = statistics.fmean(r["tracking_mean_m"] for r in rows) * 1000.0
    return f"; tracking {mean:4.1f} mm mean, {max(r['tracking_max_m'] for r in rows) * 1000.0:4.1f} max"


def _report(skill: str, kind: str, runs: dict) -> None:
    """Print each variant's speed, grams and sunk beans, then the second
    against the first (the reference): speed ratio and the grams' difference."""
    reference, other = list(runs)
    speed = {}
    for name, rows in runs.items():
        cpu = sum(r["cpu_s"] for r in rows)
        wall = sum(r["wall_s"] for r in rows)
        simulated = sum(r["simulated_s"] for r in rows)
        speed[name] = cpu / simulated
        grams = _mean_sd(r["grams"] for r in rows)
        sunk = sum(r["sunk"] for r in rows)
        loop = ""
        if all("loop_cpu_s" in r for r in rows):
            loop_cpu = sum(r["loop_cpu_s"] for r in rows)
            loop_simulated = sum(r.get("loop_simulated_s", r["simulated_s"]) for r in rows)
            loop = (f"; {'recording' if kind == 'teach' else 'stepping loop'} {loop_cpu / loop_simulated:5.2f} "
                    f"CPU s / simulated s = {loop_simulated / loop_cpu:4.2f}x")
        print(f"{skill} {kind:5s} {name:5s}: {cpu / simulated:5.2f} CPU s / simulated s "
              f"({wall / simulated:5.2f} wall) = {simulated / cpu:4.2f}x real time on one core{loop}; "
              f"grams {grams[0]:5.1f} ± {grams[1]:4.1f} (n={len(rows)}); sunk beans {sunk}{_tracking(rows)}")
    before = _mean_sd(r["grams"] for r in runs[reference])
    after = statistics.fmean(r["grams"] for r in runs[other])
    within = abs(after - before[0]) <= before[1]
    print(f"{skill} {kind:5s} ratio {reference}/{other} {speed[reference] / speed[other]:4.2f}x; grams {other} - "
          f"{reference} {after - before[0]:+5.1f} g, {'within' if within else 'OUTSIDE'} one sd ({before[1]:.1f} g) "
          f"of {reference}'s\n")


if __name__ == "__main__":
    raise SystemExit(main())
