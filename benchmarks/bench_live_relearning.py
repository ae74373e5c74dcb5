"""Live relearning after a demonstration: the teaching station and the
letters page, beside learning everything again from scratch.

    python benchmarks/bench_live_relearning.py            # default repetitions
    python benchmarks/bench_live_relearning.py --quick

Robot (the teaching station, ``workstation.station.live_learning``): 6
trajectory demonstrations of 10 s at 240 Hz (2400 samples × 7, the data of
``bench_learn.py``), and 6 keyframe demonstrations (their every 200th sample
marked), and 6 trajectory demonstrations of 60 s (aligned learner: a
scoop session taught by hand). Timed: the relearning after the 6th demonstration arrives, i.e.
``IncrementalLearner.add`` (preprocess and convert the new one) plus
``stages()`` (alignment, clustering, statistics over all six) and the
reproduction; beside it ``klfd.learn_stages`` over all six from scratch (what
``klfd learn`` does after reading the files). Target: under 100 ms.

Letters (the collection page, ``workstation.letters.collection_learning``): relearning a
cell of four simulated-teacher demonstrations of P with KLfD, per input
type (target under 100 ms), and the GMM+GMR baseline's BIC search for TD,
which the page runs in the background.

Times are CPU seconds of the thread (``time.thread_time``; the machine is
shared, so wall time also counts other processes) with wall-clock beside,
medians over the repetitions after one warm-up; ratios within one run are
the figures to trust. Exits 1 when a KLfD median is over 100 ms of CPU.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_learn import LEARNERS, RATE_HZ, demonstrations, robot_demonstration  # noqa: E402 - the learning benchmark's data

from klfd.demonstration import Demonstration  # noqa: E402
from klfd.learning import learn_stages  # noqa: E402

TARGET_SECONDS = 0.100


def _timed(function, repetitions: int) -> tuple[float, float]:
    """Median (CPU, wall) seconds of ``function()`` after one warm-up."""
    function()
    cpu, wall = [], []
    for _ in range(repetitions):
        c, w = time.thread_time(), time.perf_counter()
        function()
        cpu.append(time.thread_time() - c)
        wall.append(time.perf_counter() - w)
    return statistics.median(cpu), statistics.median(wall)


def keyframe_versions(demos) -> list[Demonstration]:
    """Every 200th sample (and the last) of each demonstration, marked as keyframes."""
    out = []
    for demo in demos:
        take = np.unique(np.r_[np.arange(0, demo.n_samples, 200), demo.n_samples - 1])
        out.append(Demonstration(demo.t[take], demo.x[take], keyframe=np.ones(take.size, bool)))
    return out


def robot_rows(repetitions: int) -> list[tuple[str, float, float, float, float]]:
    from workstation.station.live_learning import IncrementalLearner

    rows = []
    trajectories = demonstrations()
    cases = [(f"{name}, {learner}", demos, config) for learner, config in LEARNERS.items()
             for name, demos in (("6 TD of 10 s", trajectories), ("6 KD", keyframe_versions(trajectories)))]
    rng = np.random.default_rng(0)  # a scoop session taught by hand: minute-long demonstrations
    minute = [robot_demonstration(rng, samples=int(60 * RATE_HZ)) for _ in range(6)]
    cases.append(("6 TD of 60 s, aligned", minute, LEARNERS["aligned"]))
    for name, demos, config in cases:
        base = IncrementalLearner(config)
        for demo in demos[:-1]:
            base.add(demo)

        def live():
            learner = base.copy()
            learner.add(demos[-1])
            learner.stages().spd.reproduce()

        def scratch():
            learn_stages(demos, config).spd.reproduce()

        live_cpu, live_wall = _timed(live, repetitions)
        full_cpu, full_wall = _timed(scratch, repetitions)
        rows.append((name, live_cpu, live_wall, full_cpu, full_wall))
    return rows


def letters_rows(repetitions: int) -> list[tuple[str, float, float]]:
    from klfd.letters.mouse_teacher import demonstrations as letter_demonstrations
    from workstation.letters.collection_learning import LiveLetters

    rows = []
    for kind in ("TD", "KD", "HD"):
        demos = letter_demonstrations("P", kind, 4, 0)

        def klfd_only():
            live = LiveLetters({("P", kind): demos[:3]})
            live.add("P", kind, demos[3])
            return live

        rows.append((f"P {kind}, KLfD", *_timed(klfd_only, repetitions)))
        if kind == "TD":
            live = klfd_only()

            def baseline():
                live.learned["P", "TD"]["gmm_gmr"] = "pending"
                live.fit_baseline("P", "TD")

            rows.append(("P TD, GMM+GMR (BIC over 7 K, background)", *_timed(baseline, max(1, repetitions // 3))))
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args(argv)
    repetitions = 3 if args.quick else 9
    failed = False
    with threadpool_limits(1):
        print("robot: relearning after the 6th demonstration (ms, median; CPU / wall)")
        print(f"{'demonstrations':<16} {'live CPU':>9} {'live wall':>10} {'scratch CPU':>12} {'scratch wall':>13} "
              f"{'live/scratch':>13}")
        for name, live_cpu, live_wall, full_cpu, full_wall in robot_rows(repetitions):
            print(f"{name:<16} {1000 * live_cpu:9.1f} {1000 * live_wall:10.1f} {1000 * full_cpu:12.1f} "
                  f"{1000 * full_wall:13.1f} {live_cpu / full_cpu:13.2f}")
            failed |= live_cpu > TARGET_SECONDS
        print("\nletters: relearning a cell of four demonstrations (ms, median; CPU / wall)")
        for name, cpu, wall in letters_rows(repetitions):
            print(f"{name:<44} {1000 * cpu:8.1f} {1000 * wall:8.1f}")
            failed |= "KLfD" in name and cpu > TARGET_SECONDS
    print(f"\ntarget: KLfD relearning under {1000 * TARGET_SECONDS:.0f} ms of CPU: {'missed' if failed else 'met'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
