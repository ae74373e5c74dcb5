"""Multi-sequence alignment (klfd.dtw.alignment, §4.2): the pool starts with the
cheapest pair, grows by the cheapest outsider, and every sequence ends on the
final average through a warping path."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.dtw.alignment import align_sequences
from klfd.dtw.distance import dtw, pairwise_dtw_costs


def assert_warping_path_onto(path: np.ndarray, keyframe_count: int, average_length: int) -> None:
    assert path.dtype == np.int64
    assert tuple(path[0]) == (0, 0)
    assert tuple(path[-1]) == (keyframe_count - 1, average_length - 1)
    assert {tuple(step) for step in np.diff(path, axis=0)} <= {(1, 0), (0, 1), (1, 1)}


def member_mean(sequences, paths, length):
    """The documented average: per index, mean over sequences of the mean of their mapped points."""
    per_sequence = []
    for sequence, path in zip(sequences, paths):
        per_sequence.append([sequence[path[path[:, 1] == index, 0]].mean(axis=0) for index in range(length)])
    return np.mean(per_sequence, axis=0)


def offset_copies(offsets, length=6):
    """Same shape, shifted by a constant in a second dimension: cost(p, q) = length·|Δ offset|."""
    base = np.linspace(0.0, 5.0, length)
    return [np.column_stack([base, np.full(length, offset)]) for offset in offsets]


def test_single_sequence_is_its_own_average():
    sequence = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 4.0]])
    alignment = align_sequences([sequence])
    assert np.array_equal(alignment.average, sequence)
    assert alignment.order == [0]
    assert np.array_equal(alignment.paths[0], [[0, 0], [1, 1], [2, 2]])
    assert np.array_equal(alignment.pairwise_cost, [[0.0]])
    assert len(alignment.steps) == 1 and alignment.steps[0].nearest == -1


def test_two_sequences_average_is_the_per_step_mean_of_the_dtw_matched_points():
    rng = np.random.default_rng(0)
    a = np.cumsum(rng.random((7, 3)), axis=0)
    b = np.cumsum(rng.random((5, 3)), axis=0)
    cost, path = dtw(a, b)
    alignment = align_sequences([a, b])
    assert alignment.order == [0, 1]
    assert alignment.steps[1].cost == cost == alignment.steps[1].average_cost
    assert np.allclose(alignment.average, (a[path[:, 0]] + b[path[:, 1]]) / 2)
    assert np.array_equal(alignment.paths[0], np.column_stack([path[:, 0], np.arange(len(path))]))
    assert np.array_equal(alignment.paths[1], np.column_stack([path[:, 1], np.arange(len(path))]))


def test_pool_starts_with_the_cheapest_pair_and_grows_by_the_cheapest_outsider():
    # offsets 10, 0, 3, 1 (listed out of order): pairs cost 6·|Δ|; cheapest (1, 3),
    # then 2 (cost 12 to sequence 3), then 0 (cost 42 to sequence 2).
    sequences = offset_copies([10.0, 0.0, 3.0, 1.0])
    alignment = align_sequences(sequences)
    assert np.allclose(alignment.pairwise_cost[1, 3], 6.0)
    assert alignment.order == [1, 3, 2, 0]
    assert [step.nearest for step in alignment.steps] == [-1, 1, 3, 2]
    assert [step.cost for step in alignment.steps] == pytest.approx([0.0, 6.0, 12.0, 42.0])
    assert [step.pool for step in alignment.steps] == [[1], [1, 3], [1, 3, 2], [1, 3, 2, 0]]
    assert np.allclose(alignment.average[:, 1], np.mean([10.0, 0.0, 3.0, 1.0]))
    assert np.allclose(alignment.steps[1].average[:, 1], 0.5)


def test_pairwise_cost_is_the_dtw_cost_matrix():
    rng = np.random.default_rng(1)
    sequences = [rng.random((length, 2)) for length in (4, 6, 5)]
    assert np.array_equal(align_sequences(sequences).pairwise_cost, pairwise_dtw_costs(sequences))


def test_three_identical_sequences_average_to_themselves_one_to_one():
    sequence = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 2.0], [3.0, 1.0]])
    alignment = align_sequences([sequence, sequence.copy(), sequence.copy()])
    assert np.array_equal(alignment.average, sequence)
    for path in alignment.paths:
        assert np.array_equal(path, np.column_stack([np.arange(4), np.arange(4)]))


def test_average_after_each_step_is_the_member_mean_of_the_mapped_points():
    rng = np.random.default_rng(2)
    sequences = [np.cumsum(rng.random((length, 2)), axis=0) for length in (5, 8, 6, 7)]
    alignment = align_sequences(sequences)
    final = alignment.average
    assert np.allclose(final, member_mean(sequences, alignment.paths, len(final)))
    for step in alignment.steps:
        assert_warping_path_onto(step.path, len(sequences[step.joined]), len(step.average))


def test_running_mean_update_agrees_with_member_mean_without_many_to_one_matches():
    sequences = offset_copies([0.0, 2.0, 5.0])
    member = align_sequences(sequences, average_update="member-mean")
    running = align_sequences(sequences, average_update="running-mean")
    assert np.allclose(member.average, running.average)


def test_duplicated_keyframes_map_onto_one_average_point_of_the_other_sequences():
    plain = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    duplicated = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    alignment = align_sequences([plain, duplicated, plain.copy()])
    # the average keeps one point per duplicate; the plain sequences' middle
    # keyframe maps to both
    assert np.allclose(alignment.average, duplicated)
    assert [list(indices) for indices in alignment.average_indices_of(1)] == [[0], [1], [2], [3]]
    for plain_index in (0, 2):
        assert [list(indices) for indices in alignment.average_indices_of(plain_index)] == [[0], [1, 2], [3]]


def test_one_sequence_far_longer_than_the_others_still_maps_every_keyframe():
    coarse = np.linspace(0.0, 1.0, 5)[:, None] * [1.0, 2.0]
    dense = np.linspace(0.0, 1.0, 200)[:, None] * [1.0, 2.0]
    sequences = [coarse, dense, coarse + 0.01]
    alignment = align_sequences(sequences)
    assert len(alignment.average) >= 200
    for sequence, path in zip(sequences, alignment.paths):
        assert_warping_path_onto(path, len(sequence), len(alignment.average))
    assert np.allclose(alignment.average, member_mean(sequences, alignment.paths, len(alignment.average)))


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        arrays(np.float64, st.tuples(st.integers(1, 7), st.just(2)), elements=st.floats(-10, 10)),
        min_size=1,
        max_size=5,
    )
)
def test_every_sequence_reaches_the_final_average_by_a_warping_path(sequences):
    alignment = align_sequences(sequences)
    assert sorted(alignment.order) == list(range(len(sequences)))
    for sequence, path in zip(sequences, alignment.paths):
        assert_warping_path_onto(path, len(sequence), len(alignment.average))
    assert np.allclose(alignment.average, member_mean(sequences, alignment.paths, len(alignment.average)))


def test_bad_input_raises_value_error_naming_the_argument():
    with pytest.raises(ValueError, match="sequences"):
        align_sequences([])
    with pytest.raises(ValueError, match=r"sequences\[1\]"):
        align_sequences([np.zeros((3, 2)), np.zeros((3, 3))])
    with pytest.raises(ValueError, match=r"sequences\[0\]"):
        align_sequences([np.zeros((0, 2))])
    with pytest.raises(ValueError, match=r"sequences\[0\].*NaN"):
        align_sequences([np.array([[np.nan, 0.0]])])
    with pytest.raises(ValueError, match="average_update"):
        align_sequences([np.zeros((3, 2))], average_update="median")
