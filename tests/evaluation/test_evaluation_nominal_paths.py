"""The teacher's intended path as a trajectory: through every waypoint of the
skill plan, at its nominal timing, with unit quaternions."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.nominal_paths import nominal_path
from recorder.teacher.skill_plans import PLANS


@pytest.mark.parametrize("skill", sorted(PLANS))
def test_path_passes_the_plan_waypoints_at_nominal_times(skill):
    t, x = nominal_path(skill, rate_hz=100.0)
    waypoints = PLANS[skill].waypoints
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(sum(w.duration + w.dwell for w in waypoints[1:]), abs=0.02)
    np.testing.assert_allclose(x[0, :3], waypoints[0].position)
    np.testing.assert_allclose(x[-1, :3], waypoints[-1].position, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(x[:, 3:], axis=1), 1.0, atol=1e-12)


def test_speed_shortens_the_path_and_unknown_skills_are_refused():
    slow, _ = nominal_path("scoop")
    fast, _ = nominal_path("scoop", speed=2.0)
    assert fast[-1] == pytest.approx(slow[-1] / 2, abs=0.02)
    with pytest.raises(ValueError, match="skill"):
        nominal_path("stir")
