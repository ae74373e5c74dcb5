"""One demonstration, one MCAP file (ROS 2 profile: ros2msg schemas, CDR).

::

    DemoWriter(path=DIR/demos/007.mcap, facts, urdf_text, joint_names, frames)
      │ opens 007.mcap.part (never an existing name), writes header, schemas,
      │ the facts as metadata record "klfd.demo", the URDF as attachment
      │ "robot.urdf" and on /robot_description, the object frame on /tf_static
      ├── write_state(state)               every recorded physics step
      ├── write_event(t, "keyframe", ...)   flushed at once
      └── close(status)                     summary, fsync, rename to 007.mcap

Topics (types in ``recorder.files.ros2_messages.TOPICS``): ``/joint_states``
(position, velocity, effort), ``/tool_pose/base`` and ``/tool_pose/object``
(tool frame in the arm base frame and in the goal object's frame),
``/hand_target`` (the teacher hand's target, base frame; only while the hand
holds the tool), ``/teacher_wrench`` (the hand's force and torque on the
tool, world frame = base frame), ``/beans`` (beans and grams in the spoon and
the cup), ``/block_position`` (place skill: the block's centre, base frame),
``/tf`` (every link of the arm and tool, from the joint positions and the
URDF: ``recorder.world.urdf_kinematics``; with ``block_frame`` also the block's
pose relative to the world frame), ``/tf_static`` (base → object, and base →
each named object of a skill of several objects: ``bowl``, ``cup``),
``/robot_description`` (the URDF text), ``/events``, ``/clock`` (the
files' clock, ``rosgraph_msgs/Clock``, with ``/tf``). A file declares only
the channels it writes: ``/block_position`` only with ``block_frame``.

Metadata for ROS 2 tools (``recorder.files.rosbag2_metadata``): every channel
carries the ``offered_qos_profiles`` rosbag2 writes (``/tf_static`` and
``/robot_description`` latched: ``transient_local``, depth 1), and
:meth:`DemoWriter.close` adds the ``rosbag2`` metadata record. The URDF on
file names its meshes by ``package://klfd_description/...`` URIs
(``recorder.world.assets.description_urdf_text``, ``ros_packages``).

Decisions (the paper records "time stamped coordinates and rotation
quaternions of the end-effector", §5.2.2; the rest is ours):

- Clock: ``log_time``, ``publish_time``, header stamps and ``/clock`` are
  the wall-clock time at which the session's simulated clock was 0 plus the
  simulated time, in nanoseconds since 1970 (UTC): ``clock_offset_ns`` +
  simulated ns. Tools then show the session's real date; the simulated time
  runs at the world's pace (faster than the wall clock in fast sessions). The
  offset is in the facts record (``clock_offset_ns``); readers subtract it
  (``recorder.files.session_reader``), files without it have offset 0. When
  the daemon resets the world (its clock restarts at 0) the offset moves so
  the files' clock continues :data:`CLOCK_RESET_GAP` after the last step,
  as ``teach.rrd``'s session clock does.
- Rates: the learning data (joint states, poses, wrench, hand target) is
  recorded every physics step; ``/tf``, ``/beans`` and ``/block_position``
  are context for viewers and change slowly, so they are written every
  ``context_period`` seconds (default 1/60 s), a visible parameter of
  :class:`RecordingConfig`.
- Crash safety (``docs/rerun-mcap.md``): data reaches the file only when a
  chunk is flushed, so the writer flushes every ``flush_period`` seconds of
  simulated time (default 0.5 s) and at every event. A clean close writes the
  summary, fsyncs and renames ``.part`` to ``.mcap``; a crash leaves the
  ``.part`` for :mod:`recorder.files.recovery`.
- Cost: :meth:`DemoWriter.write_state` only keeps references to the step's
  arrays (``WorldState.packed`` and the hand target; a state is an immutable
  snapshot) and, for ``/tf`` and ``/beans`` samples, the counts, not the
  state objects. At each flush the buffered steps are encoded together with
  numpy (``recorder.files.mcap_batch``), a few microseconds per step in all.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from recorder.files import cdr, rosbag2_metadata
from recorder.files.mcap_batch import McapFile, RecordGroup
from recorder.files.record_names import (  # noqa: F401 - re-exported
    CLOCK_OFFSET_FACT,
    END_METADATA,
    FACTS_METADATA,
    URDF_ATTACHMENT,
)
from recorder.files.ros2_messages import (
    BLOCK_FRAME,
    BLOCK_TOPICS,
    DEFINITIONS,
    LATCHED_TOPICS,
    OBJECT_FRAME,
    TOPICS,
)
from recorder.world.urdf_kinematics import UrdfKinematics
from recorder.world.world_state import PACKED_FIELDS, PACKED_SIZE, PACKED_SLICES

PART_SUFFIX = ".part"
LIBRARY = "klfd-recorder"


@dataclass(frozen=True)
class RecordingConfig:
    """How a demonstration is written.

    flush_period : float
        Seconds of simulated time between chunk flushes (crash safety bound, <= 0.5).
    context_period : float
        Seconds of simulated time between ``/tf`` and ``/beans`` messages.
    compression : str
        Chunk compression: ``"zstd"`` (fast mode, ``mcap_batch.ZSTD_LEVEL``), ``"lz4"`` or ``"none"``.
    """

    flush_period: float = 0.5
    context_period: float = 1.0 / 60.0
    compression: str = "zstd"

    def __post_init__(self) -> None:
        if not 0 < self.flush_period <= 0.5:
            raise ValueError(f"RecordingConfig.flush_period: expected 0 < seconds <= 0.5, got {self.flush_period}")
        if not self.context_period > 0:
            raise ValueError(f"RecordingConfig.context_period: expected seconds > 0, got {self.context_period}")
        if self.compression not in ("zstd", "lz4", "none"):
            raise ValueError(f"RecordingConfig.compression: expected zstd, lz4 or none, got {self.compression!r}")


CLOCK_RESET_GAP = 0.5
"""Seconds the session clock moves on past a world reset (module docstring)."""


def seconds_to_ns(t: float) -> int:
    """Simulated seconds to integer nanoseconds (rounded)."""
    return int(round(t * 1e9))


def part_path(path: Path) -> Path:
    return path.with_name(path.name + PART_SUFFIX)


class DemoWriter:
    """Writes one demonstration to ``path`` (via ``path.part``).

    Parameters
    ----------
    path : Path
        Final file name, e.g. ``DIR/demos/003.mcap``. Neither it nor its
        ``.part`` may exist.
    facts : dict[str, str]
        Session facts for the metadata record (skill, demo index and type,
        goal location, seed, time step, software versions).
    urdf_text : str
        The arm + tool URDF written on file (``TeachingWorld.description_urdf``:
        meshes by ``package://`` URI).
    joint_names : sequence of str, length 7
    base_frame : str
        tf name of the arm base (frame of the base-frame poses and wrench;
        it coincides with the world frame).
    object_pose : (position (3,), quaternion xyzw (4,))
        The goal object's frame in the base frame (written on /tf_static).
    start_time : float
        Simulated seconds at the start (stamp of the static messages).
    config : RecordingConfig, optional
    block_frame : str or True, optional
        Put the block on ``/tf`` under this frame name (True:
        ``ros2_messages.BLOCK_FRAME``), from every context state's
        ``block_position`` and ``block_orientation`` (place skill).
    clock_offset_ns : int
        Wall-clock nanoseconds since 1970 at simulated time 0, added to every
        time on file (module docstring); stored in the facts record.
    named_frames : {name: (position (3,), quaternion (4,))}, optional
        More static frames in the base frame, on ``/tf_static`` after the
        object frame (a skill of several objects: ``bowl``, ``cup``).
    """

    def __init__(self, path, facts, urdf_text, joint_names, base_frame, object_pose, start_time, config=None,
                 block_frame=None, clock_offset_ns: int = 0, named_frames=None):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.config = config or RecordingConfig()
        if self.path.exists():
            raise FileExistsError(f"{self.path}: a recording of that name exists; it is never overwritten")
        # before any file exists: a bad URDF leaves none
        self._kinematics = UrdfKinematics(urdf_text, list(joint_names))
        _check_text(facts)  # before any file exists too: text MCAP cannot hold leaves none
        self.clock_offset_ns = int(clock_offset_ns)
        self._stream = open(self.part, "xb")
        self._file = McapFile(self._stream, profile="ros2", library=LIBRARY, compression=self.config.compression)
        self.block_frame = BLOCK_FRAME if block_frame is True else block_frame
        self.topics = {topic: kind for topic, kind in TOPICS.items() if self.block_frame or topic not in BLOCK_TOPICS}
        """Topic → type of every channel this file declares (each is written)."""
        used_types = sorted(set(self.topics.values()))
        schemas = {name: self._file.add_schema(name, "ros2msg", DEFINITIONS[name].encode()) for name in used_types}
        self._channels = {topic: self._file.add_channel(topic, "cdr", schemas[kind], {
            rosbag2_metadata.QOS_KEY: rosbag2_metadata.offered_qos_profiles(topic in LATCHED_TOPICS)})
            for topic, kind in self.topics.items()}
        self.base_frame = base_frame
        self.message_counts = {topic: 0 for topic in self.topics}
        self.closed = False
        ch = self._channels
        step = [(ch["/joint_states"], cdr.joint_state_layout(list(joint_names), base_frame)),
                (ch["/tool_pose/base"], cdr.pose_stamped_layout(base_frame)),
                (ch["/tool_pose/object"], cdr.pose_stamped_layout(OBJECT_FRAME)),
                (ch["/teacher_wrench"], cdr.wrench_stamped_layout(base_frame))]
        self._step_topics = ["/joint_states", "/tool_pose/base", "/tool_pose/object", "/teacher_wrench"]
        self._groups = {False: RecordGroup(step),
                        True: RecordGroup(step + [(ch["/hand_target"], cdr.pose_stamped_layout(base_frame))])}
        self.tf_frames = list(self._kinematics.frames)
        if self.block_frame:
            self.tf_frames.append((self.block_frame, self._kinematics.world_frame))
        self._context_group = RecordGroup([
            (ch["/tf"], cdr.tf_message_layout(self.tf_frames)),
            (ch["/beans"], cdr.bean_counts_layout(base_frame)),
            (ch["/clock"], cdr.clock_layout())])
        self._block_group = (RecordGroup([(ch["/block_position"], cdr.point_stamped_layout(base_frame))])
                             if self.block_frame else None)
        self._reset_buffers()

        start_ns = self._ns(start_time)
        self._file.add_metadata(FACTS_METADATA, {**{str(k): str(v) for k, v in facts.items()},
                                                 CLOCK_OFFSET_FACT: str(self.clock_offset_ns)})
        self._file.add_attachment(time.time_ns(), start_ns, URDF_ATTACHMENT, "application/xml", urdf_text.encode())
        self._add("/robot_description", start_ns, cdr.encode_string(urdf_text))
        statics = [(OBJECT_FRAME, object_pose), *(named_frames or {}).items()]
        static = cdr.tf_message_layout([(name, base_frame) for name, _ in statics])
        poses = {f"transform{k}": [*map(float, position), *map(float, quaternion)]
                 for k, (_, (position, quaternion)) in enumerate(statics)}
        self._add("/tf_static", start_ns, static.encode(start_ns, **poses))
        self._last_flush = start_time
        self._next_context = start_time
        self.flush()

    def _ns(self, t: float) -> int:
        """The file's time (ns) of simulated time ``t`` (s)."""
        return seconds_to_ns(t) + self.clock_offset_ns

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        self._file.add_message(self._channels[topic], t_ns, data, self.message_counts[topic])
        self.message_counts[topic] += 1

    def context_due(self, t: float) -> bool:
        """True if a state at time ``t`` (s) will also be written on ``/tf``,
        ``/beans`` and ``/block_position``: its bean counts must be fresh."""
        return t >= self._next_context - 1e-9

    def write_state(self, state) -> None:
        """Record one physics step (``state``: a ``recorder.world.world_state.WorldState``;
        its bean counts are read only when :meth:`context_due`)."""
        packed = state.packed
        if packed is None:
            packed = np.concatenate([np.asarray(getattr(state, name), dtype=float) for name, _ in PACKED_FIELDS])
        t = state.t
        self._steps_t.append(t)
        self._steps_packed.append(packed)
        self._steps_hand.append(state.hand_target)
        if t >= self._next_context - 1e-9:
            self._contexts_t.append(t)
            self._contexts_q.append(packed[PACKED_SLICES["q"]])
            self._contexts_beans.append((state.beans_in_spoon, state.beans_in_cup, state.grams_in_spoon,
                                         state.grams_in_cup))
            self._contexts_block.append((state.block_position, getattr(state, "block_orientation", None)))
            self._next_context = max(self._next_context + self.config.context_period, t)
        if t - self._last_flush >= self.config.flush_period - 1e-9:
            self.flush(t)

    def write_event(self, t: float, event: str, demo_type: str, demo_index: int, keyframe_count: int,
                    segment_count: int, sample_index: int, detail: str = "") -> None:
        """Record one teaching event and flush, so no event is lost in a crash."""
        self._encode_buffered()
        t_ns = self._ns(t)
        self._add("/events", t_ns, cdr.encode_demo_event(t_ns, event, demo_type, demo_index, keyframe_count,
                                                          segment_count, sample_index, detail))
        self.flush(t)

    def _reset_buffers(self) -> None:
        self._steps_t: list[float] = []
        self._steps_packed: list[np.ndarray] = []
        self._steps_hand: list[np.ndarray | None] = []
        self._contexts_t: list[float] = []
        self._contexts_q: list[np.ndarray] = []
        self._contexts_beans: list[tuple] = []
        self._contexts_block: list[tuple] = []

    def _encode_buffered(self) -> None:
        times, packed, hand = self._steps_t, self._steps_packed, self._steps_hand
        contexts = (self._contexts_t, self._contexts_q, self._contexts_beans, self._contexts_block)
        self._reset_buffers()
        start = 0
        for k in range(1, len(times) + 1):  # runs of steps with and without a hand target
            if k == len(times) or (hand[k] is None) != (hand[start] is None):
                self._encode_steps(times[start:k], packed[start:k], hand[start:k] if hand[start] is not None else None)
                start = k
        if contexts[0]:
            self._encode_contexts(*contexts)

    def _encode_steps(self, times: list, packed: list, hand: list | None) -> None:
        """Steps with (``hand`` a list of (7,) targets) or without a hand target."""
        with_hand = hand is not None
        group = self._groups[with_hand]
        topics = self._step_topics + (["/hand_target"] if with_hand else [])
        t_ns = np.round(np.array(times) * 1e9).astype(np.int64) + self.clock_offset_ns
        n = len(times)
        matrix = np.concatenate(packed).reshape(n, PACKED_SIZE)
        values = {
            (0, "position"): matrix[:, PACKED_SLICES["q"]],
            (0, "velocity"): matrix[:, PACKED_SLICES["qd"]],
            (0, "effort"): matrix[:, PACKED_SLICES["effort"]],
            (1, "pose"): matrix[:, PACKED_SLICES["tool_pose_base"]],
            (2, "pose"): matrix[:, PACKED_SLICES["tool_pose_object"]],
            (3, "wrench"): matrix[:, PACKED_SLICES["hand_wrench"]],
        }
        if with_hand:
            values[(4, "pose")] = np.concatenate(hand).reshape(n, 7)
        rows = group.encode(t_ns, [self.message_counts[t] for t in topics], values)
        self._file.add_rows(group, rows)
        for topic in topics:
            self.message_counts[topic] += n

    def _encode_contexts(self, times: list, q: list, beans: list, block: list) -> None:
        n = len(times)
        t_ns = np.round(np.array(times) * 1e9).astype(np.int64) + self.clock_offset_ns
        transforms = self._kinematics.transforms(np.concatenate(q).reshape(n, -1))
        values = {(0, f"transform{i}"): transforms[:, i] for i in range(transforms.shape[1])}
        if self.block_frame:
            if any(position is None or orientation is None for position, orientation in block):
                raise ValueError(f"{self.path}: block_frame set but a state has no block pose")
            values[(0, f"transform{transforms.shape[1]}")] = np.array(
                [(*position, *orientation) for position, orientation in block], dtype=float)
        counts = np.array(beans, dtype=float)
        values[(1, "counts")] = counts[:, :2]
        values[(1, "grams")] = counts[:, 2:]
        counters = [self.message_counts[topic] for topic in ("/tf", "/beans", "/clock")]
        rows = self._context_group.encode(t_ns, counters, values)
        self._file.add_rows(self._context_group, rows)
        for topic in ("/tf", "/beans", "/clock"):
            self.message_counts[topic] += n
        with_block = [k for k, (position, _) in enumerate(block) if position is not None]
        if with_block and self._block_group is not None:
            points = np.array([block[k][0] for k in with_block], dtype=float)
            rows = self._block_group.encode(t_ns[with_block], [self.message_counts["/block_position"]],
                                            {(0, "point"): points})
            self._file.add_rows(self._block_group, rows)
            self.message_counts["/block_position"] += len(with_block)

    def flush(self, t: float | None = None) -> None:
        """Encode the buffered steps, close the chunk and hand the bytes to the
        operating system (no fsync: a killed process loses nothing the OS has)."""
        self._encode_buffered()
        self._file.flush()
        if t is not None:
            self._last_flush = t

    def close(self, end_facts: dict[str, str] | None = None) -> Path:
        """Write the summary (and ``end_facts`` as metadata "klfd.demo_end"),
        fsync, and rename the ``.part`` to the final name. Returns that path."""
        if self.closed:
            return self.path
        self.flush()
        if end_facts:
            self._file.add_metadata(END_METADATA, {str(k): str(v) for k, v in end_facts.items()})
        self._add_rosbag2_metadata()
        self._file.finish()
        os.fsync(self._stream.fileno())
        self._stream.close()
        if self.path.exists():
            raise FileExistsError(f"{self.path}: appeared while recording; the new take stays in {self.part}")
        os.rename(self.part, self.path)
        _fsync_directory(self.path.parent)
        self.closed = True
        return self.path

    def abort(self) -> None:
        """Close and delete the ``.part`` of a demonstration that never began
        (its ``start`` failed): nothing of it is left behind."""
        self.closed = True
        try:
            self._stream.close()
        except OSError:
            pass
        self.part.unlink(missing_ok=True)

    def abandon(self) -> None:
        """Close the ``.part`` without finishing it (writing failed, e.g. a
        full disk): what was flushed stays for :mod:`recorder.files.recovery`."""
        self.closed = True
        try:
            self._stream.close()
        except OSError:
            pass

    def _add_rosbag2_metadata(self) -> None:
        """The "rosbag2" metadata record (``recorder.files.rosbag2_metadata``)."""
        start, end = self._file.time_range
        topics = [(topic, kind, topic in LATCHED_TOPICS, self.message_counts[topic])
                  for topic, kind in self.topics.items()]
        self._file.add_metadata(rosbag2_metadata.RECORD_NAME,
                                rosbag2_metadata.bag_record(self.path.name, topics, start, end))


def _check_text(facts: dict) -> None:
    """Raise ValueError naming the first fact whose name or value is not
    text UTF-8 can hold (a lone surrogate such as ``"\\ud800"``)."""
    for key, value in facts.items():
        for text in (str(key), str(value)):
            try:
                text.encode("utf-8")
            except UnicodeEncodeError:
                raise ValueError(f"fact {str(key)[:64]!r}: not valid Unicode text (a lone surrogate?)") from None


def _fsync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
