"""Read a recorded session back into ``klfd.Demonstration`` objects (§3, §5.2.2).

``read_session(DIR)`` goes through ``DIR/manifest.json`` (or, without one,
``DIR/demos/*.mcap``) and turns every usable demonstration into a
:class:`RecordedDemonstration`:

- ``.demonstration``: the tool pose in the goal object's frame,
  ``[px, py, pz, qx, qy, qz, qw]`` (m, unit quaternion x-y-z-w), on the
  demonstration's clock (seconds since its ``start``), with keyframe marks:

  * trajectory demonstration (TD): every sample from start to end;
  * keyframe demonstration (KD): only the samples marked ``keyframe``;
  * hybrid demonstration (HD): the samples from each ``segment on`` to its
    ``segment off`` (inclusive) as trajectory, and each keyframe mark as an
    isolated keyframe (a mark wins where both apply);

- the raw recording: sample times, tool poses in the base and the object
  frame, joint positions, velocities and efforts, the teacher's wrench, bean
  counts over time, the events, the file's metadata.

Speed (``benchmarks/bench_session_read.py``): a file is read whole and only
the channels asked for are decoded, in bulk (``recorder.files.mcap_bulk_reader``:
numpy over the CDR payloads, ``recorder.files.cdr_reader`` for the layouts). A
reader builds each demonstration from ``/tool_pose/object`` and ``/events``
(what learning needs, read at once); the other channels are decoded together,
from the bytes already read, the first time one of their attributes is used. The sample clock is the log
time of ``/tool_pose/object``, which the writer records in the same row as
``/joint_states`` for every recorded physics step, less the file's clock
offset (facts ``clock_offset_ns``, wall-clock ns at simulated time 0; 0 in
files written before it): times, ``start_time`` and event ``time_ns`` are
simulated, as learning has always read them.

Which demonstrations: status ``complete`` always; ``interrupted`` or
``recovered`` ones only if the manifest marks them ``usable`` (or with
``include_unusable=True``); ``discarded`` never (files the manifest marks
unusable are not opened). A file that is missing, truncated or corrupt is
skipped with a one-line warning naming it (:class:`SkippedDemoWarning`).

What a file must hold to be used (each refusal a :class:`DemoFileError`
naming the file; ``klfd inspect`` runs the same checks): intact CRCs and
records (``recorder.files.mcap_bulk_reader``); tool poses on
``/tool_pose/object`` at increasing times; finite joint positions and
velocities; tool positions within :data:`MAX_TOOL_DISTANCE` of the object
and quaternion norms within :data:`QUATERNION_NORMS` (a value of 1e300 is
damage, not a pose); and, when read through a manifest, its own
``klfd.demo`` facts must agree with its entry and the session (demo index,
goal, session facts): a demonstration copied in from another session or
over another index is refused.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np

from klfd.demonstration import Demonstration
from recorder.files.bounded_json import loads_bounded
from recorder.files.cdr_reader import (
    CdrCursor,
    bean_counts_offsets,
    decode_demo_event,
    joint_state_offsets,
    stamped_offset,
)
from recorder.files.demo_file_checks import (  # noqa: F401 - the errors and bounds are re-exported
    MAX_JOINT_ANGLE,
    MAX_JOINT_SPEED,
    MAX_TOOL_DISTANCE,
    QUATERNION_NORMS,
    REQUIRED_TOPICS,
    DemoFileError,
    UnusableDemonstration,
    check_entry,
    check_file_facts,
    check_finite_joint_states,
    check_tool_frames,
    check_tool_poses,
    check_types,
    fact_goal,
    fixed,
)
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_bulk_reader import ChannelMessages, McapContents, read_mcap
from recorder.files.record_names import CLOCK_OFFSET_FACT, END_METADATA, FACTS_METADATA, RECOVERY_METADATA
from recorder.files.ros2_messages import OBJECT_FRAME

_LEARNING_TOPICS = ("/tool_pose/object", "/events")
"""What learning needs: the tool in the object frame and the teaching events."""
_RAW_TOPICS = ("/joint_states", "/tool_pose/base", "/teacher_wrench", "/beans")
"""Decoded on first use of the matching attribute (``inspect``, the
evaluation's replays, the teaching station, the learning recording's robot)."""

_STEP_TOPICS = ("/tool_pose/base", "/teacher_wrench")
"""Raw channels written at every recorded step, with /tool_pose/object."""

_JOINT_ATTRIBUTES = {"position": "joint_positions", "velocity": "joint_velocities", "effort": "joint_efforts"}


class SkippedDemoWarning(UserWarning):
    """A file ``read_session`` skipped; shown as one line, ``warning: MESSAGE``."""


def _format_warning(message, category, filename, lineno, line=None, _default=warnings.formatwarning):
    if isinstance(category, type) and issubclass(category, SkippedDemoWarning):
        return f"warning: {message}\n"
    return _default(message, category, filename, lineno, line)


warnings.formatwarning = _format_warning


class RecordedDemonstration:
    """One recorded demonstration (see the module docstring).

    Read at construction: ``path``, ``index``, ``demo_type``, ``status``,
    ``usable``, ``skill``, ``goal_xy``, ``demonstration``, ``times`` (n,) s
    since ``start`` (one per recorded physics step), ``tool_pose_object``
    (n, 7), ``keyframe_samples``, ``segments``, ``events``, ``metadata``,
    ``start_time`` (s), ``attachments`` ({name: bytes}, e.g. the URDF
    ``record_names.URDF_ATTACHMENT``). Decoded in bulk on first access (and then kept):
    ``tool_pose_base`` (n, 7), ``joint_positions``, ``joint_velocities``,
    ``joint_efforts`` (n, 7), ``hand_wrench`` (n, 6) (NaN rows where a
    sample has none), ``bean_times`` (b,) s, ``beans_in_spoon``,
    ``beans_in_cup`` (b,) int64, ``grams_in_spoon``, ``grams_in_cup`` (b,).
    """

    def __init__(self, path: Path, index: int, demo_type: str, status: str, usable: bool, skill: str,
                 goal_xy: tuple[float, float], demonstration: Demonstration, times: np.ndarray,
                 tool_pose_object: np.ndarray, keyframe_samples: np.ndarray, segments: list[tuple[int, int]],
                 events: list[dict], metadata: dict, start_time: float, raw, attachments=None) -> None:
        self.path, self.index, self.demo_type, self.status, self.usable = path, index, demo_type, status, usable
        self.skill, self.goal_xy, self.demonstration = skill, goal_xy, demonstration
        self.times, self.tool_pose_object = times, tool_pose_object
        self.keyframe_samples, self.segments, self.events = keyframe_samples, segments, events
        self.metadata, self.start_time = metadata, start_time
        self.clock_offset_ns = clock_offset_ns(metadata.get(FACTS_METADATA, {}))
        self.attachments: dict[str, bytes] = dict(attachments or {})
        self._raw = raw  # () -> ({topic: ChannelMessages} of _RAW_TOPICS, sample log times (n,) ns)
        self._decoded: dict[str, np.ndarray] | None = None

    def __repr__(self) -> str:
        return f"RecordedDemonstration({self.path.name}, {self.demo_type}, {self.status}, {len(self.times)} samples)"

    @property
    def object_frame(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The goal object's frame in the base frame, from the metadata."""
        raw = self.metadata.get(FACTS_METADATA, {}).get("object_frame")
        if not raw:
            return None
        position, quaternion = loads_bounded(raw, f"{self.path}: metadata object_frame")
        return np.array(position), np.array(quaternion)

    def grams_at(self, t: float) -> tuple[float, float]:
        """(grams in the spoon, grams in the cup) of the last ``/beans`` sample
        at or before ``t`` (s since ``start``); (0, 0) before the first."""
        k = int(np.searchsorted(self.bean_times, t + 1e-9, side="right")) - 1
        return (0.0, 0.0) if k < 0 else (float(self.grams_in_spoon[k]), float(self.grams_in_cup[k]))

    def scoop_pour_grams(self) -> tuple[float, float]:
        """(grams scooped, grams in the cup) of a ``scoop_pour`` demonstration:
        the grams in the spoon when its last trajectory segment (the pour)
        opens, i.e. what was scooped and carried to the cup, and the grams in
        the cup at the end of the recording (§7's measures, g)."""
        opens = [e["time_ns"] for e in self.events if e["event"] == "segment_on"]
        if not opens:
            raise DemoFileError(f"{self.path}: no segment_on event; not a hybrid scoop and pour")
        scooped = self.grams_at((opens[-1] * 1e-9) - self.start_time)[0]
        return scooped, float(self.grams_in_cup[-1]) if len(self.grams_in_cup) else 0.0

    @property
    def object_frames(self) -> dict[str, tuple[np.ndarray, np.ndarray]] | None:
        """{object name: (position (3,), quaternion (4,))} in the base frame of
        a skill of several objects (the ``object_frames`` fact), else None."""
        raw = self.metadata.get(FACTS_METADATA, {}).get("object_frames")
        if not raw:
            return None
        frames = loads_bounded(raw, f"{self.path}: metadata object_frames")
        try:
            out = {str(name): (np.array(p, dtype=float), np.array(q, dtype=float)) for name, (p, q) in frames.items()}
        except (AttributeError, TypeError, ValueError):
            raise DemoFileError(f"{self.path}: metadata {FACTS_METADATA!r} field 'object_frames': expected "
                                "{name: [[x, y, z], [qx, qy, qz, qw]]}") from None
        if any(p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q)))
               for p, q in out.values()):
            raise DemoFileError(f"{self.path}: metadata {FACTS_METADATA!r} field 'object_frames': expected "
                                "finite [[x, y, z], [qx, qy, qz, qw]] per object")
        return out

    def _channel(self, name: str) -> np.ndarray:
        if self._decoded is None:
            try:
                decoded = _decode_raw(self.path, *self._raw(), self.start_time, self.clock_offset_ns)
                check_tool_frames(self.path, decoded["tool_pose_base"], self.tool_pose_object, self.object_frame)
                self._decoded = decoded
            except DemoFileError as error:
                message = str(error)
                raise DemoFileError(message if message.startswith(f"{self.path}: ") else
                                    f"{self.path}: {message}") from None
            except (ValueError, struct.error, IndexError, OverflowError) as error:
                raise DemoFileError(f"{self.path}: undecodable records ({type(error).__name__}: "
                                    f"{str(error)[:200]})") from None
        return self._decoded[name]

    tool_pose_base = property(lambda self: self._channel("tool_pose_base"))
    joint_positions = property(lambda self: self._channel("joint_positions"))
    joint_velocities = property(lambda self: self._channel("joint_velocities"))
    joint_efforts = property(lambda self: self._channel("joint_efforts"))
    hand_wrench = property(lambda self: self._channel("hand_wrench"))
    bean_times = property(lambda self: self._channel("bean_times"))
    beans_in_spoon = property(lambda self: self._channel("beans_in_spoon"))
    beans_in_cup = property(lambda self: self._channel("beans_in_cup"))
    grams_in_spoon = property(lambda self: self._channel("grams_in_spoon"))
    grams_in_cup = property(lambda self: self._channel("grams_in_cup"))


def _read(path: Path, topics) -> McapContents:
    try:
        return read_mcap(path, topics)
    except Exception as error:  # noqa: BLE001 - any reader failure means the file is unreadable
        raise DemoFileError(f"{path}: unreadable MCAP ({type(error).__name__}: {str(error)[:200]})") from None


def _aligned(messages: ChannelMessages | None, t_ns: np.ndarray, offset_of, width: int) -> np.ndarray:
    """(n, width) float64 of a stamped channel on the sample clock ``t_ns``
    (NaN where a sample has no message)."""
    out = np.full((len(t_ns), width), np.nan)
    if messages is None or not len(messages):
        return out
    values = fixed(messages).float64(offset_of(messages.first()), width)
    k = np.searchsorted(t_ns, messages.log_time)
    hit = (k < len(t_ns)) & (t_ns[np.minimum(k, len(t_ns) - 1)] == messages.log_time)
    out[k[hit]] = values[hit]
    return out


def _decode_raw(path: Path, channels: dict[str, ChannelMessages], t_ns: np.ndarray,
                start_time: float, clock_offset_ns: int = 0) -> dict[str, np.ndarray]:
    """The raw channels of one file as arrays (``RecordedDemonstration``'s lazy attributes)."""
    joints = channels.get("/joint_states")
    for topic in _STEP_TOPICS:  # recorded in the same row as /tool_pose/object at every step
        messages = channels.get(topic)
        if messages is not None and not np.array_equal(messages.log_time, t_ns):
            raise DemoFileError(f"{path}: {topic} and /tool_pose/object are not sampled together")
    out = {"tool_pose_base": _aligned(channels.get("/tool_pose/base"), t_ns, stamped_offset, 7),
           "hand_wrench": _aligned(channels.get("/teacher_wrench"), t_ns, stamped_offset, 6)}
    if joints is not None and len(joints):
        n, offsets = joint_state_offsets(fixed(joints).first())
        if not np.array_equal(joints.log_time, t_ns):
            raise DemoFileError(f"{path}: /joint_states and /tool_pose/object are not sampled together")
        for name, attribute in _JOINT_ATTRIBUTES.items():
            out[attribute] = joints.float64(offsets[name], n)
    else:
        for attribute in _JOINT_ATTRIBUTES.values():
            out[attribute] = np.zeros((0, 7))
    beans = channels.get("/beans")
    if beans is not None and len(beans):
        counts_at, grams_at = bean_counts_offsets(fixed(beans).first())
        counts = beans.column(counts_at, "<u4", 2).astype(np.int64)
        grams = beans.float64(grams_at, 2)
        out.update(bean_times=(beans.log_time - clock_offset_ns - int(round(start_time * 1e9))) * 1e-9,
                   beans_in_spoon=counts[:, 0], beans_in_cup=counts[:, 1],
                   grams_in_spoon=grams[:, 0], grams_in_cup=grams[:, 1])
    else:
        out.update(bean_times=np.zeros(0), beans_in_spoon=np.zeros(0, dtype=np.int64),
                   beans_in_cup=np.zeros(0, dtype=np.int64), grams_in_spoon=np.zeros(0), grams_in_cup=np.zeros(0))
    return out


def read_demo_file(path, index: int | None = None, status: str | None = None, usable: bool | None = None,
                   goal_xy=None, session: dict | None = None, check_facts: bool = True,
                   entry: dict | None = None) -> RecordedDemonstration:
    """Read one ``NNN.mcap`` (the learning channels now, the others on first
    use); raises :class:`DemoFileError` if it cannot. ``index``, ``goal_xy``
    and ``session`` (the manifest's session facts), when given, must agree
    with the file's own facts, and the file's start time and samples with
    the manifest ``entry`` (unless ``check_facts`` is false)."""
    path = Path(path)
    try:
        return _read_demo_file(path, index, status, usable, goal_xy, session, check_facts, entry)
    except DemoFileError:
        raise
    except (ValueError, struct.error, IndexError, OverflowError) as error:  # payloads no layout check foresaw
        raise DemoFileError(f"{path}: undecodable records ({type(error).__name__}: {str(error)[:200]})") from None


def _read_demo_file(path: Path, index, status, usable, goal_xy, session, check_facts, entry) -> RecordedDemonstration:
    contents = _read(path, _LEARNING_TOPICS)
    metadata = contents.metadata
    facts = metadata.get(FACTS_METADATA, {})
    if check_facts:
        check_file_facts(path, facts, index, goal_xy, session, entry)
    check_types(path, contents)
    missing = [topic for topic in REQUIRED_TOPICS if topic not in contents.topics]
    if missing:
        raise DemoFileError(f"{path}: no {missing[0]} channel; not a recorded demonstration")
    poses = contents.channels.get("/tool_pose/object")
    if poses is None or not len(poses):
        raise DemoFileError(f"{path}: no tool poses recorded on /tool_pose/object")
    offset = clock_offset_ns(facts, path)
    file_t_ns = poses.log_time  # the file's clock; simulated ns below
    t_ns = file_t_ns - offset
    try:
        frame = CdrCursor(poses.first()).header()[2]
        pose_object = fixed(poses).float64(stamped_offset(poses.first()), 7)
    except (ValueError, struct.error) as error:
        raise DemoFileError(f"{path}: /tool_pose/object is not a PoseStamped ({error})") from None
    if frame != OBJECT_FRAME:
        raise DemoFileError(f"{path}: /tool_pose/object is in frame {frame[:40]!r}, expected {OBJECT_FRAME!r}")
    if len(t_ns) > 1 and np.any(np.diff(t_ns) <= 0):
        raise DemoFileError(f"{path}: /tool_pose/object has repeated or unordered times")
    check_finite_joint_states(path, contents, file_t_ns)
    check_tool_poses(path, pose_object)
    events = []
    for file_t, payload in _payloads(contents.channels.get("/events")):
        t = file_t - offset
        try:
            m = decode_demo_event(payload)
        except (ValueError, struct.error, UnicodeDecodeError) as error:
            raise DemoFileError(f"{path}: undecodable /events message ({error})") from None
        sample = int(np.searchsorted(t_ns, t, side="right")) - 1
        events.append({"event": m["event"], "time_ns": t, "sample_index": sample,
                       "recorded_sample_index": m["sample_index"], "demo_type": m["demo_type"],
                       "demo_index": m["demo_index"], "keyframe_count": m["keyframe_count"],
                       "segment_count": m["segment_count"], "detail": m["detail"]})
    names = {e["event"] for e in events}
    if "start" not in names:
        raise DemoFileError(f"{path}: no start event on /events")
    start_ns = next((e["time_ns"] for e in events if e["event"] == "start"), int(t_ns[0]))
    if check_facts and entry is not None:
        check_entry(path, entry, start_ns, len(t_ns))
    demo_type = facts.get("demo_type") or next((e["demo_type"] for e in events), "trajectory")
    keyframes, segments = _marks(events)
    times = (t_ns - start_ns) * 1e-9
    demonstration = demonstration_from_marks(path, demo_type, times, pose_object, keyframes, segments)
    if status is None:
        end = metadata.get(END_METADATA, {})
        status = end.get("status") or ("recovered" if RECOVERY_METADATA in metadata else "interrupted")
    if status == "complete" and "end" not in names:
        raise DemoFileError(f"{path}: a complete demonstration without an end event on /events")
    if goal_xy is None:
        goal_xy = fact_goal(path, facts)
    try:
        own_index = int(facts.get("demo_index", -1))
    except ValueError:
        raise DemoFileError(f"{path}: metadata {FACTS_METADATA!r} field 'demo_index': expected an integer") from None
    return RecordedDemonstration(
        path=path,
        index=own_index if index is None else int(index),
        demo_type=demo_type, status=status, usable=(status == "complete") if usable is None else bool(usable),
        skill=facts.get("skill", ""), goal_xy=(float(goal_xy[0]), float(goal_xy[1])),
        demonstration=demonstration, times=times, tool_pose_object=pose_object,
        keyframe_samples=np.array(keyframes, dtype=np.int64), segments=segments,
        events=events, metadata=metadata, start_time=start_ns * 1e-9,
        raw=lambda: (contents.gather(_RAW_TOPICS), file_t_ns), attachments=contents.attachments,
    )


def clock_offset_ns(facts: dict, path=None) -> int:
    """Wall-clock ns at simulated time 0 of a file's facts record (0 for
    files written before it was recorded; ``recorder.files.mcap_writer``)."""
    raw = facts.get(CLOCK_OFFSET_FACT, "0")
    try:
        return int(raw)
    except ValueError:
        raise DemoFileError(f"{path or 'facts record'}: {CLOCK_OFFSET_FACT}: expected integer nanoseconds, "
                            f"got {raw!r}") from None


def _payloads(messages: ChannelMessages | None):
    """(log time ns, payload bytes) of every message of a channel."""
    if messages is None:
        return []
    if messages.fixed:
        return [(int(t), row.tobytes()) for t, row in zip(messages.log_time, messages.payloads)]
    return list(zip(messages.log_time.tolist(), messages.payload_list))


def _marks(events: list[dict]) -> tuple[list[int], list[tuple[int, int]]]:
    """Keyframe sample indices and closed (on, off) segments from the events."""
    keyframes, segments, open_at = [], [], None
    for e in events:
        if e["event"] == "keyframe":
            keyframes.append(e["sample_index"])
        elif e["event"] == "segment_on":
            open_at = e["sample_index"]
        elif e["event"] == "segment_off" and open_at is not None:
            segments.append((open_at, e["sample_index"]))
            open_at = None
    return sorted(set(keyframes)), segments


def demonstration_from_marks(path, demo_type: str, times, poses, keyframes, segments) -> Demonstration:
    """The ``klfd.Demonstration`` of recorded samples (module docstring):
    ``times`` (n,) s since start, ``poses`` (n, 7) object frame, keyframe
    sample indices and (on, off) segments; ``path`` names the source in
    errors (:class:`UnusableDemonstration`). The teaching station builds its
    in-memory demonstrations with it too."""
    n = len(times)
    if demo_type == "trajectory":
        take = np.arange(n)
        marks = None
    else:
        chosen = set(keyframes)
        if demo_type == "hybrid":
            for on, off in segments:
                chosen.update(range(on, off + 1))
        take = np.array(sorted(k for k in chosen if 0 <= k < n), dtype=np.int64)
        marks = np.isin(take, keyframes)
    try:
        return Demonstration(times[take], poses[take], keyframe=marks)
    except ValueError as error:
        raise UnusableDemonstration(f"{path}: not a usable {demo_type} demonstration ({error})") from None


def read_session(directory, include_unusable: bool = False) -> list[RecordedDemonstration]:
    """Every usable demonstration of a session directory, in index order
    (see the module docstring); unreadable files are skipped with a warning."""
    directory = Path(directory)
    manifest = SessionManifest.load(directory)
    entries = manifest.demos
    if not entries:
        entries = [{"index": int(p.name.split(".")[0]), "file": f"demos/{p.name}"}
                   for p in sorted((directory / "demos").glob("*.mcap")) if p.name.split(".")[0].isdigit()]
    out = []
    for entry in entries:
        status = entry.get("status")
        if status in ("discarded", "recording"):
            continue
        usable = entry.get("usable", status == "complete") if status is not None else None
        if usable is False and not include_unusable:
            continue
        path = directory / entry.get("file", f"demos/{int(entry['index']):03d}.mcap")
        if not path.exists():
            warnings.warn(f"{path}: listed in the manifest but missing; skipped", SkippedDemoWarning, stacklevel=2)
            continue
        try:
            demo = read_demo_file(path, entry.get("index"), status, usable, entry.get("goal_xy"),
                                  session=manifest.session, check_facts=bool(manifest.demos), entry=entry)
        except DemoFileError as error:
            warnings.warn(f"{error}; skipped", SkippedDemoWarning, stacklevel=2)
            continue
        if demo.status == "discarded" or not (demo.usable or include_unusable):
            continue
        out.append(demo)
    return sorted(out, key=lambda d: d.index)
