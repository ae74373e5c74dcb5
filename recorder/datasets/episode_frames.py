"""One recorded demonstration as per-frame arrays: what every dataset export
writes (``docs/datasets.md`` has the feature table).

Frames: one per recorded physics step, i.e. every sample of the recording's
``/joint_states`` and ``/tool_pose/object`` (240 Hz for a ``time_step`` of
1/240 s), so a dataset holds exactly the samples ``klfd learn`` learns from;
:func:`at_rate` keeps every k-th of them for a lower rate (``--fps``).
``/beans`` is recorded at 60 Hz: each frame carries the latest bean message
at or before it (zero-order hold). The goal object's frame is static during
a demonstration (``/tf_static``, the file's ``object_frame`` fact) and is
repeated on every frame.

State and action (both float64, 14 values):

- ``state``: the 7 joint positions (rad, the arm's joint order), then the
  tool pose in the goal object's frame ``[px, py, pz, qx, qy, qz, qw]``
  (m, unit quaternion x-y-z-w), the pose KLfD learns (§5.2.2);
- ``action``: the next frame's state (the last frame repeats its own): a
  taught arm is moved by the teacher's hand, so the position it reached one
  step later is the command a position-controlled policy has to issue.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from recorder.files.record_names import FACTS_METADATA, URDF_ATTACHMENT

POSE_NAMES = ("px", "py", "pz", "qx", "qy", "qz", "qw")
"""Entries of a pose: position (m) and unit quaternion x-y-z-w."""
DEFAULT_JOINT_NAMES = tuple(f"lbr_iiwa_joint_{k}" for k in range(1, 8))
"""The arm's joints where a recording names none (its URDF's revolute joints otherwise)."""

TASKS = {
    "scoop": "Scoop coffee beans from the bowl with the spoon.",
    "pour": "Pour the coffee beans from the spoon into the cup.",
    "place": "Place the held block on the target area.",
}
"""The task string of each skill (a dataset's ``meta/tasks.parquet``)."""


@dataclass
class EpisodeFrames:
    """One demonstration, n frames (module docstring).

    ``source`` the demonstration file, ``index`` its demo index,
    ``demo_type`` "trajectory" | "keyframe" | "hybrid", ``skill``,
    ``goal_xy`` (m, base frame), ``time_step`` (s), ``joint_names`` (7).
    Arrays: ``sample_time_ns`` (n,) int64 ns since the demonstration's start
    (the session reader's clock, exact); ``joint_positions`` (n, 7) rad;
    ``tool_pose_object``, ``tool_pose_base``, ``object_pose_base`` (n, 7);
    ``beans`` (n, 2) int64 beans in the spoon and in the cup; ``bean_grams``
    (n, 2) g; ``keyframe`` (n,) bool (a keyframe mark); ``segment`` (n,)
    bool (inside a hybrid demonstration's trajectory segment);
    ``joint_velocities`` (n, 7) rad/s. ``world_config``: the recording's
    world settings (``recorder.world.world_config.WorldConfig`` fields),
    ``release_sample``: the sample the place skill's block was let go (None).
    """

    source: Path
    index: int
    demo_type: str
    skill: str
    goal_xy: tuple[float, float]
    time_step: float
    joint_names: tuple[str, ...]
    sample_time_ns: np.ndarray
    joint_positions: np.ndarray
    tool_pose_object: np.ndarray
    tool_pose_base: np.ndarray
    object_pose_base: np.ndarray
    beans: np.ndarray
    bean_grams: np.ndarray
    keyframe: np.ndarray
    segment: np.ndarray
    joint_velocities: np.ndarray
    world_config: dict
    release_sample: int | None = None

    @property
    def n_frames(self) -> int:
        return len(self.sample_time_ns)

    @property
    def times(self) -> np.ndarray:
        """(n,) s since the start, computed as the session reader does."""
        return self.sample_time_ns * 1e-9

    @property
    def state(self) -> np.ndarray:
        """(n, 14): joint positions, then the tool pose in the object frame."""
        return np.hstack([self.joint_positions, self.tool_pose_object])

    @property
    def action(self) -> np.ndarray:
        """(n, 14): the next frame's state (the last frame repeats its own)."""
        state = self.state
        return np.vstack([state[1:], state[-1:]])

    @property
    def state_names(self) -> list[str]:
        return [*self.joint_names, *POSE_NAMES]

    def every(self, step: int) -> EpisodeFrames:
        """Every ``step``-th frame from the first (a dataset at 1/step of the
        recording's rate; up to step - 1 final samples are left out). A keyframe mark moves
        to the nearest kept frame (at most step/2 samples away); a kept frame
        inside a segment stays marked."""
        if step == 1:
            return self
        keep = np.arange(0, self.n_frames, step)  # a uniform clock: the last sample only if on it
        keyframe = np.zeros(len(keep), dtype=bool)
        marked = np.flatnonzero(self.keyframe)
        if len(marked):
            nearest = np.abs(keep[None, :] - marked[:, None]).argmin(axis=1)
            keyframe[nearest] = True
        arrays = {name: getattr(self, name)[keep] for name in (
            "sample_time_ns", "joint_positions", "tool_pose_object", "tool_pose_base", "object_pose_base",
            "beans", "bean_grams", "segment", "joint_velocities")}
        release = None if self.release_sample is None else int(np.abs(keep - self.release_sample).argmin())
        return replace(self, time_step=self.time_step * step, keyframe=keyframe, release_sample=release, **arrays)


def _joint_names(recorded) -> tuple[str, ...]:
    """The revolute joints of the recording's URDF, in file order (pybullet's
    order for the arm's chain), else :data:`DEFAULT_JOINT_NAMES`."""
    urdf = recorded.attachments.get(URDF_ATTACHMENT)
    if urdf:
        tags = re.findall(r"<joint\s[^>]*>", bytes(urdf).decode())
        names = [re.search(r'name="([^"]+)"', tag).group(1) for tag in tags
                 if 'type="revolute"' in tag and 'name="' in tag]
        if len(names) == 7:
            return tuple(names)
    return DEFAULT_JOINT_NAMES


def _held(times: np.ndarray, sample_times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (b, k) sampled at ``sample_times`` (b,) held to ``times`` (n,):
    the latest at or before each time (the first before the first sample)."""
    if not len(sample_times):
        return np.zeros((len(times), values.shape[1]), dtype=values.dtype)
    at = np.searchsorted(sample_times, times + 1e-9, side="right") - 1
    return values[np.clip(at, 0, len(sample_times) - 1)]


def _marks(n: int, keyframes, segments) -> tuple[np.ndarray, np.ndarray]:
    keyframe = np.zeros(n, dtype=bool)
    keyframes = np.asarray(keyframes, dtype=np.int64)
    keyframe[keyframes[(keyframes >= 0) & (keyframes < n)]] = True
    segment = np.zeros(n, dtype=bool)
    for on, off in segments:
        segment[max(int(on), 0): max(min(int(off), n - 1) + 1, 0)] = True
    return keyframe, segment


def episode_frames(recorded) -> EpisodeFrames:
    """The frames of a ``recorder.files.session_reader.RecordedDemonstration``;
    raises ``ValueError`` naming the file where a channel is missing."""
    path = recorded.path
    n = len(recorded.times)
    sample_time_ns = np.rint(recorded.times * 1e9).astype(np.int64)
    if not np.array_equal(sample_time_ns * 1e-9, recorded.times):
        raise ValueError(f"{path}: sample times are not whole nanoseconds since the start")
    joints = recorded.joint_positions
    if joints.shape != (n, 7):
        raise ValueError(f"{path}: /joint_states has {joints.shape[0]} samples of {joints.shape[1:]} "
                         f"for {n} tool poses; expected (n, 7)")
    base = recorded.tool_pose_base
    if not np.isfinite(base).all():
        raise ValueError(f"{path}: /tool_pose/base is missing at {int((~np.isfinite(base).all(axis=1)).sum())} samples")
    frame = recorded.object_frame
    if frame is None:
        raise ValueError(f"{path}: no object_frame fact (the goal object's pose in the base frame)")
    object_pose = np.tile(np.concatenate([frame[0], frame[1]]).astype(np.float64), (n, 1))
    beans = _held(recorded.times, recorded.bean_times,
                  np.stack([recorded.beans_in_spoon, recorded.beans_in_cup], axis=1).astype(np.int64))
    grams = _held(recorded.times, recorded.bean_times,
                  np.stack([recorded.grams_in_spoon, recorded.grams_in_cup], axis=1).astype(np.float64))
    keyframe, segment = _marks(n, recorded.keyframe_samples, recorded.segments)
    facts = recorded.metadata.get(FACTS_METADATA, {})
    time_step = float(facts.get("time_step", 0.0)) or float(np.median(np.diff(recorded.times)))
    release = next((e["sample_index"] for e in recorded.events if e["event"] == "release"), None)
    return EpisodeFrames(
        source=path, index=recorded.index, demo_type=recorded.demo_type, skill=recorded.skill,
        goal_xy=recorded.goal_xy, time_step=time_step, joint_names=_joint_names(recorded),
        sample_time_ns=sample_time_ns, joint_positions=np.asarray(joints, dtype=np.float64),
        tool_pose_object=np.asarray(recorded.tool_pose_object, dtype=np.float64),
        tool_pose_base=np.asarray(base, dtype=np.float64), object_pose_base=object_pose,
        beans=beans, bean_grams=grams, keyframe=keyframe, segment=segment,
        joint_velocities=np.asarray(recorded.joint_velocities, dtype=np.float64),
        world_config=json.loads(facts.get("world_config", "{}")), release_sample=release,
    )


def at_rate(episodes: list[EpisodeFrames], fps: int | None) -> list[EpisodeFrames]:
    """``episodes`` at ``fps`` frames per second (None: the recording's
    rate), which must divide the recording's rate (:meth:`EpisodeFrames.every`)."""
    rate = frames_rate(episodes)
    if fps is None or fps == rate:
        return episodes
    if fps <= 0 or rate % fps:
        divisors = [d for d in range(1, rate + 1) if rate % d == 0]
        raise ValueError(f"--fps {fps}: expected a divisor of the recording's {rate} Hz, e.g. {divisors[-4:]}")
    return [e.every(rate // fps) for e in episodes]


def frames_rate(episodes: list[EpisodeFrames]) -> int:
    """The dataset's frames per second: the recordings' physics rate
    (1 / ``time_step``), which must be a whole number and the same for all."""
    rates = {round(1.0 / e.time_step, 6) for e in episodes}
    if len(rates) != 1:
        raise ValueError(f"demonstrations recorded at different rates ({sorted(rates)} Hz); one dataset has one fps")
    rate = rates.pop()
    if abs(rate - round(rate)) > 1e-6:
        raise ValueError(f"recorded at {rate} Hz (time_step {episodes[0].time_step}); "
                         "a dataset's fps is a whole number")
    return int(round(rate))
