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
import io
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TODAY = "0266462"
CLI = {"today": "klfd.cli.main", "now": "workstation.cli.main"}


def archive(commit: str, directory: Path) -> Path:
    data = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(directory)
    return directory


def timed(command: list[str], root: Path) -> float:
    """Wall seconds of ``command`` run with ``root`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(root / ".numba-cache")}
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=env, cwd=root)
    return time.perf_counter() - start


def one_install(name: str, code: Path, session: Path, scratch: Path) -> dict:
    python = sys.executable
    out = {"install": 0.0}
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
    bare = []
    for k in range(args.repeats):
        for name in (("today", "now") if k % 2 == 0 else ("now", "today")):
            with tempfile.TemporaryDirectory() as scratch:
                scratch = Path(scratch)
                code = archive(TODAY if name == "today" else "HEAD", scratch / "code")
                runs[name].append(one_install(name, code, session, scratch))
        bare.append(timed([sys.executable, "-c", "pass"], ROOT))
    print(f"python -c pass: {statistics.median(bare):.2f} s (the interpreter alone)")
    for key, label in (("install", "install-time warm-up"), ("help", "klfd --help"),
                       ("first", "first klfd learn (fresh copy)"), ("second", "second klfd learn")):
        old = statistics.median(r[key] for r in runs["today"])
        new = statistics.median(r[key] for r in runs["now"])
        ratio = f"ratio {old / new:5.2f}x" if new > 0 and old > 0 else ""
        print(f"   {label:30s} today {old:6.2f} s   now {new:6.2f} s   {ratio}")
    print(f"load average at end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
