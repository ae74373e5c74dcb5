"""Run a scripted teaching session end to end, as a client of the daemon's API.

::

    SessionConfig ──► daemon (in-process server thread, or a ``python -m recorder.daemon`` subprocess)
        for each demonstration of the plan (§5.2.2: 3 locations × 2 demos):
            reset(goal, world seed)                 fresh bowl / spoon load / block
            teacher_script(skill, type, object frame, teacher seed)
            hand (hold) chunks between events, start / keyframe / segment / release / end

The script is played exactly as ``recorder.teacher.script_runner.run_script`` plays
it against a bare world: physics step ``j`` (time ``j·dt`` since the
script's start) pulls towards the latest script sample whose time has come
(zero-order hold), and a sample's events are sent before the first step at
which it is current. The hand stream is cut at every event and at most every
``chunk_seconds`` of simulated time. After the script the hand holds its
last target for ``tail`` seconds (not recorded: the demonstration has ended).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.errors import UserError
from recorder.daemon.client import DaemonClient, DaemonError, address_from_directory
from recorder.teacher.session_config import SessionConfig, goal_error

EVENT_REQUESTS = {
    "keyframe": ("keyframe", {}),
    "segment_on": ("segment", {"state": "on"}),
    "segment_off": ("segment", {"state": "off"}),
    "release": ("release", {}),
    "end": ("end", {}),
}


@dataclass
class TeachSummary:
    """What a session produced: one dict per demonstration (index, type,
    location, status, samples, keyframes, beans and grams at the end),
    simulated and wall seconds."""

    out_dir: Path
    demos: list[dict] = field(default_factory=list)
    simulated_seconds: float = 0.0
    wall_seconds: float = 0.0

    @property
    def real_time_factor(self) -> float:
        return self.simulated_seconds / self.wall_seconds if self.wall_seconds > 0 else float("nan")


def _step_chunks(script, time_step: float, tail: float, chunk_seconds: float):
    """Yield ``(events, waypoints (m, 8) or None, steps)`` in order: the events
    to send before the chunk, then its hold waypoints (times relative to
    the chunk's first step) and its number of steps."""
    times = np.asarray(script.t, dtype=float)
    poses = np.hstack((script.position, script.quaternion))
    activation = np.ceil(times / time_step - 1e-9).astype(np.int64)
    events_at: dict[int, list[str]] = {}
    index_of = {float(t): k for k, t in enumerate(times)}
    for t, name in script.events:
        events_at.setdefault(int(activation[index_of[float(t)]]), []).append(name)
    total = int(math.ceil((float(times[-1]) + tail) / time_step - 1e-9))
    cuts = sorted({0, total, *[j for j in events_at if j < total]})
    max_steps = max(1, int(round(chunk_seconds / time_step)))
    for a, b in zip(cuts[:-1], cuts[1:]):
        events = events_at.get(a, [])
        for j0 in range(a, b, max_steps):
            j1 = min(b, j0 + max_steps)
            inside = np.flatnonzero((activation >= j0) & (activation < j1))
            current = np.flatnonzero(activation <= j0)
            rows = []
            if current.size:  # the target in force at the chunk's first step
                rows.append((0, current[-1]))
            for k in inside:
                step = int(activation[k]) - j0
                if rows and rows[-1][0] == step:
                    rows[-1] = (step, k)
                else:
                    rows.append((step, k))
            waypoints = np.array([[s * time_step, *poses[k]] for s, k in rows]) if rows else None
            yield (events if j0 == a else []), waypoints, j1 - j0


def play_script(client: DaemonClient, script, time_step: float, start_facts: dict | None = None,
                tail: float = 0.3, chunk_seconds: float = 2.0, on_progress=None) -> dict:
    """Stream one ``TeacherScript`` through the API; returns the ``end`` reply."""
    end_reply = {}
    for events, waypoints, steps in _step_chunks(script, time_step, tail, chunk_seconds):
        for name in events:
            if name == "start":
                client.call("start", type=script.mode, facts=start_facts or {})
            else:
                cmd, fields = EVENT_REQUESTS[name]
                reply = client.call(cmd, **fields)
                if name == "end":
                    end_reply = reply
        if waypoints is None:
            client.call("settle", seconds=steps * time_step, pace="fast")
        else:
            client.call("hand", waypoints=waypoints.tolist(), interpolation="hold", duration=steps * time_step,
                        pace="fast")
        if on_progress is not None:
            on_progress(steps * time_step)
    return end_reply


DAEMON_PROCESS = "recorder.daemon"
"""The module a daemon process runs (``python -m recorder.daemon``, :mod:`recorder.daemon.__main__`)."""


class _DaemonProcess:
    """A daemon process (``python -m recorder.daemon``) serving ``out_dir``
    on a free loopback port; ``attach``: its ``--attach MODULE:FUNCTION``."""

    def __init__(self, out_dir: Path, session_file: Path, small: bool, attach: str | None) -> None:
        command = [sys.executable, "-m", DAEMON_PROCESS, "--directory", str(out_dir), "--session-file",
                   str(session_file), "--port", "0", "--pace", "fast"]
        if small:
            command.append("--small")
        if attach is not None:
            command += ["--attach", attach]
        address_file = out_dir / "daemon.json"
        if address_file.exists():
            address_file.unlink()
        self.process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 120
        while not address_file.exists():
            if self.process.poll() is not None:
                raise UserError(f"daemon process exited: {self.process.stderr.read().decode().strip()[-500:]}")
            if time.monotonic() > deadline:
                self.process.kill()
                raise RuntimeError("daemon process did not start within 120 s")
            time.sleep(0.05)
        self.port = int(address_from_directory(out_dir)["port"])

    def close(self) -> None:
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.terminate()
            self.process.wait(timeout=30)


def check_teaching_directory(out_dir: Path, append: bool) -> None:
    """Refuse to teach into a directory that already holds a session unless
    ``append`` (the daemon then checks that the session facts match)."""
    demos = out_dir / "demos"
    recorded = sorted(p.name for p in demos.iterdir()) if demos.is_dir() else []
    if not append and ((out_dir / "manifest.json").exists() or recorded):
        raise UserError(f"{out_dir}: already holds a session ({len(recorded)} files in demos/); choose a new "
                        "directory, or --append to add demonstrations taught with the same session settings")


def teach_session(config: SessionConfig, out_dir, *, daemon_process: bool = False,
                  small: bool = False, progress: bool = True, attach=None, process_attach: str | None = None,
                  append: bool = False) -> TeachSummary:
    """Teach every demonstration of ``config`` into ``out_dir``.

    ``daemon_process``: the daemon runs as a process of its own
    (``python -m recorder.daemon``; needs ``config.source`` to be the
    session file) instead of a server thread in this process.
    ``attach(daemon)``: called with the in-process daemon before teaching,
    e.g. to add observers (the live ``teach.rrd``); ``process_attach``: the
    same for the daemon process, as the ``"module:function"`` it imports.
    ``append``: add to a directory that already holds a session with the
    same facts (default: refuse, naming the directory). Returns a
    :class:`TeachSummary`.
    """
    from recorder.teacher.virtual_teacher import Variation, teacher_script

    out_dir = Path(out_dir)
    check_teaching_directory(out_dir, append)
    plan = config.demo_plan()
    server = daemon = process = None
    if daemon_process:
        out_dir.mkdir(parents=True, exist_ok=True)
        process = _DaemonProcess(out_dir, Path(config.source), small, process_attach)
        client = DaemonClient(port=process.port)
    else:
        from recorder.daemon.daemon import TeachingDaemon, WorldBuildError
        from recorder.daemon.socket_server import ControlServer

        try:
            daemon = TeachingDaemon(out_dir, config.world_config(), session=config.to_dict(), pace="fast")
        except WorldBuildError as error:
            raise goal_error(config, plan[0]["goal_xy"], error) from None
        try:
            if attach is not None:
                attach(daemon)
            server = ControlServer(daemon.handle, port=0)
        except BaseException:
            daemon.close("could not start")
            raise
        server.start_thread()
        client = DaemonClient(port=server.address[1])
    summary = TeachSummary(out_dir)
    bar = _progress_bar(progress, len(plan), config.name)
    wall0 = time.perf_counter()
    try:
        variation = Variation(**config.teacher.variation_kwargs())
        fresh = True
        for item in plan:
            if not (fresh and tuple(item["goal_xy"]) == plan[0]["goal_xy"]
                    and item["world_seed"] == plan[0]["world_seed"]):
                placed = ({"objects": {name: list(pose) for name, pose in item["object_poses"].items()}}
                          if "object_poses" in item else {"goal_xy": list(item["goal_xy"])})
                try:
                    client.call("reset", seed=item["world_seed"], **placed)
                except DaemonError as error:
                    raise goal_error(config, item["goal_xy"], error) from None
            fresh = False
            status = client.call("status")
            frame = (np.array(status["object_frame"][0]), np.array(status["object_frame"][1]))
            frames = {name: (np.array(p), np.array(q)) for name, (p, q) in status.get("object_frames", {}).items()}
            script = teacher_script(config.skill, item["demo_type"], frame, item["teacher_seed"],
                                    rate_hz=config.teacher.rate_hz, variation=variation, tempo=config.teacher.tempo,
                                    object_frames=frames)
            facts = {"location": item["location"], "repeat": item["repeat"], "teacher_seed": item["teacher_seed"],
                     "teacher": json.dumps(config.to_dict()["teacher"]), "session": config.name}

            def advance(seconds: float) -> None:
                summary.simulated_seconds += seconds
                if bar is not None:
                    wall = time.perf_counter() - wall0
                    bar.set_postfix_str(f"sim {summary.simulated_seconds:.1f} s, "
                                        f"{summary.simulated_seconds / max(wall, 1e-9):.1f}x real time")

            end = play_script(client, script, status["time_step"], facts, on_progress=advance)
            final = client.call("status")
            summary.demos.append({
                "index": end.get("demo_index"), "demo_type": item["demo_type"], "location": item["location"],
                "goal_xy": list(item["goal_xy"]), "status": end.get("status"), "samples": end.get("samples"),
                **({"object_poses": {name: list(pose) for name, pose in item["object_poses"].items()}}
                   if "object_poses" in item else {}),
                "keyframes": end.get("keyframes"), "beans_in_spoon": final["beans_in_spoon"],
                "beans_in_cup": final["beans_in_cup"], "grams_in_spoon": final["grams_in_spoon"],
                "grams_in_cup": final["grams_in_cup"],
            })
            if bar is not None:
                bar.update(1)
        if process is not None:
            client.call("shutdown")
    finally:
        summary.wall_seconds = time.perf_counter() - wall0
        if bar is not None:
            bar.close()
        client.close()
        if server is not None:
            server.close()
            daemon.close("teach session finished")
        if process is not None:
            process.close()
    return summary


def _progress_bar(enabled: bool, total: int, name: str):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"teach {name}", unit="demo", file=sys.stderr, dynamic_ncols=True)
