"""Goal locations of the teaching sessions (§5.2.2: each skill is shown at
three goal locations, two demonstrations at each, and evaluated at a
different one), (x, y) in metres in the robot's base frame.

The goal object (bowl, cup, target area) stands there facing the robot.
Chosen so the arm reaches every pose of the teacher's plan with margin
(``tests/recorder/teacher/test_teacher.py`` runs one demonstration at each):
- scoop: bowls at 0.74–0.80 m from the base (closer, the bent spoon's wrist
  runs into the elbow limit above the bowl's back);
- pour: cups at 0.70–0.73 m, to the robot's left (y > 0);
- place: targets at 0.60–0.66 m.
"""

from __future__ import annotations

TEACHING_GOALS = {
    "scoop": ((0.74, -0.08), (0.80, 0.0), (0.74, 0.08)),
    "pour": ((0.72, 0.08), (0.70, 0.20), (0.64, 0.28)),
    "place": ((0.62, -0.12), (0.66, 0.0), (0.60, 0.10)),
}
EVALUATION_GOAL = {
    "scoop": (0.77, 0.04),
    "pour": (0.68, 0.16),
    "place": (0.64, -0.05),
}
