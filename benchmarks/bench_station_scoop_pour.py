"""The teaching station's relearning of the two-object skill after each
``end`` (issue 22's target: live relearning under 100 ms).

    klfd teach sessions/scoop_pour.toml --out DIR      # 9 hybrid demonstrations (or --small: 3)
    python benchmarks/bench_station_scoop_pour.py DIR
    python benchmarks/bench_station_scoop_pour.py DIR --repetitions 5

The recorded demonstrations of DIR are handed one by one, in index order, to
the station's learner (``workstation.station.live_learning.LiveLearner.relearn``,
on this thread, after its warm-up), each with its objects' frames as the
station's in-memory demonstrations carry them: the one-frame KLfD relearned
incrementally ("klfd"), then the task-parameterised SPD learned from all of
them (``klfd.task_learning.learn_task_stages`` on
``workstation.learn_session.task_frames_of``'s inputs, its chain
incremental too, "klfd_task"). Printed per number of demonstrations: the
station's own measures, wall and CPU ms of the learning thread
(``time.thread_time``), and the same of the whole ``relearn`` call (the
model files written, three for this skill, included); medians over the
repetitions, each on a fresh learner. The
load average is printed before and after: the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("directory", type=Path, help="a taught scoop_pour session")
    parser.add_argument("--repetitions", type=int, default=3)
    args = parser.parse_args(argv)

    from workstation.learn_session import LearnSettings, read_usable
    from workstation.station.live_learning import LiveLearner

    used, _ = read_usable(args.directory)
    if used[0].object_frames is None:
        print(f"{args.directory}: not a session of several objects", file=sys.stderr)
        return 2
    print(f"{args.directory}: {len(used)} demonstrations; load average before {os.getloadavg()[0]:.2f}")
    figures: dict[int, list[tuple[float, ...]]] = {}
    for _ in range(args.repetitions):
        with tempfile.TemporaryDirectory() as out:
            learner = LiveLearner(Path(out) / "model", settings=LearnSettings(write_recording=False))
            try:
                learner.wait_idle(120)  # warmed up
                for count, recorded in enumerate(used, start=1):
                    cpu, wall = time.thread_time(), time.perf_counter()
                    result = learner.relearn(recorded.demonstration, recorded)
                    cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
                    figures.setdefault(count, []).append(tuple(1000 * v for v in (
                        result.seconds["klfd"], result.cpu_seconds["klfd"], result.seconds["klfd_task"],
                        result.cpu_seconds["klfd_task"], wall, cpu)))
            finally:
                learner.close()
    print("wall / CPU ms:")
    print("demonstrations | KLfD (one frame) | TP-KLfD     | both        | relearn call")
    for count, rows in figures.items():
        klfd, klfd_cpu, task, task_cpu, wall, cpu = (statistics.median(column) for column in zip(*rows))
        print(f"{count:14d} | {klfd:6.1f} / {klfd_cpu:5.1f}   | {task:5.1f} / {task_cpu:4.1f} | "
              f"{klfd + task:5.1f} / {klfd_cpu + task_cpu:4.1f} | {wall:5.1f} / {cpu:.1f}")
    print(f"load average after {os.getloadavg()[0]:.2f} (2 cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
