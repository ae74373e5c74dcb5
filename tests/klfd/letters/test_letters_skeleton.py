"""Skeleton and ground-truth path (§5.1.1): thinning, the depth-first traversal, the metric on it."""

import numpy as np
import pytest
from scipy import ndimage

from klfd.letters import LETTERS
from klfd.letters.skeleton import (
    depth_first_path,
    ground_truth,
    neighbour_counts,
    skeletonize_template,
    traversal_start,
)
from klfd.metrics import normalized_dtw_cost


@pytest.mark.parametrize("letter", LETTERS)
def test_skeleton_is_one_connected_line_one_pixel_thick(letter):
    skeleton = ground_truth(letter).skeleton
    _, components = ndimage.label(skeleton, structure=np.ones((3, 3)))
    assert components == 1
    blocks = skeleton[:-1, :-1] & skeleton[1:, :-1] & skeleton[:-1, 1:] & skeleton[1:, 1:]
    assert not blocks.any()
    assert np.array_equal(skeletonize_template(skeleton), skeleton)  # thinning it again removes nothing
    assert skeleton[ground_truth(letter).mask].sum() == skeleton.sum()  # inside the template


@pytest.mark.parametrize("letter", LETTERS)
def test_traversal_visits_every_skeleton_pixel_in_neighbour_steps(letter):
    truth = ground_truth(letter)
    visited = {tuple(p) for p in truth.path.astype(int)}
    rows, cols = np.nonzero(truth.skeleton)
    assert visited == set(zip(cols, rows))
    steps = np.abs(np.diff(truth.path, axis=0))
    assert steps.max() <= 1 and (steps.sum(axis=1) > 0).all()  # 8-neighbour moves, no pauses


@pytest.mark.parametrize("letter", [letter for letter in LETTERS if letter != "G"])
def test_traversal_starts_at_the_leftmost_of_the_bottom_most_skeleton_pixels(letter):
    truth = ground_truth(letter)
    rows, cols = np.nonzero(truth.skeleton)
    bottom = rows.max()
    assert tuple(truth.start) == (cols[rows == bottom].min(), bottom)


def test_g_starts_at_its_topmost_end_point():
    truth = ground_truth("G")
    ends = np.argwhere(neighbour_counts(truth.skeleton) == 1)
    top = ends[np.argmin(ends[:, 0])]
    assert tuple(truth.start) == (top[1], top[0])
    assert truth.start[1] < 100 and truth.start[0] > 200  # the upper right end of the arc


def test_traversal_explores_clockwise_from_bottom_left_and_adds_pixels_on_backtracking():
    # A T: the bar's left end is a dead end that backtracking returns from.
    skeleton = np.zeros((5, 5), bool)
    skeleton[1, :] = True
    skeleton[2:4, 2] = True
    start = traversal_start(skeleton, "bottom-left")
    assert start == (3, 2)
    path = depth_first_path(skeleton, start)
    assert path.tolist() == [[2, 3], [2, 2], [1, 1], [0, 1], [1, 1], [2, 1], [3, 1], [4, 1]]


@pytest.mark.parametrize("letter", ["O", "D"])
def test_traversal_stops_when_every_pixel_is_explored_without_retracing_to_the_start(letter):
    truth = ground_truth(letter)
    assert len(truth.path) == truth.skeleton.sum()  # once round the loop, no way back
    assert np.abs(truth.path[-1] - truth.start).max() <= 2  # and it ends beside the start


def test_bad_start_is_rejected():
    skeleton = np.zeros((3, 3), bool)
    skeleton[1, 1] = True
    with pytest.raises(ValueError, match="not a skeleton pixel"):
        depth_first_path(skeleton, (0, 0))
    with pytest.raises(ValueError, match="no end point"):
        traversal_start(ground_truth("O").skeleton, "topmost-end")
    with pytest.raises(ValueError, match="unknown traversal start rule"):
        traversal_start(skeleton, "middle")


@pytest.mark.parametrize("letter", LETTERS)
def test_ground_truth_scores_about_zero_against_itself(letter):
    path = ground_truth(letter).path
    # resampling at 1 px puts points between pixel centres, at most about half a pixel off
    assert normalized_dtw_cost(path, path) < 0.5


@pytest.mark.parametrize("letter", ["P", "O", "M"])
def test_shifted_and_reversed_paths_score_worse(letter):
    path = ground_truth(letter).path
    exact = normalized_dtw_cost(path, path)
    shifted = normalized_dtw_cost(path + [5.0, 0.0], path)
    farther = normalized_dtw_cost(path + [10.0, 0.0], path)
    assert exact < 1.0 < shifted < farther
    assert normalized_dtw_cost(path[::-1], path) > shifted  # the order of drawing counts


def test_ground_truth_is_computed_once_and_read_only():
    truth = ground_truth("P")
    assert ground_truth("p") is truth
    with pytest.raises(ValueError):
        truth.path[0, 0] = 0.0
