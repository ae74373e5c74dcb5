"""Cost of the daemon's per-step finiteness check (recorder/daemon/daemon.py,
``_finite_state``), not a test.

    python benchmarks/bench_finite_check.py

Prints, measured in the same run on the cheapest world (placement, no
beans, where the check weighs most):
1. the check alone against one recorded step (``world.step`` + ``state``);
2. a recorded 2 s hand stream through ``TeachingDaemon`` with the check
   against the same stream with the check replaced by ``True`` (the code
   before it), alternated, medians, as a ratio.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from threadpoolctl import threadpool_limits  # noqa: E402

import recorder.daemon.daemon as daemon_module  # noqa: E402
from recorder.daemon.daemon import TeachingDaemon  # noqa: E402
from recorder.daemon.protocol import Request  # noqa: E402
from recorder.world.world import TeachingWorld, WorldConfig  # noqa: E402

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
CHECK = daemon_module._finite_state


def _per_call(fn, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n


def micro() -> None:
    world = TeachingWorld(PLACE)
    state = world.state(count_beans=False)

    def step():
        world.step()
        world.state(count_beans=False)

    step_s = statistics.median(_per_call(step, 2000) for _ in range(3))
    check_s = statistics.median(_per_call(lambda: CHECK(state), 20000) for _ in range(3))
    world.close()
    print(f"recorded step (step + state): {step_s * 1e6:8.1f} us")
    print(f"finiteness check:             {check_s * 1e6:8.2f} us  ({100 * check_s / step_s:.2f} % of a step)")


def _hand_stream(daemon: TeachingDaemon) -> float:
    pose = daemon.handle(Request("status"))["tool_pose_base"]
    up = [pose[0], pose[1], pose[2] + 0.02, *pose[3:]]
    daemon.handle(Request("start", {"type": "trajectory", "facts": {}}))
    reply = daemon.handle(Request("hand", {"waypoints": [[1.0, *up], [2.0, *pose]], "frame": "base",
                                           "interpolation": "linear", "duration": 2.0, "pace": "fast"}))
    daemon.handle(Request("end"))
    return reply["wall_seconds"]


def macro(rounds: int = 5) -> None:
    with tempfile.TemporaryDirectory() as directory:
        daemon = TeachingDaemon(Path(directory) / "s", PLACE, pace="fast")
        with_check, without = [], []
        try:
            for _ in range(rounds):
                daemon_module._finite_state = CHECK
                with_check.append(_hand_stream(daemon))
                daemon_module._finite_state = lambda state: True
                without.append(_hand_stream(daemon))
        finally:
            daemon_module._finite_state = CHECK
            daemon.close("benchmark finished")
    a, b = statistics.median(with_check), statistics.median(without)
    print(f"recorded 2 s hand stream (480 steps): with check {a * 1e3:.1f} ms, without {b * 1e3:.1f} ms, "
          f"ratio {a / b:.3f}")


if __name__ == "__main__":
    with threadpool_limits(1):
        micro()
        macro()
