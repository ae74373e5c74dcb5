"""Reading a recorded session for learning, beside today's reader (commit
``TODAY``), not a test.

    python benchmarks/bench_session_read.py runs/quick/scoop      # any session directory
    python benchmarks/bench_session_read.py DIR --repeats 5

Times ``read_session(DIR)`` (what ``klfd learn`` reads: the tool poses in the
object frame and the events, the rest decoded on first use) and, separately,
the first access of every raw channel (joint states, base-frame poses,
wrench, bean counts: what ``klfd inspect``, the evaluation's replays and the
teaching station use), once with today's reader and once with this
checkout's, each in a fresh process, alternating. Prints medians of the
wall time and of the process's CPU time (``time.process_time``: on a shared
machine the wall time grows with the load), the ratios, and checks that
both give identical arrays. Today's code comes from
``git archive TODAY`` (or ``--today DIR``).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_beans import TODAY, checkout_today  # noqa: E402

_CHILD = r"""
import json, pickle, sys, time
root, directory, dump = sys.argv[1:4]
sys.path.insert(0, root)
from pathlib import Path
if (Path(root) / "recorder" / "files").is_dir():  # by the layout of root, not by trying imports
    from recorder.files.session_reader import read_session
else:  # today's flat layout
    from recorder.session_reader import read_session
start, cpu = time.perf_counter(), time.process_time()
demos = read_session(directory)
read, read_cpu = time.perf_counter() - start, time.process_time() - cpu
start, cpu = time.perf_counter(), time.process_time()
raw = [(d.joint_positions, d.joint_velocities, d.joint_efforts, d.tool_pose_base, d.hand_wrench, d.bean_times,
        d.beans_in_spoon, d.beans_in_cup, d.grams_in_spoon, d.grams_in_cup) for d in demos]
rest, rest_cpu = time.perf_counter() - start, time.process_time() - cpu
if dump:
    with open(dump, "wb") as f:
        pickle.dump([(d.times, d.tool_pose_object, d.demonstration.t, d.demonstration.x, d.events, r)
                     for d, r in zip(demos, raw)], f)
print(json.dumps({"read_s": read, "rest_s": rest, "read_cpu_s": read_cpu, "rest_cpu_s": rest_cpu, "demos": len(demos),
                  "samples": int(sum(len(d.times) for d in demos))}))
"""


def _run(root: Path, directory: str, dump: str = "") -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(root), directory, dump], check=True,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(root)})
    return json.loads(out.stdout.strip().splitlines()[-1])


def _same(a, b) -> bool:
    import numpy as np

    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("directory", help="a session directory (demos/*.mcap, manifest.json)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--today", default=None, help="a checkout of today's code (default: git archive)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        today = Path(args.today) if args.today else checkout_today(Path(scratch) / "today")
        print(f"{args.directory}: today {TODAY} ({today}) beside {ROOT}; load average {os.getloadavg()[0]:.1f}")
        runs = {"today": [], "now": []}
        for k in range(args.repeats):
            for name in (("today", "now") if k % 2 == 0 else ("now", "today")):
                dump = str(Path(scratch) / f"{name}.pickle") if k == 0 else ""
                runs[name].append(_run(today if name == "today" else ROOT, args.directory, dump))
        with open(Path(scratch) / "today.pickle", "rb") as a, open(Path(scratch) / "now.pickle", "rb") as b:
            same = _same(pickle.load(a), pickle.load(b))
    first = runs["now"][0]
    print(f"{first['demos']} demonstrations, {first['samples']} samples; medians of {args.repeats} fresh processes")
    for clock in ("wall", "CPU"):
        read, rest = ("read_s", "rest_s") if clock == "wall" else ("read_cpu_s", "rest_cpu_s")
        for every, label in ((False, "read_session (learning)"), (True, "every channel")):
            old = statistics.median(r[read] + (r[rest] if every else 0.0) for r in runs["today"])
            new = statistics.median(r[read] + (r[rest] if every else 0.0) for r in runs["now"])
            print(f"   {label:26s} {clock:4s} today {old * 1000:8.1f} ms   now {new * 1000:7.1f} ms   "
                  f"ratio {old / max(new, 1e-9):6.1f}x")
    print(f"   identical arrays and events: {'yes' if same else 'NO'}; load average {os.getloadavg()[0]:.1f}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
