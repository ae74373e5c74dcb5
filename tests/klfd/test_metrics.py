"""Letters metric (klfd.metrics, §5.1): resampling at equal arc-length spacing
and the DTW cost against a goal path, normalised by the path's length."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.dtw.distance import dtw_cost
from klfd.metrics import normalized_dtw_cost, resample_by_arc_length


def arc_positions_on(polyline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc length of each point along an axis-aligned L-shaped polyline (test helper)."""
    corner = polyline[1]
    first_leg = np.linalg.norm(corner - polyline[0])
    on_first = np.isclose(points[:, 1], polyline[0, 1]) & (points[:, 0] <= corner[0] + 1e-12)
    return np.where(on_first, points[:, 0] - polyline[0, 0], first_leg + points[:, 1] - corner[1])


def test_straight_line_of_whole_length_resamples_to_integer_positions():
    line = np.array([[0.0, 0.0], [4.0, 0.0], [10.0, 0.0]])
    resampled = resample_by_arc_length(line, spacing=1.0)
    assert np.allclose(resampled, np.column_stack([np.arange(11.0), np.zeros(11)]))


def test_end_point_is_kept_when_length_is_not_a_multiple_of_spacing():
    line = np.array([[0.0], [10.5]])
    resampled = resample_by_arc_length(line, spacing=2.0)
    assert np.allclose(resampled[:, 0], [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 10.5])


def test_samples_follow_the_polyline_around_a_corner_at_equal_arc_length():
    polyline = np.array([[0.0, 0.0], [2.5, 0.0], [2.5, 3.0]])
    resampled = resample_by_arc_length(polyline, spacing=0.5)
    assert len(resampled) == 12
    assert np.allclose(arc_positions_on(polyline, resampled), np.arange(12) * 0.5)
    assert np.allclose(resampled[6], [2.5, 0.5])


def test_uneven_speed_and_repeated_samples_do_not_change_the_resampling():
    slow_then_fast = np.column_stack([np.array([0.0, 0.1, 0.2, 0.2, 0.3, 3.0, 7.0]), np.zeros(7)])
    resampled = resample_by_arc_length(slow_then_fast, spacing=1.0)
    assert np.allclose(resampled[:, 0], np.arange(8.0))


def test_zero_length_path_resamples_to_its_first_point():
    still = np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]])
    assert np.array_equal(resample_by_arc_length(still), [[1.0, 2.0]])
    assert np.array_equal(resample_by_arc_length([[3.0, 4.0]]), [[3.0, 4.0]])


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(1, 3)), elements=st.floats(-50, 50)),
    st.floats(0.05, 5.0),
)
def test_resampling_keeps_both_ends_and_never_leaves_more_than_one_spacing_between_points(path, spacing):
    resampled = resample_by_arc_length(path, spacing)
    assert np.allclose(resampled[0], path[0])
    total = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    if total > 0:
        assert np.allclose(resampled[-1], path[-1])
        gaps = np.linalg.norm(np.diff(resampled, axis=0), axis=1)
        assert np.all(gaps <= spacing * (1 + 1e-9))
        assert len(resampled) in (int(np.floor(total / spacing)) + 1, int(np.floor(total / spacing)) + 2)


def test_path_on_its_reference_scores_zero():
    skeleton = np.column_stack([np.arange(20.0), np.zeros(20)])
    assert normalized_dtw_cost(skeleton, skeleton) == 0.0
    assert normalized_dtw_cost(skeleton[[0, 7, 19]], skeleton) == pytest.approx(0.0, abs=1e-12)


def test_parallel_offset_scores_the_offset_per_point():
    skeleton = np.column_stack([np.arange(11.0), np.zeros(11)])
    shifted = np.array([[0.0, 3.0], [10.0, 3.0]])
    assert normalized_dtw_cost(shifted, skeleton) == pytest.approx(3.0)
    assert normalized_dtw_cost(shifted, skeleton, normalization="arc_length") == pytest.approx(33.0 / 10.0)


def test_normalized_cost_is_the_dtw_cost_of_the_resampled_path_over_its_point_count():
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(size=(30, 2)) * 3.0, axis=0)
    skeleton = np.cumsum(rng.normal(size=(40, 2)), axis=0)
    resampled = resample_by_arc_length(path, 1.0)
    assert normalized_dtw_cost(path, skeleton) == pytest.approx(dtw_cost(resampled, skeleton) / len(resampled))


def test_bad_input_raises_value_error_naming_the_argument():
    with pytest.raises(ValueError, match="spacing"):
        resample_by_arc_length([[0.0], [1.0]], spacing=0.0)
    with pytest.raises(ValueError, match="spacing"):
        resample_by_arc_length([[0.0], [1.0]], spacing=float("inf"))
    with pytest.raises(ValueError, match="path"):
        resample_by_arc_length(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="path: NaN or inf at sample 1"):
        resample_by_arc_length([[0.0, 0.0], [np.nan, 1.0]])
    with pytest.raises(ValueError, match="reference"):
        normalized_dtw_cost([[0.0, 0.0], [1.0, 0.0]], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="normalization"):
        normalized_dtw_cost([[0.0, 0.0], [1.0, 0.0]], np.zeros((3, 2)), normalization="length")
    with pytest.raises(ValueError, match="arc length"):
        normalized_dtw_cost([[1.0, 1.0]], np.zeros((3, 2)), normalization="arc_length")
