"""The scripted virtual teacher (§5.2): a seeded stand-in for the person who
guides the arm, for every skill and the three demonstration types (§3).

``teacher_script(skill, mode, object_frame, seed)`` returns a
``TeacherScript``: hand targets (the tool frame pose the teacher's hand pulls
towards, base frame) sampled at ``rate_hz``, and marking events. The plan
lives in the object frame (``recorder.teacher.skill_plans``) and is placed with the
world's ``object_frame``; the script starts at the world's rest pose
(``recorder.world.world.REST_POSE_OBJECT``), moves to the demonstration's start pose
and only then marks ``start`` (so the start pose varies like a person's).

Modes (the names ``klfd demo start --type`` uses; "TD", "KD", "HD" accepted):
- ``trajectory``: ``start``, one smooth motion through every waypoint
  (clamped cubic splines, stopping only at waypoints with a dwell), ``end``.
- ``keyframe``: ``start``; for the start pose and every ``key`` waypoint:
  a minimum-jerk move there, a settle (``Variation.settle_s``), a
  ``keyframe`` mark; ``end``.
- ``hybrid``: keyframes as above outside the plan's ``hybrid_segments``; at
  each one's first waypoint ``segment_on``, a smooth motion to its last,
  ``segment_off``.
``release`` (place) follows arrival at the placement waypoint.

Human-like variation (``Variation``, all drawn from ``numpy.random.default_rng(seed)``):
an overall tempo factor and per-move duration jitter (log-normal), per-waypoint
offsets of position and angles (amplitude), and hand tremor: Gaussian noise
low-pass filtered to ``tremor_cutoff_hz`` (the paper filters demonstrations
at 2 Hz because they are noisy, §5.2.2).

Consumers hold the latest target whose time has come (zero-order hold), as
``recorder.teacher.script_runner.run_script`` does, and act on an action's events
when its time comes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from recorder.teacher.skill_plans import FRAMED_PLANS, PLANS, REFERENCE_EULER, Waypoint
from recorder.world.poses import compose, inverse, quaternion_from_euler, quaternion_multiply

MODES = ("trajectory", "keyframe", "hybrid")
MODE_ALIASES = {"TD": "trajectory", "KD": "keyframe", "HD": "hybrid"}
EVENTS = ("start", "keyframe", "segment_on", "segment_off", "end", "release")


@dataclass(frozen=True)
class Variation:
    """How much one demonstration differs from the next (seeded).

    tempo_sd, duration_sd: log-normal sd of the overall tempo and of each
    move's duration. position_sd (m), angle_sd (rad): per-waypoint offsets.
    tremor_position (m), tremor_angle (rad): rms of the hand tremor, low-pass
    filtered at tremor_cutoff_hz. settle_s: range of keyframe settle times (s).
    """

    tempo_sd: float = 0.10
    duration_sd: float = 0.08
    position_sd: float = 0.003
    angle_sd: float = math.radians(2.0)
    tremor_position: float = 0.0008
    tremor_angle: float = math.radians(0.4)
    tremor_cutoff_hz: float = 3.0
    settle_s: tuple[float, float] = (0.4, 0.8)

    @staticmethod
    def none() -> Variation:
        """No variation at all: the nominal plan."""
        return Variation(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, (0.5, 0.5))


@dataclass(frozen=True)
class TimedAction:
    """One hand target (base frame) at time ``t`` (s), with the events to
    act on when it is reached, in order."""

    t: float
    position: np.ndarray
    quaternion: np.ndarray
    events: tuple[str, ...] = ()


@dataclass(frozen=True)
class TeacherScript:
    """A scripted demonstration. Arrays: ``t (n,)`` s, ``position (n, 3)`` m
    and ``quaternion (n, 4)`` x-y-z-w of the hand target in the base frame,
    the same in the object frame (``position_object``, ``quaternion_object``),
    ``events`` a time-ordered list of ``(t, name)`` with every ``t`` one of
    the sample times."""

    skill: str
    mode: str
    seed: int
    object_frame: tuple[np.ndarray, np.ndarray]
    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    position_object: np.ndarray
    quaternion_object: np.ndarray
    events: list[tuple[float, str]] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def event_times(self, name: str) -> list[float]:
        return [t for t, e in self.events if e == name]

    def actions(self) -> list[TimedAction]:
        """The script as a list of timed actions, one per sample."""
        by_time: dict[float, list[str]] = {}
        for t, e in self.events:
            by_time.setdefault(t, []).append(e)
        return [TimedAction(float(t), self.position[k], self.quaternion[k], tuple(by_time.get(float(t), ())))
                for k, t in enumerate(self.t)]


def _normalise_mode(mode: str) -> str:
    mode = MODE_ALIASES.get(mode, mode)
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES} (or TD/KD/HD), got {mode!r}")
    return mode


def _pose_vector(w: Waypoint) -> np.ndarray:
    return np.array([*w.position, w.roll, w.pitch, w.yaw], dtype=float)


class _Timeline:
    """Pieces of a path: ``(t0, t1, f)`` with ``f(t) -> (m, 6)`` pose vectors."""

    def __init__(self, start: np.ndarray):
        self.t = 0.0
        self.pose = start
        self.pieces: list[tuple[float, float, object]] = []
        self.events: list[tuple[float, str]] = []

    def hold(self, seconds: float) -> None:
        pose = self.pose.copy()
        self.pieces.append((self.t, self.t + seconds, lambda t, pose=pose: np.tile(pose, (len(t), 1))))
        self.t += seconds

    def min_jerk(self, target: np.ndarray, seconds: float) -> None:
        a, b, t0 = self.pose.copy(), target.copy(), self.t

        def f(t, a=a, b=b, t0=t0, T=seconds):
            s = np.clip((t - t0) / T, 0.0, 1.0)[:, None]
            return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)

        self.pieces.append((t0, t0 + seconds, f))
        self.t += seconds
        self.pose = target.copy()

    def spline(self, targets: list[np.ndarray], durations: list[float]) -> None:
        knots = self.t + np.concatenate([[0.0], np.cumsum(durations)])
        points = np.vstack([self.pose] + targets)
        if len(points) == 2:
            return self.min_jerk(points[1], durations[0])
        cs = CubicSpline(knots, points, bc_type="clamped", axis=0)
        self.pieces.append((knots[0], knots[-1], lambda t, cs=cs: cs(t)))
        self.t = float(knots[-1])
        self.pose = points[-1].copy()

    def mark(self, name: str) -> None:
        self.events.append((self.t, name))

    def sample(self, rate_hz: float) -> tuple[np.ndarray, np.ndarray, list[tuple[float, str]]]:
        n = int(math.floor(self.t * rate_hz + 1e-9)) + 1
        times = np.arange(n) / rate_hz
        out = np.empty((n, 6))
        for t0, t1, f in self.pieces:
            sel = (times >= t0 - 1e-12) & (times <= t1 + 1e-12)
            if np.any(sel):
                out[sel] = f(times[sel])
        # events move to the first sample at or after their time
        events = [(float(times[min(n - 1, int(math.ceil(t * rate_hz - 1e-9)))]), e) for t, e in self.events]
        return times, out, events


def teacher_script(skill: str, mode: str | None, object_frame, seed: int, rate_hz: float = 100.0,
                   variation: Variation | None = None, tempo: float = 1.0, object_frames=None) -> TeacherScript:
    """Script one demonstration of ``skill`` (one of ``PLANS`` or
    ``FRAMED_PLANS``) in ``mode`` (None: the skill's paper mode, §5.2.1) at
    ``object_frame`` ((position (3,), quaternion (4,)) in the base frame,
    ``TeachingWorld.object_frame``). A skill of several objects also needs
    ``object_frames`` ({name: (position (3,), quaternion (4,))}, base frame,
    ``TeachingWorld.object_frames``): each waypoint is placed in its own
    frame's pose, and the hand's path runs in the base frame.
    ``tempo`` > 1 shows the skill faster. Returns a ``TeacherScript``."""
    from recorder.world.world import REST_POSE_OBJECT

    if skill not in PLANS and skill not in FRAMED_PLANS:
        raise ValueError(f"skill: expected one of {tuple(PLANS) + tuple(FRAMED_PLANS)}, got {skill!r}")
    framed = skill in FRAMED_PLANS
    plan = FRAMED_PLANS[skill] if framed else PLANS[skill]
    mode = _normalise_mode(mode or plan.default_mode)
    if not rate_hz > 0:
        raise ValueError(f"rate_hz: expected a positive rate, got {rate_hz!r}")
    var = variation if variation is not None else Variation()
    rng = np.random.default_rng(seed)
    wps = plan.waypoints
    n = len(wps)

    tempo_factor = math.exp(rng.normal(0.0, var.tempo_sd)) / tempo
    durations = [w.duration * tempo_factor * math.exp(rng.normal(0.0, var.duration_sd)) for w in wps]
    offsets = np.hstack([rng.normal(0.0, var.position_sd, (n, 3)), rng.normal(0.0, var.angle_sd, (n, 3))])
    poses = [_pose_vector(w) + offsets[k] for k, w in enumerate(wps)]
    settles = rng.uniform(*var.settle_s, size=n)
    dwell = [w.dwell * tempo_factor for w in wps]

    rest_p, rest_q = REST_POSE_OBJECT[skill]
    ref = quaternion_from_euler(*REFERENCE_EULER[skill])
    start = np.array([*rest_p, *_rest_euler(rest_q, ref)])
    placement = object_frame  # where the timeline's pose vectors are placed at the end
    if framed:  # every pose vector to the base frame, the path runs there
        frames = _plan_frames(plan, object_frame, object_frames)
        start = _vector_in(object_frame, start)
        poses = _continuous_yaw(start, [_vector_in(frames[w.frame], v) for w, v in zip(wps, poses)])
        placement = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    timeline = _Timeline(start)
    timeline.hold(0.1)
    timeline.min_jerk(poses[0], durations[0])
    timeline.hold(settles[0] if mode != "trajectory" else 0.3)
    timeline.mark("start")

    def arrive(k: int, keyframe: bool) -> None:
        if keyframe:
            timeline.hold(settles[k])
            timeline.mark("keyframe")
        if wps[k].event:
            timeline.mark(wps[k].event)
            timeline.hold(max(0.3, dwell[k]))
        elif dwell[k] > 0 and not keyframe:
            timeline.hold(dwell[k])

    segment_ends = dict(plan.hybrid_segments)  # first waypoint -> last waypoint of each segment
    if mode == "trajectory":
        arrive(0, False)
        k = 1
        while k < n:  # smooth runs, split at waypoints that stop
            stop = k
            while stop < n - 1 and not (dwell[stop] > 0 or wps[stop].event):
                stop += 1
            timeline.spline(poses[k:stop + 1], durations[k:stop + 1])
            arrive(stop, False)
            k = stop + 1
        timeline.hold(0.3)
    else:
        def segment(first: int) -> int:
            """Trajectory segment from waypoint ``first`` (reached) to the segment's last."""
            last = segment_ends[first]
            timeline.mark("segment_on")
            timeline.spline(poses[first + 1:last + 1], durations[first + 1:last + 1])
            timeline.mark("segment_off")
            arrive(last, False)
            return last + 1

        hybrid = mode == "hybrid"
        if hybrid and 0 in segment_ends:
            k = segment(0)
        else:
            arrive(0, True)
            k = 1
        while k < n:
            if hybrid and k in segment_ends:
                timeline.min_jerk(poses[k], durations[k])
                timeline.hold(settles[k])
                k = segment(k)
            elif wps[k].key:
                timeline.min_jerk(poses[k], durations[k])
                arrive(k, True)
                k += 1
            else:
                k += 1
    timeline.mark("end")
    timeline.hold(0.2)

    times, vec, events = timeline.sample(rate_hz)
    vec = vec + _tremor(rng, len(times), rate_hz, var)
    quat = quaternion_multiply(_euler_to_quaternions(vec[:, 3:]), ref)
    pos_base, quat_base = compose(placement, (vec[:, :3], quat))
    if framed:
        position_object, quaternion_object = compose(inverse(object_frame), (pos_base, quat_base))
    else:
        position_object, quaternion_object = vec[:, :3].copy(), quat
    return TeacherScript(skill, mode, int(seed), (np.asarray(object_frame[0]), np.asarray(object_frame[1])),
                         times, pos_base, quat_base, position_object, quaternion_object, events)


def _plan_frames(plan, object_frame, object_frames) -> dict:
    """{frame name: (position (3,), quaternion (4,))} of every frame a framed
    plan's waypoints name ("base": the identity); raises ValueError naming a
    missing one."""
    frames = {"base": (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))}
    frames.update({name: (np.asarray(p, dtype=float), np.asarray(q, dtype=float))
                   for name, (p, q) in (object_frames or {}).items()})
    missing = sorted({w.frame for w in plan.waypoints} - set(frames))
    if missing:
        raise ValueError(f"object_frames: the {plan.skill} plan needs the frame of {', '.join(missing)}, "
                         f"got {sorted(object_frames or {})}")
    return frames


def _vector_in(frame, vector: np.ndarray) -> np.ndarray:
    """A pose vector (6,) [p (m), roll, pitch, yaw (rad)] given in ``frame``
    (an upright frame: its quaternion turns about z only, as every object
    standing on the ground) as the same pose vector in the base frame:
    p' = origin + Rz(θ) p, yaw' = yaw + θ (Rz(θ)·Rz(yaw)·Ry·Rx = Rz(θ + yaw)·Ry·Rx)."""
    origin, quaternion = (np.asarray(v, dtype=float) for v in frame)
    if abs(quaternion[0]) > 1e-9 or abs(quaternion[1]) > 1e-9:
        raise ValueError(f"frame: expected an upright frame (a turn about z only), got quaternion "
                         f"{quaternion.tolist()}")
    theta = 2.0 * math.atan2(quaternion[2], quaternion[3])
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = vector[:3]
    return np.array([origin[0] + c * x - s * y, origin[1] + s * x + c * y, origin[2] + z,
                     vector[3], vector[4], vector[5] + theta])


def _continuous_yaw(start: np.ndarray, poses: list[np.ndarray]) -> list[np.ndarray]:
    """``poses`` with each yaw moved by whole turns to within π of the one
    before (from ``start``), so every move turns the short way."""
    out, previous = [], float(start[5])
    for pose in poses:
        pose = pose.copy()
        pose[5] = previous + (pose[5] - previous + math.pi) % (2.0 * math.pi) - math.pi
        previous = float(pose[5])
        out.append(pose)
    return out


def _rest_euler(rest_q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Euler angles (roll, pitch, yaw) of ``rest_q ⊗ ref⁻¹``."""
    from scipy.spatial.transform import Rotation

    rel = Rotation.from_quat(rest_q) * Rotation.from_quat(ref).inv()
    yaw, pitch, roll = rel.as_euler("ZYX")
    return np.array([roll, pitch, yaw])


def _euler_to_quaternions(euler: np.ndarray) -> np.ndarray:
    """Quaternions (m, 4) of Rz(yaw)·Ry(pitch)·Rx(roll) for rows (roll, pitch, yaw)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", euler[:, ::-1]).as_quat()


def _tremor(rng: np.random.Generator, n: int, rate_hz: float, var: Variation) -> np.ndarray:
    """Low-pass filtered Gaussian noise (n, 6): position (m) and angles (rad)."""
    white = rng.normal(0.0, 1.0, (n, 6))
    sigma = rate_hz / (2.0 * math.pi * var.tremor_cutoff_hz)
    smooth = gaussian_filter1d(white, sigma, axis=0, mode="nearest")
    smooth /= max(1e-12, float(np.std(smooth)))
    fade_in = np.clip(np.arange(n) / (0.3 * rate_hz), 0.0, 1.0)[:, None]  # the hand starts at the rest pose
    return fade_in * smooth * np.array([var.tremor_position] * 3 + [var.tremor_angle] * 3)
