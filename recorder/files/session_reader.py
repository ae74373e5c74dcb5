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

Which demonstrations: status ``complete`` always; ``interrupted`` or
``recovered`` ones only if the manifest marks them ``usable`` (or with
``include_unusable=True``); ``discarded`` never. A file that is missing,
truncated or corrupt is skipped with a warning naming it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.demonstration import Demonstration
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import END_METADATA, FACTS_METADATA
from recorder.files.recovery import RECOVERY_METADATA

_TOPICS = ("/joint_states", "/tool_pose/base", "/tool_pose/object", "/teacher_wrench", "/beans", "/events")


@dataclass(frozen=True, eq=False)
class RecordedDemonstration:
    """One recorded demonstration. Raw arrays have one row per recorded
    physics step (``n`` samples); ``times`` are seconds since ``start``."""

    path: Path
    index: int
    demo_type: str
    status: str
    usable: bool
    skill: str
    goal_xy: tuple[float, float]
    demonstration: Demonstration
    times: np.ndarray
    tool_pose_base: np.ndarray
    tool_pose_object: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_efforts: np.ndarray
    hand_wrench: np.ndarray
    keyframe_samples: np.ndarray
    segments: list[tuple[int, int]]
    bean_times: np.ndarray
    beans_in_spoon: np.ndarray
    beans_in_cup: np.ndarray
    grams_in_spoon: np.ndarray
    grams_in_cup: np.ndarray
    events: list[dict] = field(default_factory=list)
    metadata: dict = field(default_factory=dict)
    start_time: float = 0.0

    @property
    def object_frame(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The goal object's frame in the base frame, from the metadata."""
        raw = self.metadata.get(FACTS_METADATA, {}).get("object_frame")
        if not raw:
            return None
        position, quaternion = json.loads(raw)
        return np.array(position), np.array(quaternion)


class DemoFileError(ValueError):
    """A demonstration file that cannot be read (message names the file)."""


def _read_messages(path: Path) -> tuple[dict, dict[str, list]]:
    from mcap.reader import make_reader  # noqa: PLC0415
    from mcap_ros2.decoder import DecoderFactory  # noqa: PLC0415

    messages: dict[str, list] = {topic: [] for topic in _TOPICS}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=list(_TOPICS), log_time_order=True):
            messages[channel.topic].append((message.log_time, decoded))
    return metadata, messages


def _pose(decoded) -> list[float]:
    p, q = decoded.pose.position, decoded.pose.orientation
    return [p.x, p.y, p.z, q.x, q.y, q.z, q.w]


def read_demo_file(path, index: int | None = None, status: str | None = None, usable: bool | None = None,
                   goal_xy=None) -> RecordedDemonstration:
    """Read one ``NNN.mcap``; raises :class:`DemoFileError` if it cannot."""
    path = Path(path)
    try:
        metadata, messages = _read_messages(path)
    except Exception as error:  # noqa: BLE001 - any reader failure means the file is unreadable
        raise DemoFileError(f"{path}: unreadable MCAP ({type(error).__name__}: {str(error)[:200]})") from None
    facts = metadata.get(FACTS_METADATA, {})
    joints = messages["/joint_states"]
    if not joints:
        raise DemoFileError(f"{path}: no joint states recorded")
    t_ns = np.array([t for t, _ in joints], dtype=np.int64)
    by_time = {t: k for k, t in enumerate(t_ns.tolist())}

    def aligned(topic: str, extract, width: int) -> np.ndarray:
        out = np.full((len(t_ns), width), np.nan)
        for t, decoded in messages[topic]:
            k = by_time.get(t)
            if k is not None:
                out[k] = extract(decoded)
        return out

    wrench = aligned("/teacher_wrench", lambda m: [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                                                    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z], 6)
    pose_base = aligned("/tool_pose/base", _pose, 7)
    pose_object = aligned("/tool_pose/object", _pose, 7)
    positions = np.array([m.position for _, m in joints], dtype=float)
    broken = ~np.isfinite(positions).all(axis=1)
    if broken.any():  # a broken simulation (issue 14); the daemon now ends such demonstrations as failed
        first = int(np.flatnonzero(broken)[0])
        raise DemoFileError(f"{path}: non-finite joint states from sample {first} on; not a usable demonstration")
    if np.isnan(pose_object).any():
        raise DemoFileError(f"{path}: /tool_pose/object does not cover every joint-state sample")
    events = []
    for t, m in messages["/events"]:
        sample = int(np.searchsorted(t_ns, t, side="right")) - 1
        events.append({"event": m.event, "time_ns": t, "sample_index": sample, "recorded_sample_index": m.sample_index,
                       "demo_type": m.demo_type, "demo_index": m.demo_index, "keyframe_count": m.keyframe_count,
                       "segment_count": m.segment_count, "detail": m.detail})
    start_ns = next((e["time_ns"] for e in events if e["event"] == "start"), int(t_ns[0]))
    demo_type = facts.get("demo_type") or next((e["demo_type"] for e in events), "trajectory")
    keyframes, segments = _marks(events)
    times = (t_ns - start_ns) * 1e-9
    demonstration = _demonstration(path, demo_type, times, pose_object, keyframes, segments)
    beans = messages["/beans"]
    bean_t = np.array([t for t, _ in beans], dtype=np.int64)
    if status is None:
        end = metadata.get(END_METADATA, {})
        status = end.get("status") or ("recovered" if RECOVERY_METADATA in metadata else "interrupted")
    if goal_xy is None:
        goal_xy = tuple(json.loads(facts["goal_xy"])) if "goal_xy" in facts else (float("nan"), float("nan"))
    return RecordedDemonstration(
        path=path,
        index=int(facts.get("demo_index", -1)) if index is None else int(index),
        demo_type=demo_type, status=status, usable=(status == "complete") if usable is None else bool(usable),
        skill=facts.get("skill", ""), goal_xy=(float(goal_xy[0]), float(goal_xy[1])),
        demonstration=demonstration, times=times, tool_pose_base=pose_base, tool_pose_object=pose_object,
        joint_positions=positions,
        joint_velocities=np.array([m.velocity for _, m in joints]),
        joint_efforts=np.array([m.effort for _, m in joints]), hand_wrench=wrench,
        keyframe_samples=np.array(keyframes, dtype=np.int64), segments=segments,
        bean_times=(bean_t - start_ns) * 1e-9,
        beans_in_spoon=np.array([m.beans_in_spoon for _, m in beans], dtype=np.int64),
        beans_in_cup=np.array([m.beans_in_cup for _, m in beans], dtype=np.int64),
        grams_in_spoon=np.array([m.grams_in_spoon for _, m in beans]),
        grams_in_cup=np.array([m.grams_in_cup for _, m in beans]),
        events=events, metadata=metadata, start_time=start_ns * 1e-9,
    )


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


def _demonstration(path: Path, demo_type: str, times, poses, keyframes, segments) -> Demonstration:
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
        raise DemoFileError(f"{path}: not a usable {demo_type} demonstration ({error})") from None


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
        path = directory / entry.get("file", f"demos/{int(entry['index']):03d}.mcap")
        if not path.exists():
            warnings.warn(f"{path}: listed in the manifest but missing; skipped", stacklevel=2)
            continue
        try:
            demo = read_demo_file(path, entry.get("index"), status, usable, entry.get("goal_xy"))
        except DemoFileError as error:
            warnings.warn(f"{error}; skipped", stacklevel=2)
            continue
        if demo.status == "discarded" or not (demo.usable or include_unusable):
            continue
        out.append(demo)
    return sorted(out, key=lambda d: d.index)
