"""One bean-world run for ``benchmarks/bench_beans.py``, in its own process so
the code under test can be today's checkout or this one (``--root``).

    python benchmarks/bean_run.py --root DIR --kind demo|trial|teach --skill scoop|pour --seed K [--time-step S]

Prints one JSON line: ``cpu_s`` and ``wall_s`` of the run (demo: the
scripted demonstration after the world's reset; trial: the whole
``run_trial``, world build, settle, IK and replay; teach: the whole teaching
path of one demonstration, ``recorder.teacher.teach_session`` as ``klfd teach``
runs it: the in-process daemon and its server thread, the world's build and
settle, the live ``teach.rrd`` and the MCAP file, CPU of every thread of the
process), ``simulated_s``,
``reset_s`` (demo), ``grams`` (in the spoon after scooping, in the cup after
pouring), ``sunk`` (beans whose centre ended below ``SUNK_Z``: fell
through the bowl's floor, the ground), ``time_step`` (s, the world's;
``--time-step`` sets it, default the world's own) and the tracking, in m:
``tracking_mean_m`` / ``tracking_max_m`` (demo: the tool position's distance
from the hand's target, sampled every ``RECORD_S``; trial: the replay
controller's error over the skill part, ``evaluation.tracking_controller``).
``loop_cpu_s`` over ``loop_simulated_s`` is the CPU while the world must keep
up with the wall clock: teach, the process CPU (every thread: stepping,
MCAP, ``teach.rrd``, the teacher client) from the demonstration's start
command to its end command, over the simulated time between them (the
recorded demonstration, without start-up, the world's build and settle, or
the cheaper steps before and after it); trial, the replay loop's
``physics`` and ``control`` parts (``evaluation.tracking_controller.execute``,
wall seconds of one thread, observations included) over the trial's
simulated time; demo, ``cpu_s``.

A demonstration at seed k is ``benchmarks/demo_outcomes.py``'s demo
``k % 2`` at teaching goal ``k // 2`` (world seed ``100·goal + demo``,
teacher seed + 50); a teach run at seed k is demonstration k of
``sessions/SKILL.toml``'s plan, taught alone (its goal, world and teacher
seeds) into a temporary directory, with ``klfd teach``'s defaults
(server thread, ``teach.rrd``; ``tracking_*`` is not reported); a trial at seed k replays the teacher's intended path
(``evaluation.nominal_paths``) at the held-out goal with trial seed
``trial_seed(0, skill, location, k)``, as ``benchmarks/bench_evaluation.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

SUNK_Z = 0.004
"""m: a resting bean's centre is at its radius, 0.005 m, above the ground."""
RECORD_S = 0.1
"""s between a demonstration's recorded states (each costs a bean count)."""


def _new_layout() -> bool:
    """Whether the code on the path has the redesigned layout (decided by its
    folders: with an editable install, a failed import can fall through to
    the installed tree)."""
    import recorder

    return (Path(recorder.__file__).parent / "files").is_dir()


def _imports():
    """The teaching world's names in this layout or in today's flat one."""
    if _new_layout():
        from recorder.teacher.goals import TEACHING_GOALS
        from recorder.teacher.script_runner import run_script
        from recorder.teacher.virtual_teacher import teacher_script
        from recorder.world.world import TeachingWorld, WorldConfig
    else:  # today's checkout, before the layout redesign
        from recorder.goals import TEACHING_GOALS
        from recorder.script_runner import run_script
        from recorder.teacher import teacher_script
        from recorder.world import TeachingWorld, WorldConfig
    return TEACHING_GOALS, run_script, teacher_script, TeachingWorld, WorldConfig


def _demo(skill: str, k: int, world_options: dict) -> dict:
    import numpy as np

    TEACHING_GOALS, run_script, teacher_script, TeachingWorld, WorldConfig = _imports()

    goal_index, demo = divmod(k, 2)
    goal = TEACHING_GOALS[skill][goal_index % len(TEACHING_GOALS[skill])]
    seed = 100 * goal_index + demo
    start = time.perf_counter()
    with TeachingWorld(WorldConfig(skill=skill, goal_xy=goal, n_beans=450, seed=seed, **world_options)) as world:
        reset = time.perf_counter() - start
        script = teacher_script(skill, None, world.object_frame, seed + 50)
        cpu, wall = time.process_time(), time.perf_counter()
        run = run_script(world, script, record_every=max(1, round(RECORD_S / world.time_step)))
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        z = np.asarray(world.bean_positions())[:, 2]
        time_step = world.time_step
    grams = run.final.grams_in_spoon if skill == "scoop" else run.final.grams_in_cup
    held = ~np.isnan(run.hand_target[:, 0])
    error = np.linalg.norm(run.tool_pose_base[held, :3] - run.hand_target[held, :3], axis=1)
    return dict(cpu_s=cpu, wall_s=wall, simulated_s=run.simulated_seconds, loop_cpu_s=cpu, reset_s=reset,
                grams=float(grams),
                sunk=int((z < SUNK_Z).sum()), time_step=time_step, tracking_mean_m=float(error.mean()),
                tracking_max_m=float(error.max()))


def _teach(skill: str, k: int, world_options: dict, root: Path, span: DemonstrationSpan | None = None) -> dict:
    """span: the :class:`DemonstrationSpan` to measure with (a caller may read
    its ``recording`` while the run goes), default a new one."""
    import tempfile
    from dataclasses import replace

    from recorder.teacher.session_config import load_session
    from recorder.teacher.teach_session import teach_session
    from viewer_blueprints.teaching_recording import attach_teaching_recording

    if world_options:
        raise SystemExit("bean_run.py: --time-step is not supported with --kind teach")
    config = load_session(root / "sessions" / f"{skill}.toml")
    item = config.demo_plan()[k % config.n_demos]
    config = replace(config, teaching_goals=(tuple(item["goal_xy"]),), demos_per_location=1,
                     seed=int(item["world_seed"]), demo_types=(item["demo_type"],))
    with tempfile.TemporaryDirectory() as scratch, _TeachWorld() as worlds, (span or DemonstrationSpan()) as loop:
        cpu, wall = time.process_time(), time.perf_counter()
        summary = teach_session(config, Path(scratch) / "session", progress=False, attach=attach_teaching_recording)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    demo = summary.demos[0]
    z = worlds.last_bean_z
    return dict(cpu_s=cpu, wall_s=wall, simulated_s=summary.simulated_seconds, loop_cpu_s=loop.cpu_s,
                loop_simulated_s=loop.simulated_s,
                grams=float(demo["grams_in_spoon"] if skill == "scoop" else demo["grams_in_cup"]),
                sunk=int((z < SUNK_Z).sum()), time_step=config.time_step, world_seed=int(item["world_seed"]))


class DemonstrationSpan:
    """Process CPU seconds (``cpu_s``) and simulated seconds
    (``simulated_s``) from each demonstration's start command to its end
    command, summed, and whether one is recording now (``recording``)
    (``TeachingDaemon._cmd_start`` and ``_cmd_end`` wrapped while the
    context is open)."""

    def __init__(self):
        self.cpu_s = self.simulated_s = 0.0
        self.recording = False

    def __enter__(self):
        from recorder.daemon.daemon import TeachingDaemon

        self._class = TeachingDaemon
        self._start, self._end = TeachingDaemon._cmd_start, TeachingDaemon._cmd_end
        keep, begin, end = self, self._start, self._end
        opened = {}

        def cmd_start(daemon, *args, **kwargs):
            reply = begin(daemon, *args, **kwargs)
            opened.update(cpu=time.process_time(), t=daemon.world.time)
            keep.recording = True
            return reply

        def cmd_end(daemon, *args, **kwargs):
            keep.recording = False
            if opened:
                keep.cpu_s += time.process_time() - opened["cpu"]
                keep.simulated_s += daemon.world.time - opened.pop("t")
            return end(daemon, *args, **kwargs)

        TeachingDaemon._cmd_start, TeachingDaemon._cmd_end = cmd_start, cmd_end
        return self

    def __exit__(self, *exc):
        self._class._cmd_start, self._class._cmd_end = self._start, self._end


class _TeachWorld:
    """Keeps the bean heights (N,) m of the last world the daemon closes
    (``TeachingWorld.close`` wrapped while the context is open)."""

    def __enter__(self):
        import numpy as np

        from recorder.world.world import TeachingWorld

        self._class, self._close = TeachingWorld, TeachingWorld.close
        self.last_bean_z = np.zeros(0)
        keep = self

        def close(world):
            if not world._closed:
                keep.last_bean_z = np.asarray(world.bean_positions()).reshape(-1, 3)[:, 2]
            keep._close(world)

        TeachingWorld.close = close
        return self

    def __exit__(self, *exc):
        self._class.close = self._close


def _trial(skill: str, k: int, world_options: dict) -> dict:
    import numpy as np

    from evaluation.nominal_paths import nominal_path
    from evaluation.trials import TrialSpec, run_trial, trial_seed
    if _new_layout():
        from recorder.teacher.goals import EVALUATION_GOAL
    else:  # today's checkout
        from recorder.goals import EVALUATION_GOAL

    t, x = nominal_path(skill)
    goal = EVALUATION_GOAL[skill]
    location = f"held-out {goal}"
    spec = TrialSpec(skill=skill, method="klfd", location=location, goal_xy=goal, trial=k,
                     seed=trial_seed(0, skill, location, k), t=t, x=x, n_beans=450,
                     world_options=world_options)
    result = run_trial(spec)
    z = np.asarray(result.series["bean_positions"])[:, 2]
    loop = result.timings.get("physics", 0.0) + result.timings.get("control", 0.0)
    return dict(cpu_s=result.timings["cpu"], wall_s=result.timings["wall"], loop_cpu_s=loop,
                simulated_s=float(result.series["t"][-1]), grams=float(result.row["grams"]),
                sunk=int((z < SUNK_Z).sum()), completed=bool(result.row["completed"]),
                time_step=world_options.get("time_step"), tracking_mean_m=float(result.row["tracking_error_m"]),
                tracking_max_m=float(result.row["tracking_error_max_m"]))


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", required=True, help="the checkout whose code runs")
    parser.add_argument("--kind", choices=("demo", "trial", "teach"), required=True)
    parser.add_argument("--skill", choices=("scoop", "pour"), required=True)
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--time-step", type=float, default=None, help="s; default: the world's own")
    args = parser.parse_args()
    world_options = {} if args.time_step is None else {"time_step": args.time_step}
    sys.path.insert(0, args.root)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        if args.kind == "teach":
            out = _teach(args.skill, args.seed, world_options, Path(args.root))
        else:
            out = (_demo if args.kind == "demo" else _trial)(args.skill, args.seed, world_options)
    import recorder

    out["code"] = str(recorder.__file__)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
