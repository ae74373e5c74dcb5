"""What the virtual teacher intends to show for each skill (§5.2.1), in the
object frame: a sequence of tool poses (waypoints) with nominal timing.

A waypoint is the tool frame pose (``recorder.world.assets``: origin at the scoop
floor's centre or the block's centre) as position (m) and Euler angles
(rad) about the object frame's axes, applied to the skill's reference
orientation: ``R = Rz(yaw)·Ry(pitch)·Rx(roll)·R_ref`` (``REFERENCE_EULER``:
level scoop pointing away from the robot, so ``pitch`` > 0 tips the scoop's
front down and ``roll`` > 0 turns its opening towards -y; block holder
pointing down).
``duration`` is the nominal time (s) to reach it from the previous waypoint,
``dwell`` a nominal stop there (s) even in trajectory mode, ``event`` an
action done after arriving (``"release"`` lets go of the block).

``key`` marks the waypoints a teacher shows as keyframes in keyframe mode
(every waypoint is passed in trajectory mode). ``hybrid_segments = ((i, j), ...)``:
in hybrid mode waypoints ``i..j`` are shown as one trajectory segment
(the dip of the scoop, the tipping of the pour, the last approach of the
placement), the other key waypoints as keyframes.

``PLANS`` hold one-object skills, every waypoint in the object frame.
``FRAMED_PLANS`` hold skills of several objects (``recorder.world.skills.SKILL_OBJECTS``):
each waypoint names its ``frame`` (an object's, or ``"base"``, the robot
base), so one demonstration works on each object in that object's frame.

The first waypoint is the demonstration's start pose: the teacher moves
there from the world's rest pose before marking the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

D = math.radians


@dataclass(frozen=True)
class Waypoint:
    name: str
    position: tuple[float, float, float]
    pitch: float = 0.0
    roll: float = 0.0
    yaw: float = 0.0
    duration: float = 1.0
    dwell: float = 0.0
    key: bool = True
    event: str | None = None
    frame: str = "object"


@dataclass(frozen=True)
class SkillPlan:
    skill: str
    waypoints: tuple[Waypoint, ...]
    hybrid_segments: tuple[tuple[int, int], ...]
    default_mode: str


REFERENCE_EULER = {
    "scoop": (0.0, 0.0, 0.0),
    "pour": (0.0, 0.0, 0.0),
    "place": (0.0, math.pi, 0.0),
    "scoop_pour": (0.0, 0.0, 0.0),
}
"""Euler angles (roll, pitch, yaw) rad of the tool in the object frame that
waypoint angles are relative to (the block holder points down with tool x
towards the robot, see ``recorder.world.world.REST_POSE_OBJECT``)."""

SCOOP = SkillPlan(
    "scoop",
    (
        Waypoint("start", (-0.03, 0.0, 0.14), pitch=D(5), duration=1.0),
        Waypoint("above_back", (-0.045, 0.0, 0.08), pitch=D(40), duration=1.0),
        Waypoint("dip", (-0.042, 0.0, 0.018), pitch=D(38), duration=0.9),
        Waypoint("drag", (0.02, 0.0, 0.010), pitch=D(8), duration=1.3),
        Waypoint("scoop_up", (0.045, 0.0, 0.03), pitch=D(-20), duration=0.9),
        Waypoint("lift", (0.03, 0.0, 0.12), pitch=D(-15), duration=1.1),
        Waypoint("hold", (-0.01, 0.0, 0.16), pitch=D(-10), duration=1.0, dwell=0.8),
    ),
    hybrid_segments=((2, 4),),
    default_mode="trajectory",
)
"""Scooping: tip the front down over the back of the bowl, dig in, drag the
scoop along the bowl's floor while levelling it, tip it back and lift."""

POUR = SkillPlan(
    "pour",
    (
        Waypoint("start", (-0.02, 0.0, 0.21), pitch=D(-10), duration=0.8),
        Waypoint("over_cup", (0.0, 0.015, 0.15), duration=1.0),
        Waypoint("tip", (0.0, 0.015, 0.145), roll=D(50), duration=1.0, key=False),
        Waypoint("pour", (0.0, 0.012, 0.14), roll=D(110), duration=1.2, dwell=0.8),
        Waypoint("upright", (-0.01, 0.0, 0.17), duration=1.0),
        Waypoint("back", (-0.06, 0.0, 0.22), pitch=D(-5), duration=1.0, dwell=0.4),
    ),
    hybrid_segments=((1, 4),),
    default_mode="trajectory",
)
"""Pouring by rolling the scoop about its length (beans leave over the side
wall, towards -y of the object frame): tipping the bent spoon forward over its
lip drove the wrist into its joint limit before the scoop was empty."""

PLACE = SkillPlan(
    "place",
    (
        Waypoint("start", (-0.09, 0.0, 0.15), duration=0.8),
        Waypoint("pre_place", (0.0, 0.0, 0.08), duration=1.6),
        Waypoint("place", (0.0, 0.0, 0.026), duration=1.2, dwell=0.3, event="release"),
        Waypoint("retreat", (0.0, 0.0, 0.10), duration=1.0),
        Waypoint("end", (-0.08, 0.0, 0.16), duration=1.2),
    ),
    hybrid_segments=((1, 2),),
    default_mode="keyframe",
)

PLANS = {"scoop": SCOOP, "pour": POUR, "place": PLACE}
"""The one-object plans (waypoints in the object frame)."""


def _in_frame(plan: SkillPlan, frame: str) -> tuple[Waypoint, ...]:
    return tuple(replace(w, frame=frame) for w in plan.waypoints)


SCOOP_POUR_CARRY = Waypoint("carry", (0.62, 0.0, 0.24), pitch=D(-10), duration=1.4, frame="base")
"""The carry keyframe between the bowl and the cup, fixed in the robot base
(between the two objects' placement ranges, above both): the loaded scoop
tipped back 10° as at the end of the scoop and the start of the pour."""

SCOOP_POUR = SkillPlan(
    "scoop_pour",
    _in_frame(SCOOP, "bowl") + (SCOOP_POUR_CARRY,) + _in_frame(POUR, "cup"),
    hybrid_segments=(SCOOP.hybrid_segments[0],
                     tuple(len(SCOOP.waypoints) + 1 + i for i in POUR.hybrid_segments[0])),
    default_mode="hybrid",
)
"""Scoop and pour in one hybrid demonstration (§7): keyframes to above the
bowl, the scoop's segment (dip, drag, scoop up) in the bowl's frame,
keyframes lifting and carrying (the carry keyframe in the base frame), the
pour's segment (over the cup, tip, pour, upright) in the cup's frame, and a
final keyframe backing off above the cup. The waypoints are the scoop's and
the pour's plans unchanged."""

FRAMED_PLANS = {"scoop_pour": SCOOP_POUR}
"""Plans of the skills with several objects (waypoints in named frames)."""
