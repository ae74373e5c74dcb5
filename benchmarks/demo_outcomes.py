"""Outcomes of the scripted teacher's demonstrations (§5.2, Table 1's
"Demonstrations" row: 38.4 g scooped, 26.2 g poured on average), not a test.

    python benchmarks/demo_outcomes.py                      # scoop and pour, 2 demos per location
    python benchmarks/demo_outcomes.py --skill place --demos 2
    python benchmarks/demo_outcomes.py --skill scoop --mode hybrid --demos 1

Runs each demonstration directly against a fresh ``TeachingWorld`` at every
teaching goal and the evaluation goal of ``recorder.teacher.goals`` (world seed
``100·location + demo``, teacher seed that + 50) and prints grams moved (or
the block's distance from the target), with mean and standard deviation.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from recorder.teacher.goals import EVALUATION_GOAL, TEACHING_GOALS  # noqa: E402
from recorder.teacher.script_runner import run_script  # noqa: E402
from recorder.teacher.virtual_teacher import teacher_script  # noqa: E402
from recorder.world.world import TeachingWorld, WorldConfig  # noqa: E402


def outcome(skill: str, goal, world_seed: int, teacher_seed: int, mode: str | None,
            n_beans: int) -> tuple[float, float]:
    """(measure, wall seconds): grams in spoon (scoop), grams in cup (pour) or
    the block's distance from the target in mm (place)."""
    start = time.perf_counter()
    with TeachingWorld(WorldConfig(skill=skill, goal_xy=goal, n_beans=n_beans, seed=world_seed)) as w:
        run = run_script(w, teacher_script(skill, mode, w.object_frame, teacher_seed), record_every=24)
        f = run.final
        if skill == "scoop":
            value = f.grams_in_spoon
        elif skill == "pour":
            value = f.grams_in_cup
        else:
            value = 1000.0 * float(np.linalg.norm(f.block_position[:2] - np.asarray(goal)))
    return value, time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n")[0])
    parser.add_argument("--skill", choices=("scoop", "pour", "place"), action="append")
    parser.add_argument("--mode", choices=("trajectory", "keyframe", "hybrid"), default=None)
    parser.add_argument("--demos", type=int, default=2, help="demonstrations per location")
    parser.add_argument("--beans", type=int, default=450)
    args = parser.parse_args()
    for skill in args.skill or ["scoop", "pour"]:
        unit = "mm from target" if skill == "place" else "g"
        print(f"{skill} ({args.mode or 'paper mode'}), {unit}:")
        teaching = []
        goals = list(TEACHING_GOALS[skill]) + [EVALUATION_GOAL[skill]]
        for i, goal in enumerate(goals):
            values = []
            for j in range(args.demos):
                value, wall = outcome(skill, goal, 100 * i + j, 100 * i + j + 50, args.mode, args.beans)
                values.append(value)
                print(f"   goal {goal} demo {j}: {value:6.1f}  ({wall:.0f} s wall)", flush=True)
            if i < len(TEACHING_GOALS[skill]):
                teaching += values
        v = np.array(teaching)
        print(f"   teaching goals: mean {v.mean():.1f}, sd {v.std(ddof=1) if len(v) > 1 else 0.0:.1f} "
              f"over {len(v)} demos")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
