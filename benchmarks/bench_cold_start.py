"""Cold start of the command line beside today's code (commit ``TODAY``) and
the code before the ahead-of-time kernels and the recording process
(commit ``BEFORE``), not a test.

    python benchmarks/bench_cold_start.py runs/quick/scoop     # a recorded 6-demo session
    python benchmarks/bench_cold_start.py DIR --repeats 3 --skip-today

A fresh install is simulated by a fresh copy of the code (``git archive``
of each commit into a temporary directory: no numba cache, no compiled
kernels, no byte-compiled modules). For each copy:

1. its install step (``install.sh``'s warm-up of that commit, timed once):
   ``TODAY`` nothing; ``BEFORE`` ``klfd.dtw.compile_kernels()`` (numba's
   cache); now ``compile_kernels()`` (the ahead-of-time module and numba's
   cache) and ``python -m compileall`` of the packages;
2. ``klfd --help`` (``python -m <cli>.main --help``), wall from process start
   to exit;
3. the first ``klfd learn`` of a fresh copy of the session, wall from process
   start to exit (the models, ``learn.rrd`` and its blueprints written), then
   the second.

The children run without ``PYTHONDONTWRITEBYTECODE`` (as on a user's
machine: the first command writes the byte code an install did not). CPU is
user + system time of the command and every process it waited for (the
recording process included), so CPU > wall means two cores worked at once.
Runs alternate between the copies; medians over ``--repeats`` fresh copies.
Beside them ``python -c pass`` (the interpreter's own start, which no code
change can remove) and the load average: on a loaded machine wall times
grow with the load, CPU times much less.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_beans import TODAY, archive  # noqa: E402

BEFORE = "858f795"
"""The code before these cold-start changes (DTW through numba's cache, the recording in process)."""

PACKAGES = ["klfd", "recorder", "evaluation", "viewer_blueprints", "workstation", "ros_packages"]
COMPILE_KERNELS = ["-c", "from klfd.dtw import compile_kernels; compile_kernels()"]
CODES = {  # name: (commit, command-line module, install steps as python arguments)
    "today": (TODAY, "klfd.cli.main", []),
    "before": (BEFORE, "workstation.cli.main", [COMPILE_KERNELS]),
    "now": ("HEAD", "workstation.cli.main", [COMPILE_KERNELS, ["-m", "compileall", "-q", *PACKAGES]]),
}


def timed(command: list[str], root: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of ``command`` run in ``root`` with ``root`` first on
    the import path; CPU is user + system time of the command and the
    processes it waited for."""
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(root / ".numba-cache")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=env, cwd=root)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def one_install(name: str, code: Path, session: Path, scratch: Path) -> dict:
    python = sys.executable
    _, cli, steps = CODES[name]
    install = [timed([python, *step], code) for step in steps]
    out = {"install": (sum(t[0] for t in install), sum(t[1] for t in install))}
    out["help"] = timed([python, "-m", cli, "--help"], code)
    for run in ("first", "second"):
        copy = scratch / f"{name}-{run}"
        shutil.copytree(session, copy, ignore=shutil.ignore_patterns("model", "learn*", "evaluate*", "earlier"))
        out[run] = timed([python, "-m", cli, "learn", str(copy)], code)
        for written in ("model/klfd.spd.json", "learn.rrd", "learn.rbl"):
            if not (copy / written).is_file():
                raise SystemExit(f"{name}: {written} not written")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("session", help="a recorded session directory (demos/, manifest.json)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--skip-today", action="store_true",
                        help=f"compare with {BEFORE} only (today's first learn compiles for about 25 CPU s)")
    args = parser.parse_args()
    session = Path(args.session).resolve()
    names = ["before", "now"] if args.skip_today else ["today", "before", "now"]
    print(f"session {session} ({len(list((session / 'demos').glob('*.mcap')))} demonstration files); "
          f"load average {os.getloadavg()[0]:.1f} at start; codes: "
          + ", ".join(f"{name} = {CODES[name][0]}" for name in names))
    runs = {name: [] for name in names}
    bare: list[tuple[float, float]] = []
    for k in range(args.repeats):
        for name in (names if k % 2 == 0 else names[::-1]):
            with tempfile.TemporaryDirectory() as scratch:
                scratch = Path(scratch)
                code = archive(CODES[name][0], scratch / "code")
                runs[name].append(one_install(name, code, session, scratch))
        bare.append(timed([sys.executable, "-c", "pass"], ROOT))
    print(f"python -c pass: {statistics.median(b[0] for b in bare):.2f} s wall, "
          f"{statistics.median(b[1] for b in bare):.2f} s CPU (the interpreter alone)")
    print("   seconds: wall / CPU; ratios: each code's wall / now's wall (CPU / now's CPU)")
    for key, label in (("install", "install-time warm-up"), ("help", "klfd --help"),
                       ("first", "first klfd learn (fresh copy)"), ("second", "second klfd learn")):
        medians = {name: [statistics.median(r[key][i] for r in runs[name]) for i in (0, 1)] for name in names}
        cells = "   ".join(f"{name} {wall:6.2f} / {cpu:6.2f}" for name, (wall, cpu) in medians.items())
        now_wall, now_cpu = medians["now"]
        ratios = ", ".join(f"{name} {wall / now_wall:5.2f}x ({cpu / now_cpu:5.2f}x)"
                           for name, (wall, cpu) in medians.items() if name != "now" and min(wall, cpu) > 0)
        print(f"   {label:30s} {cells}   {ratios}")
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
