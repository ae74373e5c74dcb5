"""Modes of demonstrations (klfd.modes) and the aligned learner following one
mode where demonstrations take clearly different ways (LASA's Multi_Models
shapes: the mean between the ways is near none of them)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from klfd.demonstration import Demonstration
from klfd.learning import MODE_GAP, LearningConfig, learn_stages
from klfd.metrics import normalized_dtw_cost
from klfd.modes import demonstration_modes, followed_mode

LETTERS = LearningConfig(threshold=1.0, keyframe_speed=250.0, learner="aligned")


def costs_of_points(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    return np.abs(points[:, None] - points[None, :])


def test_two_far_groups_are_two_modes_and_a_gradual_chain_is_one():
    far = costs_of_points([0.0, 1.0, 2.0, 100.0, 101.0, 102.5])
    np.testing.assert_array_equal(demonstration_modes(far, MODE_GAP), [0, 0, 0, 1, 1, 1])
    chain = costs_of_points(np.arange(8) * 3.0)  # the ends are far apart, neighbours are not
    np.testing.assert_array_equal(demonstration_modes(chain, MODE_GAP), np.zeros(8))


def test_no_gap_identical_demonstrations_and_pairs_are_one_mode():
    far = costs_of_points([0.0, 1.0, 100.0, 101.0])
    np.testing.assert_array_equal(demonstration_modes(far, None), np.zeros(4))
    np.testing.assert_array_equal(demonstration_modes(np.zeros((4, 4)), MODE_GAP), np.zeros(4))
    np.testing.assert_array_equal(demonstration_modes(costs_of_points([0.0, 100.0]), MODE_GAP), [0, 0])


def test_labels_are_numbered_by_first_member():
    mixed = costs_of_points([100.0, 0.0, 101.0, 1.0, 2.0, 102.0])
    np.testing.assert_array_equal(demonstration_modes(mixed, MODE_GAP), [0, 1, 0, 1, 1, 0])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1000.0), min_size=3, max_size=8), st.integers(-10, 10).map(lambda k: 2.0**k),
       st.randoms(use_true_random=False))
def test_modes_have_no_unit_and_do_not_depend_on_order(points, scale, random):
    """The rule is scale-free (pixels or metres; powers of two scale exactly)
    and a partition of the demonstrations, whatever order they come in."""
    cost = costs_of_points(points)
    labels = demonstration_modes(cost, MODE_GAP)
    np.testing.assert_array_equal(demonstration_modes(scale * cost, MODE_GAP), labels)
    order = list(range(len(points)))
    random.shuffle(order)
    shuffled = demonstration_modes(cost[np.ix_(order, order)], MODE_GAP)
    same = labels[:, None] == labels[None, :]
    np.testing.assert_array_equal(shuffled[:, None] == shuffled[None, :], same[np.ix_(order, order)])


def way_into(start, n=150, duration=2.0, wobble=0.0):
    """A stroke from ``start`` along a bend into the shared end (200, 200), pixels."""
    u = np.linspace(0.0, 1.0, n)
    start = np.asarray(start, dtype=float)
    end = np.array([200.0, 200.0])
    bend = np.array([-(end - start)[1], (end - start)[0]]) * 0.15 * np.sin(np.pi * u)[:, None]
    x = start + u[:, None] * (end - start) + bend + wobble * np.sin(9 * u)[:, None]
    return Demonstration(np.linspace(0.0, duration, n), x)


def test_followed_mode_is_the_best_centre_of_all_demonstrations():
    # a long way (three demonstrations) and a short one (two): the long way's medoid is
    # the better centre by the letters' measure, which divides by the centre's own length
    demos = ([way_into((20, 40), wobble=w) for w in (0.0, 1.5, -1.5)]
             + [way_into((180, 150), wobble=w) for w in (0.0, 1.0)])
    paths = [d.x for d in demos]
    pairwise = np.array([[normalized_dtw_cost(a, b) for b in paths] for a in paths])
    labels = demonstration_modes(pairwise, MODE_GAP)
    np.testing.assert_array_equal(labels, [0, 0, 0, 1, 1])
    np.testing.assert_array_equal(followed_mode(pairwise, labels, paths), [0, 1, 2])
    np.testing.assert_array_equal(followed_mode(pairwise, np.zeros(5, dtype=int), paths), np.arange(5))


def test_the_aligned_learner_follows_one_way_instead_of_the_mean_between_ways():
    """Regression (LASA Multi_Models): demonstrations from three places into one
    end point; the mean of corresponding samples started between them, near none."""
    starts = [(20, 40), (25, 35), (380, 60), (385, 55), (200, 390), (195, 385)]
    demos = [way_into(s, n=120 + 7 * i, duration=1.5 + 0.1 * i) for i, s in enumerate(starts)]
    stages = learn_stages(demos, LETTERS)
    dense = stages.dense_alignment
    assert len(np.unique(dense.modes)) == 3
    followed = dense.followed.tolist()
    assert len(followed) == 2 and dense.modes[followed[0]] == dense.modes[followed[1]]
    for members in stages.cluster_members:  # one keyframe of every followed demonstration, no other
        assert sorted(members[:, 0].tolist()) == followed
    first_starts = np.array([demos[i].x[0] for i in followed])
    reproduction = stages.spd.reproduce().x
    assert np.linalg.norm(reproduction[0] - first_starts.mean(axis=0)) < 3.0
    assert np.linalg.norm(reproduction[-1] - [200.0, 200.0]) < 3.0
    for i in followed:  # it is a reproduction of that way: close to its demonstrations
        assert normalized_dtw_cost(reproduction, demos[i].x) < 5.0
    # every demonstration still gets keyframes from its first to its last sample
    for demo, sequence in zip(demos, stages.keyframe_sequences):
        assert sequence.sample_index[0] == 0 and sequence.sample_index[-1] == demo.n_samples - 1
        assert np.all(np.diff(sequence.t) > 0)
    # without modes, the reproduction starts between the ways (the old behaviour)
    averaged = learn_stages(demos, LETTERS.replace(mode_gap=None))
    assert np.linalg.norm(averaged.spd.reproduce().x[0] - np.mean([d.x[0] for d in demos], axis=0)) < 3.0


def test_one_way_drawn_at_different_speeds_is_one_mode():
    """Regression: with velocity features in the mode costs, a demonstration
    four times slower than the others was split off as a mode of its own."""
    rng = np.random.default_rng(3)
    demos = []
    for i, duration in enumerate((1.0, 1.1, 1.2, 4.0, 1.05)):
        n = 60 + 15 * i
        u = np.linspace(0.0, 1.0, n) ** (0.8 + 0.1 * i)
        x = way_into((20, 40), n=n).x[np.clip((u * (n - 1)).astype(int), 0, n - 1)] + rng.normal(0, 1.0, (n, 2))
        demos.append(Demonstration(np.linspace(0.0, duration, n), x))
    stages = learn_stages(demos, LETTERS)
    np.testing.assert_array_equal(stages.dense_alignment.modes, np.zeros(5))
    for members in stages.cluster_members:
        assert sorted(members[:, 0].tolist()) == list(range(5))


def test_mode_gap_is_checked():
    with pytest.raises(ValueError, match="LearningConfig.mode_gap"):
        LearningConfig(mode_gap=-1.0)
    assert LearningConfig(mode_gap=None).mode_gap is None
