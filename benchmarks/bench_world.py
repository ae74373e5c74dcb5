"""Speed of the teaching world (recorder/world/world.py), not a test.

    python benchmarks/bench_world.py            # everything, ~2 min
    python benchmarks/bench_world.py --quick    # no 450-bean demonstration

Reports
1. steps per second of the arm without beans: bare ``stepSimulation``, a
   gravity-compensated ``world.step()``, a step with the teacher's hand, and
   a whole scripted demonstration (teacher script, hand, state recorded every
   4 steps) as a real-time factor (the goal: at least 20× real time);
2. a scooping demonstration with 450 beans: wall seconds per simulated
   second, split into the physics engine (time inside ``stepSimulation``),
   state queries (bean counting) and the Python control around them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pybullet  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from recorder.teacher.goals import TEACHING_GOALS  # noqa: E402
from recorder.teacher.script_runner import run_script  # noqa: E402
from recorder.teacher.teacher import teacher_script  # noqa: E402
from recorder.world.world import TeachingWorld, WorldConfig  # noqa: E402


def _rate(fn, n: int, repeats: int = 3) -> float:
    """Median calls per second of ``fn`` over ``repeats`` runs of ``n`` calls."""
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        rates.append(n / (time.perf_counter() - start))
    return statistics.median(rates)


class _PhysicsClock:
    """Wraps ``pybullet.stepSimulation`` and ``TeachingWorld.state`` to add up
    the wall time spent in each."""

    def __init__(self):
        self.physics = 0.0
        self.state = 0.0
        self._step = pybullet.stepSimulation
        self._state = TeachingWorld.state

    def __enter__(self):
        clock = self
        step, state = self._step, self._state

        def timed_step(*args, **kwargs):
            t = time.perf_counter()
            out = step(*args, **kwargs)
            clock.physics += time.perf_counter() - t
            return out

        def timed_state(world):
            t = time.perf_counter()
            out = state(world)
            clock.state += time.perf_counter() - t
            return out

        pybullet.stepSimulation = timed_step
        TeachingWorld.state = timed_state
        return self

    def __exit__(self, *exc):
        pybullet.stepSimulation = self._step
        TeachingWorld.state = self._state


def bench_without_beans() -> None:
    print("1. arm without beans (steps per second, median of 3)")
    for skill in ("scoop", "place"):
        goal = TEACHING_GOALS[skill][1]
        with TeachingWorld(WorldConfig(skill=skill, goal_xy=goal, n_beans=0, settle_time=0.0)) as w:
            target = w.tool_pose()
            bare = _rate(lambda: pybullet.stepSimulation(physicsClientId=w.client), 5000)
            comp = _rate(w.step, 5000)
            hand = _rate(lambda: w.step(hand_target=target), 5000)
            w.reset()
            script = teacher_script(skill, None, w.object_frame, seed=1)
            t0 = time.perf_counter()
            script = teacher_script(skill, None, w.object_frame, seed=1)
            t_script = time.perf_counter() - t0
            run = run_script(w, script, record_every=4)
        print(f"   {skill:5s}: bare stepSimulation {bare:8.0f}/s | gravity comp. step {comp:7.0f}/s | "
              f"with hand {hand:7.0f}/s | scripted demo {run.steps / run.wall_seconds:7.0f}/s = "
              f"{run.real_time_factor:5.1f}x real time ({run.simulated_seconds:.1f} s simulated; "
              f"script {t_script * 1000:.0f} ms)")


def bench_with_beans(n_beans: int) -> None:
    print(f"2. scooping demonstration with {n_beans} beans")
    goal = TEACHING_GOALS["scoop"][1]
    start = time.perf_counter()
    world = TeachingWorld(WorldConfig(skill="scoop", goal_xy=goal, n_beans=n_beans))
    reset = time.perf_counter() - start
    with world:
        script = teacher_script("scoop", None, world.object_frame, seed=1)
        with _PhysicsClock() as clock:
            run = run_script(world, script, record_every=4)
    wall, sim = run.wall_seconds, run.simulated_seconds
    python = wall - clock.physics - clock.state
    print(f"   reset (build, drop, settle {world.config.settle_time:.1f} s): {reset:.1f} s wall")
    print(f"   demonstration: {sim:.1f} s simulated in {wall:.1f} s wall = {wall / sim:.2f} wall s per simulated s; "
          f"{run.final.grams_in_spoon:.1f} g scooped")
    for name, seconds in (("physics (stepSimulation)", clock.physics),
                          ("state() every 4 steps (bean counting)", clock.state),
                          ("Python control, hand, teacher", python)):
        print(f"   {name:40s} {seconds:6.2f} s  {100 * seconds / wall:5.1f} %  "
              f"{1e6 * seconds / run.steps:7.0f} us/step")


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="skip the 450-bean demonstration")
    parser.add_argument("--beans", type=int, default=450)
    args = parser.parse_args()
    with threadpool_limits(1):
        bench_without_beans()
        if not args.quick:
            bench_with_beans(args.beans)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
