"""The bean world beside today's (commit ``TODAY``): speed and grams, not a test.

    python benchmarks/bench_beans.py                       # scoop and pour, 4 demos + 4 trials each, ~30 min loaded
    python benchmarks/bench_beans.py --skills scoop --seeds 2 --kinds demo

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
(or ``--today DIR``, a checkout of it).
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


def checkout_today(directory: Path) -> Path:
    """Extract commit ``TODAY`` into ``directory`` (the code these benchmarks compare with)."""
    return archive(TODAY, directory)


def one_run(root: Path, kind: str, skill: str, seed: int) -> dict:
    """Run ``bean_run.py`` against the code in ``root``; its JSON result."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bean_run.py"), "--root", str(root),
                          "--kind", kind, "--skill", skill, "--seed", str(seed)],
                         check=True, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(root)})
    return json.loads(out.stdout.strip().splitlines()[-1])


def _mean_sd(values) -> tuple[float, float]:
    values = list(values)
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skills", default="scoop,pour")
    parser.add_argument("--kinds", default="demo,trial")
    parser.add_argument("--seeds", type=int, default=4, help="runs per skill and kind")
    parser.add_argument("--today", default=None, help="a checkout of today's code (default: git archive)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        today = Path(args.today) if args.today else checkout_today(Path(scratch))
        print(f"today: {TODAY} ({today}); now: {ROOT}; {os.cpu_count()} cores, "
              f"load average {os.getloadavg()[0]:.1f} at start")
        for skill in args.skills.split(","):
            for kind in args.kinds.split(","):
                runs = {"today": [], "now": []}
                for seed in range(args.seeds):
                    order = ("today", "now") if seed % 2 == 0 else ("now", "today")
                    for name in order:
                        runs[name].append(one_run(today if name == "today" else ROOT, kind, skill, seed))
                    print(f"   {skill} {kind} seed {seed}: " + "   ".join(
                        f"{name} {runs[name][-1]['grams']:5.1f} g {runs[name][-1]['cpu_s']:6.1f} s CPU"
                        for name in ("today", "now")), flush=True)
                _report(skill, kind, runs)
        print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


def _report(skill: str, kind: str, runs: dict) -> None:
    speed = {}
    for name, rows in runs.items():
        cpu = sum(r["cpu_s"] for r in rows)
        wall = sum(r["wall_s"] for r in rows)
        simulated = sum(r["simulated_s"] for r in rows)
        speed[name] = cpu / simulated
        grams = _mean_sd(r["grams"] for r in rows)
        sunk = sum(r["sunk"] for r in rows)
        print(f"{skill} {kind:5s} {name:5s}: {cpu / simulated:5.2f} CPU s / simulated s "
              f"({wall / simulated:5.2f} wall) = {simulated / cpu:4.2f}x real time on one core; "
              f"grams {grams[0]:5.1f} ± {grams[1]:4.1f} (n={len(rows)}); sunk beans {sunk}")
    today = _mean_sd(r["grams"] for r in runs["today"])
    now = statistics.fmean(r["grams"] for r in runs["now"])
    within = abs(now - today[0]) <= today[1]
    print(f"{skill} {kind:5s} ratio today/now {speed['today'] / speed['now']:4.2f}x; grams now - today "
          f"{now - today[0]:+5.1f} g, {'within' if within else 'OUTSIDE'} one sd ({today[1]:.1f} g) of today's\n")


if __name__ == "__main__":
    raise SystemExit(main())
