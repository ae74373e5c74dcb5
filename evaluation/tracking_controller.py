"""Joint-space plans and a computed-torque controller that tracks them.

The paper leaves the controller open (§4.3: "a controller is needed to follow
this trajectory"). Here a skill's IK solutions become a joint plan and the arm
follows it under torque control:

- :class:`JointPlan`: a cubic spline through the IK solutions (C², end
  velocities = the first and last finite differences, so a skill that
  starts or ends moving is not forced to stop within one sample), preceded
  by an *approach*, a quintic from the arm's current joints at rest to the
  skill's first sample with the skill's velocity and acceleration there, and
  followed by a *brake*, a quintic from the skill's last state to rest
  (travelling on by half the last velocity times ``brake_s``), and a *hold*
  so the beans settle before they are counted. Approach duration =
  max(``approach_min_s``, largest joint change / ``approach_speed_rad_s``).
- :class:`ComputedTorque`: τ = ID(q, q̇, q̈_ref + Kp (q_ref − q) + Kd (q̇_ref − q̇))
  with pybullet's inverse dynamics of the arm in the world's own client
  (tool mass included, bean load not). Kp 400, Kd 40 tracked to ~0.01 mm in
  free space (``docs/simulation.md``); joint friction motors must be off (the world's
  replay mode), since unmodelled friction cost 15–19 mm.
- :func:`execute`: steps the world once per physics step with the torque and
  measures the tracking error, the tool position's distance (m) from the
  planned tool position, over the skill part (not the approach or the hold).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pybullet
from scipy.interpolate import CubicSpline

from klfd.quintic import evaluate_quintic, quintic_coefficients


def _quintic(q0, v0, a0, q1, v1, a1, duration: float, time_step: float):
    """One joint-space quintic sampled at steps 0..n-1 of ``time_step``: (q, qd, qdd), each (n, 7)."""
    coefficients = quintic_coefficients(*(np.atleast_2d(v) for v in (q0, v0, a0, q1, v1, a1)), [duration])
    n = int(np.ceil(duration / time_step))
    return evaluate_quintic(coefficients, np.zeros(n, dtype=np.intp), np.arange(n) * time_step)


@dataclass(frozen=True, eq=False)
class JointPlan:
    """Reference joint motion sampled at every physics step.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Seconds from the start of the approach, one per physics step.
    q, qd, qdd : ndarray, shape (m, 7)
        Reference joint positions (rad), velocities (rad/s), accelerations (rad/s²).
    tool_position : ndarray, shape (m, 3)
        Planned tool position in the base frame (m); NaN outside the skill part.
    skill_start, skill_stop : int
        Steps [skill_start, skill_stop) follow the skill; before is the
        approach, after are the brake and the hold.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tool_position: np.ndarray
    skill_start: int
    skill_stop: int

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def skill_duration(self) -> float:
        return float((self.skill_stop - self.skill_start) * (self.t[1] - self.t[0])) if self.n_steps > 1 else 0.0


def plan_joint_motion(
    t: np.ndarray,
    q: np.ndarray,
    tool_positions: np.ndarray,
    time_step: float,
    *,
    q_current: np.ndarray | None = None,
    approach_speed_rad_s: float = 0.6,
    approach_min_s: float = 0.5,
    brake_s: float = 0.3,
    hold_s: float = 0.5,
) -> JointPlan:
    """Build the approach + skill + brake + hold plan at the physics rate.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times of the IK solutions (s, increasing).
    q : ndarray, shape (n, 7)
        IK solutions (rad).
    tool_positions : ndarray, shape (n, 3)
        Target tool positions at those samples (m, base frame).
    time_step : float
        Physics step (s).
    q_current : ndarray, shape (7,), optional
        The arm's joints now; None means no approach (start at q[0]).
    """
    t = np.asarray(t, dtype=float) - float(t[0])
    q = np.asarray(q, dtype=float)
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("plan_joint_motion: need at least two samples with increasing times")
    v_start = (q[1] - q[0]) / (t[1] - t[0])
    v_end = (q[-1] - q[-2]) / (t[-1] - t[-2])
    spline = CubicSpline(t, q, bc_type=((1, v_start), (1, v_end)), axis=0)
    skill_t = np.arange(0.0, t[-1], time_step)
    parts = [(spline(skill_t), spline(skill_t, 1), spline(skill_t, 2))]
    tool = [np.column_stack([np.interp(skill_t, t, tool_positions[:, k]) for k in range(3)])]
    a_start, a_end = spline(0.0, 2), spline(t[-1], 2)

    n_approach = 0
    if q_current is not None:
        duration = max(approach_min_s, float(np.max(np.abs(q[0] - q_current))) / approach_speed_rad_s)
        parts.insert(0, _quintic(q_current, 0.0 * v_start, 0.0 * v_start, q[0], v_start, a_start, duration, time_step))
        n_approach = parts[0][0].shape[0]
        tool.insert(0, np.full((n_approach, 3), np.nan))
    stop = q[-1] + 0.5 * brake_s * v_end
    parts.append(_quintic(q[-1], v_end, a_end, stop, 0.0 * v_end, 0.0 * v_end, brake_s, time_step))
    n_hold = int(np.ceil(hold_s / time_step)) + 1
    parts.append((np.repeat(stop[None], n_hold, axis=0), np.zeros((n_hold, q.shape[1])),
                  np.zeros((n_hold, q.shape[1]))))
    tool.append(np.full((parts[-2][0].shape[0] + n_hold, 3), np.nan))
    all_q = np.vstack([part[0] for part in parts])
    return JointPlan(
        t=np.arange(all_q.shape[0]) * time_step,
        q=all_q,
        qd=np.vstack([part[1] for part in parts]),
        qdd=np.vstack([part[2] for part in parts]),
        tool_position=np.vstack(tool),
        skill_start=n_approach,
        skill_stop=n_approach + skill_t.shape[0],
    )


class ComputedTorque:
    """Computed-torque control of a pybullet arm.

    Parameters
    ----------
    client, body : int
        pybullet client and body id of the arm (the world's own).
    joint_indices : list[int]
        The 7 movable joints, in order.
    kp, kd : float
        Gains on position (1/s²) and velocity (1/s) errors.
    """

    def __init__(self, client: int, body: int, joint_indices, kp: float = 400.0, kd: float = 40.0) -> None:
        self.client = client
        self.body = body
        self.joint_indices = list(joint_indices)
        self.kp = float(kp)
        self.kd = float(kd)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = pybullet.getJointStates(self.body, self.joint_indices, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def torque(self, q, qd, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        """Joint torques (N·m), shape (7,)."""
        command = qdd_ref + self.kp * (q_ref - q) + self.kd * (qd_ref - qd)
        return np.array(pybullet.calculateInverseDynamics(
            self.body, q.tolist(), qd.tolist(), command.tolist(), physicsClientId=self.client))


@dataclass
class ExecutionLog:
    """What one execution of a plan measured.

    Attributes
    ----------
    tracking_error_mean_m, tracking_error_max_m : float
        Tool position error (m) over the skill part.
    observed_t : ndarray, shape (k,)
        Times (s) of the observations below (every ``observe_every`` steps).
    observed_q : ndarray, shape (k, 7)
        Joint positions (rad) at those times.
    observed_tool : ndarray, shape (k, 3)
        Tool positions (m, base frame) at those times.
    timings : dict
        Wall seconds spent in "physics" (world steps) and "control".
    """

    tracking_error_mean_m: float
    tracking_error_max_m: float
    observed_t: np.ndarray
    observed_q: np.ndarray
    observed_tool: np.ndarray
    timings: dict = field(default_factory=dict)


def execute(
    plan: JointPlan,
    controller: ComputedTorque,
    step: Callable[[np.ndarray], None],
    tool_link: int,
    *,
    observe: Callable[[], None] | None = None,
    observe_every: int = 10,
    on_step: Callable[[int], None] | None = None,
) -> ExecutionLog:
    """Track ``plan`` with ``controller``, calling ``step(torque)`` once per physics step.

    ``observe()`` (optional) runs before every ``observe_every``-th step and
    the last, when joints and tool are recorded; ``on_step(k)`` (optional)
    runs after step ``k`` (e.g. to release a block).
    """
    client, body = controller.client, controller.body
    errors = []
    obs_t, obs_q, obs_tool = [], [], []
    physics = control = 0.0
    for k in range(plan.n_steps):
        start = time.perf_counter()
        q, qd = controller.joint_state()
        observing = k % observe_every == 0 or k == plan.n_steps - 1
        tool = None
        if observing or plan.skill_start <= k < plan.skill_stop:
            tool = np.asarray(pybullet.getLinkState(body, tool_link, computeForwardKinematics=True,
                                                    physicsClientId=client)[4])
        if observing:
            obs_t.append(plan.t[k])
            obs_q.append(q)
            obs_tool.append(tool)
            if observe is not None:
                observe()
        if plan.skill_start <= k < plan.skill_stop:
            errors.append(float(np.linalg.norm(tool - plan.tool_position[k])))
        tau = controller.torque(q, qd, plan.q[k], plan.qd[k], plan.qdd[k])
        middle = time.perf_counter()
        step(tau)
        if on_step is not None:
            on_step(k)
        physics += time.perf_counter() - middle
        control += middle - start
    errors = np.asarray(errors) if errors else np.array([np.nan])
    return ExecutionLog(
        tracking_error_mean_m=float(np.mean(errors)),
        tracking_error_max_m=float(np.max(errors)),
        observed_t=np.asarray(obs_t),
        observed_q=np.asarray(obs_q),
        observed_tool=np.asarray(obs_tool),
        timings={"physics": physics, "control": control},
    )
