"""Keyframe clustering (klfd.clustering.clustering, §4.2, §4.2.1): connected components
of keyframes aligned together, in order along the average."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.clustering.clustering import Cluster, cluster_keyframes
from klfd.dtw.alignment import align_sequences


def members_of(clusters: list[Cluster]) -> list[list[list[int]]]:
    return [cluster.members.tolist() for cluster in clusters]


def cluster_index_of_each_keyframe(clusters: list[Cluster], sequence_lengths: list[int]) -> list[np.ndarray]:
    index = [np.full(length, -1) for length in sequence_lengths]
    for position, cluster in enumerate(clusters):
        for sequence, keyframe in cluster.members:
            assert index[sequence][keyframe] == -1, "a keyframe is in two clusters"
            index[sequence][keyframe] = position
    return index


def assert_partition_in_order(clusters: list[Cluster], sequences) -> None:
    for per_sequence in cluster_index_of_each_keyframe(clusters, [len(s) for s in sequences]):
        assert np.all(per_sequence >= 0), "a keyframe is in no cluster"
        assert np.all(np.diff(per_sequence) >= 0), "a sequence runs backwards through the clusters"


def test_three_identical_keyframe_sequences_cluster_into_their_own_keyframes_one_to_one():
    sequence = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 4.0], [6.0, 0.0]])
    sequences = [sequence, sequence.copy(), sequence.copy()]
    clusters = cluster_keyframes(align_sequences(sequences))
    assert members_of(clusters) == [[[0, k], [1, k], [2, k]] for k in range(5)]
    assert [cluster.average_position for cluster in clusters] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_a_single_sequence_gives_one_member_clusters_one_per_keyframe():
    sequence = np.array([[0.0], [1.0], [1.0], [5.0]])
    clusters = cluster_keyframes(align_sequences([sequence]))
    assert members_of(clusters) == [[[0, k]] for k in range(4)]
    assert all(len(cluster) == 1 for cluster in clusters)


def test_duplicated_keyframe_joins_the_cluster_of_the_keyframe_it_repeats():
    plain = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    duplicated = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    clusters = cluster_keyframes(align_sequences([plain, duplicated, plain.copy()]))
    assert members_of(clusters) == [
        [[0, 0], [1, 0], [2, 0]],
        [[0, 1], [1, 1], [1, 2], [2, 1]],
        [[0, 2], [1, 3], [2, 2]],
    ]
    assert clusters[1].sequences.tolist() == [0, 1, 2]


def test_distance_threshold_splits_a_far_keyframe_into_a_one_member_cluster_in_order():
    ends_only = np.array([[0.0], [10.0]])
    with_middle = np.array([[0.0], [5.0], [10.0]])
    sequences = [ends_only, with_middle]
    alignment = align_sequences(sequences)
    coarse = cluster_keyframes(alignment)
    assert len(coarse) == 2
    assert sum(len(cluster) for cluster in coarse) == 5
    split = cluster_keyframes(alignment, distance_threshold=1.0, sequences=sequences)
    assert members_of(split) == [[[0, 0], [1, 0]], [[1, 1]], [[0, 1], [1, 2]]]
    positions = [cluster.average_position for cluster in split]
    assert positions == sorted(positions)


def test_threshold_keeps_edges_exactly_at_the_threshold():
    sequences = [np.array([[0.0], [10.0]]), np.array([[1.0], [11.0]])]
    alignment = align_sequences(sequences)
    assert len(cluster_keyframes(alignment, distance_threshold=1.0, sequences=sequences)) == 2
    assert len(cluster_keyframes(alignment, distance_threshold=0.999, sequences=sequences)) == 4


def test_a_split_that_would_reverse_a_sequence_is_merged_back():
    # Threshold 2 cuts keyframe 2 of the second sequence (value 0) off every
    # neighbour, but its keyframes 1 and 3 share a cluster: it must join it.
    sequences = [
        np.array([[2.0], [3.0]]),
        np.array([[3.0], [4.0], [0.0], [3.0], [4.0]]),
        np.array([[0.0], [3.0], [4.0], [4.0]]),
    ]
    clusters = cluster_keyframes(align_sequences(sequences), distance_threshold=2.0, sequences=sequences)
    assert_partition_in_order(clusters, sequences)
    cluster_of = cluster_index_of_each_keyframe(clusters, [2, 5, 4])
    assert cluster_of[1][1] == cluster_of[1][2] == cluster_of[1][3]


def test_one_sequence_far_longer_than_the_others_spreads_over_all_clusters():
    coarse = np.linspace(0.0, 1.0, 4)[:, None] * [1.0, 2.0]
    dense = np.linspace(0.0, 1.0, 60)[:, None] * [1.0, 2.0]
    sequences = [coarse, coarse + 0.01, dense]
    clusters = cluster_keyframes(align_sequences(sequences))
    assert_partition_in_order(clusters, sequences)
    assert len(clusters) == 4
    for cluster in clusters:
        assert cluster.sequences.tolist() == [0, 1, 2]
    dense_counts = [int(np.sum(cluster.members[:, 0] == 2)) for cluster in clusters]
    assert sum(dense_counts) == 60 and min(dense_counts) >= 10


keyframe_sequences = st.lists(
    arrays(np.float64, st.tuples(st.integers(1, 6), st.just(2)), elements=st.floats(-5, 5)),
    min_size=1,
    max_size=4,
)


@settings(max_examples=80, deadline=None)
@given(keyframe_sequences)
def test_clusters_preserve_order_and_meet_every_sequence_without_threshold(sequences):
    clusters = cluster_keyframes(align_sequences(sequences))
    assert_partition_in_order(clusters, sequences)
    positions = [cluster.average_position for cluster in clusters]
    assert positions == sorted(positions)
    for cluster in clusters:
        assert cluster.sequences.tolist() == list(range(len(sequences)))
        assert np.array_equal(cluster.members, np.unique(cluster.members, axis=0))


@settings(max_examples=80, deadline=None)
@given(keyframe_sequences, st.floats(0.0, 6.0))
def test_clusters_preserve_order_with_a_distance_threshold(sequences, threshold):
    alignment = align_sequences(sequences)
    clusters = cluster_keyframes(alignment, distance_threshold=threshold, sequences=sequences)
    assert_partition_in_order(clusters, sequences)
    assert len(clusters) >= len(cluster_keyframes(alignment))


def test_bad_threshold_or_sequences_raise_value_error_naming_the_argument():
    sequences = [np.zeros((3, 2)), np.ones((2, 2))]
    alignment = align_sequences(sequences)
    with pytest.raises(ValueError, match="sequences"):
        cluster_keyframes(alignment, distance_threshold=1.0)
    for bad in (-1.0, float("nan"), "1"):
        with pytest.raises(ValueError, match="distance_threshold"):
            cluster_keyframes(alignment, distance_threshold=bad, sequences=sequences)
    with pytest.raises(ValueError, match="sequences"):
        cluster_keyframes(alignment, distance_threshold=1.0, sequences=sequences[:1])
    with pytest.raises(ValueError, match=r"sequences\[1\]"):
        cluster_keyframes(alignment, distance_threshold=1.0, sequences=[sequences[0], np.zeros((5, 2))])
