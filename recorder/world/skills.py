"""The skills the workstation teaches, learns and evaluates: the one list
every layer reads (the world, session files, trials, ``klfd run``).

A skill's name is its key everywhere: ``WorldConfig.skill`` picks its tool
and objects (``recorder.world.world``), the teacher's plans script it
(``recorder.teacher.virtual_teacher``), a session file names it
(``sessions/<skill>.toml``), the trials measure it (``evaluation.trials``)
and ``klfd run`` teaches, learns and evaluates every one in this order.
Adding a skill: ``docs/design.md``, "Adding a skill".
"""

from __future__ import annotations

SKILLS = ("scoop", "pour", "place", "scoop_pour")
"""Every skill, in the order of the chain and of the tables."""

SKILL_OBJECTS = {"scoop": ("bowl",), "pour": ("cup",), "place": ("target",), "scoop_pour": ("bowl", "cup")}
"""The objects each skill works on, the goal object first: its frame is the
skill's object frame (the start pose, ``/tool_pose/object``). A skill with
more than one object places each of them independently
(``WorldConfig.object_poses``, a session's ``teaching_placements``)."""

MULTI_OBJECT_SKILLS = tuple(skill for skill in SKILLS if len(SKILL_OBJECTS[skill]) > 1)
"""Skills whose objects are placed one by one (``scoop_pour``: scoop from the
bowl, pour into the cup, §7's hybrid example)."""

RUN_SKILLS = SKILLS
"""The skills ``klfd run`` teaches, learns and evaluates: every skill (a skill
of several objects with its goal map over pairs of placements,
``evaluation.pair_map``)."""
