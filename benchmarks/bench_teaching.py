"""Teaching speed through the daemon's API, and what recording costs.

Four measurements (run ``python benchmarks/bench_teaching.py``):

1. Teaching without beans: one scripted demonstration per skill streamed
   through the API (loopback socket, in-process daemon, fast pace) with
   recording on; simulated seconds per wall second (target >= 20x).
   Beside it the same stream not recording, and the same script played on a
   bare world (``recorder.teacher.script_runner``, no API, no recording).
   ``klfd teach``: a whole session per skill without beans, as the command
   runs it (MCAP files and the live ``teach.rrd`` observer).
2. Scooping with 450 beans: wall seconds per simulated second, and where the
   time goes (physics step, ``world.state()`` and the bean counting inside
   it, the MCAP writer, the rest: API, interpolation, locking); once with
   MCAP recording only, once with the ``teach.rrd`` observer too (it makes
   the daemon count the beans at every step and fetches bean snapshots).
3. Recording cost per physics step, interleaved with the steps it records
   (same run, so machine load affects both alike): the MCAP writer's and
   the ``teach.rrd`` observer's time as fractions of one physics step
   (``world.step`` + ``world.state``, the smallest thing a teaching step
   does) and of ``world.step`` alone.

Times are medians over ``--repeats`` runs; the machine is shared, so ratios
within one run are the figures to trust. Each timed run starts after a full
garbage collection: the first full collection of a fresh process (all the
imported modules' objects, about 50 ms) would otherwise land in one run.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recorder.daemon.client import DaemonClient  # noqa: E402
from recorder.daemon.daemon import TeachingDaemon  # noqa: E402
from recorder.daemon.socket_server import ControlServer  # noqa: E402
from recorder.files.mcap_writer import DemoWriter  # noqa: E402
from recorder.teacher.script_runner import run_script  # noqa: E402
from recorder.teacher.session_config import load_session  # noqa: E402
from recorder.teacher.teach_session import play_script, teach_session  # noqa: E402
from recorder.teacher.virtual_teacher import Variation, teacher_script  # noqa: E402
from recorder.world.world import TeachingWorld  # noqa: E402
from viewer_blueprints.teaching_recording import TeachingRecording, attach_teaching_recording  # noqa: E402


class Timers:
    """Wraps methods of one object with wall-clock accumulators."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}

    def timed(self, function, label: str):
        """``function`` wrapped so its calls add to ``label``'s seconds and count."""
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start
                self.calls[label] = self.calls.get(label, 0) + 1

        return timed

    def wrap(self, obj, name: str, label: str) -> None:
        setattr(obj, name, self.timed(getattr(obj, name), label))


def teach_through_api(skill: str, n_beans: int, seed: int, breakdown: bool = False, record: bool = True,
                      live_recording: bool = False) -> dict:
    """One demonstration of ``skill`` streamed through the API, recorded
    (``record=False``: the same hand stream without start/end, so nothing is
    recorded and no state is read per step; ``live_recording``: the
    ``teach.rrd`` observer as well, as ``klfd teach`` adds it)."""
    config = load_session(ROOT / "sessions" / f"{skill}.toml")
    world_config = config.world_config()
    from dataclasses import replace

    world_config = replace(world_config, n_beans=n_beans)
    if skill == "pour" and n_beans == 0:
        world_config = replace(world_config, spoon_load=0)
    with tempfile.TemporaryDirectory() as directory:
        daemon = TeachingDaemon(directory, world_config, session=config.to_dict(), pace="fast")
        timers = Timers()
        if live_recording:
            recording = attach_teaching_recording(daemon)
            if breakdown:
                daemon.observers[-1] = timers.timed(recording, "teach.rrd observer")
        if breakdown:
            timers.wrap(daemon.world, "step", "physics step")
            timers.wrap(daemon.world, "_count_beans", "bean counting")
            timers.wrap(daemon.world, "state", "world.state()")
            timers.wrap(daemon.world, "bean_positions", "bean snapshots")
            original = DemoWriter.write_state
            DemoWriter.write_state = timers.timed(original, "MCAP writer")
        server = ControlServer(daemon.handle, port=0)
        server.start_thread()
        try:
            with DaemonClient(port=server.address[1]) as client:
                status = client.call("status")
                frame = (np.array(status["object_frame"][0]), np.array(status["object_frame"][1]))
                script = teacher_script(skill, None, frame, seed,
                                        variation=Variation(**config.teacher.variation_kwargs()))
                if not record:
                    script = _without_events(script)
                gc.collect()
                start = time.perf_counter()
                play_script(client, script, status["time_step"])
                wall = time.perf_counter() - start
                simulated = client.call("status")["time"] - status["time"]
        finally:
            if breakdown:
                DemoWriter.write_state = original
            server.close()
            daemon.close()
            if live_recording:
                recording.close()
    return {"simulated": simulated, "wall": wall, "rtf": simulated / wall, "timers": timers}


def klfd_teach(skill: str) -> dict:
    """A whole session of ``skill`` without beans as ``klfd teach`` runs it
    (in-process daemon, MCAP files and the live ``teach.rrd``)."""
    from dataclasses import replace

    config = replace(load_session(ROOT / "sessions" / f"{skill}.toml"), n_beans=0, spoon_load=0)
    gc.collect()
    with tempfile.TemporaryDirectory() as directory:
        summary = teach_session(config, Path(directory) / "session", progress=False, attach=attach_teaching_recording)
    return {"rtf": summary.real_time_factor, "simulated": summary.simulated_seconds, "demos": len(summary.demos)}


def _without_events(script):
    from dataclasses import replace

    return replace(script, events=[])


def bare_world(skill: str, n_beans: int, seed: int) -> dict:
    config = load_session(ROOT / "sessions" / f"{skill}.toml")
    from dataclasses import replace

    world_config = replace(config.world_config(), n_beans=n_beans)
    if skill == "pour" and n_beans == 0:
        world_config = replace(world_config, spoon_load=0)
    world = TeachingWorld(world_config)
    try:
        script = teacher_script(skill, None, world.object_frame, seed,
                                variation=Variation(**config.teacher.variation_kwargs()))
        gc.collect()
        run = run_script(world, script, record_every=10**9)
    finally:
        world.close()
    return {"rtf": run.real_time_factor}


def recording_cost(steps: int) -> dict:
    """Interleaved per-step timing of step, state, the MCAP writer and the
    teach.rrd observer (both fed every state, as the daemon does)."""
    config = load_session(ROOT / "sessions" / "place.toml")
    world = TeachingWorld(config.world_config())
    totals = {"step": 0.0, "state": 0.0, "writer": 0.0, "observer": 0.0, "close": 0.0}
    with tempfile.TemporaryDirectory() as directory:
        writer = DemoWriter(Path(directory) / "000.mcap", {"skill": "place"}, Path(world.urdf_path).read_text(),
                            world.joint_names, world.base_link_name, world.object_frame, world.time,
                            block_frame=True)
        observer = TeachingRecording(Path(directory) / "teach.rrd", urdf_path=world.urdf_path,
                                     joint_names=list(world.joint_names), bean_source=world.bean_positions,
                                     object_frame_source=lambda: world.object_frame)
        p0, q0 = world.tool_pose()
        gc.collect()
        clock = time.perf_counter
        for k in range(steps):
            target = (p0 + np.array([0.0, 0.0, 0.03 * np.sin(k / 120)]), q0)
            a = clock()
            world.step(hand_target=target)
            b = clock()
            state = world.state()
            c = clock()
            writer.write_state(state)
            d = clock()
            observer(state, None)
            e = clock()
            totals["step"] += b - a
            totals["state"] += c - b
            totals["writer"] += d - c
            totals["observer"] += e - d
        a = clock()
        writer.close({"status": "complete"})
        totals["close"] = clock() - a
        size = writer.path.stat().st_size
        observer.close()
    world.close()
    per_step = {k: v / steps * 1e6 for k, v in totals.items() if k != "close"}
    per_step["close_ms"] = totals["close"] * 1e3
    per_step["bytes_per_second"] = size / (steps * world.time_step)
    return per_step


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--beans", type=int, default=450, help="beans for the loaded measurement")
    parser.add_argument("--steps", type=int, default=4800, help="steps of the recording-cost measurement")
    parser.add_argument("--skip-beans", action="store_true", help="skip the 450-bean run (slow)")
    args = parser.parse_args()

    print("1. teaching without beans, through the API, recording on (simulated s per wall s)")
    for skill in ("scoop", "pour", "place"):
        api, idle, bare = [], [], []
        for r in range(args.repeats):  # interleaved, so load changes hit all three alike
            api.append(teach_through_api(skill, 0, 7 + r)["rtf"])
            idle.append(teach_through_api(skill, 0, 7 + r, record=False)["rtf"])
            bare.append(bare_world(skill, 0, 7 + r)["rtf"])
        print(f"   {skill:6s} API + recording {statistics.median(api):5.1f}x real time   "
              f"API, not recording {statistics.median(idle):5.1f}x   bare world {statistics.median(bare):5.1f}x   "
              f"(API + recording runs: " + ", ".join(f"{x:.1f}" for x in api) + ")")
    print("   klfd teach (whole session, no beans, MCAP + teach.rrd):")
    for skill in ("scoop", "pour", "place"):
        runs = [klfd_teach(skill) for _ in range(args.repeats)]
        print(f"   {skill:6s} {statistics.median(r['rtf'] for r in runs):5.1f}x real time   "
              f"({runs[0]['demos']} demos, {runs[0]['simulated']:.0f} s simulated; runs: "
              + ", ".join(f"{r['rtf']:.1f}" for r in runs) + ")")

    print("\n3. recording cost per physics step (place world, no beans, interleaved)")
    costs = [recording_cost(args.steps) for _ in range(args.repeats)]
    med = {k: statistics.median(c[k] for c in costs) for k in costs[0]}
    teaching_step = med["step"] + med["state"]
    print(f"   world.step {med['step']:.1f} us, world.state() {med['state']:.1f} us, "
          f"MCAP writer {med['writer']:.1f} us (amortised: flushes, encoding, compression, /tf), "
          f"teach.rrd observer {med['observer']:.1f} us (amortised: buffering, send_columns)")
    for name, label in (("writer", "MCAP writer"), ("observer", "teach.rrd observer")):
        print(f"   {label:18s} / (step + state) = {med[name] / teaching_step:5.1%};  / step alone = "
              f"{med[name] / med['step']:5.1%}")
    print(f"   close (summary + fsync + rename) {med['close_ms']:.1f} ms once;  "
          f"file {med['bytes_per_second'] / 1024:.0f} KiB "
          f"per simulated second")

    if not args.skip_beans:
        for live, title in ((False, "MCAP recording"), (True, "MCAP recording + teach.rrd observer")):
            print(f"\n2. scooping with {args.beans} beans through the API (one demonstration), {title}")
            run = teach_through_api("scoop", args.beans, 7, breakdown=True, live_recording=live)
            print(f"   {run['wall'] / run['simulated']:.2f} wall s per simulated s ({run['rtf']:.2f}x real time), "
                  f"{run['simulated']:.1f} s simulated")
            seconds = run["timers"].seconds
            outer = sum(v for k, v in seconds.items() if k not in ("bean counting", "bean snapshots"))
            for label, spent in sorted(seconds.items(), key=lambda kv: -kv[1]):
                inside = {"bean counting": "  (inside world.state())",
                          "bean snapshots": "  (inside the observer)"}.get(label, "")
                print(f"   {label:20s} {spent / run['wall']:6.1%} of wall time  "
                      f"({spent / run['timers'].calls[label] * 1e6:8.1f} us a call, "
                      f"{run['timers'].calls[label]} calls){inside}")
            print(f"   {'rest (API, locking)':20s} {(run['wall'] - outer) / run['wall']:6.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
