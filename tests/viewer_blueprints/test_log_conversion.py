"""Display budget of the conversion log (viewer_blueprints/log_conversion.py)."""

from __future__ import annotations

import numpy as np
import pytest

from viewer_blueprints.log_conversion import shown_iterations, thin_path


def test_every_iteration_when_few_else_evenly_spaced_with_both_ends():
    np.testing.assert_array_equal(shown_iterations(5, 40), np.arange(6))
    shown = shown_iterations(300, 40)
    assert shown[0] == 0 and shown[-1] == 300 and len(shown) == 40 and np.all(np.diff(shown) > 0)
    with pytest.raises(ValueError, match="max_reproductions"):
        shown_iterations(10, 1)


def test_thinned_path_keeps_ends_and_bound():
    points = np.arange(3001 * 3, dtype=float).reshape(-1, 3)
    thin = thin_path(points, 400)
    assert len(thin) <= 400 and (thin[0] == points[0]).all() and (thin[-1] == points[-1]).all()
    assert thin_path(points[:10], 400).shape == (10, 3)
