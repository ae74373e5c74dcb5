"""Where the CPU of a bean-world run goes, pybullet's step beside the rest.

    python benchmarks/bean_cpu_split.py --root DIR --kind teach|trial|demo --seed K [--while-recording]

Runs ``bean_run.py``'s run of that kind and seed (scoop, 450 beans) against
the code in ``DIR`` with the world's parts wrapped in thread-CPU timers
(``time.thread_time``: the thread that steps the world, the daemon's
server thread when teaching) and prints, per part, CPU seconds and CPU
seconds per simulated second: ``stepSimulation``, the resting-bean checks
(``RestingBeans.check``), the bean counts (``TeachingWorld._count_beans``),
``TeachingWorld.state`` (with its counts), the hand, the world's build
(``TeachingWorld.reset``, with its settle steps), the MCAP writer and the
live ``teach.rrd`` observer (teach), the replay controller (trial). Parts
nest (a step's check is inside ``world.step``); the whole run's process CPU
(every thread) is the first line. The wrappers cost about 1 µs a call.
``--while-recording`` (teach) times only the span from the demonstration's
start command to its end command and divides by its simulated seconds
(``bean_run.py``'s ``loop_*``).
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", required=True, help="the checkout whose code runs")
    parser.add_argument("--kind", choices=("demo", "trial", "teach"), required=True)
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--while-recording", action="store_true",
                        help="teach: time the parts only from the demonstration's start command to its end "
                             "command, per simulated second of the demonstration")
    args = parser.parse_args()
    if args.while_recording and args.kind != "teach":
        parser.error("--while-recording: only with --kind teach")
    sys.path.insert(0, args.root)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bean_run
    import pybullet

    spent: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter = collections.Counter()

    span = bean_run.DemonstrationSpan()  # its start to end commands (teach)
    counting = (lambda: span.recording) if args.while_recording else (lambda: True)  # whether the timers count now

    def timed(owner, name: str, label: str) -> None:
        inner = getattr(owner, name)

        def wrapper(*a, **k):
            if not counting():
                return inner(*a, **k)
            start = time.thread_time()
            try:
                return inner(*a, **k)
            finally:
                spent[label] += time.thread_time() - start
                calls[label] += 1

        setattr(owner, name, wrapper)

    from recorder.world.hand import VirtualHand
    from recorder.world.resting_beans import RestingBeans
    from recorder.world.world import TeachingWorld

    timed(pybullet, "stepSimulation", "pybullet stepSimulation")
    timed(TeachingWorld, "step", "TeachingWorld.step (stepSimulation, check, hand, torques)")
    timed(RestingBeans, "check", "RestingBeans.check")
    timed(TeachingWorld, "state", "TeachingWorld.state (with its counts)")
    timed(TeachingWorld, "_count_beans", "bean counts")
    timed(TeachingWorld, "reset", "TeachingWorld.reset (build and settle steps)")
    timed(VirtualHand, "pull", "VirtualHand.pull")
    if args.kind == "teach":
        from recorder.daemon.daemon import TeachingDaemon
        from recorder.files.mcap_writer import DemoWriter
        from viewer_blueprints.teaching_recording import TeachingRecording

        timed(TeachingDaemon, "handle", "TeachingDaemon.handle (every request)")
        timed(DemoWriter, "write_state", "DemoWriter.write_state")
        timed(TeachingRecording, "__call__", "teach.rrd observer")
    if args.kind == "trial":
        import evaluation.tracking_controller as tracking

        timed(tracking.ComputedTorque, "torque", "ComputedTorque.torque")
        timed(tracking.ComputedTorque, "joint_state", "ComputedTorque.joint_state")
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        if args.kind == "teach":
            out = bean_run._teach("scoop", args.seed, {}, Path(args.root), span)
        else:
            out = (bean_run._demo if args.kind == "demo" else bean_run._trial)("scoop", args.seed, {})
    simulated = out["simulated_s"]
    cpu = out["cpu_s"]
    if args.while_recording:
        simulated, cpu = out["loop_simulated_s"], out["loop_cpu_s"]
        print("while the demonstration records (start to end command):")
    print(f"{args.kind} seed {args.seed} ({args.root}): process CPU {cpu:.3f} s, simulated {simulated:.2f} s, "
          f"{cpu / simulated:.3f} CPU s per simulated s, {out['grams']:.2f} g")
    for label in sorted(spent, key=lambda k: -spent[k]):
        print(f"  {label:58s} {spent[label]:7.3f} s  {spent[label] / simulated:6.3f} per simulated s  "
              f"({calls[label]} calls)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
