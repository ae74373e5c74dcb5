"""The checks a demonstration file must pass before it is used
(``recorder.files.session_reader.read_demo_file``; ``klfd inspect`` runs
them through it, ``docs/bad-input.md`` lists them): the channels every
recording has, each declaring its message type; finite, physically possible
joint states and tool poses; the file's own ``klfd.demo`` facts, start
time and sample count agreeing with its manifest entry and session. Each
refusal is a :class:`DemoFileError` naming the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from klfd.frames import rotation_matrix
from recorder.daemon.protocol import WORKSPACE_HALF_WIDTH
from recorder.files.bounded_json import loads_bounded
from recorder.files.cdr_reader import joint_state_offsets
from recorder.files.mcap_bulk_reader import ChannelMessages, McapContents
from recorder.files.record_names import FACTS_METADATA
from recorder.files.ros2_messages import TOPICS
from recorder.files.session_directory import IGNORED_FACTS

REQUIRED_TOPICS = ("/joint_states", "/tool_pose/base", "/tool_pose/object", "/teacher_wrench", "/events")
"""Channels every recorded demonstration has (``recorder.files.mcap_writer``)."""
CHECKED_TOPICS = ("/tool_pose/object", "/events", "/joint_states", "/tool_pose/base", "/teacher_wrench", "/beans")
"""Channels whose declared message type is checked: those the reader decodes."""
MAX_TOOL_DISTANCE = 2 * WORKSPACE_HALF_WIDTH
"""Metres: the farthest a tool position in the object frame can be (tool and
goal object each within the 2 m workspace of the base, docs/bad-input.md)."""
MAX_JOINT_ANGLE = 2 * np.pi
"""Radians: no joint of the arm turns further (the iiwa's limits are within ±3.05 rad)."""
MAX_JOINT_SPEED = 100.0
"""Radians per second: far beyond anything the 60 N hand can drive the arm to
(the iiwa's own limits are below 2.5 rad/s)."""
QUATERNION_NORMS = (0.5, 1.5)
"""Recorded orientations are unit quaternions; the control protocol's bound."""


class DemoFileError(ValueError):
    """A demonstration file that cannot be read (message names the file)."""


class UnusableDemonstration(DemoFileError):
    """An intact file whose samples do not make a demonstration of its type
    (too few samples or keyframes): learning skips it, nothing is damaged."""


def fixed(messages: ChannelMessages) -> ChannelMessages:
    """``messages`` if every payload has the same size, else DemoFileError."""
    if not messages.fixed:
        raise DemoFileError(f"{messages.topic}: messages of different sizes (not a fixed layout)")
    return messages


def check_finite_joint_states(path: Path, contents: McapContents, t_ns: np.ndarray) -> None:
    """A broken simulation (non-finite joint positions or velocities, or tool
    poses) is not a usable demonstration; the daemon ends such
    demonstrations as failed, older files may hold them. ``t_ns``: (n,) int64
    log times of ``/tool_pose/object`` on the file's clock (ns)."""
    joints = contents.gather(("/joint_states",)).get("/joint_states")
    if joints is None or not len(joints):
        return
    if not np.array_equal(joints.log_time, t_ns):
        raise DemoFileError(f"{path}: /joint_states and /tool_pose/object are not sampled together")
    n, offsets = joint_state_offsets(fixed(joints).first())
    positions, velocities = joints.float64(offsets["position"], n), joints.float64(offsets["velocity"], n)
    broken = ~np.isfinite(np.hstack((positions, velocities))).all(axis=1)
    absurd = (np.abs(positions) > MAX_JOINT_ANGLE).any(axis=1) | (np.abs(velocities) > MAX_JOINT_SPEED).any(axis=1)
    if absurd.any() and not broken.any():
        first = int(np.flatnonzero(absurd)[0])
        raise DemoFileError(f"{path}: /joint_states sample {first}: joint angles within {MAX_JOINT_ANGLE:.3g} rad and "
                            f"speeds within {MAX_JOINT_SPEED:g} rad/s expected; not a usable demonstration")
    if broken.any():
        first = int(np.flatnonzero(broken)[0])
        raise DemoFileError(f"{path}: non-finite joint states from sample {first} on; not a usable demonstration")


TOOL_FRAME_TOLERANCE = 1e-6
"""m: how far ``/tool_pose/base`` may lie from the object frame applied to
``/tool_pose/object`` (both come from one forward-kinematics pose; float64)."""


def check_tool_frames(path: Path, tool_pose_base: np.ndarray, tool_pose_object: np.ndarray,
                      object_frame: tuple[np.ndarray, np.ndarray] | None) -> None:
    """The tool poses in the base frame (n, 7) and in the object frame (n, 7)
    must be one pose: base position = object position + R(object) @ object-frame
    position (m), for the object frame of the file's facts (position (3,),
    x-y-z-w quaternion (4,)). Rows missing from ``/tool_pose/base`` (NaN) are
    not compared; without an object frame nothing is."""
    if object_frame is None or not len(tool_pose_base):
        return
    position, quaternion = object_frame
    predicted = position + tool_pose_object[:, :3] @ rotation_matrix(quaternion).T
    recorded = np.isfinite(tool_pose_base[:, 0])
    gap = np.linalg.norm(tool_pose_base[recorded, :3] - predicted[recorded], axis=1)
    if len(gap) and not gap.max() <= TOOL_FRAME_TOLERANCE:
        sample = int(np.flatnonzero(recorded)[int(np.nanargmax(gap)) if np.isfinite(gap).all() else 0])
        raise DemoFileError(f"{path}: /tool_pose/base is not /tool_pose/object in the facts' object frame "
                            f"(sample {sample}: {float(np.nanmax(gap)) * 1000:.3g} mm apart)")


def check_types(path: Path, contents: McapContents) -> None:
    """Each channel read declares the message type the project records on it
    (``ros2_messages.TOPICS``): a file with swapped schemas is refused."""
    for topic in CHECKED_TOPICS:
        declared = contents.types.get(topic)
        if declared is not None and declared != TOPICS[topic]:
            raise DemoFileError(f"{path}: {topic} declares type {declared[:80]!r}, expected {TOPICS[topic]}")


def check_tool_poses(path: Path, pose_object: np.ndarray) -> None:
    """Finite, physically possible tool poses (n, 7) or DemoFileError."""
    if not np.isfinite(pose_object).all():
        raise DemoFileError(f"{path}: non-finite tool poses on /tool_pose/object; not a usable demonstration")
    far = np.abs(pose_object[:, :3]).max(axis=1)
    with np.errstate(over="ignore"):  # a norm of 1e300 components is inf, and refused
        norms = np.linalg.norm(pose_object[:, 3:], axis=1)
    low, high = QUATERNION_NORMS
    bad = (far > MAX_TOOL_DISTANCE) | (norms < low) | (norms > high)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DemoFileError(f"{path}: /tool_pose/object sample {k}: position within {MAX_TOOL_DISTANCE:g} m and a "
                            f"quaternion norm from {low} to {high} expected, got {far[k]:.3g} m and norm "
                            f"{norms[k]:.3g}; not a usable demonstration")


def check_file_facts(path: Path, facts: dict, index: int | None, goal_xy, session: dict | None,
                 entry: dict | None) -> None:
    """The file's own ``klfd.demo`` facts agree with its manifest entry and
    session, or DemoFileError (a demonstration copied from elsewhere)."""
    where = f"{path}: its own metadata {FACTS_METADATA!r}"
    if entry is not None and not facts:
        raise DemoFileError(f"{path}: no {FACTS_METADATA!r} metadata record; not a recorded demonstration")
    kind = (entry or {}).get("demo_type")
    if kind is not None and "demo_type" in facts and facts["demo_type"] != kind:
        raise DemoFileError(f"{where} says a {facts['demo_type'][:20]!r} demonstration, the manifest {kind!r}")
    if "object_frame" in facts:
        frame = _fact_json(path, facts, "object_frame")
        if not (isinstance(frame, list) and len(frame) == 2 and [len(p) if isinstance(p, list) else 0 for p in frame]
                == [3, 4] and all(isinstance(x, (int, float)) and np.isfinite(x) for p in frame for x in p)
                and np.abs(frame[0]).max() <= WORKSPACE_HALF_WIDTH and abs(np.linalg.norm(frame[1]) - 1) <= 1e-6):
            raise DemoFileError(f"{where} field 'object_frame': expected [[x, y, z], [qx, qy, qz, qw]] within "
                                f"{WORKSPACE_HALF_WIDTH:g} m and a unit quaternion")
    if index is not None and "demo_index" in facts and facts["demo_index"] != str(int(index)):
        raise DemoFileError(f"{where} says demonstration {facts['demo_index'][:20]!r}, the manifest lists it as "
                            f"{int(index)} (a file copied from another demonstration or session?)")
    if goal_xy is not None and "goal_xy" in facts:
        recorded = _fact_json(path, facts, "goal_xy")
        if not (isinstance(recorded, list) and len(recorded) == 2
                and all(isinstance(x, (int, float)) and abs(x - float(g)) <= 1e-9 for x, g in zip(recorded, goal_xy))):
            raise DemoFileError(f"{where} has goal_xy {facts['goal_xy'][:60]}, the manifest {list(goal_xy)}")
    if session and "session" in facts:
        recorded = _fact_json(path, facts, "session")
        if not isinstance(recorded, dict):
            raise DemoFileError(f"{where} field 'session': expected an object of session facts")
        for key in sorted(recorded):  # a session's facts only gain keys (``--append``), never lose or change one
            if key not in IGNORED_FACTS and recorded[key] != session.get(key, _ABSENT):
                theirs = repr(session[key]) if key in session else "does not have it"
                raise DemoFileError(f"{where} has session fact {key!r} = {recorded[key]!r}, the manifest "
                                    f"{theirs} (a file from another session?)"[:400])


_ABSENT = object()


def check_entry(path: Path, entry: dict, start_ns: int, samples: int) -> None:
    """The file's start time and sample count agree with its manifest ``entry``
    (``start_time`` s, ``samples``), or DemoFileError."""
    where = f"{path}: its recording"
    start = entry.get("start_time")
    if isinstance(start, (int, float)) and not isinstance(start, bool) and abs(start_ns * 1e-9 - start) > 1e-6:
        raise DemoFileError(f"{where} starts at {start_ns * 1e-9:.6f} s, the manifest says {start:.6f} s "
                            "(a file copied from another demonstration or session?)")
    count = entry.get("samples")
    if entry.get("status") == "complete" and isinstance(count, int) and count != samples:
        raise DemoFileError(f"{where} holds {samples} tool-pose samples, the manifest says {count}")


def _fact_json(path: Path, facts: dict, name: str):
    where = f"{path}: metadata {FACTS_METADATA!r} field {name!r}"
    try:
        return loads_bounded(facts[name], where)
    except ValueError as error:
        message = str(error)
        raise DemoFileError((message if message.startswith(where)
                             else f"{where}: not JSON ({message})")[:300]) from None


def fact_goal(path: Path, facts: dict) -> tuple[float, float]:
    """The goal the file records ((NaN, NaN) without one)."""
    if "goal_xy" not in facts:
        return (float("nan"), float("nan"))
    goal = _fact_json(path, facts, "goal_xy")
    if not (isinstance(goal, list) and len(goal) == 2 and all(isinstance(x, (int, float)) for x in goal)):
        raise DemoFileError(f"{path}: metadata {FACTS_METADATA!r} field 'goal_xy': expected [x, y] in metres")
    return (float(goal[0]), float(goal[1]))
