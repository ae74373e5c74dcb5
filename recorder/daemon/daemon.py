"""The teaching daemon: one simulated world, one session directory, the
control API (``recorder.daemon.protocol``) and the recording of every demonstration.

::

    client (klfd demo / klfd teach / teleoperation) ──JSON lines──► ControlServer
        └─► TeachingDaemon.handle(request)
              ├─ TeachingStateMachine     which command is allowed now
              ├─ TeachingWorld            physics, stepped only by hand/settle requests
              ├─ DemoWriter               DIR/demos/NNN.mcap(.part)
              ├─ SessionManifest          DIR/manifest.json
              └─ observers                observer(state, event) each step and event

Pacing (decision): simulated time advances only while a ``hand`` (or
``settle``) request is being carried out; between requests the world waits.
``pace="realtime"`` sleeps so simulated time never runs ahead of the wall
clock (a person watching or a teleoperation device streaming targets);
``pace="fast"`` steps as fast as the computer can (scripted sessions). Each
request may override the daemon's default pace. The world lock is taken per
physics step, so a ``keyframe`` or ``status`` from a second client acts
between two steps of a running hand stream; only one hand stream runs at a
time (a second gets an error).

Observers (hook for live viewers, e.g. the ``teach.rrd`` logger): callables
``observer(state, event)`` called after every physics step with
``event=None`` and after every teaching event with the event as a dict
(``{"event": "keyframe", "demo_index": 3, "demo_type": "keyframe", ...}``);
an observer's optional ``close()`` is called when the daemon closes. An
observer that raises is dropped with a warning; recording goes on.

A broken world (issue 14): after every recorded step the state is checked
to be finite (``_finite_state``, one dot product of the packed state, about
1 µs; steps nobody records are checked once at the end of their request).
A non-finite state is never written: the open demonstration ends as
``failed`` (not usable), the world is rebuilt with its configuration, and
the request gets an error reply saying so. Positions far outside the
workspace never reach the world (``recorder.daemon.protocol`` bounds them).

Bean counts (decision, for speed): the files record them only on ``/beans``
(60 Hz), so the daemon counts beans only for the steps
``DemoWriter.context_due`` names or an observer asks for; the other states
repeat the last counts (``WorldState.beans_counted_at`` says when they were
taken). An observer with a ``wants_bean_counts(world_time)`` method is asked
before each step's state is taken (the live ``teach.rrd`` keeps 60 Hz of the
240 Hz steps); an observer without one gets fresh counts every step.
Counting only reads the world, so the simulation is the same either way
(``docs/bean-world-speed.md``, "The CPU outside the physics step (12-18)").
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
import traceback
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from recorder.daemon.protocol import PACES, WORKSPACE_HALF_WIDTH, Request, error_reply, ok_reply
from recorder.daemon.state_machine import CommandRejected, TeachingStateMachine
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import CLOCK_RESET_GAP, DemoWriter, RecordingConfig, part_path, seconds_to_ns
from recorder.files.session_directory import (
    check_same_session,
    lock_directory,
    recover_leftovers,
    refuse_links_out,
    unlock_directory,
)
from recorder.files.versions import software_versions
from recorder.world.hand_path import step_targets


class TeachingDaemon:
    """Holds the world and records demonstrations into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Session directory (created). ``demos/`` holds one MCAP per
        demonstration; ``manifest.json`` lists them. Leftover ``.part`` files
        are recovered at construction.
    world_config : recorder.world.world.WorldConfig
        The world to build (skill, first goal location, beans, time step).
    session : dict, optional
        Session facts stored in the manifest and each file's metadata.
    pace : "realtime" | "fast"
        Default pacing of hand and settle requests.
    recording : RecordingConfig, optional
    observers : list of callables ``(state, event)``, optional
    """

    def __init__(self, out_dir, world_config, session=None, pace="realtime", recording=None, observers=None):
        if pace not in PACES:
            raise ValueError(f"pace: expected one of {PACES}, got {pace!r}")
        self.out_dir = Path(out_dir)
        self.demos_dir = self.out_dir / "demos"
        refuse_links_out(self.out_dir, "demos")
        # everything that can refuse comes before the first file is made (no lock file left behind)
        check_same_session(self.out_dir, SessionManifest.load(self.out_dir).session, session or {})
        self.world_config = world_config
        self.world = self._build_world(world_config)
        try:
            self.demos_dir.mkdir(parents=True, exist_ok=True)
            self._lock_file = lock_directory(self.out_dir)
        except BaseException:
            self.world.close()
            raise
        self.pace = pace
        self.recording = recording or RecordingConfig()
        self.observers = list(observers or [])
        self.machine = TeachingStateMachine()
        try:
            self.manifest = SessionManifest.load(self.out_dir)  # again, under the lock
            check_same_session(self.out_dir, self.manifest.session, session or {})
            self.manifest.session.update(session or {})
            self.recovered = recover_leftovers(self.out_dir, self.manifest)
            self.manifest.save()
        except BaseException:
            self.world.close()
            unlock_directory(self.out_dir, self._lock_file)
            raise

        self._lock = threading.RLock()
        self._hand_busy = threading.Lock()
        self._stopping = threading.Event()
        self.stop_requested = threading.Event()
        self._writer: DemoWriter | None = None
        self._samples = 0
        self._last_target = None
        self._last_state = None
        self._versions = software_versions()
        self.clock_offset_ns = time.time_ns() - seconds_to_ns(self.world.time)
        """Wall-clock ns since 1970 at simulated time 0: the files' clock is this plus simulated time."""
        self.closed = False

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _build_world(config):
        from recorder.world.world import TeachingWorld

        try:
            return TeachingWorld(config)
        except ValueError as error:  # e.g. a goal out of the arm's reach
            raise WorldBuildError(str(error)) from None

    # ------------------------------------------------------------- dispatching
    def handle(self, request: Request) -> dict:
        """Carry out one request; never raises (errors become error replies)."""
        method = getattr(self, "_cmd_" + request.cmd, None)
        if method is None:
            return error_reply(request.cmd, f"unknown command {request.cmd!r}", request.id)
        if self.closed:
            return error_reply(request.cmd, f"{request.cmd}: the daemon is shutting down", request.id)
        try:
            fields = method(**request.args) or {}
        except CommandRejected as error:
            return error_reply(request.cmd, str(error), request.id)
        except (ValueError, OSError) as error:
            return error_reply(request.cmd, f"{request.cmd}: {error}", request.id)
        except Exception as error:  # noqa: BLE001 - a daemon keeps serving
            traceback.print_exc(file=sys.stderr)
            return error_reply(request.cmd, f"{request.cmd}: internal error {type(error).__name__}: {error}",
                               request.id)
        return ok_reply(request.cmd, request.id, **fields)

    # ----------------------------------------------------------------- stepping
    def _step(self, hand_target) -> None:
        """One physics step (caller holds the lock); records and notifies."""
        world = self.world
        world.step(hand_target=hand_target)
        writer = self._writer
        if writer is None and not self.observers:
            return
        # bean counts (costly with many beans) only when recorded: at /beans samples, or when an observer asks
        count = (writer is not None and writer.context_due(world.time)) or any(
            _wants_bean_counts(observer, world.time) for observer in self.observers)
        state = world.state(count_beans=count)
        if not _finite_state(state):
            raise NonFiniteWorld(f"the simulation became non-finite at t = {world.time:.4f} s")
        self._last_state = state
        if writer is not None:
            try:
                writer.write_state(state)
            except OSError as error:  # e.g. a full disk at a flush
                raise WriteFailed(self._end_write_failure(error), error) from None
            self._samples += 1
        for observer in self.observers:
            self._notify(observer, state, None)

    def _notify(self, observer, state, event) -> None:
        try:
            observer(state, event)
        except Exception as error:  # noqa: BLE001
            print(f"teaching daemon: warning: observer {observer!r} failed ({error}); removed", file=sys.stderr)
            self.observers.remove(observer)

    def _run_targets(self, targets, pace: str, cmd: str = "hand") -> dict:
        """Step once per target: ``targets`` (n, 7) base frame, or a list of
        (position, quaternion) or None ("no hand"); returns timing facts.
        A non-finite world ends the request (see :meth:`_end_non_finite`)."""
        if not self._hand_busy.acquire(blocking=False):
            raise CommandRejected(f"{cmd}: another client is streaming hand targets; wait for it to finish")
        try:
            dt = self.world.time_step
            if isinstance(targets, np.ndarray):
                targets = [(tuple(row[:3]), tuple(row[3:])) for row in targets.tolist()]
            wall0 = time.perf_counter()
            steps = 0
            for target in targets:
                if self._stopping.is_set():
                    break
                with self._lock:
                    if self.closed:
                        break
                    try:
                        self._step(target)
                    except NonFiniteWorld as error:
                        raise CommandRejected(f"{cmd}: {self._end_non_finite(str(error))}") from None
                    except WriteFailed as error:
                        raise CommandRejected(f"{cmd}: {error}") from None
                    if target is not None:
                        self._last_target = target
                steps += 1
                if pace == "realtime":
                    ahead = steps * dt - (time.perf_counter() - wall0)
                    if ahead > 0:
                        time.sleep(ahead)
            with self._lock:  # steps nobody recorded were not checked one by one
                if not self.closed and not _finite_state(self.world.state(count_beans=False)):
                    message = f"the simulation became non-finite by t = {self.world.time:.4f} s"
                    raise CommandRejected(f"{cmd}: {self._end_non_finite(message)}")
            wall = time.perf_counter() - wall0
            return {"steps": steps, "time": self.world.time, "wall_seconds": wall,
                    "realtime_factor": steps * dt / wall if wall > 0 else None}
        finally:
            self._hand_busy.release()

    def _end_non_finite(self, what: str) -> str:
        """The world's state is NaN or infinite (caller holds the lock): end
        the open demonstration as ``failed`` (its file keeps the finite
        samples before), rebuild the world with its configuration, and
        return the one-line reason for the reply."""
        message = what
        new_world = self._build_world(self.world_config)
        if self.machine.demo is not None and self._writer is not None:
            index = self.machine.demo.index
            self._event("failed", detail=what, observer_state=self._last_state)
            self._close_demo("failed", usable=False, reason=what[:500])
            message += f"; demonstration {index} ended as failed (not usable)"
        old, self.world = self.world, new_world
        old.close()
        self._last_target = None
        self._last_state = None
        return message + "; the world was rebuilt"

    def _end_write_failure(self, error: OSError) -> str:
        """Writing the open demonstration failed (caller holds the lock), e.g.
        on a full disk: end it as ``failed`` (not usable) and return to idle.
        Its ``.part`` is closed as it is, never written to again (a failed
        write may have left a torn record), and keeps everything flushed
        before: a daemon started on the session again recovers it
        (``recorder.files.recovery``). Returns the one-line reason for the reply."""
        demo = self.machine.discard()
        writer, self._writer = self._writer, None
        writer.abandon()
        reason = f"writing failed ({error})"[:500]
        self.manifest.upsert(demo.index, status="failed", usable=False, samples=self._samples, reason=reason,
                             end_time=self.world.time)
        kept = f"{writer.part.name} keeps what was flushed and is recovered when the daemon starts again"
        try:
            self.manifest.save()
        except OSError:
            kept += f"; {self.manifest.path.name} was not updated"
        return f"demonstration {demo.index} {reason}; it ended as failed (not usable), {kept}; the daemon is idle"

    # ------------------------------------------------------------------ events
    def _event(self, event: str, detail: str = "", sample: int | None = None, observer_state=None) -> dict:
        """Record an event in the open file (if any) and tell the observers
        (with ``observer_state``, or the world's state now)."""
        demo = self.machine.demo
        sample_index = self._samples - 1 if sample is None else sample
        info = {"event": event, "time": self.world.time, "sample_index": sample_index, "detail": detail}
        if demo is not None:
            info.update(demo_index=demo.index, demo_type=demo.demo_type,
                        keyframe_count=len(demo.keyframes), segment_count=len(demo.segments))
        if self._writer is not None and demo is not None:
            try:
                self._writer.write_event(self.world.time, event, demo.demo_type, demo.index, len(demo.keyframes),
                                         len(demo.segments), sample_index, detail)
            except OSError as error:  # e.g. a full disk
                raise WriteFailed(self._end_write_failure(error), error) from None
        if self.observers:
            state = self.world.state() if observer_state is None else observer_state
            for observer in list(self.observers):
                self._notify(observer, state, info)
        return info

    # ---------------------------------------------------------------- commands
    def demo_path(self, index: int) -> Path:
        """The file demonstration ``index`` is recorded to (``DIR/demos/NNN.mcap``)."""
        return self.demos_dir / f"{index:03d}.mcap"

    def _cmd_start(self, type: str, facts=None) -> dict:  # noqa: A002 - protocol field name
        with self._lock:
            self.machine.require_idle("start")
            if not _finite_state(self.world.state(count_beans=False)):  # never record a broken world
                raise CommandRejected(f"start: {self._end_non_finite('the world state is non-finite')}; start again")
            index = self.manifest.next_index()
            path = self.demo_path(index)
            world = self.world
            meta = self._facts(index, type, facts or {})
            part = part_path(path)
            if part.exists():  # never the case (next_index counts it); the writer would refuse it anyway
                raise FileExistsError(f"{part} exists; refusing to record over it")
            try:
                writer = DemoWriter(path, meta, world.description_urdf, world.joint_names,
                                    world.base_link_name, world.object_frame, world.time, self.recording,
                                    block_frame=getattr(world, "block", None) is not None,
                                    clock_offset_ns=self.clock_offset_ns,
                                    named_frames=world.object_frames if world.config.object_poses else None)
            except (OSError, ValueError) as error:
                part.unlink(missing_ok=True)  # made by this writer (it opens only a new name)
                raise CommandRejected(_start_failed(index, error)) from None
            except BaseException:
                part.unlink(missing_ok=True)
                raise
            try:
                self._writer = writer
                self.machine.start(type, index)
                self._samples = 0
                state = world.state()
                self._writer.write_state(state)
                self._samples = 1
                self.manifest.upsert(
                    index, file=f"demos/{path.name}", status="recording", usable=False, demo_type=type,
                    skill=world.config.skill, goal_xy=list(world.config.goal_xy), seed=world.config.seed,
                    start_time=world.time, started_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    facts=dict(facts or {}), **_placed_objects(world.config),
                )
                self.manifest.save()
                self._event("start")
            except BaseException as error:
                self._undo_start(index, writer)
                if isinstance(error, (OSError, ValueError, WriteFailed)):
                    raise CommandRejected(_start_failed(index, getattr(error, "cause", error))) from None
                raise
            return {"state": self.machine.state, "demo_index": index, "demo_type": type, "file": str(path)}

    def _undo_start(self, index: int, writer: DemoWriter) -> None:
        """A ``start`` that failed part way (e.g. a full disk): delete its
        file, drop its manifest entry and return to idle (caller holds the lock)."""
        self._writer = None
        self._samples = 0
        writer.abort()
        if self.machine.demo is not None:
            self.machine.discard()
        if self.manifest.entry(index) is not None:
            self.manifest.demos = [d for d in self.manifest.demos if d.get("index") != index]
            try:
                self.manifest.save()
            except OSError as error:  # the entry on disk says "recording"; the next daemon settles it
                print(f"teaching daemon: warning: {self.manifest.path} not updated ({error})", file=sys.stderr)

    def _facts(self, index: int, demo_type: str, client_facts: dict) -> dict:
        world = self.world
        config = world.config
        facts = {
            "skill": config.skill,
            "demo_index": index,
            "demo_type": demo_type,
            "goal_xy": json.dumps(list(config.goal_xy)),
            "object_frame": json.dumps([world.object_frame[0].tolist(), world.object_frame[1].tolist()]),
            **_object_facts(world),
            "seed": config.seed,
            "time_step": repr(world.time_step),
            "n_beans": getattr(config, "n_beans", ""),
            "world_config": json.dumps(_jsonable(config)),
            "session": json.dumps(self.manifest.session),
            "recording": json.dumps(_jsonable(self.recording)),
        }
        facts.update({f"version.{name}": value for name, value in self._versions.items()})
        facts.update({f"client.{key}": str(value) for key, value in client_facts.items()})
        return facts

    def _cmd_keyframe(self) -> dict:
        with self._lock:
            count = self.machine.keyframe(self._samples - 1)
            self._event("keyframe")
            return {"keyframes": count, "sample_index": self._samples - 1, "time": self.world.time}

    def _cmd_segment(self, state: str) -> dict:
        with self._lock:
            sample = self._samples - 1
            if state == "on":
                count = self.machine.segment_on(sample)
                self._event("segment_on")
            else:
                count = self.machine.segment_off(sample)
                self._event("segment_off")
            return {"segment": state, "segments": count, "sample_index": sample, "time": self.world.time}

    def _cmd_end(self) -> dict:
        with self._lock:
            sample = self._samples - 1
            if self.machine.check_end(sample):
                self.machine.segment_off(sample)
                self._event("segment_off", detail="closed by end")
            self._event("end")
            return self._close_demo("complete", usable=True)

    def _cmd_discard(self, reason: str = "") -> dict:
        with self._lock:
            if self.machine.demo is None:
                raise CommandRejected("discard: no demonstration is being recorded")
            self._event("discard", detail=reason)
            return self._close_demo("discarded", usable=False, reason=reason)

    def _close_demo(self, status: str, usable: bool, **extra) -> dict:
        """Close the open file with ``status`` (complete, discarded or
        interrupted) and record it in the manifest; ``extra`` goes to both."""
        demo = self.machine.end() if status == "complete" else self.machine.discard()
        writer, self._writer = self._writer, None
        summary = {
            "status": status, "samples": self._samples, "keyframes": len(demo.keyframes),
            "segments": len(demo.segments), "end_time": self.world.time,
        }
        try:
            path = writer.close({**summary, **extra, "demo_index": demo.index, "demo_type": demo.demo_type,
                                 "message_counts": json.dumps(writer.message_counts)})
        except OSError as error:  # e.g. a full disk: the demonstration cannot be finished, the daemon goes on
            self._writer = writer
            self.machine.demo = demo
            raise CommandRejected(self._end_write_failure(error)) from None
        entry = self.manifest.entry(demo.index) or {}
        duration = self.world.time - float(entry.get("start_time", self.world.time))
        self.manifest.upsert(demo.index, usable=usable, duration=duration, keyframe_samples=list(demo.keyframes),
                             segment_samples=[list(s) for s in demo.segments], **summary, **extra)
        self.manifest.save()
        return {"state": self.machine.state, "demo_index": demo.index, "file": str(path), **summary}

    def _cmd_status(self) -> dict:
        with self._lock:
            state = self.world.state()
            demo = self.machine.demo
            return {
                "state": self.machine.state,
                "skill": self.world.config.skill,
                "goal_xy": list(self.world.config.goal_xy),
                "seed": self.world.config.seed,
                "time": state.t,
                "time_step": self.world.time_step,
                "object_frame": [self.world.object_frame[0].tolist(), self.world.object_frame[1].tolist()],
                "object_frames": {name: [frame[0].tolist(), frame[1].tolist()]
                                  for name, frame in self.world.object_frames.items()},
                "pace": self.pace,
                "hand_streaming": self._hand_busy.locked(),
                "demo": None if demo is None else {
                    "index": demo.index, "type": demo.demo_type, "samples": self._samples,
                    "keyframes": len(demo.keyframes), "segments": len(demo.segments),
                    "segment_open": demo.open_segment is not None,
                },
                "demos_recorded": len(self.manifest.demos),
                "tool_pose_base": state.tool_pose_base.tolist(),
                "tool_pose_object": state.tool_pose_object.tolist(),
                "beans_in_spoon": state.beans_in_spoon, "beans_in_cup": state.beans_in_cup,
                "grams_in_spoon": state.grams_in_spoon, "grams_in_cup": state.grams_in_cup,
                "block_held": bool(getattr(state, "block_held", False)),
            }

    def _cmd_hand(self, waypoints, frame: str = "base", interpolation: str = "linear", duration: float | None = None,
                  pace: str | None = None) -> dict:
        with self._lock:
            rows = np.asarray(waypoints, dtype=float)
            if frame == "object":
                rows = np.hstack((rows[:, :1], _object_to_base(self.world.object_frame, rows[:, 1:])))
                far = np.abs(rows[:, 1:4]).max()
                if far > WORKSPACE_HALF_WIDTH:
                    raise ValueError(f"waypoints in the object frame reach {far:.3g} m from the base, outside "
                                     f"the workspace (at most {WORKSPACE_HALF_WIDTH} m along each axis)")
            start = self._last_target
            if start is None or self.world.hand.target is None:
                start = self.world.state(count_beans=False).tool_pose_base
            else:
                start = np.concatenate(start)
            targets = step_targets(start, rows, self.world.time_step, duration, interpolation)
        return self._run_targets(targets, pace or self.pace)

    def _cmd_settle(self, seconds: float, pace: str | None = None) -> dict:
        n = max(1, int(round(seconds / self.world.time_step)))
        self._last_target = None
        return self._run_targets([None] * n, pace or self.pace, cmd="settle")

    def _cmd_release(self) -> dict:
        with self._lock:
            if self.world.config.skill != "place":
                raise CommandRejected("release: only the place skill holds a block (this world: "
                                      f"{self.world.config.skill})")
            if not self.world.release_block():
                raise CommandRejected("release: the block was already released")
            self._event("release")
            return {"time": self.world.time}

    def _cmd_reset(self, goal_xy=None, seed: int = 0, objects=None) -> dict:
        from dataclasses import replace

        with self._lock:
            self.machine.require_idle("reset")
            if self._hand_busy.locked():
                raise CommandRejected("reset: a hand stream is running")
            placed = _placement_fields(self.world_config, goal_xy, objects)
            config = replace(self.world_config, seed=int(seed), **placed)
            world = self._build_world(config)
            end_ns = self.clock_offset_ns + seconds_to_ns(self.world.time)
            self.world.close()
            self.world, self.world_config = world, config
            self.clock_offset_ns = end_ns + seconds_to_ns(CLOCK_RESET_GAP) - seconds_to_ns(world.time)
            self._last_target = None
            reply = {"goal_xy": list(config.goal_xy), "seed": config.seed, "time": world.time}
            if config.object_poses is not None:
                reply["objects"] = {name: list(pose) for name, pose in config.object_poses.items()}
            return reply

    @contextmanager
    def exclusive_motion(self, what: str):
        """Hold the world for a motion the caller drives itself (a replay of a
        learned skill): refused (:class:`CommandRejected`) while a
        demonstration is recorded or a hand stream runs, and no hand stream
        starts meanwhile. Yields ``step(joint_torque)``: one physics step with
        the torques (7,) N m, the joint friction off, observers notified as
        for any step; nothing is recorded to a demonstration file."""
        if not self._hand_busy.acquire(blocking=False):
            raise CommandRejected(f"{what}: a hand stream is running; wait for it to finish")
        try:
            with self._lock:
                self.machine.require_idle(what)
                self.world.set_joint_friction(False)
                self._last_target = None
            try:
                def step(joint_torque) -> None:
                    with self._lock:
                        if self.closed:
                            raise CommandRejected(f"{what}: the daemon is shutting down")
                        self.world.step(joint_torque=joint_torque)
                        if self.observers:
                            state = self.world.state()
                            for observer in list(self.observers):
                                self._notify(observer, state, None)

                yield step
            finally:
                with self._lock:
                    if not self.closed:
                        self.world.set_joint_friction(True)
        finally:
            self._hand_busy.release()

    def _cmd_shutdown(self) -> dict:
        interrupted = self.close("shutdown")
        self.stop_requested.set()
        return {"interrupted_demo": interrupted}

    # ------------------------------------------------------------------ closing
    def close(self, reason: str = "interrupted") -> int | None:
        """Close an open demonstration cleanly (status ``interrupted``), the
        observers and the world. Returns the interrupted demo's index, if any.
        Safe to call from a signal handler's context and more than once."""
        self._stopping.set()
        with self._lock:
            if self.closed:
                return None
            interrupted = None
            if self.machine.demo is not None and self._writer is not None:
                interrupted = self.machine.demo.index
                try:
                    self._event("interrupted", detail=reason)
                    self._close_demo("interrupted", usable=False, reason=reason)
                except CommandRejected as error:  # it could not be written: ended as failed
                    print(f"teaching daemon: warning: {error}", file=sys.stderr)
            self.closed = True
            for observer in self.observers:
                close = getattr(observer, "close", None)
                if close is not None:
                    try:
                        close()
                    except Exception as error:  # noqa: BLE001
                        print(f"teaching daemon: warning: observer close failed ({error})", file=sys.stderr)
            try:
                self.world.close()
                self.manifest.save()
            finally:
                unlock_directory(self.out_dir, self._lock_file)
            return interrupted


def _placement_fields(config, goal_xy, objects) -> dict:
    """The ``WorldConfig`` fields a ``reset`` changes: ``goal_xy`` for a world
    of one object, ``object_poses`` for one of several (``goal_xy``, if given
    too, must be the goal object's); raises CommandRejected naming the field."""
    from recorder.world.skills import MULTI_OBJECT_SKILLS, SKILL_OBJECTS

    names = SKILL_OBJECTS[config.skill]
    if config.skill not in MULTI_OBJECT_SKILLS:
        if objects is not None:
            raise CommandRejected(f"reset.objects: the {config.skill} world has one object; give goal_xy")
        if goal_xy is None:
            raise CommandRejected(f"reset.goal_xy: the {config.skill} world needs the goal [x, y]")
        return {"goal_xy": tuple(goal_xy)}
    if objects is None or sorted(objects) != sorted(names):
        got = "nothing" if objects is None else ", ".join(sorted(objects))
        raise CommandRejected(f"reset.objects: the {config.skill} world places {', '.join(names)} "
                              f"({{name: [x m, y m, yaw rad]}}), got {got}")
    goal = objects[names[0]]
    if goal_xy is not None and any(abs(float(a) - float(b)) > 1e-9 for a, b in zip(goal_xy, goal[:2])):
        raise CommandRejected(f"reset.goal_xy: {list(goal_xy)} is not the {names[0]}'s place {goal[:2]}; "
                              "give objects alone")
    return {"object_poses": {name: tuple(float(v) for v in objects[name]) for name in names}}


class WorldBuildError(ValueError):
    """The world of a configuration cannot be built (the message says why)."""


class NonFiniteWorld(Exception):
    """The world's state holds NaN or an infinity."""


class WriteFailed(CommandRejected):
    """Writing the open demonstration failed; it was ended (the message says
    how); ``cause`` is the OSError."""

    def __init__(self, message: str, cause: OSError) -> None:
        super().__init__(message)
        self.cause = cause


def _start_failed(index: int, error: Exception) -> str:
    return (f"start: demonstration {index} could not be written ({str(error)[:200]}); nothing was recorded, "
            "the daemon is idle")


def _wants_bean_counts(observer, world_time: float) -> bool:
    """Whether ``observer`` reads the bean counts of the state at
    ``world_time`` (s): its ``wants_bean_counts(world_time)``, True without one."""
    wants = getattr(observer, "wants_bean_counts", None)
    return True if wants is None else bool(wants(world_time))


def _finite_state(state) -> bool:
    """Whether every per-step value of ``state`` is finite: one dot product
    of the packed (41,) array (about 1 µs; NaN and infinities propagate, and
    so does a value beyond 1e154, which no physical state reaches)."""
    packed = state.packed
    if packed is None:
        packed = np.concatenate((state.q, state.qd, state.effort, state.tool_pose_base, state.tool_pose_object))
    return math.isfinite(packed.dot(packed))


def _object_to_base(object_frame, poses: np.ndarray) -> np.ndarray:
    """Poses (n, 7) in the object frame → base frame."""
    from recorder.world.poses import compose

    position, quaternion = compose(object_frame, (poses[:, :3], poses[:, 3:]))
    return np.hstack((position, quaternion))


def _placed_objects(config) -> dict:
    """The manifest entry's ``object_poses`` ({name: [x m, y m, yaw rad]}) of
    a world of several objects; nothing for one object."""
    if config.object_poses is None:
        return {}
    return {"object_poses": {name: list(pose) for name, pose in config.object_poses.items()}}


def _object_facts(world) -> dict:
    """Facts of a world of several objects: ``object_poses`` (JSON {name:
    [x m, y m, yaw rad]}, as placed) and ``object_frames`` (JSON {name:
    [[x, y, z], [qx, qy, qz, qw]]}, base frame); none for one object."""
    poses = world.config.object_poses
    if poses is None:
        return {}
    frames = {name: [frame[0].tolist(), frame[1].tolist()] for name, frame in world.object_frames.items()}
    return {"object_poses": json.dumps({name: list(pose) for name, pose in poses.items()}),
            "object_frames": json.dumps(frames)}


def _jsonable(value):
    from dataclasses import asdict, is_dataclass

    if is_dataclass(value):
        value = asdict(value)
    return json.loads(json.dumps(value, default=str))
