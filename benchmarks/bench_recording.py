"""What recording costs per physics step, beside today's writer (commit
``TODAY``), not a test.

    python benchmarks/bench_recording.py                 # 4800 steps, 3 runs each
    python benchmarks/bench_recording.py --steps 2400 --repeats 5

In a fresh process per run (today's checkout or this one, alternating), the
place world without beans is stepped with the teacher's hand moving
(``world.step`` then ``world.state()``, the smallest thing a teaching step
does) and every state goes to a ``DemoWriter`` at once, interleaved as the
daemon does. Each part is timed in CPU seconds of the process
(``time.process_time``), so other processes on a shared machine do not land
in the figures. Printed: the writer's amortised cost per step (buffering,
the encoding and compression at each flush, the close) as a fraction of
``step + state``, today and now, and the ratio. The goal: under 10 %.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_beans import checkout_today  # noqa: E402

_CHILD = r"""
import json, sys, tempfile, time
root, steps = sys.argv[1], int(sys.argv[2])
sys.path.insert(0, root)
import numpy as np
from pathlib import Path
if (Path(root) / "recorder" / "files").is_dir():  # by the layout of root, not by trying imports
    from recorder.files.mcap_writer import DemoWriter
    from recorder.teacher.session_config import load_session
    from recorder.world.world import TeachingWorld
else:  # today's flat layout
    from recorder.mcap_writer import DemoWriter
    from recorder.session_config import load_session
    from recorder.world import TeachingWorld
world = TeachingWorld(load_session(Path(root) / "sessions" / "place.toml").world_config())
clock = time.process_time
with tempfile.TemporaryDirectory() as directory:
    writer = DemoWriter(Path(directory) / "000.mcap", {"skill": "place"}, Path(world.urdf_path).read_text(),
                        world.joint_names, world.base_link_name, world.object_frame, world.time, block_frame=True)
    p0, q0 = world.tool_pose()
    step = state = write = 0.0
    for k in range(steps):
        target = (p0 + np.array([0.0, 0.0, 0.03 * np.sin(k / 120)]), q0)
        a = clock()
        world.step(hand_target=target)
        b = clock()
        s = world.state()
        c = clock()
        writer.write_state(s)
        d = clock()
        step += b - a
        state += c - b
        write += d - c
    a = clock()
    writer.close({"status": "complete"})
    close = clock() - a
    size = writer.path.stat().st_size
world.close()
print(json.dumps({"step": step / steps, "state": state / steps, "writer": write / steps, "close": close,
                  "bytes": size}))
"""


def _run(root: Path, steps: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(root), str(steps)], check=True, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(root)})
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=4800)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--today", default=None, help="a checkout of today's code (default: git archive)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        today = Path(args.today) if args.today else checkout_today(Path(scratch))
        print(f"place world, {args.steps} steps per run, {args.repeats} runs each; load average "
              f"{os.getloadavg()[0]:.1f}")
        runs = {"today": [], "now": []}
        for k in range(args.repeats):
            for name in (("today", "now") if k % 2 == 0 else ("now", "today")):
                runs[name].append(_run(today if name == "today" else ROOT, args.steps))
    share = {}
    for name, rows in runs.items():
        fractions = [(r["writer"] + r["close"] / args.steps) / (r["step"] + r["state"]) for r in rows]
        share[name] = statistics.median(fractions)
        med = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
        print(f"   {name:5s}: step {med['step'] * 1e6:6.1f} us + state {med['state'] * 1e6:5.1f} us CPU; writer "
              f"{med['writer'] * 1e6:5.1f} us/step (+ close {med['close'] * 1e3:.0f} ms) = {share[name]:5.1%} of "
              f"step + state (runs: " + ", ".join(f"{f:.1%}" for f in fractions)
              + f"); file {med['bytes'] / 1e6:.2f} MB")
    print(f"   writer share today / now: {share['today'] / share['now']:.2f}x; goal < 10 %: "
          f"{'met' if share['now'] < 0.10 else 'NOT met'}; load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
