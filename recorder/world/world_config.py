"""Configuration of the simulated teaching world (``recorder.world.world``):
skill, goal location, beans, time step, control and physics parameters,
validated on construction (one-line errors naming the field)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from recorder.world.hand import HandConfig
from recorder.world.skills import SKILLS

MODES = ("teach", "replay")


@dataclass(frozen=True)
class WorldConfig:
    """Configuration of a ``TeachingWorld``.

    skill: "scoop" | "pour" | "place". goal_xy: goal object position (m, base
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

    def __post_init__(self):
        if self.skill not in SKILLS:
            raise ValueError(f"skill: expected one of {SKILLS}, got {self.skill!r}")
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
