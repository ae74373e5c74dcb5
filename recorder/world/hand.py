"""The virtual teacher's hand (§5.2: the teacher guides the gravity-compensated
arm kinesthetically): a spring-damper that pulls the tool frame towards the
pose the teacher intends.

The spring-damper, stacked as a wrench ``W`` = [force; torque] (6,) at the
tool frame origin, world frame: ``W = K·e + D·(v_target - v)`` with
``K = diag(Kp, Kp, Kp, Ko, Ko, Ko)``, ``D = diag(Kd, Kd, Kd, Do, Do, Do)``,
``e`` = [position error; rotation vector from the tool's orientation to the
target's] and ``v`` = [velocity of the tool frame origin (the link's centre
of mass velocity corrected by ``w × r``); angular velocity ``w``].

It is evaluated at the end of the physics step it acts over (backward
Euler), so it is stable whatever the step ``h``: with the arm's task-space
mobility ``A = J·M⁻¹·Jᵀ`` (6, 6) (``J`` the tool frame's Jacobian (6, 7),
``M`` the joint mass matrix (7, 7), both of the arm with its tool), the tool
velocity after the step is ``v + h·A·W``, and

    (I + h·(h·K + D)·A) · W = K·e + (h·K + D)·(v_target - v).

Applied as given (explicit), the wrist's light axis (the spoon's lever on
the last joint, about 0.15 kg at the tool) made the hand ring at 1/120 s;
the explicit law needs ``Kd·h/m`` and ``Do·h/I`` well below 2. Force and
torque are each capped in norm after the solve and applied through
``applyExternalForce``/``applyExternalTorque`` for the next physics step
(``docs/bean-world-speed.md``, "A physics step of 1/120 s").

The target's own velocity ``v_target``, ``w_target`` is estimated from
successive distinct targets divided by the time between them (a hand that
follows a moving path, whether the targets come every step or held for a
few); it falls to zero once a target has stayed for 1.5 of those intervals
or after a gap of more than 0.25 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from recorder.world.poses import quaternion_error_scalar

ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class HandConfig:
    """The virtual teacher's hand: a capped spring-damper on the tool frame.

    Translation gains as measured under bean load (docs/simulation.md). The
    rotational damping ``do`` = 0.3 is near critical damping with ``ko`` = 40
    on the last joint (I ≈ 0.0015 kg m² with the spoon; the arm's own
    damping damps the heavy axes). The hand's law is implicit in the step
    (``VirtualHand``), so these hold for any physics step."""

    kp: float = 1000.0  # N/m
    kd: float = 60.0  # N s/m
    ko: float = 40.0  # N m/rad
    do: float = 0.3  # N m s/rad
    max_force: float = 60.0  # N
    max_torque: float = 6.0  # N m


class VirtualHand:
    """The hand holding the tool link ``tool_link`` of body ``arm``.

    ``target``: ((3,), (4,)) tuples of the last target or None;
    ``wrench``: (6,) tuple [force N, torque N m] last applied (world frame).
    """

    def __init__(self, config: HandConfig, client: int, arm: int, tool_link: int, joints, time_step: float):
        """joints: the arm's movable joint indices (the mass matrix's order);
        time_step: s, the physics step each pull acts over."""
        self.config = config
        self.client, self.arm, self.tool_link = client, arm, tool_link
        self.joints, self.time_step = list(joints), float(time_step)
        h = self.time_step
        self._stiffness = np.array([config.kp] * 3 + [config.ko] * 3)
        self._damping = np.array([config.kd] * 3 + [config.do] * 3)
        self._velocity_gain = h * self._stiffness + self._damping  # h·K + D, diagonal (6,)
        self._zero = [0.0] * len(self.joints)
        self.let_go()

    def let_go(self) -> None:
        """No hand on the tool any more."""
        self.target = None
        self.wrench = (0.0,) * 6
        self._track = None  # (p, q, time set, v, w, interval)

    def pull(self, hand_target, now: float, q=None) -> None:
        """Apply the hand's wrench towards ``hand_target`` = (position (3,),
        quaternion (4,)) base frame, at simulation time ``now`` (s), for the
        next physics step. q: the arm's joint angles now (rad, ``joints``
        order), read from the arm when None."""
        pt = tuple(map(float, hand_target[0]))
        qt = tuple(map(float, hand_target[1]))
        track = self._track
        if track is None:
            track = (pt, qt, now, ZERO3, ZERO3, 0.0)
        elif pt != track[0] or qt != track[1]:
            dt = now - track[2]
            if 0.0 < dt <= 0.25:
                vt = tuple((a - b) / dt for a, b in zip(pt, track[0]))
                wt = tuple(e / dt for e in quaternion_error_scalar(qt, track[1]))
            else:
                vt = wt = ZERO3
            track = (pt, qt, now, vt, wt, dt)
        elif now - track[2] > 1.5 * track[5] + 1e-9 and (track[3] != ZERO3 or track[4] != ZERO3):
            track = (pt, qt, track[2], ZERO3, ZERO3, track[5])
        self._track = track
        self.target = (pt, qt)
        vt, wt = track[3], track[4]
        h = self.config
        c = self.client
        if q is None:
            q = [s[0] for s in p.getJointStates(self.arm, self.joints, physicsClientId=c)]
        q = list(q)
        ls = p.getLinkState(self.arm, self.tool_link, computeLinkVelocity=1, computeForwardKinematics=1,
                            physicsClientId=c)
        com, com_orn, pos, orn, vcom, w = ls[0], ls[1], ls[4], ls[5], ls[6], ls[7]
        rx, ry, rz = pos[0] - com[0], pos[1] - com[1], pos[2] - com[2]
        v = (vcom[0] + w[1] * rz - w[2] * ry, vcom[1] + w[2] * rx - w[0] * rz, vcom[2] + w[0] * ry - w[1] * rx)
        e = quaternion_error_scalar(qt, orn)
        error = np.array([pt[0] - pos[0], pt[1] - pos[1], pt[2] - pos[2], *e])
        velocity_error = np.array([*vt, *wt]) - np.array([*v, *w])
        # the tool frame origin in the link's centre-of-mass frame (calculateJacobian's localPosition)
        local = p.multiplyTransforms((0.0, 0.0, 0.0), p.invertTransform(com, com_orn)[1], (rx, ry, rz),
                                     (0.0, 0.0, 0.0, 1.0))[0]
        linear, angular = p.calculateJacobian(self.arm, self.tool_link, local, q, self._zero, self._zero,
                                              physicsClientId=c)
        jacobian = np.vstack([linear, angular])  # (6, 7) world frame
        mass = np.asarray(p.calculateMassMatrix(self.arm, q, physicsClientId=c))
        mobility = jacobian @ np.linalg.solve(mass, jacobian.T)  # A = J M⁻¹ Jᵀ (6, 6)
        system = np.eye(6) + self.time_step * self._velocity_gain[:, None] * mobility
        wrench = np.linalg.solve(system, self._stiffness * error + self._velocity_gain * velocity_error)
        f, t = wrench[:3].tolist(), wrench[3:].tolist()
        fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if fn > h.max_force:
            f = [x * (h.max_force / fn) for x in f]
        tn = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        if tn > h.max_torque:
            t = [x * (h.max_torque / tn) for x in t]
        p.applyExternalForce(self.arm, self.tool_link, f, pos, p.WORLD_FRAME, physicsClientId=c)
        p.applyExternalTorque(self.arm, self.tool_link, t, p.WORLD_FRAME, physicsClientId=c)
        self.wrench = (*f, *t)
