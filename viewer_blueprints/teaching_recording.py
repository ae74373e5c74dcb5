"""The live teaching recording ``DIR/teach.rrd`` (``sim_time`` timeline).

A :class:`TeachingRecording` is a daemon observer
(``recorder.daemon.daemon.TeachingDaemon(observers=[...])``): called as
``recording(state, event)`` after every physics step (``event`` None) and
every teaching event (``event`` a dict with ``event``, ``time``,
``demo_index``, ``demo_type``, ``detail``); its ``close()`` is called when
the daemon closes; the daemon asks its :meth:`~TeachingRecording.wants_bean_counts`
before it counts the beans of a step, so only the kept steps are counted.
:func:`attach_teaching_recording` wires one to a running daemon. Steps are buffered and sent as columns
(``send_columns``) every ``flush_period`` simulated seconds and at every event, so the per-step cost
is a few list appends.

``sim_time`` is the session's simulated clock: the world's clock restarts at
0 when the daemon resets the world (a new goal location), so each restart
continues :data:`RESET_GAP` seconds after the last step seen, and the object
frame is logged again from there. Everything on ``sim_time`` is also on
``wall_time``, a timestamp timeline: the wall-clock time at which the
session clock was 0 (``clock_offset_ns``, the daemon's, as in the
demonstration files) plus ``sim_time``, so the viewer shows the session's
date.

Entities (all in the robot base frame, metres, newtons):

- ``/lbr_iiwa/**`` (the URDF's robot name) the arm, static meshes; joint
  transforms on ``/robot_joints/transforms`` (see :mod:`.robot_model`);
- ``/world/tool``, ``/world/hand``: tool pose and the teacher hand's target
  pose as moving frames (``Transform3D`` + axes);
- ``/world/hand_force``: the teacher's force on the tool as an arrow at the
  tool (:data:`FORCE_ARROW_SCALE` metres per newton);
- ``/world/beans``: bean centres (``Points3D``), sampled every
  ``bean_period`` s (the daemon asks :meth:`~TeachingRecording.wants_beans`
  before fetching them, which is the costly part);
- ``/world/block``: the block's position when the skill has one;
- ``/world/object_frame``: the goal object's frame;
- ``/plots/hand_force`` (x, y, z newtons), ``/plots/beans`` (grams in the
  spoon and in the cup), ``/plots/joints/q`` (radians, one series a joint);
- ``/events`` (``TextLog``, one row per event) and ``/demo/state``
  (``StateChange``: idle, recording TD/KD/HD, segment, ...).

Choices: steps are kept at most at ``rate_hz`` (default 60 Hz, a quarter of
the 240 Hz physics; the viewer shows no difference and the file is four
times smaller), while a demonstration records on its file's 60 Hz grid of
``/tf`` and ``/beans`` samples, whose bean counts it shares; events are
always kept. The file is written as
``teach.rrd.part`` and renamed on :meth:`~TeachingRecording.close`; a
killed daemon leaves the ``.part`` file, which Rerun still reads. Optional
live streaming goes to a viewer on the loopback interface only. The
teaching blueprint (:mod:`.teaching_view`, which leaves out the collision
meshes: drawn on the visual ones they flicker) is sent into the recording
itself as its default, so the file opened alone and a live viewer show the
same layout as ``teach.rrd`` opened with ``teach.rbl``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import rerun as rr

from klfd.errors import UserError
from recorder.daemon.loopback import loopback_address
from recorder.files.mcap_writer import CLOCK_RESET_GAP
from viewer_blueprints.recording_files import application_id, finish, new_recording, partial_path
from viewer_blueprints.robot_model import RobotModel
from viewer_blueprints.teaching_view import teaching_blueprint

#: Metres of arrow per newton of hand force.
FORCE_ARROW_SCALE = 0.005
#: Length of the tool / hand / object frame axes (metres).
AXIS_LENGTH = 0.08
#: Seconds of session clock between the last step before a world reset and
#: the first one after it (the demonstration files' clock moves on as much).
RESET_GAP = CLOCK_RESET_GAP

_STATE_OF_EVENT = {
    "start": "recording",
    "segment_on": "segment",
    "segment_off": "recording",
    "keyframe": None,
    "release": None,
    "end": "idle",
    "discard": "idle",
    "interrupted": "idle",
    "failed": "idle",
}


def check_loopback_url(url: str) -> str:
    """Accept only ``rerun+http://127.0.0.1:PORT/proxy``-style URLs on the
    loopback interface (``recorder.daemon.loopback``); raise
    :class:`UserError` otherwise."""
    parsed = urlparse(url)
    if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or parsed.path != "/proxy":
        raise UserError(f"viewer URL {url!r}: expected rerun+http://127.0.0.1:PORT/proxy")
    if loopback_address(parsed.hostname) is None:
        raise UserError(f"viewer URL {url!r}: only a viewer on 127.0.0.1 may be streamed to")
    return url


class TeachingRecording:
    """Writes ``path`` (e.g. ``DIR/teach.rrd``) while a session is taught.

    Parameters
    ----------
    path : path
        Final file name; must not exist yet (a recording is never
        overwritten). Written as ``<path>.part`` until :meth:`close`.
    urdf_path : path, optional
        Arm + tool URDF (``TeachingWorld.urdf_path``); None logs no robot.
    joint_names : sequence of str, optional
        Joint order of ``WorldState.q`` (``TeachingWorld.joint_names``).
    object_frame : (position (3,), quaternion xyzw (4,)), optional
        The goal object's frame in the base frame (static).
    bean_source : callable () -> (N, 3), optional
        Bean centres in the base frame (e.g. ``lambda: daemon.world.bean_positions()``),
        called only when a snapshot is due.
    object_frame_source : callable () -> (position, quaternion), optional
        The current goal object frame, logged at the first step and after
        every world reset.
    rate_hz : float
        Most steps kept per simulated second (events always kept).
    bean_period : float
        Simulated seconds between bean snapshots.
    flush_period : float
        Simulated seconds between sends of the buffered columns.
    viewer_url : str, optional
        Also stream live to a viewer at this loopback URL.
    recording_id : str, optional
    clock_offset_ns : int, optional
        Wall-clock ns since 1970 at session time 0 (``wall_time``); default now.
    app_id : str, optional
        Application id (default the teach stage's; the blueprint gets it too).
    """

    def __init__(self, path, urdf_path=None, joint_names=None, object_frame=None, bean_source=None,
                 object_frame_source=None, rate_hz: float = 60.0, bean_period: float = 0.1,
                 flush_period: float = 0.5, viewer_url: str | None = None, recording_id: str | None = None,
                 clock_offset_ns: int | None = None, app_id: str | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise UserError(f"{self.path}: exists already; a teaching recording is never overwritten")
        for name, value in (("rate_hz", rate_hz), ("bean_period", bean_period), ("flush_period", flush_period)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"TeachingRecording.{name}: expected a positive number, got {value!r}")
        self._min_step = 1.0 / rate_hz
        self.bean_period = float(bean_period)
        self.flush_period = float(flush_period)
        self._temporary = partial_path(self.path)
        self.clock_offset_ns = time.time_ns() if clock_offset_ns is None else int(clock_offset_ns)
        self.rec = new_recording("teach", recording_id, app_id)
        self.app_id = app_id or application_id("teach")
        sinks = [rr.FileSink(str(self._temporary))]
        if viewer_url is not None:
            sinks.append(rr.GrpcSink(check_loopback_url(viewer_url)))
        self.rec.set_sinks(*sinks)
        self.robot = RobotModel(urdf_path, joint_names) if urdf_path is not None else None
        # the layout goes into the file and to a live viewer too, so teach.rrd opened alone (or streamed)
        # also shows only the visual meshes: the collision meshes lie on them and flicker
        self.blueprint = teaching_blueprint(self.robot.name if self.robot is not None else None)
        """The layout sent into the recording (``attach_teaching_recording`` saves it beside it)."""
        self.rec.send_blueprint(self.blueprint, make_active=True, make_default=True)
        self._log_static()
        if object_frame is not None:
            self.set_object_frame(*object_frame)
        self._reset_buffers()
        self._next_kept = -math.inf  # session time (s) from which the next step is kept
        self._last_beans = -math.inf
        self._last_flush = -math.inf
        self.bean_source = bean_source
        self.object_frame_source = object_frame_source
        self._offset = 0.0
        self._world_t: float | None = None
        self._session_t = 0.0
        self.rows_sent = {"steps": 0, "beans": 0, "events": 0}
        self._closed = False

    # -- static context -------------------------------------------------
    def _log_static(self) -> None:
        rec = self.rec
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if self.robot is not None:
            self.robot.log_static(rec)
            rec.log("/plots/joints/q", rr.SeriesLines(names=self.robot.joint_names), static=True)
        for entity in ("/world/tool", "/world/hand"):
            rec.log(entity, rr.TransformAxes3D(AXIS_LENGTH), static=True)
        rec.log("/world/hand_force", rr.Arrows3D.from_fields(colors=[[250, 170, 40]]), static=True)
        rec.log("/world/beans", rr.Points3D.from_fields(radii=[0.005], colors=[[120, 72, 40]]), static=True)
        rec.log("/plots/hand_force", rr.SeriesLines(colors=[[230, 60, 60], [60, 200, 60], [70, 110, 240]],
                                                     names=["force x (N)", "force y (N)", "force z (N)"]), static=True)
        rec.log("/plots/beans", rr.SeriesLines(names=["grams in spoon", "grams in cup"]), static=True)

    def set_object_frame(self, position, quaternion, t: float | None = None) -> None:
        """Place the goal object's frame (static, or from time ``t`` on)."""
        transform = rr.Transform3D(translation=np.asarray(position, float), quaternion=np.asarray(quaternion, float))
        if t is None:
            self.rec.log("/world/object_frame", transform, rr.TransformAxes3D(AXIS_LENGTH), static=True)
        else:
            self.rec.send_columns(
                "/world/object_frame",
                indexes=self.indexes([float(t)]),
                columns=rr.Transform3D.columns(translation=[position], quaternion=[quaternion]),
            )

    # -- the daemon's observer interface ----------------------------------
    def __call__(self, state, event=None) -> None:
        """Observer hook: a step (``event`` None) or a teaching event dict."""
        t = self.session_time(float(state.t))
        if event is None:
            beans = None
            if self.bean_source is not None and self.wants_beans(t):
                beans = self.bean_source()
            self.on_step(state, beans, t=t)
        else:
            self.on_event(str(event.get("event", "event")), t, event.get("demo_index"), event.get("demo_type"),
                          str(event.get("detail") or ""))

    @property
    def session_t(self) -> float:
        """The session time (s, ``sim_time``) of the newest step or event seen."""
        return self._session_t

    def session_time(self, world_t: float) -> float:
        """The session clock for world time ``world_t``: continues
        :data:`RESET_GAP` after the last step when the world clock restarts
        (and logs the new object frame there)."""
        if self._world_t is None:
            self._log_current_object_frame(world_t)
        elif world_t < self._world_t:
            self._offset = self._session_t + RESET_GAP - world_t
            self._log_current_object_frame(world_t + self._offset)
        self._world_t = world_t
        self._session_t = world_t + self._offset
        return self._session_t

    def _log_current_object_frame(self, t: float) -> None:
        if self.object_frame_source is not None:
            position, quaternion = self.object_frame_source()
            self.set_object_frame(position, quaternion, t)

    # -- per step -------------------------------------------------------
    def _reset_buffers(self) -> None:
        self._t: list[float] = []
        self._q: list[np.ndarray] = []
        self._tool: list[np.ndarray] = []
        self._hand_t: list[float] = []
        self._hand: list[np.ndarray] = []
        self._wrench: list[np.ndarray] = []
        self._grams: list[tuple[float, float]] = []
        self._block_t: list[float] = []
        self._block: list[np.ndarray] = []
        self._bean_t: list[float] = []
        self._beans: list[np.ndarray] = []

    def wants_bean_counts(self, world_t: float) -> bool:
        """True when the step at world time ``world_t`` (s) will be kept
        (:meth:`on_step`, at most ``rate_hz``), so its state needs fresh bean
        counts (the grams plotted); the daemon asks before it counts. Changes
        nothing: a step after a world reset (the clock went back) or the
        first step is always kept."""
        if self._world_t is None or world_t < self._world_t:
            return True
        return world_t + self._offset >= self._next_kept - 1e-9

    def wants_beans(self, t: float) -> bool:
        """True when the step at ``t`` should carry a bean snapshot."""
        return t - self._last_beans >= self.bean_period - 1e-9

    def on_step(self, state, beans: np.ndarray | None = None, t: float | None = None) -> None:
        """Buffer one ``WorldState`` (and optionally bean centres (N, 3)) at
        session time ``t`` (default ``state.t``)."""
        t = float(state.t) if t is None else float(t)
        if beans is not None and self.wants_beans(t):
            self._bean_t.append(t)
            self._beans.append(np.asarray(beans, dtype=np.float32).reshape(-1, 3))
            self._last_beans = t
        if t >= self._next_kept - 1e-9:
            # on the grid while on time (the MCAP file's /tf rule); a new grid from t after a gap
            self._next_kept += self._min_step
            if self._next_kept <= t:
                self._next_kept = t + self._min_step
            self._t.append(t)
            self._q.append(np.asarray(state.q, dtype=float))
            self._tool.append(np.asarray(state.tool_pose_base, dtype=float))
            self._wrench.append(np.asarray(state.hand_wrench, dtype=float))
            self._grams.append((float(state.grams_in_spoon), float(state.grams_in_cup)))
            if state.hand_target is not None:
                self._hand_t.append(t)
                self._hand.append(np.asarray(state.hand_target, dtype=float))
            if getattr(state, "block_position", None) is not None:
                self._block_t.append(t)
                self._block.append(np.asarray(state.block_position, dtype=float))
        if t - self._last_flush >= self.flush_period:
            self.flush()
            self._last_flush = t

    def on_event(self, name: str, t: float, demo_index: int | None = None, demo_type: str | None = None,
                 detail: str = "") -> None:
        """Log a demonstration event ("start", "keyframe", "segment_on",
        "segment_off", "end", "discard", "release", "interrupted") at session
        time ``t``; buffered steps are sent first. From a "start" on, the
        kept steps are the demonstration file's ``/tf`` and ``/beans`` steps
        (every ``1 / rate_hz`` from the start, as ``DemoWriter`` takes them
        at 60 Hz), so the daemon counts the beans once for both."""
        self.flush()
        if name == "start":
            self._next_kept = float(t) + self._min_step
        index = self.indexes([float(t)])
        parts = [name]
        if demo_index is not None:
            parts.append(f"demo {demo_index}")
        if demo_type:
            parts.append(demo_type)
        if detail:
            parts.append(detail)
        level = "WARN" if name == "discard" else "INFO"
        self.rec.send_columns("/events", indexes=index,
                              columns=rr.TextLog.columns(text=[" · ".join(parts)], level=[level]))
        state = _STATE_OF_EVENT.get(name)
        if state == "recording" and demo_type:
            state = f"recording {demo_type}"
        if state is not None:
            self.rec.send_columns("/demo/state", indexes=index, columns=rr.StateChange.columns(state=[state]))
        self.rows_sent["events"] += 1

    # -- sending --------------------------------------------------------
    def indexes(self, t) -> list[rr.TimeColumn]:
        """The time columns of session times ``t`` (n,) s: ``sim_time`` and ``wall_time``."""
        t = np.asarray(t, dtype=float)
        wall = (np.round(t * 1e9).astype(np.int64) + self.clock_offset_ns).astype("datetime64[ns]")
        return [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("wall_time", timestamp=wall)]

    def flush(self) -> None:
        """Send every buffered step as columns."""
        rec = self.rec
        if self._t:
            t = np.asarray(self._t)
            index = self.indexes(t)
            tool = np.asarray(self._tool)
            wrench = np.asarray(self._wrench)
            grams = np.asarray(self._grams)
            if self.robot is not None:
                self.robot.log_joint_positions(rec, index, np.asarray(self._q))
            rec.send_columns("/world/tool", indexes=index,
                             columns=rr.Transform3D.columns(translation=tool[:, :3], quaternion=tool[:, 3:7]))
            rec.send_columns("/world/hand_force", indexes=index,
                             columns=rr.Arrows3D.columns(origins=tool[:, :3],
                                                         vectors=FORCE_ARROW_SCALE * wrench[:, :3]))
            rec.send_columns("/plots/hand_force", indexes=index, columns=rr.Scalars.columns(scalars=wrench[:, :3]))
            rec.send_columns("/plots/beans", indexes=index, columns=rr.Scalars.columns(scalars=grams))
            rec.send_columns("/plots/joints/q", indexes=index, columns=rr.Scalars.columns(scalars=np.asarray(self._q)))
            self.rows_sent["steps"] += len(self._t)
        if self._hand_t:
            hand = np.asarray(self._hand)
            rec.send_columns("/world/hand", indexes=self.indexes(self._hand_t),
                             columns=rr.Transform3D.columns(translation=hand[:, :3], quaternion=hand[:, 3:7]))
        if self._block_t:
            rec.send_columns("/world/block", indexes=self.indexes(self._block_t),
                             columns=rr.Points3D.columns(positions=np.asarray(self._block)))
        if self._bean_t:
            lengths = [len(b) for b in self._beans]
            rec.send_columns("/world/beans", indexes=self.indexes(self._bean_t),
                             columns=rr.Points3D.columns(positions=np.concatenate(self._beans)).partition(lengths))
            self.rows_sent["beans"] += len(self._bean_t)
        self._reset_buffers()

    def close(self) -> Path:
        """Send what is buffered, close the file and give it its final name."""
        if self._closed:
            return self.path
        self.flush()
        self._closed = True
        return finish(self.rec, self._temporary, self.path)

    def __enter__(self) -> TeachingRecording:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def attach_teaching_recording(daemon, path=None, viewer_url: str | None = None, **options) -> TeachingRecording:
    """Create a :class:`TeachingRecording` for a ``recorder.daemon.daemon.TeachingDaemon``
    and add it to its observers. ``path`` defaults to ``DIR/teach.rrd`` (or
    ``DIR/teach-2.rrd``, ... when that exists: a recording is never
    overwritten); its blueprint ``teach.rbl`` is written beside it.
    ``rate_hz`` (in ``options``) defaults to the rate of the daemon's
    demonstration files' ``/tf`` and ``/beans`` samples
    (``RecordingConfig.context_period``), so both keep the same steps."""
    from viewer_blueprints.recording_files import save_blueprints, session_application_id

    world = daemon.world
    path = free_path(daemon.out_dir, "teach") if path is None else Path(path)
    options.setdefault("rate_hz", 1.0 / daemon.recording.context_period)  # the demonstration files' /tf rate
    recording = TeachingRecording(
        path, urdf_path=world.urdf_path, joint_names=list(world.joint_names),
        bean_source=lambda: daemon.world.bean_positions(), object_frame_source=lambda: daemon.world.object_frame,
        viewer_url=viewer_url, clock_offset_ns=daemon.clock_offset_ns,
        app_id=session_application_id("teach", daemon.out_dir, world.config.skill), **options,
    )
    save_blueprints(path, recording.app_id, recording.blueprint, {})
    daemon.observers.append(recording)
    return recording


def free_path(directory, stem: str, suffix: str = ".rrd") -> Path:
    """``DIR/stem.rrd``, or ``DIR/stem-2.rrd``, ``-3``, ... the first that
    exists neither finished nor as a ``.part``."""
    directory = Path(directory)
    number = 1
    while True:
        name = f"{stem}{suffix}" if number == 1 else f"{stem}-{number}{suffix}"
        candidate = directory / name
        if not candidate.exists() and not partial_path(candidate).exists():
            return candidate
        number += 1
