"""The one inverse-kinematics solver: tool poses to joint angles of the 7-DoF
arm, inside its joint limits, on one branch along a trajectory.

Used wherever the arm is placed: the world's start pose at every reset
(``recorder.world``) and every sample of a replayed skill
(``evaluation.trials``). A learned skill is a tool-pose trajectory in the
object frame (§5.2); :func:`place_in_base` expresses it in the base frame.

Decisions (the paper is silent; parameters on :class:`InverseKinematics`):

- **Limits.** The URDF's joint limits, widened by ``limit_margin_rad``
  (:data:`SOFT_LIMIT_MARGIN_RAD`, 4°, by default): pybullet's limits are
  soft, and the teaching world records demonstrations up to ~3.6° past
  joint 7's stop (pouring, ``docs/simulation.md``), so replays must be
  allowed as far. A solution
  strictly inside the URDF limits is always preferred (tiers below).
- **Tiers per sample**, each warm-started from the previous sample's answer
  so the whole trajectory stays on one branch (a later sample's candidate
  that moves a joint more than ``max_joint_step_rad`` is not taken):
  1. pybullet's damped-least-squares IK (``calculateInverseKinematics``),
     repeated with the joints reset to each answer (one call misses by
     centimetres, ``docs/simulation.md``); then, if a joint is in the outer 15 % of its half range,
     the answer is moved back through the Jacobian's null space (the elbow
     swivel, :meth:`InverseKinematics._centre_in_null_space`) and converged
     again; the first of these strictly inside the URDF limits is taken;
  2. damped least squares that pins joints at their limits (the clamping
     loop of Baerlocher & Boulic) with a small null-space pull towards the
     middle of each range, inside the URDF limits;
  3. only then pybullet's answer if it lies inside the soft allowance, and
     last the bounded solver inside the widened limits (from the previous
     answer, then from pybullet's).
  4. for a pose with no branch to keep (a single pose such as the world's
     start pose, or a trajectory's first sample) that pybullet's answer
     reaches past a limit of a joint other than the elbow: the elbow swivel
     is walked both ways from that answer (``SWIVEL_STEPS`` steps of
     ``SWIVEL_STEP_RAD`` along the Jacobian's null space, each converged
     back onto the pose, :meth:`InverseKinematics._swivel_seeds`), and the
     first configuration inside the URDF limits, else inside the soft
     allowance, is taken. Only where everything above failed, so every
     pose solved before is solved as before.
  A sample none of whose reached answers stays within ``max_joint_step_rad``
  of the previous one has no answer on the trajectory's branch: it is
  unreachable, named by the joint pybullet's answer (the branch's own
  continuation) needs past its limit. It used to be taken anyway: the
  learned pour at (0.72, 0.08) then flipped the wrist (joints 5 and 7 by
  2.0 rad) between two samples 20 ms apart, past joint 2's stop
  (``docs/goal-map.md``).
  A reached answer inside the URDF limits always wins over one in the
  allowance: the simulated arm under the replay controller stops at the
  URDF limit (it is pushed past only by the teacher's hand), so a plan
  past it is not followed. Taking pybullet's answer 4° past joint 2's stop
  before trying tier 2 jerked the tool 25 mm off its path while the beans
  left a GMM+GMR pour (9.5 g in the cup instead of 29; ``docs/simulation.md``).
  pybullet's own null-space form (``lowerLimits``, ``upperLimits``,
  ``jointRanges``, ``restPoses``) was tried as a tier and dropped: on the
  learned pour it never converged where these failed, and with the
  previous answer as rest pose it jumped between branches (the poured
  grams halved). Goals whose joints stay in the inner 85 % of every range
  get the joint angles pybullet's iteration always gave them.
- **Reached** means within ``reach_tolerance_m`` (5 mm) and
  ``reach_tolerance_rad`` (3°) inside the widened limits; a smaller miss is
  executed and shows in the tracking error. Joints are never clipped
  silently: an unreachable sample is reported with the joint that blocks it
  and that joint's limit (:meth:`IKResult.describe_unreachable`).
- **Why a null space does not always help.** The iiwa is a
  spherical-revolute-spherical arm: joint 4's angle is fixed by the
  distance between the shoulder (joints 1–3) and the wrist (joints 5–7),
  so by the tool pose alone; the redundant "elbow swivel" moves the other
  joints only. A tool pose that needs the elbow folded past ±120° is out of
  reach whatever the solver (the tool too close to the base; measured
  figures in ``docs/simulation.md``), and its reason says so; a skill's
  start pose there is reached by turning the skill about its goal object
  instead (``evaluation.skill_turn``).
- The solver either owns a private pybullet DIRECT client holding only the
  arm (:class:`InverseKinematics` from a URDF, so a world's physics is never
  touched) or works on a given client's arm (``client=``, ``body=``; the
  world uses this at reset, before any physics runs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet
import pybullet_data
from scipy.spatial.transform import Rotation

from klfd.errors import UserError
from recorder.world.poses import quaternion_error_scalar

#: The bare KUKA iiwa of pybullet_data and its flange link; used when no
#: world URDF (arm + tool) is given.
IIWA_URDF = f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf"
IIWA_FLANGE_LINK = 6

SOFT_LIMIT_MARGIN_RAD = float(np.radians(4.0))
"""rad, allowance past the URDF joint limits that counts as inside them
(pybullet's limits are soft; see the module docstring)."""

_AT_LIMIT_RAD = 1e-6
CENTRING_START = 0.85
CENTRING_STEP_RAD = 0.03
CENTRING_ROUNDS = 2
SWIVEL_STEP_RAD = 0.15
SWIVEL_STEPS = 40
ELBOW_JOINT = 3
"""Index of the iiwa's elbow (joint 4): its angle is fixed by the shoulder–wrist
distance, so by the tool pose; no elbow swivel changes it (module docstring)."""


class UnreachablePose(ValueError):
    """A tool pose the arm cannot take inside its joint limits; the message
    is one line naming the pose, the joint that blocks it and its limit."""


def place_in_base(poses_object: np.ndarray, object_position, object_quaternion) -> np.ndarray:
    """Express tool poses given in an object frame in the robot base frame.

    Parameters
    ----------
    poses_object : ndarray, shape (n, 7)
        [px, py, pz, qx, qy, qz, qw] of the tool in the object frame (metres).
    object_position : array-like, shape (3,)
        Origin of the object frame in the base frame (metres).
    object_quaternion : array-like, shape (4,)
        Orientation of the object frame in the base frame (x, y, z, w).

    Returns
    -------
    ndarray, shape (n, 7)
        The same poses in the base frame, quaternions normalised, x-y-z-w.
    """
    poses_object = np.atleast_2d(np.asarray(poses_object, dtype=float))
    if poses_object.shape[1] != 7:
        raise ValueError(f"place_in_base: expected poses of shape (n, 7), got {poses_object.shape}")
    frame = Rotation.from_quat(np.asarray(object_quaternion, dtype=float))
    position = frame.apply(poses_object[:, :3]) + np.asarray(object_position, dtype=float)
    orientation = (frame * Rotation.from_quat(poses_object[:, 3:])).as_quat()
    return np.hstack([position, orientation])


def orientation_error(quaternion_a: np.ndarray, quaternion_b: np.ndarray) -> np.ndarray:
    """Angle (rad) between orientations, shapes (..., 4) x-y-z-w -> (...)."""
    a = np.asarray(quaternion_a, dtype=float)
    b = np.asarray(quaternion_b, dtype=float)
    dot = np.abs(np.sum(a * b, axis=-1)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


@dataclass(frozen=True, eq=False)
class IKResult:
    """Joint solutions for a pose trajectory.

    Attributes
    ----------
    q : ndarray, shape (n, 7)
        Joint positions (rad), one row per target pose.
    position_error : ndarray, shape (n,)
        Distance (m) between the tool at ``q`` and the target.
    orientation_error : ndarray, shape (n,)
        Angle (rad) between the tool orientation at ``q`` and the target.
    within_limits : ndarray, shape (n,), bool
        ``q`` lies inside the (widened) joint limits.
    reachable : ndarray, shape (n,), bool
        Within limits and within the reach tolerances.
    rounds : ndarray, shape (n,), int
        IK rounds spent on each sample.
    blocking_joint : ndarray, shape (n,), int
        For an unreachable sample, the joint (index) held at a limit whose
        unconstrained value lies farthest past it; -1 otherwise or if none.
    unconstrained_q : ndarray, shape (n, 7)
        pybullet's answer without limits (NaN where the sample was reachable).
    lower, upper : ndarray, shape (7,)
        The limits used (rad); ``urdf_lower``, ``urdf_upper`` the URDF's.
    joint_names : tuple of str
    joint_step : ndarray, shape (n,)
        Largest joint change (rad) from the previous sample's answer (0 for
        the first sample).
    off_branch : ndarray, shape (n,), bool
        Reached inside the limits only by moving a joint more than
        ``max_joint_step_rad`` from the previous answer: the answer left the
        trajectory's branch, so the sample is unreachable.
    max_joint_step_rad : float
    """

    q: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    within_limits: np.ndarray
    reachable: np.ndarray
    rounds: np.ndarray
    blocking_joint: np.ndarray
    unconstrained_q: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    urdf_lower: np.ndarray
    urdf_upper: np.ndarray
    joint_names: tuple
    joint_step: np.ndarray
    off_branch: np.ndarray
    max_joint_step_rad: float

    @property
    def ok(self) -> bool:
        return bool(np.all(self.reachable))

    @property
    def unreachable_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.reachable)

    def blocker(self, index: int) -> str:
        """'lbr_iiwa_joint_4 needs -2.197 rad, past its limit -2.094 rad (-2.164 with the soft allowance)',
        or the miss when no joint is at a limit, for sample ``index``."""
        joint = int(self.blocking_joint[index])
        miss = (f"{self.position_error[index] * 1000:.1f} mm / "
                f"{np.degrees(self.orientation_error[index]):.1f} deg short")
        off_branch = bool(self.off_branch[index])
        if off_branch:
            miss = (f"the nearest answer inside the limits leaves the branch (a joint turns "
                    f"{self.joint_step[index]:.2f} rad in one sample, more than {self.max_joint_step_rad:.2f})")
        if joint < 0 and off_branch:
            return miss
        if joint < 0:
            return f"no joint at a limit, {miss} (beyond the arm's reach)"
        needed = float(self.unconstrained_q[index, joint])
        at_lower = (needed < self.lower[joint] if off_branch else
                    abs(self.q[index, joint] - self.lower[joint]) < abs(self.q[index, joint] - self.upper[joint]))
        limit, urdf = ((self.lower[joint], self.urdf_lower[joint]) if at_lower
                       else (self.upper[joint], self.urdf_upper[joint]))
        allowance = f" ({limit:+.3f} with the soft allowance)" if abs(limit - urdf) > 1e-9 else ""
        need = f"needs {needed:+.3f} rad, past its limit" if np.isfinite(needed) else "is held at its limit"
        elbow = (" (the elbow's angle is set by the tool pose: no elbow swivel reaches it)"
                 if joint == ELBOW_JOINT and len(self.joint_names) == 7 else "")
        return f"{self.joint_names[joint]} {need} {urdf:+.3f} rad{allowance}, {miss}{elbow}"

    def describe_unreachable(self, times=None) -> str:
        """One line: how many samples are unreachable, the first of them
        (index, time if ``times`` (n,) s of all the targets given), its
        blocking joint and limit ('' if none)."""
        bad = self.unreachable_indices
        if bad.size == 0:
            return ""
        first = int(bad[0])
        when = f" (t {float(times[first]):.2f} s)" if times is not None else ""
        total = self.reachable.size if times is None else len(times)
        count = (f"{bad.size} of {total} samples unreachable, first" if self.reachable.size == total
                 else f"the first unreachable of {total} samples is")
        return f"{count} sample {first}{when}: {self.blocker(first)}"


class InverseKinematics:
    """The limit-aware IK of one arm (see the module docstring).

    Parameters
    ----------
    urdf_path : str
        Arm (+ tool) URDF loaded into a private client; the default is the
        bare iiwa of pybullet_data. Ignored when ``client`` and ``body`` are given.
    tool_link : int
        Link index whose URDF frame is the controlled tool frame.
    client, body : int, optional
        Work on this pybullet client's arm instead (its joint states are
        left at the last solution; not disconnected by :meth:`close`).
    converge_tolerance_m : float
        Stop iterating a sample once the tool is this close (metres).
    converge_tolerance_rad : float or None
        Also require the orientation this close (rad); None: position only.
    reach_tolerance_m, reach_tolerance_rad : float
        A sample whose final error exceeds these is unreachable.
    max_rounds : int
        Outer rounds (reset joints, call pybullet IK) per sample and tier.
    inner_iterations : int
        ``maxNumIterations`` of each pybullet call.
    residual_threshold : float or None
        ``residualThreshold`` of each pybullet call (None: a tenth of
        ``converge_tolerance_m``).
    orientation_weight_m : float
        Metres per radian of orientation error in the bounded tier.
    limit_margin_rad : float
        Allowance beyond the URDF limits (default :data:`SOFT_LIMIT_MARGIN_RAD`).
    max_joint_step_rad : float
        Largest joint change from one sample's answer to the next that stays
        on the branch (rad; trajectories are solved at 50 Hz, where the
        learned skills move a joint by at most ~0.16 rad per sample).
    """

    def __init__(
        self,
        urdf_path: str = IIWA_URDF,
        tool_link: int = IIWA_FLANGE_LINK,
        *,
        client: int | None = None,
        body: int | None = None,
        converge_tolerance_m: float = 1e-5,
        converge_tolerance_rad: float | None = None,
        reach_tolerance_m: float = 5e-3,
        reach_tolerance_rad: float = float(np.radians(3.0)),
        max_rounds: int = 20,
        inner_iterations: int = 50,
        residual_threshold: float | None = None,
        orientation_weight_m: float = 0.1,
        limit_margin_rad: float = SOFT_LIMIT_MARGIN_RAD,
        max_joint_step_rad: float = 0.25,
    ) -> None:
        self.tool_link = int(tool_link)
        self.converge_tolerance_m = float(converge_tolerance_m)
        self.converge_tolerance_rad = None if converge_tolerance_rad is None else float(converge_tolerance_rad)
        self.reach_tolerance_m = float(reach_tolerance_m)
        self.reach_tolerance_rad = float(reach_tolerance_rad)
        self.max_rounds = int(max_rounds)
        self.inner_iterations = int(inner_iterations)
        self.residual_threshold = (self.converge_tolerance_m * 0.1 if residual_threshold is None
                                   else float(residual_threshold))
        self.orientation_weight_m = float(orientation_weight_m)
        self.limit_margin_rad = float(limit_margin_rad)
        self.max_joint_step_rad = float(max_joint_step_rad)
        if client is not None and body is not None:
            self._client, self._body, self._owned = int(client), int(body), False
        else:
            self._client, self._owned = pybullet.connect(pybullet.DIRECT), True
            try:
                self._body = pybullet.loadURDF(urdf_path, useFixedBase=True, physicsClientId=self._client)
            except pybullet.error as error:
                pybullet.disconnect(self._client)
                raise UserError(f"inverse kinematics: cannot load URDF {urdf_path}: {error}") from None
        joints = [pybullet.getJointInfo(self._body, j, physicsClientId=self._client) for j in
                  range(pybullet.getNumJoints(self._body, physicsClientId=self._client))]
        movable = [info for info in joints if info[2] != pybullet.JOINT_FIXED]
        self.joint_indices = [info[0] for info in movable]
        self.joint_names = tuple(info[1].decode() for info in movable)
        self.urdf_lower = np.array([info[8] for info in movable])
        self.urdf_upper = np.array([info[9] for info in movable])
        self.lower = self.urdf_lower - self.limit_margin_rad
        self.upper = self.urdf_upper + self.limit_margin_rad
        self._middle = 0.5 * (self.urdf_lower + self.urdf_upper)
        if not 0 <= self.tool_link < len(joints):
            self.close()
            raise UserError(f"inverse kinematics: tool link {tool_link} not in {urdf_path} ({len(joints)} links)")

    # -- pybullet helpers -------------------------------------------------
    def _set(self, q) -> None:
        for index, value in zip(self.joint_indices, q):
            pybullet.resetJointState(self._body, index, float(value), 0.0, physicsClientId=self._client)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics: joint positions (7,) -> tool pose (7,) in the base frame (joints left at q)."""
        self._set(q)
        state = pybullet.getLinkState(self._body, self.tool_link, computeForwardKinematics=True,
                                      physicsClientId=self._client)
        return np.concatenate([state[4], state[5]])

    def _errors(self, q, target) -> tuple[float, float]:
        """Position error (m) and rotation angle (rad) of the tool at ``q`` from ``target`` (joints left at q)."""
        pose = self.tool_pose(q)
        rotation = quaternion_error_scalar(tuple(target[3:]), tuple(pose[3:]))
        return float(np.linalg.norm(pose[:3] - target[:3])), float(np.linalg.norm(rotation))

    def _converged(self, error: float, angle: float) -> bool:
        return error < self.converge_tolerance_m and (
            self.converge_tolerance_rad is None or angle < self.converge_tolerance_rad)

    def _iterate(self, target: np.ndarray, start):
        """Tier 1: repeated pybullet IK from ``start``. Returns (q, error m, angle rad, rounds)."""
        q = np.asarray(start, dtype=float)
        error, angle = self._errors(q, target)
        rounds = 0
        while not self._converged(error, angle) and rounds < self.max_rounds:
            rounds += 1
            q = np.array(pybullet.calculateInverseKinematics(
                self._body, self.tool_link, list(target[:3]), list(target[3:]),
                maxNumIterations=self.inner_iterations, residualThreshold=self.residual_threshold,
                physicsClientId=self._client)[:len(self.joint_indices)])
            error, angle = self._errors(q, target)  # leaves joints at q
        return q, error, angle, rounds

    def _centre_in_null_space(self, q: np.ndarray) -> np.ndarray:
        """Move joints that are in the outer ``1 - CENTRING_START`` of their
        half range back towards the middle, through the Jacobian's null space
        (the tool stays where it is to first order; the elbow swivel of the
        7-DoF arm): a few steps of ``(I - J⁺J)·w·(middle - q)``, each joint
        moving at most ``CENTRING_STEP_RAD`` (the others four times that).
        Returns the new joints (7,)."""
        zeros = [0.0] * len(self.joint_indices)
        half = 0.5 * (self.urdf_upper - self.urdf_lower)
        for _ in range(CENTRING_ROUNDS):
            weight = np.clip((np.abs(q - self._middle) / half - CENTRING_START) / (1.0 - CENTRING_START), 0.0, 1.0)
            if not weight.any():
                break
            linear, angular = pybullet.calculateJacobian(self._body, self.tool_link, [0.0, 0.0, 0.0], list(q),
                                                         zeros, zeros, physicsClientId=self._client)
            jacobian = np.vstack([np.asarray(linear), np.asarray(angular)])
            projector = np.eye(len(q)) - np.linalg.pinv(jacobian, rcond=1e-4) @ jacobian
            step = projector @ (weight * (self._middle - q))
            towards = float(np.max(np.abs(step[weight > 0])))  # the joints being centred move at most the step
            if towards < 1e-6:
                break
            scale = min(1.0, CENTRING_STEP_RAD / towards, 4 * CENTRING_STEP_RAD / float(np.max(np.abs(step))))
            q = q + step * scale
        return q

    def _swivel_seeds(self, q: np.ndarray, target: np.ndarray):
        """Configurations (7,) along the arm's self-motion through ``q`` (a
        configuration that reaches ``target``): from ``q`` both ways along the
        Jacobian's one-dimensional null space (the elbow swivel), steps of
        ``SWIVEL_STEP_RAD``, each converged back onto ``target`` by tier 1;
        yields (q, error m, angle rad, rounds) of each step, nearest first.
        A way stops where a step does not converge back onto the pose (a
        singularity or the end of the self-motion's reach)."""
        zeros = [0.0] * len(self.joint_indices)
        walkers = [[np.asarray(q, dtype=float), None, sign] for sign in (1.0, -1.0)]
        for _ in range(SWIVEL_STEPS):
            walkers = [walker for walker in walkers if walker[0] is not None]
            for walker in walkers:
                here, previous, sign = walker
                linear, angular = pybullet.calculateJacobian(self._body, self.tool_link, [0.0, 0.0, 0.0],
                                                             list(here), zeros, zeros, physicsClientId=self._client)
                null = np.linalg.svd(np.vstack([np.asarray(linear), np.asarray(angular)]))[2][-1]
                if previous is None:
                    null = null * sign
                elif float(null @ previous) < 0.0:  # the null space's sign is arbitrary: keep walking one way
                    null = -null
                candidate = self._iterate(target, here + SWIVEL_STEP_RAD * null)
                walker[0], walker[1] = (candidate[0] if self._reached(*candidate[1:3]) else None), null
                yield candidate

    def _solve_bounded(self, target: np.ndarray, start: np.ndarray, lower: np.ndarray, upper: np.ndarray):
        """Tier 3: damped least squares inside ``lower``..``upper`` from ``start`` (pulled in).

        Each step solves ``J dq = e`` (e = position error and
        ``orientation_weight_m`` × rotation-vector error, J from pybullet) with
        damping; joints the step would push through a limit are pinned there
        and the step is solved again without them, so the free joints make
        up for them. The null space of the free joints' Jacobian pulls each
        free joint towards the middle of its range (0.5 % of the way per step).
        Returns (q, error m, angle rad, steps).
        """
        goal = tuple(float(v) for v in target[3:])
        weight = self.orientation_weight_m
        zeros = [0.0] * len(self.joint_indices)
        q = np.clip(start, lower, upper)
        damping = 1e-3
        error = best = np.inf
        steps = last_gain = 0
        for steps in range(1, 20 * self.max_rounds + 1):
            pose = self.tool_pose(q)
            position_error = target[:3] - pose[:3]
            error = float(np.linalg.norm(position_error))
            rotation_error = np.array(quaternion_error_scalar(goal, tuple(pose[3:])))
            residual = np.concatenate([position_error, weight * rotation_error])
            if error < self.converge_tolerance_m and np.linalg.norm(rotation_error) < 1e-4:
                break
            cost = float(residual @ residual)
            if cost < best * (1.0 - 1e-6):
                best, last_gain = cost, steps
            elif steps - last_gain > 8:  # stalled: at a limit or out of reach
                break
            linear, angular = pybullet.calculateJacobian(self._body, self.tool_link, [0.0, 0.0, 0.0], list(q),
                                                         zeros, zeros, physicsClientId=self._client)
            jacobian = np.vstack([np.asarray(linear), weight * np.asarray(angular)])
            free = np.ones(q.shape[0], dtype=bool)
            for _ in range(q.shape[0]):
                active = jacobian[:, free]
                inverse = active.T @ np.linalg.inv(active @ active.T + damping**2 * np.eye(6))
                pull = 0.005 * (self._middle[free] - q[free])
                step = np.zeros_like(q)
                step[free] = inverse @ residual + pull - inverse @ (active @ pull)
                through = free & ((q + step < lower) | (q + step > upper))
                if not through.any():
                    break
                free &= ~through
                if not free.any():
                    break
            q = np.clip(q + step, lower, upper)
        error, angle = self._errors(q, target)
        return q, error, angle, steps

    def _inside(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
        return bool(np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9))

    def _reached(self, error: float, angle: float) -> bool:
        return error <= self.reach_tolerance_m and angle <= self.reach_tolerance_rad

    def _solve_sample(self, target: np.ndarray, previous: np.ndarray, first: bool, reference: np.ndarray | None = None):
        """The tiers of the module docstring for one target from the previous
        answer; a candidate of a later sample that moves a joint more than
        ``max_joint_step_rad`` from the previous answer left the branch and is
        not taken. ``reference`` (7,) rad, optional: joints known to put the
        tool near this target (a demonstration's recorded joints); the answer
        from them is tried first and taken if it reaches the target inside
        the soft allowance on the branch. Returns (q, error, angle, rounds,
        unconstrained q)."""
        rounds = 0
        best = None

        def good(candidate, lower, upper) -> bool:
            nonlocal best
            q, error, angle = candidate[:3]
            inside = self._inside(q, lower, upper)
            if inside and self._inside(q, self.lower, self.upper) and (
                    best is None
                    or error + self.orientation_weight_m * angle < best[1] + self.orientation_weight_m * best[2]):
                best = candidate
            return (inside and self._reached(error, angle)
                    and (first or float(np.max(np.abs(q - previous))) <= self.max_joint_step_rad))

        if reference is not None:
            recorded = self._iterate(target, np.asarray(reference, dtype=float))
            rounds += recorded[3]
            if good(recorded, self.lower, self.upper):
                return (*recorded[:3], rounds, recorded[0])
        naive = self._iterate(target, previous)
        rounds += naive[3]
        unconstrained = naive[0]
        centred = self._centre_in_null_space(naive[0])
        if centred is not naive[0]:
            candidate = self._iterate(target, centred)
            rounds += candidate[3]
            if self._converged(*candidate[1:3]) and good(candidate, self.urdf_lower, self.urdf_upper):
                return (*candidate[:3], rounds, unconstrained)
        if good(naive, self.urdf_lower, self.urdf_upper):
            return (*naive[:3], rounds, unconstrained)
        tiers = [lambda: self._solve_bounded(target, previous, self.urdf_lower, self.urdf_upper),
                 lambda: (*naive[:3], 0),  # pybullet's answer inside the soft allowance
                 lambda: self._solve_bounded(target, previous, self.lower, self.upper),
                 lambda: self._solve_bounded(target, unconstrained, self.lower, self.upper)]
        limits = [(self.urdf_lower, self.urdf_upper), (self.lower, self.upper), (self.lower, self.upper),
                  (self.lower, self.upper)]
        for tier, (lower, upper) in zip(tiers, limits):
            candidate = tier()
            rounds += candidate[3]
            if good(candidate, lower, upper):
                return (*candidate[:3], rounds, unconstrained)
        elbow_inside = self.lower[ELBOW_JOINT] <= unconstrained[ELBOW_JOINT] <= self.upper[ELBOW_JOINT]
        if first and elbow_inside and self._reached(*naive[1:3]):
            in_allowance = None
            for candidate in self._swivel_seeds(unconstrained, target):
                rounds += candidate[3]
                if good(candidate, self.urdf_lower, self.urdf_upper):
                    return (*candidate[:3], rounds, unconstrained)
                if in_allowance is None and good(candidate, self.lower, self.upper):
                    in_allowance = candidate
            if in_allowance is not None:
                return (*in_allowance[:3], rounds, unconstrained)
        if best is None:
            best = naive
        return (*best[:3], rounds, unconstrained)

    # -- public -----------------------------------------------------------
    def solve(self, poses_base: np.ndarray, q_start: np.ndarray | None = None,
              stop_at_unreachable: bool = False, q_reference: np.ndarray | None = None) -> IKResult:
        """Joint positions for each target pose, warm-started sample to sample.

        Parameters
        ----------
        poses_base : ndarray, shape (n, 7)
            Tool poses in the base frame, [p (m), q x-y-z-w].
        q_start : ndarray, shape (7,), optional
            Warm start of the first sample (default: all zeros).
        stop_at_unreachable : bool
            Stop at the first unreachable sample (a replay cannot run anyway);
            the result then holds the samples up to it.
        q_reference : ndarray, shape (n, 7), optional
            Joints that put the tool at each pose, such as a demonstration's
            recorded joints: each sample is first solved from them, so a
            replay of a demonstration keeps the branch the teacher's arm took
            (docs/goal-map.md).
        """
        poses_base = np.atleast_2d(np.asarray(poses_base, dtype=float))
        n = poses_base.shape[0]
        dof = len(self.joint_indices)
        q_prev = np.zeros(dof) if q_start is None else np.asarray(q_start, dtype=float).copy()
        q_all = np.empty((n, dof))
        unconstrained_all = np.full((n, dof), np.nan)
        position_error = np.empty(n)
        angle_error = np.empty(n)
        inside = np.empty(n, dtype=bool)
        reachable = np.empty(n, dtype=bool)
        rounds = np.empty(n, dtype=int)
        blocking = np.full(n, -1, dtype=int)
        step = np.zeros(n)
        off_branch = np.zeros(n, dtype=bool)
        if q_reference is not None:
            q_reference = np.asarray(q_reference, dtype=float)
            if q_reference.shape != (n, dof) or not np.all(np.isfinite(q_reference)):
                raise ValueError(f"q_reference: expected finite joints of shape {(n, dof)}, got {q_reference.shape}")
        for i, target in enumerate(poses_base):
            q, error, angle, used, unconstrained = self._solve_sample(
                target, q_prev, first=i == 0, reference=None if q_reference is None else q_reference[i])
            q_all[i], position_error[i], angle_error[i], rounds[i] = q, error, angle, used
            step[i] = 0.0 if i == 0 else float(np.max(np.abs(q - q_prev)))
            on_branch = step[i] <= self.max_joint_step_rad + 1e-9
            inside[i] = self._inside(q, self.lower, self.upper)
            reached = inside[i] and self._reached(error, angle)
            reachable[i] = reached and on_branch
            off_branch[i] = reached and not on_branch
            if reachable[i]:
                q_prev = q
                continue
            unconstrained_all[i] = unconstrained
            at_limit = (np.abs(q - self.lower) < _AT_LIMIT_RAD) | (np.abs(q - self.upper) < _AT_LIMIT_RAD)
            past = np.maximum(self.lower - unconstrained, unconstrained - self.upper)
            if off_branch[i]:
                if past.max() > 0:  # the branch's own continuation (pybullet's answer) needs this joint past its limit
                    blocking[i] = int(np.argmax(past))
            elif at_limit.any():
                past = np.where(at_limit, past, -np.inf)
                blocking[i] = int(np.argmax(past))
            if stop_at_unreachable:
                n = i + 1
                q_all, unconstrained_all, position_error, angle_error = (
                    q_all[:n], unconstrained_all[:n], position_error[:n], angle_error[:n])
                inside, reachable, rounds, blocking, step, off_branch = (
                    inside[:n], reachable[:n], rounds[:n], blocking[:n], step[:n], off_branch[:n])
                break
        return IKResult(q_all, position_error, angle_error, inside, reachable, rounds, blocking, unconstrained_all,
                        self.lower.copy(), self.upper.copy(), self.urdf_lower.copy(), self.urdf_upper.copy(),
                        self.joint_names, step, off_branch, self.max_joint_step_rad)

    def solve_pose(self, position, quaternion, seed_q) -> np.ndarray:
        """Joint angles (7,) rad putting the tool at one pose (base frame),
        from ``seed_q`` (7,). Raises :class:`UnreachablePose` (one line: the
        pose, the blocking joint and its limit) if it is out of reach."""
        target = np.concatenate([np.asarray(position, dtype=float), np.asarray(quaternion, dtype=float)])
        result = self.solve(target[None], seed_q)
        if not result.ok:
            raise UnreachablePose(f"tool pose {np.round(target[:3], 3).tolist()} is out of the arm's reach: "
                                  f"{result.blocker(0)}")
        return result.q[0]

    def close(self) -> None:
        if self._owned and self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    def __enter__(self) -> "InverseKinematics":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

