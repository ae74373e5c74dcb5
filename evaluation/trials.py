"""One evaluation trial: execute a tool-pose trajectory at a goal and measure it.

A trial is a pure function of its :class:`TrialSpec` (skill, method,
location, trial index, seed, the object-frame trajectory, world and
controller settings): :func:`run_trial` builds a fresh replay-mode world with
the trial's seed (beans reset by that seed), places the trajectory at the
goal (§5.2: skills live in the object frame), solves IK, follows the joint
plan with computed torque and measures, as the paper does (§5.2, §6.2.2):

- scoop: grams in the spoon after the motion and a hold;
- pour: grams in the cup after the motion and a hold (the world starts the
  spoon with its fixed initial load);
- scoop_pour: grams in the cup after the motion and a hold, and the grams
  scooped (the most the spoon held on the way, sampled at ``observe_hz``);
  the row also says where each object stood (``bowl_x``, ``bowl_y``,
  ``bowl_yaw_deg``, the same for the cup);
- place: the block is released at the trajectory's lowest tool point (in
  the object frame; decision, as learned skills carry no release event) and
  its horizontal distance (m) from the target's origin after the hold.

A trial that cannot run (a goal IK cannot reach, a failing simulation, an
arm that ends away from its plan by more than ``max_end_error_m``) is returned
as not completed with the reason; it never raises, so the other trials go on.
"""

from __future__ import annotations

import time
import traceback
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from recorder.world.skills import SKILLS

if TYPE_CHECKING:
    from evaluation.tracking_controller import JointPlan

METHODS = ("demos", "klfd", "klfd_paper", "gmm_gmr", "klfd_cup", "klfd_task", "gmm_task", "klfd_cov")


def trial_seed(base_seed: int, skill: str, location: str, trial: int) -> int:
    """Seed of one trial's beans, a 32-bit integer.

    Depends on the skill, location and trial index but not on the method, so
    trial ``i`` of every method at one location starts from the same bean
    arrangement (paired comparison); stable across processes and machines
    (CRC32, not Python's salted ``hash``).
    """
    words = [int(base_seed), zlib.crc32(skill.encode()), zlib.crc32(location.encode()), int(trial)]
    return int(np.random.SeedSequence(words).generate_state(1)[0])


@dataclass(frozen=True)
class TrialSettings:
    """Execution parameters of every trial (decisions; the paper is silent).

    ik_rate_hz: trajectory samples per second solved by IK (then splined).
    joint_limit_margin_rad: IK accepts joints this far past the URDF
    limits; None: the solver's ``SOFT_LIMIT_MARGIN_RAD`` (4°, see
    ``recorder.world.inverse_kinematics``), the same the world's start pose gets.
    approach_speed_rad_s, approach_min_s: the move from the world's start
    joints to the skill's first pose. brake_s, hold_s: coming to rest after
    the skill, then still time before measuring. kp, kd: computed-torque
    gains. observe_hz: rate of the joint, tool and grams series returned
    for logging; bean_hz: rate of the bean positions among them. max_end_error_m: a trial whose tool ends farther than
    this from its planned end pose did not finish (stuck on the bowl, say) and is not
    completed; contact on the way only shows in the tracking error.
    turn_about_object: where the skill as taught is out of reach, turn it about
    the goal object's vertical axis as far as the object allows
    (``evaluation.skill_turn``; the goal map's rule; the row's
    ``skill_turn_deg`` says by how much).
    """

    ik_rate_hz: float = 50.0
    joint_limit_margin_rad: float | None = None
    approach_speed_rad_s: float = 0.6
    approach_min_s: float = 0.5
    brake_s: float = 0.3
    hold_s: float = 0.5
    kp: float = 400.0
    kd: float = 40.0
    observe_hz: float = 30.0
    bean_hz: float = 5.0
    max_end_error_m: float = 0.02
    turn_about_object: bool = False


@dataclass(frozen=True, eq=False)
class TrialSpec:
    """Everything one trial depends on (picklable, sent to worker processes).

    t : ndarray, shape (n,) seconds; x : ndarray, shape (n, 7) tool poses
    [px, py, pz, qx, qy, qz, qw] in the object frame (metres). goal_xy:
    the goal object's location (m, base frame). world_options: extra
    ``WorldConfig`` fields (e.g. ``time_step``). source: the model or
    demonstration file the trajectory came from (recorded, not read).
    q_reference: ndarray, shape (n, 7) rad, optional: the joints recorded
    with ``x`` (a demonstration's replay at its own goal; for a learned skill
    of several objects, the nearest demonstration's joints matched to ``x``,
    ``evaluation.session_plan.reference_joints``): where the solver
    finds no plan on one branch of its own, the replay is planned on the
    branch the teacher's arm took (:func:`plan_replay`; only where the skill
    is not turned). placement_turns: for a learned method's trial of a skill
    of several objects, the turns about its objects it may take where its
    path is out of reach as placed and the path at each
    (``evaluation.session_plan.PlacementTurns``, called in the trial's
    process; used where ``settings.turn_about_object``); None: the skill's
    turn about its goal object (``SKILL_TURN_SYMMETRY_DEG``), if any.
    """

    skill: str
    method: str
    location: str
    goal_xy: tuple[float, float]
    trial: int
    seed: int
    t: np.ndarray
    x: np.ndarray
    n_beans: int = 450
    source: str = ""
    world_options: dict = field(default_factory=dict)
    settings: TrialSettings = TrialSettings()
    q_reference: np.ndarray | None = None
    placement_turns: object = None

    @property
    def key(self) -> tuple:
        """Sort key that fixes the table order whatever the executor."""
        return (SKILLS.index(self.skill), METHODS.index(self.method), self.location, self.trial)


@dataclass
class TrialResult:
    """A trial's table row, its time series for logging and its wall timings.

    row: dict with skill, method, location, trial, seed, grams,
    placement_error_m, tracking_error_m, tracking_error_max_m, completed,
    reason, source. series: "t" (k,) s, "q" (k, 7) rad, "tool_position"
    (k, 3) m, "grams_in_spoon" (k,), "grams_in_cup" (k,), "bean_t" (b,) s
    with "bean_frames" (b arrays (N, 3) float32 m), "bean_positions" (N, 3)
    m at the end, "planned_path" (n, 3) m, "object_frame" (7,), "goal_xy".
    timings: wall seconds per part (world, ik, physics, control, measure).
    """

    row: dict
    series: dict
    timings: dict


def resample_poses(t: np.ndarray, x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Resample poses (n, 7) at ``rate_hz``: positions linearly, quaternions
    normalised-linearly after making consecutive signs agree. End points kept."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float).copy()
    for i in range(1, x.shape[0]):
        if np.dot(x[i, 3:], x[i - 1, 3:]) < 0:
            x[i, 3:] *= -1.0
    count = max(2, int(np.ceil((t[-1] - t[0]) * rate_hz)) + 1)
    grid = np.linspace(t[0], t[-1], count)
    out = np.column_stack([np.interp(grid, t, x[:, k]) for k in range(7)])
    out[:, 3:] /= np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
    return grid - grid[0], out


class UnreachableReplay(Exception):
    """:func:`plan_replay` cannot plan the poses: the message says which
    sample is unreachable (one line, with joint and limit)."""


@dataclass(frozen=True, eq=False)
class ReplayPlan:
    """What :func:`plan_replay` planned.

    plan: the joint motion (``evaluation.tracking_controller.JointPlan``:
    approach, skill, brake, hold); t_ik (m,) s and x_ik (m, 7) the
    resampled tool poses in the object frame; targets (m, 7) the same in
    the base frame; planned_end (3,) m, base frame, the tool position the
    plan ends at; joint_indices (7,): the arm's joints in the world's URDF.
    """

    plan: JointPlan
    t_ik: np.ndarray
    x_ik: np.ndarray
    targets: np.ndarray
    planned_end: np.ndarray
    joint_indices: Sequence[int]


def plan_replay(world, t, x, settings: TrialSettings, q_reference=None) -> ReplayPlan:
    """The joint plan replaying tool poses ``x`` (n, 7), object frame, at
    times ``t`` (n,) s on ``world`` (a ``recorder.world.TeachingWorld``) from
    its joints now: resampled at ``settings.ik_rate_hz``, placed in the base
    frame through the world's ``skill_frame`` (its object frame unless the
    skill is turned about the object, ``WorldConfig.skill_turn``), solved by IK, planned with approach, brake and hold.
    q_reference (n, 7) rad, optional: joints recorded with ``x``. Where the
    solver cannot plan ``x`` on one branch from the world's joints, the plan
    is solved again from these (resampled with ``x``; each sample's first
    start, ``InverseKinematics.solve``): the branch the teacher's arm took.
    Only then, since the teacher pushed the last joint past its stop, which
    the replayed arm stops at (``docs/goal-map.md``).

    Returns a :class:`ReplayPlan`; raises :class:`UnreachableReplay`
    saying which sample is unreachable."""
    from evaluation.tracking_controller import plan_joint_motion
    from recorder.world.inverse_kinematics import InverseKinematics, place_in_base

    t_ik, x_ik = resample_poses(t, x, settings.ik_rate_hz)
    position, quaternion = world.skill_frame
    targets = place_in_base(x_ik, position, quaternion)
    first = world.state()
    margin = {} if settings.joint_limit_margin_rad is None else {"limit_margin_rad": settings.joint_limit_margin_rad}
    with InverseKinematics(world.urdf_path, world.tool_link, **margin) as ik:
        solution = ik.solve(targets, first.q, stop_at_unreachable=True)
        if not solution.ok and q_reference is not None:
            q_reference = np.asarray(q_reference, dtype=float)
            times = np.asarray(t, dtype=float)
            reference = np.column_stack([np.interp(t_ik + times[0], times, q_reference[:, k])
                                         for k in range(q_reference.shape[1])])
            recorded_branch = ik.solve(targets, first.q, stop_at_unreachable=True, q_reference=reference)
            solution = recorded_branch if recorded_branch.ok else solution
        if not solution.ok:
            raise UnreachableReplay(solution.describe_unreachable(t_ik))
        plan = plan_joint_motion(t_ik, solution.q, targets[:, :3], world.time_step, q_current=first.q,
                                 approach_speed_rad_s=settings.approach_speed_rad_s,
                                 approach_min_s=settings.approach_min_s, brake_s=settings.brake_s,
                                 hold_s=settings.hold_s)
        planned_end = ik.tool_pose(plan.q[-1])[:3]
        joints = ik.joint_indices  # the same URDF as the world's arm
    return ReplayPlan(plan, t_ik, x_ik, targets, planned_end, joints)


def _row(spec: TrialSpec, **values) -> dict:
    row = dict(skill=spec.skill, method=spec.method, location=spec.location, trial=spec.trial, seed=spec.seed,
               grams=np.nan, placement_error_m=np.nan, tracking_error_m=np.nan, tracking_error_max_m=np.nan,
               completed=False, reason="", source=spec.source, skill_turn_deg=0.0)
    objects = spec.world_options.get("object_poses")
    if objects:  # a skill of several objects: where each stood (metrics_table.OBJECT_COLUMNS)
        row["grams_scooped"] = np.nan
        for name, (x, y, yaw) in objects.items():
            row.update({f"{name}_x": float(x), f"{name}_y": float(y), f"{name}_yaw_deg": float(np.degrees(yaw)),
                        f"{name}_turn_deg": 0.0})
    row.update(values)
    return row


def run_trial(spec: TrialSpec) -> TrialResult:
    """Run one trial; never raises (failures become a not-completed row).

    ``timings`` also holds "wall" and "cpu" (this process's CPU seconds) for the whole trial."""
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        result = _run(spec)
    except Exception as error:  # noqa: BLE001 - a trial's failure is data; the others run on
        where = traceback.extract_tb(error.__traceback__)[-1]
        reason = f"{type(error).__name__}: {error} (at {where.filename.rsplit('/', 1)[-1]}:{where.lineno})"
        result = TrialResult(_row(spec, reason=reason), {}, {})
    result.timings.update(wall=time.perf_counter() - wall, cpu=time.process_time() - cpu)
    return result


def stops_passed(world, replay) -> str:
    """'' if the joint plan of ``replay`` (a :class:`ReplayPlan`) keeps
    every joint but the last inside its URDF stop, else which joint it plans
    past its stop and by how much. The solver's soft allowance past the stops
    (``recorder.world.inverse_kinematics``) exists for the last joint, which
    the teacher's hand pushes past its stop in every pour; the replayed arm
    stops at the others' stops, so a plan past them is not followed (the
    tool leaves its path while the beans leave, ``docs/goal-map.md``)."""
    q = replay.plan.q
    lower, upper = world.joint_limits()
    below, above = lower - q.min(axis=0), q.max(axis=0) - upper
    past = np.flatnonzero(np.maximum(below, above)[:-1] > STOP_TOLERANCE_RAD)
    if past.size == 0:
        return ""
    joint = int(past[0])
    stop = lower[joint] if below[joint] >= above[joint] else upper[joint]
    return (f"{world.joint_names[joint]} planned {np.degrees(max(below[joint], above[joint])):.1f}° past its stop "
            f"{stop:+.3f} rad")


STOP_TOLERANCE_RAD = 1e-4
"""rad a plan may lie past a URDF stop and still count as inside it (the
solvers pin joints at their stops to about 1e-6 rad)."""


def turned_reasons(spec: TrialSpec, turn_deg: float) -> tuple[str, str]:
    """Whether the skill of ``spec`` turned by ``turn_deg`` about its goal
    object can be replayed, from one plan: (why it is unreachable or '', the
    one-line reason of the start pose or of the first sample that no answer
    inside the joint limits on one branch reaches, with joint and limit;
    why its plan is past a stop or '', :func:`stops_passed`, also '' where
    unreachable). Inverse kinematics only, on a world without beans and
    without settling (``evaluation.skill_turn``)."""
    from recorder.world.inverse_kinematics import UnreachablePose
    from recorder.world.world import TeachingWorld, WorldConfig

    options = dict(spec.world_options, n_beans=0, spoon_load=0, settle_time=0.0, resting_beans=False,
                   skill_turn=float(np.radians(turn_deg)))
    try:
        world = TeachingWorld(WorldConfig(skill=spec.skill, goal_xy=tuple(spec.goal_xy), mode="replay", **options))
    except UnreachablePose as error:
        return f"start pose: {error}", ""
    try:
        try:
            replay = plan_replay(world, spec.t, spec.x, spec.settings)
        except UnreachableReplay as error:
            return str(error), ""
        return "", stops_passed(world, replay)
    finally:
        world.close()


def _world_and_replay(spec: TrialSpec, turn_deg: float, timings: dict, turned: str | None = None):
    """The trial's world with the skill turned by ``turn_deg`` about the goal
    object (0: as taught) and its replay plan (:func:`plan_replay`); raises
    :class:`UnreachableReplay` with the one-line reason it is unreachable
    (the world is then closed; ``turned``: how the skill was turned, for
    that reason). Adds the "world" and "ik" wall seconds to ``timings``."""
    from recorder.world.inverse_kinematics import UnreachablePose
    from recorder.world.world import TeachingWorld, WorldConfig

    if turned is None:
        turned = f" (the skill turned by {turn_deg:+g}° about the object)" if turn_deg else ""
    start = time.perf_counter()
    try:
        world = TeachingWorld(WorldConfig(skill=spec.skill, goal_xy=tuple(spec.goal_xy), n_beans=spec.n_beans,
                                          seed=spec.seed, mode="replay", skill_turn=float(np.radians(turn_deg)),
                                          **spec.world_options))
    except UnreachablePose as error:
        timings["world"] = timings.get("world", 0.0) + time.perf_counter() - start
        raise UnreachableReplay(f"unreachable{turned}: {error}") from None
    timings["world"] = timings.get("world", 0.0) + time.perf_counter() - start
    start = time.perf_counter()
    try:
        replay = plan_replay(world, spec.t, spec.x, spec.settings, q_reference=None if turn_deg else spec.q_reference)
    except UnreachableReplay as error:
        timings["ik"] = timings.get("ik", 0.0) + time.perf_counter() - start
        world.close()
        raise UnreachableReplay(f"unreachable at goal ({spec.goal_xy[0]:.3f}, {spec.goal_xy[1]:.3f}){turned}: "
                                f"{error}") from None
    except BaseException:
        world.close()
        raise
    timings["ik"] = timings.get("ik", 0.0) + time.perf_counter() - start
    return world, replay


def _object_turns(spec: TrialSpec):
    """The trial's turns about its objects (``spec.placement_turns``) where
    ``settings.turn_about_object``, else None (then the skill's turn about
    its goal object, if the skill has one)."""
    return spec.placement_turns if spec.settings.turn_about_object else None


def _candidate_spec(spec: TrialSpec, candidate) -> tuple[TrialSpec, float]:
    """(the spec whose path is that of ``candidate``, the goal object's turn
    in deg, the world's ``skill_turn``): a turn in deg of the skill about its
    goal object, or {name: deg} of its objects, the method's path reproduced
    for them (``PlacementTurns.path``; the teacher's joints, matched to the
    path as placed, are not used)."""
    if not isinstance(candidate, dict):
        return spec, float(candidate)
    t, x = spec.placement_turns.path(candidate)
    return replace(spec, t=t, x=x, q_reference=None), spec.placement_turns.goal_turn_deg(candidate)


def _search_turns(spec: TrialSpec, timings: dict):
    """``evaluation.skill_turn.search_candidates`` over the turns ``spec``
    allows (its objects' candidates where it has ``placement_turns``, else
    the goal object's turns), each planned once (:func:`turned_reasons`);
    adds the "turn" wall seconds to ``timings``. Returns (inside the stops,
    reachable, how many tried) as ``search_candidates`` does."""
    from evaluation.skill_turn import candidate_turns, search_candidates
    from recorder.world.objects import SKILL_TURN_SYMMETRY_DEG

    start = time.perf_counter()
    turns = _object_turns(spec)
    candidates = (turns.candidates() if turns is not None
                  else candidate_turns(SKILL_TURN_SYMMETRY_DEG.get(spec.skill)))
    found = search_candidates(lambda candidate: turned_reasons(*_candidate_spec(spec, candidate)), candidates)
    timings["turn"] = time.perf_counter() - start
    return found


def _describe_search(spec: TrialSpec) -> str:
    from evaluation.skill_turn import describe_object_turns, describe_turns
    from recorder.world.objects import SKILL_TURN_SYMMETRY_DEG

    turns = _object_turns(spec)
    return (describe_object_turns(turns.symmetries()) if turns is not None
            else describe_turns(SKILL_TURN_SYMMETRY_DEG.get(spec.skill)))


class _UnreachableTrial(Exception):
    """A trial no turn of its skill makes replayable: the reason, and the
    turn it was last planned at (deg, or {name: deg} of its objects; NaN
    when no turn was reachable)."""

    def __init__(self, reason: str, turn_deg) -> None:
        super().__init__(reason)
        self.turn_deg = turn_deg


def _turned(spec: TrialSpec, candidate, timings: dict):
    """(world, replay, ``candidate``) of the skill turned by ``candidate``
    (deg about the goal object, or {name: deg} of its objects), or :class:`_UnreachableTrial`."""
    from evaluation.skill_turn import describe_candidate

    turned_spec, goal_turn = _candidate_spec(spec, candidate)
    turned = f" ({describe_candidate(candidate)} turned)" if isinstance(candidate, dict) else None
    try:
        world, replay = _world_and_replay(turned_spec, goal_turn, timings, turned)
    except UnreachableReplay as error:
        raise _UnreachableTrial(str(error), candidate) from None
    return world, replay, candidate


def _planned_world(spec: TrialSpec, timings: dict):
    """(world, replay plan, turn) of the trial: as taught, or turned about
    the goal object (turn in deg) or about its objects (turn {name: deg}) by
    ``evaluation.skill_turn``'s rule where ``settings.turn_about_object``;
    raises :class:`_UnreachableTrial`."""
    settings = spec.settings
    try:
        world, replay = _world_and_replay(spec, 0.0, timings)
    except UnreachableReplay as unreachable:
        if not settings.turn_about_object:
            raise _UnreachableTrial(str(unreachable), 0.0) from None
        inside_stops, reachable, tried = _search_turns(spec, timings)
        chosen = reachable if inside_stops is None else inside_stops  # the rule's step 2
        if chosen is None:
            raise _UnreachableTrial(f"{unreachable}; {_describe_search(spec)} ({tried} turn"
                                    f"{'' if tried == 1 else 's'}): none reachable", np.nan) from None
        return _turned(spec, chosen, timings)
    if settings.turn_about_object and stops_passed(world, replay):
        # Reached as taught only through the soft allowance past a stop the
        # replayed arm stops at: the nearest turn inside the stops, if any
        # (evaluation.skill_turn's rule, step 1); else as taught.
        chosen, _, _ = _search_turns(spec, timings)
        if chosen is not None:
            world.close()
            return _turned(spec, chosen, timings)
    return world, replay, 0.0


def _turn_columns(spec: TrialSpec, turn) -> dict:
    """The row's turn columns: ``skill_turn_deg`` (the goal object's turn,
    the skill frame's), and for a skill of several objects ``{name}_turn_deg``
    of each object (NaN where no turn was reachable)."""
    objects = spec.world_options.get("object_poses") or {}
    if isinstance(turn, dict):
        columns = {f"{name}_turn_deg": float(turn.get(name, 0.0)) for name in objects}
        columns["skill_turn_deg"] = float(turn.get(next(iter(objects)), 0.0)) if objects else 0.0
        return columns
    columns = {"skill_turn_deg": float(turn)}
    if objects and not np.isfinite(turn):
        columns.update({f"{name}_turn_deg": float("nan") for name in objects})
    elif objects:
        columns[f"{next(iter(objects))}_turn_deg"] = float(turn)
    return columns


def _run(spec: TrialSpec) -> TrialResult:
    # Heavy imports here: the module itself stays importable without pybullet.
    from evaluation.tracking_controller import ComputedTorque, execute

    settings = spec.settings
    timings = {}
    try:
        world, replay, turn_deg = _planned_world(spec, timings)
    except _UnreachableTrial as error:
        return TrialResult(_row(spec, reason=str(error), **_turn_columns(spec, error.turn_deg)), {}, timings)
    try:
        position, quaternion = world.object_frame
        plan, t_ik, x_ik, targets, joints = replay.plan, replay.t_ik, replay.x_ik, replay.targets, replay.joint_indices
        planned_end = replay.planned_end
        controller = ComputedTorque(world.client, world.arm, joints, settings.kp, settings.kd)
        release_step = None
        if spec.skill == "place":
            lowest = int(np.argmin(x_ik[:, 2]))
            release_step = plan.skill_start + int(round(t_ik[lowest] / world.time_step))

        def on_step(k: int) -> None:
            if k == release_step:
                world.release_block()

        observe_every = max(1, int(round(1.0 / (settings.observe_hz * world.time_step))))
        bean_every = max(1, int(round(settings.observe_hz / settings.bean_hz)))
        grams_series, bean_t, bean_frames = [], [], []

        def observe():
            state = world.state()
            if len(grams_series) % bean_every == 0:
                bean_t.append(state.t)
                bean_frames.append(world.bean_positions().astype(np.float32))
            grams_series.append((state.grams_in_spoon, state.grams_in_cup))

        log = execute(plan, controller, lambda tau: world.step(joint_torque=tau), world.tool_link,
                      observe=observe, observe_every=observe_every,
                      on_step=on_step if release_step is not None else None)
        timings.update(log.timings)

        start = time.perf_counter()
        final = world.state()
        grams = placement = np.nan
        scoop_pour = {}
        if spec.skill == "scoop":
            grams = float(final.grams_in_spoon)
        elif spec.skill in ("pour", "scoop_pour"):
            grams = float(final.grams_in_cup)
            if spec.skill == "scoop_pour":  # the most the spoon held on the way (30 Hz), what was scooped
                scoop_pour["grams_scooped"] = float(max([g for g, _ in grams_series], default=0.0))
        else:
            placement = float(np.linalg.norm(np.asarray(final.block_position)[:2] - np.asarray(position)[:2]))
        end_error = float(np.linalg.norm(final.tool_pose_base[:3] - planned_end))
        completed = bool(end_error <= settings.max_end_error_m)
        reason = "" if completed else (f"did not finish: the tool ended {end_error * 1000:.0f} mm from its planned "
                                       f"end (> {settings.max_end_error_m * 1000:.0f} mm)")
        observed = np.asarray(grams_series, dtype=float).reshape(-1, 2)
        series = dict(t=log.observed_t, q=log.observed_q, tool_position=log.observed_tool,
                      grams_in_spoon=observed[:, 0], grams_in_cup=observed[:, 1],
                      bean_t=np.asarray(bean_t), bean_frames=bean_frames,
                      bean_positions=np.asarray(world.bean_positions()), planned_path=targets[:, :3],
                      object_frame=np.concatenate([position, quaternion]),
                      goal_xy=np.asarray(spec.goal_xy, dtype=float), skill_start_s=plan.t[plan.skill_start])
        timings["measure"] = time.perf_counter() - start
        row = _row(spec, grams=grams, placement_error_m=placement, tracking_error_m=log.tracking_error_mean_m,
                   tracking_error_max_m=log.tracking_error_max_m, completed=completed, reason=reason,
                   **_turn_columns(spec, turn_deg), **scoop_pour)
        return TrialResult(row, series, timings)
    finally:
        world.close()

