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

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from evaluation.trials import METHODS, SKILLS, TrialSettings, TrialSpec, trial_seed
from klfd.errors import ParameterError, UserError
from recorder.files.result_names import MODEL_FILES

#: Session-fact key of the held-out goal location [x, y] (m, base frame); see recorder.teacher.session_config.
HELD_OUT_KEY = "evaluation_goal"
REPRODUCTION_RATE_HZ = 100.0
MAX_GOAL_DISTANCE_M = 10.0
"""A held-out goal farther than this from the arm's base (m) is refused at once (the arm reaches under 1 m)."""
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
    §6.2: GMM+GMR is not made for sparse keyframe demonstrations)."""
    methods = ["demos", "klfd"]
    for optional in ("klfd_paper", "gmm_gmr"):
        if (Path(directory) / MODEL_FILES[optional]).is_file():
            methods.append(optional)
    return methods


def location_label(kind: str, goal_xy) -> str:
    return f"{kind} ({goal_xy[0]:.3f}, {goal_xy[1]:.3f})"


def _session_facts(directory: Path) -> dict:
    from recorder.files.manifest import SessionManifest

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
    turning = any(spec.settings.turn_about_object for spec in plan.specs if spec.method != "demos")
    symmetry = SKILL_TURN_SYMMETRY_DEG.get(plan.skill)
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

    relative = MODEL_FILES[method]
    path = directory / relative
    if not path.is_file():
        raise UserError(f"{path}: {method} model file not found; run 'klfd learn {directory}' first")
    model = klfd.GMMGMR.load(path) if method == "gmm_gmr" else klfd.SPD.load(path)
    trajectory = model.reproduce(rate_hz=REPRODUCTION_RATE_HZ)
    x = np.asarray(trajectory.x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 7 or not np.all(np.isfinite(x)):
        raise UserError(f"{path}: expected a tool-pose model of 7 dimensions [p, q], reproduced shape {x.shape}")
    return np.asarray(trajectory.t, dtype=float), x, relative


def _demonstrations(directory: Path):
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
    session = _session_facts(directory)
    skill = session.get("skill")
    if skill not in SKILLS:
        raise UserError(f"{directory / 'manifest.json'}: session 'skill' is {skill!r}, expected one of {SKILLS}")
    held_out = _held_out(session, directory, goal_xy)
    beans = int(n_beans if n_beans is not None else session.get("n_beans", 450))
    world_options = {key: session[key] for key in WORLD_KEYS if key in session}

    learned_settings = replace(settings, turn_about_object=bool(turn_skills))

    def spec(method, location, goal, trial, t, x, source, q_reference=None):
        return TrialSpec(skill=skill, method=method, location=location, goal_xy=tuple(goal), trial=trial,
                         seed=trial_seed(base_seed, skill, location, trial), t=t, x=x, n_beans=beans,
                         source=source, world_options=world_options,
                         settings=settings if method == "demos" else learned_settings, q_reference=q_reference)

    specs: list[TrialSpec] = []
    for method in methods:
        if method == "demos":
            per_location: dict[str, int] = {}
            for demo in _demonstrations(directory):
                location = location_label("teach", demo.goal_xy)
                t, x = recorded_path(demo)
                joints = recorded_joints(demo)  # the teacher's branch (docs/goal-map.md)
                source = Path(demo.path).relative_to(directory).as_posix()
                for _ in range(replays):
                    trial = per_location.get(location, 0)
                    per_location[location] = trial + 1
                    specs.append(spec(method, location, demo.goal_xy, trial, t, x, source, joints))
        else:
            t, x, source = _model_trajectory(directory, method)
            location = location_label("held-out", held_out)
            specs.extend(spec(method, location, held_out, k, t, x, source) for k in range(trials))
    return EvaluationPlan(directory, skill, held_out, specs, beans)
