"""Which trials an evaluation of a session directory runs (§6.2.2).

For a session ``DIR`` (``manifest.json``, ``demos/*.mcap``, ``model/*.json``):

- ``klfd``: the SPD of ``DIR/model/klfd.spd.json`` reproduced (§4.3) and
  executed ``trials`` times at the held-out goal location, turned about the
  goal object where the arm cannot do it as taught (the goal map's rule,
  ``evaluation.skill_turn``; ``plan_session(turn_skills=False)``, ``klfd
  evaluate --no-turn``: as taught);
- ``klfd_paper``: the SPD of the paper's chain, ``DIR/model/klfd_paper.spd.json``
  (``klfd learn`` writes it beside the default learner's), the same way;
- ``gmm_gmr``: the GMR mean of ``DIR/model/gmm_gmr.json``, the same way;
- ``klfd_cov``: the default learner's SPD (``klfd``'s file) reproduced
  covariance-aware (§4.3.1, ``klfd.covariance_reproduction``, the file's
  ``covariance_jerk_weight``) instead of by quintics through the means, the
  same way (:data:`REPRODUCED_AS`);
- ``klfd_task`` (a session of several objects, ``scoop_pour``): the
  task-parameterised SPD of ``DIR/model/klfd.task_spd.json`` reproduced for
  the held-out placement of every object (``--goal bowl=X,Y --goal cup=X,Y``,
  or the session's ``evaluation_placement``) and executed the same way
  (:func:`placement_path`, through :func:`learned_path` as every learned
  method's path; its per-cluster frame weights go to
  ``EvaluationPlan.frame_weights``); beside it, for the same placement,
  ``gmm_task`` (TP-GMM + GMR, ``DIR/model/gmm_gmr.task.json``) and
  ``klfd_cup`` (the one-frame KLfD in the cup's frame,
  ``DIR/model/klfd_cup.spd.json``, placed on the cup); the one-frame models
  in the bowl's frame (``klfd``, ``klfd_paper``) are executed at that
  placement too, and every demonstration is replayed where its own objects
  stood;
- ``demos``: every usable recorded demonstration's object-frame tool
  path (:func:`recorded_path`) replayed ``replays`` times (default 3) *at its own teaching
  location*, as the paper's sanity check does ("played back on the robot
  three times per respective location", 6 × 3 = 18 samples). Replaying a
  demonstration at the held-out location instead would make it a third
  learned-skill-like row and lose the check that the demonstrations
  themselves succeed.

Every trial's beans are reset by :func:`evaluation.trials.trial_seed` of the
base seed, skill, location and trial index; the worlds take the session's
bean count, spoon load, settle time and time step (:data:`WORLD_KEYS`), so
a pour starts with the load the teacher poured. The held-out location comes from
``--goal`` or the session facts in the manifest (:data:`HELD_OUT_KEY`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from evaluation.trials import METHODS, SKILLS, TrialSettings, TrialSpec, trial_seed
from klfd.errors import ParameterError, UserError
from recorder.files.result_names import MODEL_FILES, PLACEMENT_MODEL_FILES

#: Session-fact key of the held-out goal location [x, y] (m, base frame); see recorder.teacher.session_config.
HELD_OUT_KEY = "evaluation_goal"
REPRODUCTION_RATE_HZ = 100.0
MAX_GOAL_DISTANCE_M = 10.0
"""A held-out goal farther than this from the arm's base (m) is refused at once (the arm reaches under 1 m)."""
#: Methods that reproduce another method's model file another way: method -> (that method, ``SPD.reproduce`` method).
REPRODUCED_AS = {"klfd_cov": ("klfd", "covariance")}
#: Session facts that configure the trial worlds as they configured the teaching world.
WORLD_KEYS = ("time_step", "settle_time", "spoon_load")


@dataclass
class EvaluationPlan:
    """The trials of one session evaluation and the facts they share."""

    directory: Path
    skill: str
    held_out_xy: tuple[float, float]
    specs: list[TrialSpec]
    n_beans: int
    held_out_objects: dict | None = None
    """A skill of several objects: {name: (x m, y m, yaw rad)} of the held-out
    placement (``held_out_xy`` is then the goal object's x, y)."""
    frame_weights: list = field(default_factory=list)
    """:class:`FrameWeights` of every ``klfd_task`` placement planned."""


def parse_methods(text: str) -> list[str]:
    """'demos,klfd' -> ['demos', 'klfd'] in the table's order; unknown names are a UserError."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in METHODS]
    if unknown or not names:
        raise ParameterError("methods", f"unknown method {', '.join(map(repr, unknown)) or '(none given)'}; "
                        f"expected a comma-separated list of {', '.join(METHODS)}")
    return [m for m in METHODS if m in names]


def default_methods(directory) -> list[str]:
    """demos and klfd, plus klfd_paper and gmm_gmr where their model files
    exist (``klfd learn`` fits the baseline only on trajectory sessions,
    §6.2: GMM+GMR is not made for sparse keyframe demonstrations), and
    klfd_cup, klfd_task and gmm_task where theirs exist (a session of
    several objects, ``PLACEMENT_MODEL_FILES``); in ``METHODS`` order."""
    files = {**MODEL_FILES, **PLACEMENT_MODEL_FILES}
    return [method for method in METHODS
            if method in ("demos", "klfd") or (method in files and (Path(directory) / files[method]).is_file())]


def placement_label(kind: str, objects: dict) -> str:
    """'held-out bowl (0.755, -0.130) cup (0.680, 0.190)' of {name: (x, y, yaw)}."""
    return kind + " " + " ".join(f"{name} ({pose[0]:.3f}, {pose[1]:.3f})" for name, pose in objects.items())


def _held_out_objects(session: dict, directory: Path, skill: str, override) -> dict:
    """{name: (x m, y m, yaw rad)} of the held-out placement of a skill of
    several objects: ``--goal NAME=X,Y`` for each object (each facing the
    robot, yaw ``atan2(y, x)``), or the session's ``evaluation_placement``
    (yaw in degrees there)."""
    import math

    from recorder.world.skills import SKILL_OBJECTS

    names = SKILL_OBJECTS[skill]
    if override is not None:
        if not isinstance(override, dict) or sorted(override) != sorted(names):
            got = ", ".join(sorted(override)) if isinstance(override, dict) else "one X,Y"
            raise UserError(f"--goal: the {skill} session places {', '.join(names)}: give --goal "
                            + " --goal ".join(f"{name}=X,Y" for name in names) + f" (got {got})")
        placed = {name: (float(override[name][0]), float(override[name][1]),
                         math.atan2(float(override[name][1]), float(override[name][0]))) for name in names}
    else:
        placement = session.get("evaluation_placement")
        if not isinstance(placement, dict) or sorted(placement) != sorted(names):
            raise UserError(f"{directory / 'manifest.json'}: session facts have no evaluation_placement naming "
                            f"{', '.join(names)}; pass --goal " + " --goal ".join(f"{name}=X,Y" for name in names))
        placed = {name: (float(placement[name][0]), float(placement[name][1]), math.radians(float(placement[name][2])))
                  for name in names}
    for name, (x, y, _) in placed.items():
        if not (np.isfinite(x) and np.isfinite(y) and np.hypot(x, y) <= MAX_GOAL_DISTANCE_M):
            raise UserError(f"--goal {name}: expected x, y within {MAX_GOAL_DISTANCE_M:g} m of the arm's base, "
                            f"got {[x, y]!r}"[:300])
    return placed


ONE_FRAME_METHODS = {"klfd_cup": "cup"}
"""One-frame models of a skill of several objects in an object frame other
than the goal object's (``klfd learn``'s ``model/klfd_cup.spd.json``), by
method: the frame they are reproduced in for a placement."""


@dataclass(frozen=True, eq=False)
class PlacementPath:
    """A learned path of a skill of several objects for one placement
    (:func:`placement_path`): times ``t`` (n,) s, tool poses ``x`` (n, 7) in
    the goal object's frame, the model's relative path ``source``, and for
    ``klfd_task`` the reproduction itself (``klfd.task_spd.TaskReproduction``:
    the fused SPD in the base frame and the per-cluster frame weights (K, F)),
    else None."""

    t: np.ndarray
    x: np.ndarray
    source: str
    reproduction: object = None


@dataclass(frozen=True, eq=False)
class FrameWeights:
    """Which frame the task-parameterised SPD followed at one evaluated
    placement: ``reproduction.position_weights`` / ``orientation_weights``
    (K, F), frames ``reproduction.frame_names``, knots (the fused cluster
    means, base frame) ``reproduction.spd.means[:, :3]`` m."""

    method: str
    location: str
    reproduction: object

    def followed(self) -> list[str]:
        """The frame of the largest position weight, per cluster (K names)."""
        names = self.reproduction.frame_names
        return [names[j] for j in np.argmax(self.reproduction.position_weights, axis=1)]


def frame_weights_frame(records: list[FrameWeights]):
    """The rows of ``frame_weights.csv``: method, location, cluster (1..K),
    frame, position_weight, orientation_weight; one per cluster and frame."""
    import pandas as pd

    rows = [{"method": record.method, "location": record.location, "cluster": k + 1, "frame": name,
             "position_weight": float(record.reproduction.position_weights[k, j]),
             "orientation_weight": float(record.reproduction.orientation_weights[k, j])}
            for record in records for k in range(record.reproduction.position_weights.shape[0])
            for j, name in enumerate(record.reproduction.frame_names)]
    return pd.DataFrame(rows, columns=["method", "location", "cluster", "frame", "position_weight",
                                       "orientation_weight"])


def write_frame_weights(records: list[FrameWeights], directory) -> Path:
    """Write :func:`frame_weights_frame` as ``directory/frame_weights.csv``
    (``FRAME_WEIGHTS_FILE``, via a temporary name)."""
    from klfd.atomic_files import replacing
    from recorder.files.result_names import FRAME_WEIGHTS_FILE

    path = Path(directory) / FRAME_WEIGHTS_FILE
    with replacing(path) as temporary:
        frame_weights_frame(records).to_csv(temporary, index=False)
    return path


def followed_summary(record: FrameWeights) -> str:
    """'klfd_task at held-out ...: follows bowl for clusters 1-5, base 6, cup 7-10'."""
    runs: list[list] = []
    for k, name in enumerate(record.followed(), start=1):
        if runs and runs[-1][0] == name:
            runs[-1][2] = k
        else:
            runs.append([name, k, k])
    parts = [f"{name} {'cluster' if first == last else 'clusters'} {first}" + (f"-{last}" if last > first else "")
             for name, first, last in runs]
    return f"{record.method} at {record.location}: follows " + ", ".join(parts)


def _placement_frames(objects: dict) -> dict:
    """{name: (position (3,), quaternion (4,))} of each object standing upright
    at (x, y, yaw rad), and ``base`` (the identity)."""
    frames = {name: (np.array([x, y, 0.0]), np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]))
              for name, (x, y, yaw) in objects.items()}
    frames["base"] = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    return frames


def placement_path(directory: Path, method: str, objects: dict) -> PlacementPath:
    """A learned model of a skill of several objects reproduced for the
    placement ``objects`` ({name: (x, y, yaw rad)}), its base-frame path
    expressed in the goal object's (the first object's) frame, as every
    trial places its path. ``method`` (``PLACEMENT_MODEL_FILES``):

    - ``klfd_task``: the task-parameterised SPD, frames ``base`` (the
      identity) and each object's, fused per cluster;
    - ``gmm_task``: TP-GMM + GMR on the same frames, fused per time step;
    - ``klfd_cup``: the one-frame SPD in the cup's frame
      (:data:`ONE_FRAME_METHODS`), placed on the cup.

    UserError names the file when it is missing or malformed."""
    from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR
    from klfd.task_spd import TaskParameterisedSPD

    relative = PLACEMENT_MODEL_FILES[method]
    path = directory / relative
    if not path.is_file():
        raise UserError(f"{path}: {method} model file not found; run 'klfd learn {directory}' first")
    try:
        if method == "gmm_task":
            model = TaskGMMGMR.load(path)
        else:
            model = TaskParameterisedSPD.load(path, single_frame_name=ONE_FRAME_METHODS.get(method, "object"))
    except ValueError as error:  # klfd.errors.ModelFormatError among them
        raise UserError(f"{path}: {str(error).splitlines()[0]}"[:300]) from None
    return placed_path(model, method, objects, relative, path)


def placed_path(model, method: str, objects: dict, source: str = "", where=None) -> PlacementPath:
    """:func:`placement_path` of a model in memory (``klfd.task_spd.TaskParameterisedSPD``
    for ``klfd_task`` and ``klfd_cup``, ``TaskGMMGMR`` for ``gmm_task``; the
    teaching station reproduces its live model so): reproduced for the
    placement ``objects`` ({name: (x, y, yaw rad)}, the goal object first) and
    expressed in the goal object's frame. ``source``: the model's relative
    path (or a name) for :attr:`PlacementPath.source`; ``where`` names it in
    errors (UserError)."""
    from klfd.frames import FramePose

    where = where or source or method
    frames = _placement_frames(objects)
    missing = sorted(set(model.frame_names) - set(frames))
    if missing:
        raise UserError(f"{where}: the model's frames {list(model.frame_names)} include {missing}, which the "
                        "placement does not give")
    poses = {name: frames[name] for name in model.frame_names}
    reproduction = None
    if method == "gmm_task":
        trajectory = model.reproduce(poses, rate_hz=REPRODUCTION_RATE_HZ)
    else:
        reproduction = model.reproduce(poses, rate_hz=REPRODUCTION_RATE_HZ)
        trajectory = reproduction.trajectory
    goal = FramePose(*frames[next(iter(objects))])
    inverse, c = goal.inverse_map(7, 3)
    x = (np.asarray(trajectory.x, dtype=float) - c) @ inverse.T
    if x.ndim != 2 or x.shape[1] != 7 or not np.all(np.isfinite(x)):
        raise UserError(f"{where}: expected a tool-pose model of 7 dimensions [p, q], reproduced shape {x.shape}")
    return PlacementPath(np.asarray(trajectory.t, dtype=float), x, source,
                         reproduction if method == "klfd_task" else None)


def learned_path(directory: Path, method: str, objects: dict | None = None) -> PlacementPath:
    """Any learned method's path for a trial at the placement ``objects``
    ({name: (x, y, yaw rad)}, a skill of several objects; None for one
    object): :func:`placement_path` for the methods of
    ``PLACEMENT_MODEL_FILES``, else the model's own path in its goal
    object's frame (``MODEL_FILES``; the same at every placement)."""
    if method in PLACEMENT_MODEL_FILES:
        if objects is None:
            raise ParameterError("methods", f"{method}: only for sessions of several objects")
        return placement_path(directory, method, objects)
    return PlacementPath(*_model_trajectory(directory, method))


@dataclass(frozen=True, eq=False)
class PlacementTurns:
    """The turns about its objects a learned method's trial of a skill of
    several objects may take where its path is out of reach as placed (the
    rule of ``evaluation.skill_turn``, ``docs/goal-map.md``), and the path
    at each: a planner the trial calls in its own process (picklable).

    directory: the session; method: a learned method; objects: the trial's
    placement {name: (x m, y m, yaw rad)}, the goal object first."""

    directory: str
    method: str
    objects: dict

    def symmetries(self) -> dict:
        """{name: symmetry deg or None} of the objects the method's path
        depends on (``recorder.world.objects.OBJECT_TURN_SYMMETRY_DEG``):
        every object for the task-parameterised models, the frame's object
        for a one-frame model (``klfd_cup``: the cup; ``klfd`` and the other
        bowl-frame models: the bowl); the goal object first."""
        from recorder.world.objects import OBJECT_TURN_SYMMETRY_DEG

        names = list(self.objects)
        if self.method in ONE_FRAME_METHODS:
            names = [ONE_FRAME_METHODS[self.method]]
        elif self.method not in PLACEMENT_MODEL_FILES:
            names = names[:1]
        return {name: OBJECT_TURN_SYMMETRY_DEG.get(name) for name in names}

    def candidates(self) -> list[dict]:
        """{name: deg} per candidate after the placement as it is, in the rule's order
        (``evaluation.skill_turn.candidate_object_turns``)."""
        from evaluation.skill_turn import candidate_object_turns

        return candidate_object_turns(self.symmetries())

    def goal_turn_deg(self, turns: dict) -> float:
        """The goal object's turn (deg) in ``turns``: the world's ``skill_turn``, the frame the path is in."""
        return float(turns.get(next(iter(self.objects)), 0.0))

    def path(self, turns: dict) -> tuple[np.ndarray, np.ndarray]:
        """(times (n,) s, poses (n, 7)) of the method's path for the placement
        with each object of ``turns`` ({name: deg}) yawed by its turn,
        expressed in the goal object's frame yawed by its turn (the trial
        world's ``skill_frame`` at ``skill_turn`` = that turn): the model
        reproduced again (TP-KLfD, TP-GMM+GMR, ``klfd_cup`` on the cup) or,
        for a model in the goal object's frame, its path, which that frame
        turns rigidly."""
        turned = {name: (x, y, yaw + np.radians(float(turns.get(name, 0.0))))
                  for name, (x, y, yaw) in self.objects.items()}
        learned = learned_path(Path(self.directory), self.method, turned)
        return learned.t, learned.x


def _task_trajectory(directory: Path, objects: dict) -> tuple[np.ndarray, np.ndarray, str]:
    """``klfd_task``'s :func:`placement_path` as (times (n,) s, poses (n, 7),
    the model's relative path), as callers of this earlier name expect."""
    path = placement_path(directory, "klfd_task", objects)
    return path.t, path.x, path.source


def reference_joints(t: np.ndarray, x: np.ndarray, objects: dict, demos) -> np.ndarray | None:
    """Joints (n, 7) rad for a learned path of a skill of several objects:
    the teacher's arm where it did the same part of the skill. ``t`` (n,) s,
    ``x`` (n, 7) the path in the goal object's frame of the placement
    ``objects``; ``demos``: the recorded demonstrations. The demonstration
    whose objects stood nearest (sum of the objects' distances) is matched to
    the path by DTW of the tool's base-frame positions (and 0.1 × its
    quaternions, m), each path sample taking the joints of its last matched
    demonstration sample. The replay's inverse kinematics starts each sample
    from them only where it finds no plan of its own (``trials.plan_replay``),
    which keeps the elbow on the teacher's side through the pour. None when
    no demonstration records finite joints."""
    from klfd.dtw.distance import dtw
    from klfd.frames import FramePose

    def nearest(demo) -> float:
        placed = _demo_objects(demo) or {}
        return sum(float(np.hypot(placed[name][0] - x0, placed[name][1] - y0)) if name in placed else np.inf
                   for name, (x0, y0, _) in objects.items())

    def features(poses: np.ndarray, frame: FramePose) -> np.ndarray:
        T, c = frame.state_map(7, 3)
        base = poses @ T.T + c
        quaternions = base[:, 3:].copy()
        quaternions[quaternions[:, 3] < 0] *= -1.0
        return np.ascontiguousarray(np.hstack([base[:, :3], 0.1 * quaternions]))

    for demo in sorted(demos, key=nearest):
        joints = recorded_joints(demo)
        if joints is None:
            continue
        _, recorded = recorded_path(demo)
        step = max(1, len(recorded) // max(1, len(t)))
        goal = next(iter(objects.values()))
        frame = FramePose(np.array([goal[0], goal[1], 0.0]),
                          np.array([0.0, 0.0, np.sin(goal[2] / 2), np.cos(goal[2] / 2)]))
        _, path = dtw(features(np.asarray(x, dtype=float), frame),
                      features(recorded[::step], FramePose(*demo.object_frame)))
        matched = np.zeros(len(t), dtype=np.int64)
        matched[path[:, 0]] = path[:, 1]  # the last match of each path sample
        return joints[::step][matched]
    return None


def _demo_objects(demo) -> dict | None:
    """{name: (x, y, yaw rad)} where a demonstration of several objects had them (its ``object_frames``)."""
    frames = demo.object_frames
    if frames is None:
        return None
    return {name: (float(p[0]), float(p[1]), float(2.0 * np.arctan2(q[2], q[3]))) for name, (p, q) in frames.items()}


def location_label(kind: str, goal_xy) -> str:
    return f"{kind} ({goal_xy[0]:.3f}, {goal_xy[1]:.3f})"


def session_facts(directory) -> dict:
    """The session facts of ``directory``'s manifest (UserError where it has none)."""
    from recorder.files.manifest import SessionManifest

    directory = Path(directory)
    if not (directory / "manifest.json").is_file():
        raise UserError(f"{directory}: not a session directory (no manifest.json); record one with 'klfd teach'")
    return SessionManifest.load(directory).session


def _held_out(session: dict, directory: Path, override) -> tuple[float, float]:
    value = override
    if value is None:
        value = session.get(HELD_OUT_KEY)
    if value is None:
        raise UserError(f"{directory / 'manifest.json'}: session facts have no held-out goal location "
                        f"('{HELD_OUT_KEY}'); pass --goal X,Y")
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise UserError(f"held-out goal location: expected [x, y] in metres, got {value!r}") from None
    if not (np.isfinite(x) and np.isfinite(y) and np.hypot(x, y) <= MAX_GOAL_DISTANCE_M):
        raise UserError(f"held-out goal location: expected [x, y] within {MAX_GOAL_DISTANCE_M:g} m of the arm's "
                        f"base, got {[x, y]!r}"[:300])
    return (x, y)


def held_out_problem(plan: EvaluationPlan) -> str | None:
    """Why no method can run at the plan's held-out goal (the skill's start
    pose there is out of the arm's reach as taught and, where the learned
    methods' trials may turn the skill about the goal object
    (``TrialSettings.turn_about_object``), at every turn the object allows,
    as ``evaluation.skill_turn`` tries them), or None. One world without
    beans per turn tried, inverse kinematics only (about 0.4 s each); checked
    before any trial runs or any result is moved."""
    from evaluation.skill_turn import candidate_turns, describe_turns
    from recorder.world.inverse_kinematics import UnreachablePose
    from recorder.world.objects import SKILL_TURN_SYMMETRY_DEG
    from recorder.world.world import TeachingWorld, WorldConfig

    world_options = plan.specs[0].world_options if plan.specs else {}
    options = dict(world_options, n_beans=0, spoon_load=0, settle_time=0.0, resting_beans=False)
    if plan.held_out_objects is not None:  # the held-out placement, not the first demonstration's
        options["object_poses"] = dict(plan.held_out_objects)
    turning = any(spec.settings.turn_about_object for spec in plan.specs if spec.method != "demos")
    symmetry = SKILL_TURN_SYMMETRY_DEG.get(plan.skill)
    if plan.held_out_objects is not None:  # the start pose turns with the goal object only (PlacementTurns)
        from recorder.world.objects import OBJECT_TURN_SYMMETRY_DEG

        symmetry = OBJECT_TURN_SYMMETRY_DEG.get(next(iter(plan.held_out_objects)))
    as_taught = None
    for turn_deg in [0.0] + (candidate_turns(symmetry) if turning else []):
        try:
            world = TeachingWorld(WorldConfig(skill=plan.skill, goal_xy=plan.held_out_xy, mode="replay",
                                              skill_turn=float(np.radians(turn_deg)), **options))
        except UnreachablePose as error:
            as_taught = as_taught or str(error).splitlines()[0][:300]
            continue
        world.close()
        return None
    return as_taught + (f"; {describe_turns(symmetry)}: none reachable" if turning else "")


def _model_trajectory(directory: Path, method: str) -> tuple[np.ndarray, np.ndarray, str]:
    import klfd

    model_method, reproduction = REPRODUCED_AS.get(method, (method, None))
    relative = MODEL_FILES[model_method]
    path = directory / relative
    if not path.is_file():
        raise UserError(f"{path}: {method} model file not found; run 'klfd learn {directory}' first")
    if model_method == "gmm_gmr":
        trajectory = klfd.GMMGMR.load(path).reproduce(rate_hz=REPRODUCTION_RATE_HZ)
    else:
        trajectory = klfd.SPD.load(path).reproduce(rate_hz=REPRODUCTION_RATE_HZ, method=reproduction)
    x = np.asarray(trajectory.x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 7 or not np.all(np.isfinite(x)):
        raise UserError(f"{path}: expected a tool-pose model of 7 dimensions [p, q], reproduced shape {x.shape}")
    return np.asarray(trajectory.t, dtype=float), x, relative


def read_demonstrations(directory) -> list:
    """The session's usable recorded demonstrations (UserError when there are none)."""
    from recorder.files.session_reader import read_session

    demos = read_session(directory)
    if not demos:
        raise UserError(f"{directory}: no usable demonstrations to replay (method 'demos')")
    return demos


def _recorded_span(demo) -> np.ndarray:
    """Mask (n,) of the demo's recorded samples from its start to its end event."""
    times = np.asarray(demo.times, dtype=float)
    end = next((e["time_ns"] * 1e-9 - demo.start_time for e in demo.events if e["event"] == "end"), times[-1])
    keep = (times >= 0.0) & (times <= end + 1e-9)
    if keep.sum() < 2:
        raise UserError(f"{demo.path}: fewer than two recorded samples between start and end")
    return keep


def recorded_path(demo) -> tuple[np.ndarray, np.ndarray]:
    """The tool's recorded object-frame path from the demo's start to its end event.

    The whole recording, not only the keyframes a KD/HD demonstration keeps
    for learning: a replay repeats what the teacher did. Returns times (n,)
    s from 0 and poses (n, 7).
    """
    keep = _recorded_span(demo)
    times = np.asarray(demo.times, dtype=float)[keep]
    return times - times[0], np.asarray(demo.tool_pose_object, dtype=float)[keep]


def recorded_joints(demo) -> np.ndarray | None:
    """The arm's recorded joints (n, 7) rad over :func:`recorded_path`'s
    samples, or None where the recording has no finite joint states."""
    joints = demo.joint_positions
    if joints is None:
        return None
    joints = np.asarray(joints, dtype=float)[_recorded_span(demo)]
    return joints if joints.ndim == 2 and joints.shape[1] == 7 and np.all(np.isfinite(joints)) else None


def plan_session(directory, methods: list[str], *, trials: int = 10, replays: int = 3, n_beans: int | None = None,
                 base_seed: int = 0, goal_xy=None, settings: TrialSettings = TrialSettings(),
                 turn_skills: bool = True) -> EvaluationPlan:
    """Build every trial of ``methods`` for the session in ``directory``.

    ``turn_skills``: the learned methods' trials at the held-out goal turn a
    skill the arm cannot do as taught about the goal object's vertical axis
    (``TrialSettings.turn_about_object``, ``evaluation.skill_turn``), by the
    same rule as the goal map's trials; the demonstrations are replayed as
    taught at their own goals.

    Raises UserError naming the file or field when the session, a model
    file or the held-out location is missing or malformed.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise UserError(f"{directory}: session directory not found")
    if trials < 1 or replays < 1:
        if trials < 1:
            raise ParameterError("trials", f"expected a positive number, got {trials}")
        raise ParameterError("replays", f"expected a positive number, got {replays}")
    session = session_facts(directory)
    skill = session.get("skill")
    if skill not in SKILLS:
        raise UserError(f"{directory / 'manifest.json'}: session 'skill' is {skill!r}, expected one of {SKILLS}")
    from recorder.world.skills import MULTI_OBJECT_SKILLS

    held_out_objects = None
    if skill in MULTI_OBJECT_SKILLS:
        held_out_objects = _held_out_objects(session, directory, skill, goal_xy)
        first = next(iter(held_out_objects.values()))
        held_out = (first[0], first[1])
    else:
        if isinstance(goal_xy, dict):
            raise UserError(f"--goal: the {skill} session has one object; give --goal X,Y")
        placed = [method for method in methods if method in PLACEMENT_MODEL_FILES]
        if placed:
            raise ParameterError("methods", f"{', '.join(placed)}: only for sessions of several objects, not {skill}")
        held_out = _held_out(session, directory, goal_xy)
    beans = int(n_beans if n_beans is not None else session.get("n_beans", 450))
    world_options = {key: session[key] for key in WORLD_KEYS if key in session}

    learned_settings = replace(settings, turn_about_object=bool(turn_skills))

    def spec(method, location, goal, trial, t, x, source, q_reference=None, objects=None):
        options = world_options if objects is None else dict(world_options, object_poses=dict(objects))
        turns = (PlacementTurns(str(directory), method, dict(objects))
                 if turn_skills and objects is not None and method != "demos" else None)
        return TrialSpec(skill=skill, method=method, location=location, goal_xy=tuple(goal), trial=trial,
                         seed=trial_seed(base_seed, skill, location, trial), t=t, x=x, n_beans=beans,
                         source=source, world_options=options,
                         settings=settings if method == "demos" else learned_settings, q_reference=q_reference,
                         placement_turns=turns)

    recorded: list = []

    def demonstrations() -> list:  # read once, by the first method that needs them
        if not recorded:
            recorded.extend(read_demonstrations(directory))
        return recorded

    specs: list[TrialSpec] = []
    frame_weights: list[FrameWeights] = []
    for method in methods:
        if method == "demos":
            per_location: dict[str, int] = {}
            for demo in demonstrations():
                objects = _demo_objects(demo) if held_out_objects is not None else None
                if held_out_objects is not None and objects is None:
                    raise UserError(f"{demo.path}: records no object_frames; a {skill} demonstration is replayed "
                                    "where its objects stood")
                location = (location_label("teach", demo.goal_xy) if objects is None
                            else placement_label("teach", objects))
                t, x = recorded_path(demo)
                joints = recorded_joints(demo)  # the teacher's branch (docs/goal-map.md)
                source = Path(demo.path).relative_to(directory).as_posix()
                for _ in range(replays):
                    trial = per_location.get(location, 0)
                    per_location[location] = trial + 1
                    specs.append(spec(method, location, demo.goal_xy, trial, t, x, source, joints, objects))
        else:
            location = (location_label("held-out", held_out) if held_out_objects is None
                        else placement_label("held-out", held_out_objects))
            learned = learned_path(directory, method, held_out_objects)
            t, x, source = learned.t, learned.x, learned.source
            if learned.reproduction is not None:
                frame_weights.append(FrameWeights(method, location, learned.reproduction))
            joints = (None if held_out_objects is None
                      else reference_joints(t, x, held_out_objects, demonstrations()))
            specs.extend(spec(method, location, held_out, k, t, x, source, joints, objects=held_out_objects)
                         for k in range(trials))
    return EvaluationPlan(directory, skill, held_out, specs, beans, held_out_objects, frame_weights)
