"""Configuration of the simulated teaching world (``recorder.world.world``):
skill, goal location, beans, time step, control and physics parameters,
validated on construction (one-line errors naming the field)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from recorder.world.hand import HandConfig
from recorder.world.skills import MULTI_OBJECT_SKILLS, SKILL_OBJECTS, SKILLS

MODES = ("teach", "replay")

DEFAULT_OBJECT_POSES = {
    "scoop_pour": {"bowl": (0.76, -0.12, math.atan2(-0.12, 0.76)), "cup": (0.70, 0.16, math.atan2(0.16, 0.70))},
}
"""Where a multi-object skill's objects stand when no ``object_poses`` are
given: (x m, y m, yaw rad) in the base frame, each facing the robot (the
middle of ``sessions/scoop_pour.toml``'s teaching placements)."""


@dataclass(frozen=True)
class WorldConfig:
    """Configuration of a ``TeachingWorld``.

    skill: one of ``skills.SKILLS``. goal_xy: goal object position (m, base
    frame). n_beans: beans in the bowl (scoop only). spoon_load: beans asked
    for the pour skill's initial spoon load. time_step: s. seed: bean drop
    jitter. mode: "teach" (joint friction on) | "replay" (off).
    damping: c of ``-c·M·qd`` (1/s). friction_torque: N m per joint (teach).
    settle_time: s simulated at reset so beans come to rest (the clock is
    then set to 0). solver_iterations, contact_breaking_threshold (m),
    cone_friction: physics engine parameters (``numSolverIterations``,
    ``contactBreakingThreshold``, ``enableConeFriction``; their cost and the
    grams they give are in ``docs/bean-world-speed.md``).
    contact_erp_per_s2: 1/s², the contacts' error reduction per step is this
    times ``time_step``² (``contact_erp``). object_yaw: rad, None = face the robot base.
    skill_turn: rad, the skill frame (the start pose's and a replay's frame)
    is the object frame turned by this about the object's vertical axis; the
    objects themselves stay (0: the skill frame is the object frame; the
    goal map turns skills about symmetric objects, ``evaluation.skill_turn``).
    hand: ``HandConfig`` (or a dict of its fields).
    object_poses: multi-object skills (``skills.MULTI_OBJECT_SKILLS``) only:
    ``{object name: (x m, y m, yaw rad)}`` in the base frame for every object
    of ``skills.SKILL_OBJECTS[skill]`` (None: ``DEFAULT_OBJECT_POSES``); the
    goal object's entry (the first, the bowl) then sets ``goal_xy`` and
    ``object_yaw``, so they are derived, never given apart.
    """

    skill: str = "scoop"
    goal_xy: tuple[float, float] = (0.76, 0.0)
    n_beans: int = 450
    time_step: float = 1.0 / 240.0
    seed: int = 0
    mode: str = "teach"
    spoon_load: int = 84
    damping: float = 5.0
    friction_torque: float = 0.2
    settle_time: float = 1.0
    solver_iterations: int = 10
    contact_breaking_threshold: float = 0.001
    cone_friction: bool = False
    contact_erp_per_s2: float = 4608.0
    object_yaw: float | None = None
    skill_turn: float = 0.0
    hand: HandConfig = field(default_factory=HandConfig)
    resting_beans: bool = True
    object_poses: dict | None = None

    def __post_init__(self):
        if self.skill not in SKILLS:
            raise ValueError(f"skill: expected one of {SKILLS}, got {self.skill!r}")
        self._place_objects()
        if self.mode not in MODES:
            raise ValueError(f"mode: expected one of {MODES}, got {self.mode!r}")
        if len(self.goal_xy) != 2 or not all(math.isfinite(float(v)) for v in self.goal_xy):
            raise ValueError(f"goal_xy: expected two finite numbers (m), got {self.goal_xy!r}")
        if not math.isfinite(float(self.skill_turn)):
            raise ValueError(f"skill_turn: expected a finite angle (rad), got {self.skill_turn!r}")
        if not (0.0 < self.time_step <= 0.01):
            raise ValueError(f"time_step: expected 0 < time_step <= 0.01 s, got {self.time_step!r}")
        if not (self.contact_erp_per_s2 > 0.0 and math.isfinite(self.contact_erp_per_s2)):
            raise ValueError(f"contact_erp_per_s2: expected a positive number (1/s²), got {self.contact_erp_per_s2!r}")
        if self.n_beans < 0 or self.spoon_load < 0:
            raise ValueError("n_beans, spoon_load: expected non-negative counts")
        object.__setattr__(self, "goal_xy", (float(self.goal_xy[0]), float(self.goal_xy[1])))
        if isinstance(self.hand, dict):  # e.g. from a session file
            unknown = set(self.hand) - set(HandConfig.__dataclass_fields__)
            if unknown:
                raise ValueError(f"hand: unknown keys {sorted(unknown)}, expected some of "
                                 f"{sorted(HandConfig.__dataclass_fields__)}")
            object.__setattr__(self, "hand", HandConfig(**self.hand))

    def _place_objects(self) -> None:
        """Check ``object_poses`` (one-line errors naming the object) and derive
        the goal object's ``goal_xy`` and ``object_yaw`` from it."""
        if self.skill not in MULTI_OBJECT_SKILLS:
            if self.object_poses is not None:
                raise ValueError(f"object_poses: only for the skills that place several objects "
                                 f"({', '.join(MULTI_OBJECT_SKILLS)}); the {self.skill} world places its object "
                                 "at goal_xy")
            return
        poses = DEFAULT_OBJECT_POSES[self.skill] if self.object_poses is None else self.object_poses
        names = SKILL_OBJECTS[self.skill]
        if not isinstance(poses, dict) or sorted(poses) != sorted(names):
            got = sorted(poses) if isinstance(poses, dict) else poses
            raise ValueError(f"object_poses: expected {{{', '.join(names)}: (x m, y m, yaw rad)}}, got {got!r}"[:300])
        placed = {}
        for name in names:
            pose = poses[name]
            if (not isinstance(pose, (list, tuple)) or len(pose) != 3
                    or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                               for v in pose)):
                raise ValueError(f"object_poses[{name!r}]: expected (x m, y m, yaw rad), three finite numbers, "
                                 f"got {pose!r}"[:300])
            x, y, yaw = (float(v) for v in pose)
            if max(abs(x), abs(y)) > 2.0 or abs(yaw) > 2 * math.pi:
                raise ValueError(f"object_poses[{name!r}]: expected x, y within 2 m and yaw within ±2π rad, "
                                 f"got {list(pose)}")
            placed[name] = (x, y, yaw)
        goal = placed[names[0]]
        object.__setattr__(self, "object_poses", placed)
        object.__setattr__(self, "goal_xy", (goal[0], goal[1]))
        object.__setattr__(self, "object_yaw", goal[2])

    @property
    def contact_erp(self) -> float:
        """pybullet's ``contactERP`` (the fraction of a contact's penetration
        removed per step) for this ``time_step``: ``contact_erp_per_s2 · h²``,
        at most 1. A settled pile presses its lowest beans into the ground
        by about g·h²/ERP, so this keeps their depth whatever the step; the
        default 4608 s⁻² is pybullet's own 0.08 at 1/240 s (bit-identical
        runs), 0.32 at 1/120 s (``docs/bean-world-speed.md``, "A physics
        step of 1/120 s (12-18)")."""
        return min(1.0, self.contact_erp_per_s2 * self.time_step * self.time_step)

    @property
    def tool(self) -> str:
        return "holder" if self.skill == "place" else "spoon"
