"""The virtual teacher's hand (§5.2: the teacher guides the gravity-compensated
arm kinesthetically): a spring-damper that pulls the tool frame towards the
pose the teacher intends.

Force ``Kp·e + Kd·(v_target - v)`` at the tool frame origin and torque
``Ko·e_rot + Do·(w_target - w)`` (``e_rot`` the rotation vector from the
tool's orientation to the target's), each capped in norm, world frame,
through ``applyExternalForce``/``applyExternalTorque`` for the next physics
step. ``v`` is the velocity of the tool frame origin (the link's centre of
mass velocity corrected by ``w × r``).

The target's own velocity ``v_target``, ``w_target`` is estimated from
successive distinct targets divided by the time between them (a hand that
follows a moving path, whether the targets come every step or held for a
few); it falls to zero once a target has stayed for 1.5 of those intervals
or after a gap of more than 0.25 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as p

from recorder.world.poses import quaternion_error_scalar

ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class HandConfig:
    """The virtual teacher's hand: a capped spring-damper on the tool frame.

    Translation gains as measured under bean load (docs/simulation.md). The
    rotational damping ``do`` must stay below about ``2·I/dt`` for the
    explicit external torque to be stable, where I ≈ 0.0015 kg m² is the
    inertia of the last joint with the spoon: 1.5 N m s/rad made the wrist
    spin up at dt = 1/240 s, 0.3 is near critical damping with ``ko`` = 40
    on that joint (the arm's own damping damps the heavy axes). The force
    has the same kind of bound, ``kd < 2·m/dt`` with m the tool's lightest
    effective mass (the spoon's lever on the last joint, ~0.15 kg): at
    dt = 1/120 s these gains ring (the wrist at ~20 rad/s rms, 40 N at rest;
    ``docs/bean-world-speed.md``, "A physics step of 1/120 s (12-18)")."""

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

    def __init__(self, config: HandConfig, client: int, arm: int, tool_link: int):
        self.config = config
        self.client, self.arm, self.tool_link = client, arm, tool_link
        self.let_go()

    def let_go(self) -> None:
        """No hand on the tool any more."""
        self.target = None
        self.wrench = (0.0,) * 6
        self._track = None  # (p, q, time set, v, w, interval)

    def pull(self, hand_target, now: float) -> None:
        """Apply the hand's wrench towards ``hand_target`` = (position (3,),
        quaternion (4,)) base frame, at simulation time ``now`` (s)."""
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
        ls = p.getLinkState(self.arm, self.tool_link, computeLinkVelocity=1, computeForwardKinematics=1,
                            physicsClientId=self.client)
        com, pos, orn, vcom, w = ls[0], ls[4], ls[5], ls[6], ls[7]
        rx, ry, rz = pos[0] - com[0], pos[1] - com[1], pos[2] - com[2]
        v = (vcom[0] + w[1] * rz - w[2] * ry, vcom[1] + w[2] * rx - w[0] * rz, vcom[2] + w[0] * ry - w[1] * rx)
        kp, kd, ko, do = h.kp, h.kd, h.ko, h.do
        f = [kp * (pt[0] - pos[0]) + kd * (vt[0] - v[0]), kp * (pt[1] - pos[1]) + kd * (vt[1] - v[1]),
             kp * (pt[2] - pos[2]) + kd * (vt[2] - v[2])]
        e = quaternion_error_scalar(qt, orn)
        t = [ko * e[0] + do * (wt[0] - w[0]), ko * e[1] + do * (wt[1] - w[1]), ko * e[2] + do * (wt[2] - w[2])]
        fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if fn > h.max_force:
            f = [x * (h.max_force / fn) for x in f]
        tn = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        if tn > h.max_torque:
            t = [x * (h.max_torque / tn) for x in t]
        p.applyExternalForce(self.arm, self.tool_link, f, pos, p.WORLD_FRAME, physicsClientId=self.client)
        p.applyExternalTorque(self.arm, self.tool_link, t, p.WORLD_FRAME, physicsClientId=self.client)
        self.wrench = (*f, *t)
