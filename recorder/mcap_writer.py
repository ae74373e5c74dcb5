"""One demonstration, one MCAP file (ROS 2 profile: ros2msg schemas, CDR).

::

    DemoWriter(path=DIR/demos/007.mcap, facts, urdf_text, joint_names, frames)
      │ opens 007.mcap.part (never an existing name), writes header, schemas,
      │ the facts as metadata record "klfd.demo", the URDF as attachment
      │ "robot.urdf" and on /robot_description, the object frame on /tf_static
      ├── write_state(state, link_poses)   every recorded physics step
      ├── write_event(t, "keyframe", ...)   flushed at once
      └── close(status)                     summary, fsync, rename to 007.mcap

Topics (types in ``recorder.ros2_messages.TOPICS``): ``/joint_states``
(position, velocity, effort), ``/tool_pose/base`` and ``/tool_pose/object``
(tool frame in the arm base frame and in the goal object's frame),
``/hand_target`` (the teacher hand's target, base frame; only while the hand
holds the tool), ``/teacher_wrench`` (the hand's force and torque on the
tool, world frame = base frame), ``/beans`` (beans and grams in the spoon and
the cup), ``/tf`` (every link of the arm and tool), ``/tf_static`` (base →
object), ``/robot_description`` (the URDF text), ``/events``.

Decisions (the paper records "time stamped coordinates and rotation
quaternions of the end-effector", §5.2.2; the rest is ours):

- Clock: ``log_time`` and header stamps are simulated time in nanoseconds
  (the world's clock), not wall time; read with Rerun's
  ``timeline_type="duration_ns"`` or as plain numbers.
- Rates: the learning data (joint states, poses, wrench, hand target) is
  recorded every physics step; ``/tf`` and ``/beans`` are context for viewers
  and change slowly, so they are written every ``context_period`` seconds
  (default 1/60 s). Both are visible parameters of :class:`RecordingConfig`.
- Crash safety (``notes/rerun-mcap.md``): data reaches the file only when a
  chunk is flushed, so the writer flushes every ``flush_period`` seconds of
  simulated time (default 0.5 s) and at every event. A clean close writes the
  summary, fsyncs and renames ``.part`` to ``.mcap``; a crash leaves the
  ``.part`` for :mod:`recorder.recovery`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from recorder import cdr
from recorder.ros2_messages import DEFINITIONS, OBJECT_FRAME, TOPICS

PART_SUFFIX = ".part"
FACTS_METADATA = "klfd.demo"
END_METADATA = "klfd.demo_end"
URDF_ATTACHMENT = "robot.urdf"
LIBRARY = "klfd-recorder"


@dataclass(frozen=True)
class RecordingConfig:
    """How a demonstration is written.

    flush_period : float
        Seconds of simulated time between chunk flushes (crash safety bound).
    context_period : float
        Seconds of simulated time between ``/tf`` and ``/beans`` messages.
    chunk_size : int
        Bytes after which a chunk is closed even before the flush period.
    compression : str
        ``"zstd"``, ``"lz4"`` or ``"none"``.
    """

    flush_period: float = 0.5
    context_period: float = 1.0 / 60.0
    chunk_size: int = 4 * 1024 * 1024
    compression: str = "zstd"

    def __post_init__(self) -> None:
        if not 0 < self.flush_period <= 0.5:
            raise ValueError(f"RecordingConfig.flush_period: expected 0 < seconds <= 0.5, got {self.flush_period}")
        if not self.context_period > 0:
            raise ValueError(f"RecordingConfig.context_period: expected seconds > 0, got {self.context_period}")
        if self.compression not in ("zstd", "lz4", "none"):
            raise ValueError(f"RecordingConfig.compression: expected zstd, lz4 or none, got {self.compression!r}")


_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def seconds_to_ns(t: float) -> int:
    """Simulated seconds to integer nanoseconds (rounded), the files' clock."""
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
        The arm + tool URDF (absolute mesh paths).
    joint_names : sequence of str, length 7
    base_frame : str
        tf name of the arm base (frame of the base-frame poses and wrench).
    object_pose : (position (3,), quaternion xyzw (4,))
        The goal object's frame in the base frame (written on /tf_static).
    start_time : float
        Simulated seconds at the start (stamp of the static messages).
    """

    def __init__(self, path, facts, urdf_text, joint_names, base_frame, object_pose, start_time, config=None):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.config = config or RecordingConfig()
        if self.path.exists():
            raise FileExistsError(f"{self.path}: a recording of that name exists; it is never overwritten")
        self._stream = open(self.part, "xb")
        self._writer = Writer(
            self._stream, chunk_size=self.config.chunk_size, compression=_COMPRESSION[self.config.compression]
        )
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas = {
            name: self._writer.register_schema(name, "ros2msg", text.encode()) for name, text in DEFINITIONS.items()
        }
        self._channels = {
            topic: self._writer.register_channel(topic, "cdr", self._schemas[type_name])
            for topic, type_name in TOPICS.items()
        }
        self.base_frame = base_frame
        self._joint_state = cdr.JointStateEncoder(list(joint_names), base_frame)
        self._pose_base = cdr.PoseStampedEncoder(base_frame)
        self._pose_object = cdr.PoseStampedEncoder(OBJECT_FRAME)
        self._wrench = cdr.WrenchStampedEncoder(base_frame)
        self._beans = cdr.BeanCountsEncoder(base_frame)
        self._tf = None
        self.message_counts = {topic: 0 for topic in TOPICS}
        self.closed = False

        start_ns = seconds_to_ns(start_time)
        self._writer.add_metadata(FACTS_METADATA, {str(k): str(v) for k, v in facts.items()})
        self._writer.add_attachment(time.time_ns(), start_ns, URDF_ATTACHMENT, "application/xml", urdf_text.encode())
        self._add("/robot_description", start_ns, cdr.encode_string(urdf_text))
        position, quaternion = object_pose
        static = cdr.TFMessageEncoder([(OBJECT_FRAME, base_frame)])
        self._add("/tf_static", start_ns, static.encode(start_ns, [(list(position), list(quaternion))]))
        self._last_flush = start_time
        self._next_context = start_time
        self.flush()

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], t_ns, data, t_ns, self.message_counts[topic])
        self.message_counts[topic] += 1

    def write_state(self, state, link_poses=None) -> None:
        """Record one physics step.

        ``state`` is a ``recorder.world.WorldState``; ``link_poses`` the
        world's ``link_poses()`` list (child, parent, position (3,),
        quaternion (4,)), only needed when a context message is due (see
        :meth:`context_due`).
        """
        t_ns = seconds_to_ns(state.t)
        add = self._add
        add(
            "/joint_states",
            t_ns,
            self._joint_state.encode(t_ns, state.q.tolist(), state.qd.tolist(), state.effort.tolist()),
        )
        add("/tool_pose/base", t_ns, self._pose_base.encode(t_ns, state.tool_pose_base.tolist()))
        add("/tool_pose/object", t_ns, self._pose_object.encode(t_ns, state.tool_pose_object.tolist()))
        add("/teacher_wrench", t_ns, self._wrench.encode(t_ns, state.hand_wrench.tolist()))
        if state.hand_target is not None:
            add("/hand_target", t_ns, self._pose_base.encode(t_ns, list(state.hand_target)))
        if link_poses is not None:
            self._write_context(t_ns, state, link_poses)
        if state.t - self._last_flush >= self.config.flush_period - 1e-9:
            self.flush(state.t)

    def context_due(self, t: float) -> bool:
        """Whether the next :meth:`write_state` at time ``t`` should carry /tf and /beans."""
        return t >= self._next_context - 1e-9

    def _write_context(self, t_ns: int, state, link_poses) -> None:
        moving = [pose for pose in link_poses if pose[0] != OBJECT_FRAME]  # the object frame is on /tf_static
        if self._tf is None:
            self._tf = cdr.TFMessageEncoder([(child, parent) for child, parent, _, _ in moving])
        self._add("/tf", t_ns, self._tf.encode(t_ns, [(p.tolist(), q.tolist()) for _, _, p, q in moving]))
        self._add(
            "/beans",
            t_ns,
            self._beans.encode(t_ns, state.beans_in_spoon, state.beans_in_cup, state.grams_in_spoon, state.grams_in_cup),
        )
        self._next_context = max(self._next_context + self.config.context_period, t_ns * 1e-9)

    def write_event(self, t: float, event: str, demo_type: str, demo_index: int, keyframe_count: int,
                    segment_count: int, sample_index: int, detail: str = "") -> None:
        """Record one teaching event and flush, so no event is lost in a crash."""
        t_ns = seconds_to_ns(t)
        data = cdr.encode_demo_event(t_ns, event, demo_type, demo_index, keyframe_count, segment_count,
                                     sample_index, detail)
        self._add("/events", t_ns, data)
        self.flush(t)

    def flush(self, t: float | None = None) -> None:
        """Close the open chunk and hand the bytes to the operating system."""
        self._writer.flush()
        if t is not None:
            self._last_flush = t

    def close(self, end_facts: dict[str, str] | None = None) -> Path:
        """Write the summary (and ``end_facts`` as metadata "klfd.demo_end"),
        fsync, and rename the ``.part`` to the final name. Returns that path."""
        if self.closed:
            return self.path
        if end_facts:
            self._writer.add_metadata(END_METADATA, {str(k): str(v) for k, v in end_facts.items()})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        if self.path.exists():
            raise FileExistsError(f"{self.path}: appeared while recording; the new take stays in {self.part}")
        os.rename(self.part, self.path)
        _fsync_directory(self.path.parent)
        self.closed = True
        return self.path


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
