"""Cold start of the command line beside today's code (commit ``TODAY``), not a test.

    python benchmarks/bench_cold_start.py runs/quick/scoop     # a recorded 6-demo session
    python benchmarks/bench_cold_start.py DIR --repeats 3

A fresh install is simulated by a fresh copy of the code (``git archive``
of ``TODAY`` and of ``HEAD`` into temporary directories, so no numba cache
exists). For each copy:

1. the install step: today nothing; now ``install.sh``'s warm-up,
   ``klfd.dtw.compile_kernels()`` (timed, once);
2. ``klfd --help`` (``python -m <cli>.main --help``), wall from process start
   to exit;
3. the first ``klfd learn`` of a fresh copy of the session, wall from process
   start to the written model and learning recording, then the second.

Runs alternate between today and now; medians over ``--repeats`` fresh
copies. Beside them ``python -c pass`` (the interpreter's own start, which
no code change can remove) and the load average.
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

CLI = {"today": "klfd.cli.main", "now": "workstation.cli.main"}


def timed(command: list[str], root: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of ``command`` run with ``root`` first on the import
    path; CPU is the child's user + system time, what a quiet machine's wall
    time would be for single-threaded work."""
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(root / ".numba-cache")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=env, cwd=root)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def one_install(name: str, code: Path, session: Path, scratch: Path) -> dict:
    python = sys.executable
    out = {"install": (0.0, 0.0)}
    if name == "now":
        out["install"] = timed([python, "-c", "from klfd.dtw import compile_kernels; compile_kernels()"], code)
    out["help"] = timed([python, "-m", CLI[name], "--help"], code)
    for run in ("first", "second"):
        copy = scratch / f"{name}-{run}"
        shutil.copytree(session, copy, ignore=shutil.ignore_patterns("model", "learn*", "evaluate*"))
        out[run] = timed([python, "-m", CLI[name], "learn", str(copy)], code)
        if not (copy / "model" / "klfd.spd.json").is_file():
            raise SystemExit(f"{name}: no model written")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("session", help="a recorded session directory (demos/, manifest.json)")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    session = Path(args.session).resolve()
    print(f"session {session}; load average {os.getloadavg()[0]:.1f} at start")
    runs = {"today": [], "now": []}
    bare: list[tuple[float, float]] = []
    for k in range(args.repeats):
        for name in (("today", "now") if k % 2 == 0 else ("now", "today")):
            with tempfile.TemporaryDirectory() as scratch:
                scratch = Path(scratch)
                code = archive(TODAY if name == "today" else "HEAD", scratch / "code")
                runs[name].append(one_install(name, code, session, scratch))
        bare.append(timed([sys.executable, "-c", "pass"], ROOT))
    print(f"python -c pass: {statistics.median(b[0] for b in bare):.2f} s wall, "
          f"{statistics.median(b[1] for b in bare):.2f} s CPU (the interpreter alone)")
    print("   seconds: wall / CPU (user + system of the process)")
    for key, label in (("install", "install-time warm-up"), ("help", "klfd --help"),
                       ("first", "first klfd learn (fresh copy)"), ("second", "second klfd learn")):
        old = [statistics.median(r[key][i] for r in runs["today"]) for i in (0, 1)]
        new = [statistics.median(r[key][i] for r in runs["now"]) for i in (0, 1)]
        ratio = f"ratio {old[0] / new[0]:5.2f}x wall, {old[1] / new[1]:5.2f}x CPU" if min(*old, *new) > 0 else ""
        print(f"   {label:30s} today {old[0]:6.2f} / {old[1]:6.2f}   now {new[0]:6.2f} / {new[1]:6.2f}   {ratio}")
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
