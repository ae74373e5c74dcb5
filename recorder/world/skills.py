"""The skills the workstation teaches, learns and evaluates: the one list
every layer reads (the world, session files, trials, ``klfd run``).

A skill's name is its key everywhere: ``WorldConfig.skill`` picks its tool
and objects (``recorder.world.world``), the teacher's plans script it
(``recorder.teacher.teacher``), a session file names it
(``sessions/<skill>.toml``), the trials measure it (``evaluation.trials``)
and ``klfd run`` teaches, learns and evaluates every one in this order.
Adding a skill: ``docs/design.md``, "Adding a skill".
"""

from __future__ import annotations

SKILLS = ("scoop", "pour", "place")
"""Every skill, in the order of the chain and of the tables."""
