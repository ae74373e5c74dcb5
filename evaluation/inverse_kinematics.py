"""Tool-pose trajectories to joint targets: frame placement and iterative IK.

A learned skill is a tool-pose trajectory in the object frame (§5.2: states
are end-effector positions and x-y-z-w quaternions relative to the goal
object). To execute it at a goal location, :func:`place_in_base` expresses
it in the robot base frame, and :class:`InverseKinematics` turns every sample
into joint positions of the 7-DoF arm.

Decisions (the paper is silent; parameters on :class:`InverseKinematics`):

- pybullet's ``calculateInverseKinematics`` misses by centimetres in one call
  (``docs/simulation.md``). Each sample is solved by repeating it, joints reset to
  the previous answer each round, until the tool position is within
  ``converge_tolerance_m`` (1e-5 m) or ``max_rounds`` rounds have run. Each
  sample is warm-started from the previous sample's solution, so the arm
  stays on one branch along the trajectory.
- pybullet's IK knows no joint limits in this form, and along a trajectory
  the 7-DoF arm's free (null-space) motion can drift into a limit. A
  solution outside the URDF limits is therefore re-solved by damped least
  squares that pins joints at their limits (residual = position error and
  ``orientation_weight_m`` × rotation-vector error, Jacobian from pybullet),
  warm-started from the previous sample (then from pybullet's answer pulled
  inside). If the tool then misses by more than ``reach_tolerance_m``
  (5 mm) or ``reach_tolerance_rad`` (3°), the sample is *unreachable* and
  reported with its index and error; a smaller miss is executed and shows in
  the tracking error, which is measured against the target. Joints are
  never silently clipped.
- IK runs in its own pybullet DIRECT client holding only the arm, so a
  world's physics state is never touched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet
import pybullet_data
from scipy.spatial.transform import Rotation

from klfd.errors import UserError

#: The bare KUKA iiwa of pybullet_data and its flange link; used when no
#: world URDF (arm + tool) is given.
IIWA_URDF = f"{pybullet_data.getDataPath()}/kuka_iiwa/model.urdf"
IIWA_FLANGE_LINK = 6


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
        ``q`` lies inside the URDF joint limits.
    reachable : ndarray, shape (n,), bool
        Within limits and within the reach tolerances.
    rounds : ndarray, shape (n,), int
        IK rounds spent on each sample.
    """

    q: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    within_limits: np.ndarray
    reachable: np.ndarray
    rounds: np.ndarray

    @property
    def ok(self) -> bool:
        return bool(np.all(self.reachable))

    @property
    def unreachable_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.reachable)

    def describe_unreachable(self, limit: int = 3) -> str:
        """One line naming the first unreachable samples and their errors ('' if none)."""
        bad = self.unreachable_indices
        if bad.size == 0:
            return ""
        parts = []
        for index in bad[:limit]:
            why = "outside joint limits" if not self.within_limits[index] else "missed"
            parts.append(
                f"sample {index}: {why}, position error {self.position_error[index] * 1000:.1f} mm, "
                f"orientation error {np.degrees(self.orientation_error[index]):.1f} deg"
            )
        more = f" (+{bad.size - limit} more)" if bad.size > limit else ""
        return f"{bad.size} of {self.reachable.size} samples unreachable: " + "; ".join(parts) + more


class InverseKinematics:
    """Iterative IK of one arm in a private pybullet client.

    Parameters
    ----------
    urdf_path : str
        Arm (+ tool) URDF; the default is the bare iiwa of pybullet_data.
    tool_link : int
        Link index whose URDF frame is the controlled tool frame.
    converge_tolerance_m : float
        Stop iterating a sample once the tool is this close (metres).
    reach_tolerance_m, reach_tolerance_rad : float
        A sample whose final error exceeds these is unreachable.
    max_rounds : int
        Outer rounds (reset joints, call pybullet IK) per sample.
    inner_iterations : int
        ``maxNumIterations`` of each pybullet call.
    orientation_weight_m : float
        Metres per radian of orientation error in the bounded fallback.
    limit_margin_rad : float
        Allowance beyond the URDF limits (default 0: the limits as written).
        pybullet's joint limits are soft: a demonstration pushed against a
        stop can be recorded a few degrees past it.
    """

    def __init__(
        self,
        urdf_path: str = IIWA_URDF,
        tool_link: int = IIWA_FLANGE_LINK,
        *,
        converge_tolerance_m: float = 1e-5,
        reach_tolerance_m: float = 5e-3,
        reach_tolerance_rad: float = np.radians(3.0),
        max_rounds: int = 20,
        inner_iterations: int = 50,
        orientation_weight_m: float = 0.1,
        limit_margin_rad: float = 0.0,
    ) -> None:
        self.tool_link = int(tool_link)
        self.converge_tolerance_m = float(converge_tolerance_m)
        self.reach_tolerance_m = float(reach_tolerance_m)
        self.reach_tolerance_rad = float(reach_tolerance_rad)
        self.max_rounds = int(max_rounds)
        self.inner_iterations = int(inner_iterations)
        self.orientation_weight_m = float(orientation_weight_m)
        self._client = pybullet.connect(pybullet.DIRECT)
        try:
            self._body = pybullet.loadURDF(urdf_path, useFixedBase=True, physicsClientId=self._client)
        except pybullet.error as error:
            pybullet.disconnect(self._client)
            raise UserError(f"inverse kinematics: cannot load URDF {urdf_path}: {error}") from None
        joints = [pybullet.getJointInfo(self._body, j, physicsClientId=self._client) for j in
                  range(pybullet.getNumJoints(self._body, physicsClientId=self._client))]
        movable = [info for info in joints if info[2] != pybullet.JOINT_FIXED]
        self.joint_indices = [info[0] for info in movable]
        self.limit_margin_rad = float(limit_margin_rad)
        self.lower = np.array([info[8] for info in movable]) - self.limit_margin_rad
        self.upper = np.array([info[9] for info in movable]) + self.limit_margin_rad
        if not 0 <= self.tool_link < len(joints):
            self.close()
            raise UserError(f"inverse kinematics: tool link {tool_link} not in {urdf_path} ({len(joints)} links)")

    # -- pybullet helpers -------------------------------------------------
    def _set(self, q: np.ndarray) -> None:
        for index, value in zip(self.joint_indices, q):
            pybullet.resetJointState(self._body, index, float(value), physicsClientId=self._client)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics: joint positions (7,) -> tool pose (7,) in the base frame."""
        self._set(q)
        state = pybullet.getLinkState(self._body, self.tool_link, computeForwardKinematics=True,
                                      physicsClientId=self._client)
        return np.concatenate([state[4], state[5]])

    def _ik_call(self, position, quaternion) -> np.ndarray:
        return np.array(pybullet.calculateInverseKinematics(
            self._body, self.tool_link, position, quaternion, maxNumIterations=self.inner_iterations,
            residualThreshold=self.converge_tolerance_m * 0.1, physicsClientId=self._client))

    def _solve_one(self, target: np.ndarray, start: np.ndarray):
        q = start
        error = np.inf
        rounds = 0
        self._set(q)
        for rounds in range(1, self.max_rounds + 1):
            q = self._ik_call(target[:3], target[3:])
            error = float(np.linalg.norm(self.tool_pose(q)[:3] - target[:3]))  # leaves joints at q
            if error < self.converge_tolerance_m:
                break
        return q, error, rounds

    def _solve_bounded(self, target: np.ndarray, start: np.ndarray):
        """Damped least squares inside the joint limits, from ``start`` (clipped in).

        Each step solves ``J dq = e`` (e = position error and
        ``orientation_weight_m`` × rotation-vector error) with damping
        ``damping_m``; joints the step would push through a limit are pinned
        there and the step is solved again without them (the clamping loop
        of Baerlocher & Boulic), so the free joints make up for them.
        """
        goal_rotation = Rotation.from_quat(target[3:])
        weight = self.orientation_weight_m
        zeros = [0.0] * len(self.joint_indices)
        q = np.clip(start, self.lower, self.upper)
        damping = 1e-3
        error = best = np.inf
        steps = last_gain = 0
        for steps in range(1, 20 * self.max_rounds + 1):
            pose = self.tool_pose(q)
            position_error = target[:3] - pose[:3]
            error = float(np.linalg.norm(position_error))
            rotation_error = (goal_rotation * Rotation.from_quat(pose[3:]).inv()).as_rotvec()
            residual = np.concatenate([position_error, weight * rotation_error])
            if error < self.converge_tolerance_m and np.linalg.norm(rotation_error) < 1e-4:
                break
            cost = float(residual @ residual)
            if cost < best * (1.0 - 1e-6):
                best, last_gain = cost, steps
            elif steps - last_gain > 20:  # stalled: at a limit or out of reach
                break
            linear, angular = pybullet.calculateJacobian(self._body, self.tool_link, [0.0, 0.0, 0.0], list(q),
                                                         zeros, zeros, physicsClientId=self._client)
            jacobian = np.vstack([np.asarray(linear), weight * np.asarray(angular)])
            free = np.ones(q.shape[0], dtype=bool)
            for _ in range(q.shape[0]):
                active = jacobian[:, free]
                step = np.zeros_like(q)
                step[free] = active.T @ np.linalg.solve(active @ active.T + damping**2 * np.eye(6), residual)
                through = free & ((q + step < self.lower) | (q + step > self.upper))
                if not through.any():
                    break
                free &= ~through
                if not free.any():
                    break
            q = np.clip(q + step, self.lower, self.upper)
        return q, error, steps

    def _inside(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9))

    # -- public -----------------------------------------------------------
    def solve(self, poses_base: np.ndarray, q_start: np.ndarray | None = None) -> IKResult:
        """Joint positions for each target pose, warm-started sample to sample.

        Parameters
        ----------
        poses_base : ndarray, shape (n, 7)
            Tool poses in the base frame, [p (m), q x-y-z-w].
        q_start : ndarray, shape (7,), optional
            Warm start of the first sample (default: all zeros).
        """
        poses_base = np.atleast_2d(np.asarray(poses_base, dtype=float))
        n = poses_base.shape[0]
        dof = len(self.joint_indices)
        q_prev = np.zeros(dof) if q_start is None else np.asarray(q_start, dtype=float).copy()
        q_all = np.empty((n, dof))
        position_error = np.empty(n)
        angle_error = np.empty(n)
        inside = np.empty(n, dtype=bool)
        rounds = np.empty(n, dtype=int)
        for i, target in enumerate(poses_base):
            q, error, used = self._solve_one(target, q_prev)
            if not self._inside(q):
                best = None
                for start in (q_prev, q):  # the previous sample, then pybullet's answer pulled inside
                    candidate = self._solve_bounded(target, start)
                    used += candidate[2]
                    if best is None or candidate[1] < best[1]:
                        best = candidate
                    if best[1] <= self.reach_tolerance_m:
                        break
                q, error = best[0], best[1]
            q_all[i] = q
            position_error[i] = error
            angle_error[i] = orientation_error(self.tool_pose(q)[3:], target[3:])
            inside[i] = self._inside(q)
            rounds[i] = used
            if inside[i]:
                q_prev = q
        reachable = inside & (position_error <= self.reach_tolerance_m) & (angle_error <= self.reach_tolerance_rad)
        return IKResult(q_all, position_error, angle_error, inside, reachable, rounds)

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    def __enter__(self) -> "InverseKinematics":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
