"""Task-parameterised learning of a two-object hybrid skill: TP-KLfD and
TP-GMM + GMR against the one-frame learner, on one core.

    python benchmarks/bench_task_parameters.py            # default repetitions
    python benchmarks/bench_task_parameters.py --quick    # fewer repetitions

Data: ``klfd.two_object_demonstrations`` — 9 synthetic hybrid scoop-and-pour
demonstrations (3 bowl × 3 cup placements, varied independently), states
[p (m), q (x-y-z-w)] in the robot base frame, ~305 samples each (two
1.5 s trajectory segments at 100 Hz and five marked keyframes), with the
frames "base", "bowl" and "cup".

Timed under ``threadpoolctl.threadpool_limits(1)`` after one warm-up call,
in CPU time of the thread (``time.thread_time``; steadier on a shared
machine than wall-clock, whose medians are printed beside it):

- the one-frame learner (``klfd.learn_stages``) on the same demonstrations,
  default preset (``workstation.presets.ROBOT``, aligned) and the paper's
  chain (``ROBOT_PAPER``);
- task-parameterised KLfD (``klfd.task_learning.learn_task_stages``) with
  the three frames, the same presets; the ratio to the one-frame learner,
  and the seconds of its "frames" stage;
- TP-GMM + GMR (``klfd.gmm_gmr.task_gmm_gmr``), K by BIC among its default
  candidates (fewer repetitions: it takes seconds);
- reproduction for a new (bowl, cup) pair: fusion + quintics, fusion +
  covariance-aware, TP-GMM's fused GMR at 100 Hz.

The target (learning TP-KLfD under 100 ms, default preset) is printed with
the verdict; the script always exits 0 (a benchmark, not a test).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from threadpoolctl import threadpool_limits

from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR
from klfd.learning import learn_stages
from klfd.task_learning import learn_task_stages
from klfd.two_object_demonstrations import TEACHING_BOWLS, TEACHING_CUPS, two_object_set, yaw_pose
from workstation.presets import ROBOT, ROBOT_PAPER

TARGET_SECONDS = 0.100
IDENTITY = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
NEW_POSES = {"base": IDENTITY, "bowl": yaw_pose(0.60, -0.12, 0.45), "cup": yaw_pose(0.40, 0.34, -0.40)}


def timed(function, repetitions: int) -> tuple[float, float, object]:
    """Median CPU seconds, median wall seconds and the last result of ``repetitions`` calls after a warm-up."""
    result = function()
    cpu, wall = [], []
    for _ in range(repetitions):
        started_cpu, started_wall = time.thread_time(), time.perf_counter()
        result = function()
        cpu.append(time.thread_time() - started_cpu)
        wall.append(time.perf_counter() - started_wall)
    return statistics.median(cpu), statistics.median(wall), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    repetitions = 5 if args.quick else 21
    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS, seed=0)
    print(f"{len(demos)} hybrid demonstrations, {sum(d.n_samples for d in demos)} samples, frames {list(frames[0])}")
    with threadpool_limits(1):
        print(f"\n{'learning (ms, median of ' + str(repetitions) + ')':40s} {'cpu':>8s} {'wall':>8s} "
              f"{'/ one-frame':>12s}")
        for label, config in (("default (aligned)", ROBOT), ("paper", ROBOT_PAPER)):
            one_cpu, one_wall, _ = timed(lambda config=config: learn_stages(demos, config), repetitions)
            tp_cpu, tp_wall, stages = timed(
                lambda config=config: learn_task_stages(demos, frames, config, clock=time.thread_time), repetitions)
            print(f"{'one-frame KLfD, ' + label:40s} {1e3 * one_cpu:8.1f} {1e3 * one_wall:8.1f} {1.0:12.2f}")
            print(f"{'TP-KLfD (3 frames), ' + label:40s} {1e3 * tp_cpu:8.1f} {1e3 * tp_wall:8.1f}"
                  f" {tp_cpu / one_cpu:12.2f}   frames stage {1e3 * stages.timings['frames']:.1f} ms,"
                  f" K = {stages.model.frame_model('base').n_clusters}")
            if config is ROBOT:
                default_one_cpu = one_cpu
                verdict = "met" if tp_cpu < TARGET_SECONDS else "NOT met"
                print(f"{'':40s} target {1e3 * TARGET_SECONDS:.0f} ms (cpu): {verdict}")
                model = stages.model
        gmm_repetitions = 1 if args.quick else 3
        gmm_cpu, gmm_wall, gmm = timed(lambda: TaskGMMGMR(quaternion_start=3).fit(demos, frames), gmm_repetitions)
        print(f"{'TP-GMM + GMR, K by BIC ' + str(sorted(gmm.bic)):40s} {1e3 * gmm_cpu:8.1f} {1e3 * gmm_wall:8.1f} "
              f"{gmm_cpu / default_one_cpu:12.2f}   K = {gmm.n_components} (ratio to the default one-frame learner)")

        print(f"\n{'reproduction for a new (bowl, cup) pair (ms)':40s} {'cpu':>8s} {'wall':>8s}")
        for label, method in (("TP-KLfD fusion + quintics", "quintic"),
                              ("TP-KLfD fusion + covariance-aware", "covariance")):
            cpu, wall, _ = timed(lambda method=method: model.reproduce(NEW_POSES, method=method), repetitions)
            print(f"{label:40s} {1e3 * cpu:8.1f} {1e3 * wall:8.1f}")
        cpu, wall, _ = timed(lambda: gmm.reproduce(NEW_POSES), repetitions)
        print(f"{'TP-GMM + GMR fused per time step':40s} {1e3 * cpu:8.1f} {1e3 * wall:8.1f}")


if __name__ == "__main__":
    main()
