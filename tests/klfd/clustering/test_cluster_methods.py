"""The §4.2.1 clustering alternatives (klfd.clustering.ordered_assignment, klfd.clustering.ordered_split,
klfd.clustering.graph_cut, klfd.clustering.count_clustering, klfd.clustering.cluster_methods) and the order
tie-break of split components."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.clustering.cluster_methods import CLUSTERINGS, cluster_with
from klfd.clustering.clustering import cluster_keyframes
from klfd.clustering.count_clustering import cluster_by_keyframe_count, selected_count
from klfd.clustering.graph_cut import graph_cut_clusters
from klfd.clustering.ordered_assignment import ordered_assignment
from klfd.clustering.ordered_split import split_to_one_per_sequence
from klfd.demonstration import Demonstration
from klfd.dtw.alignment import align_sequences
from klfd.learning import LearningConfig


def cluster_of_each_keyframe(clusters, lengths) -> list[np.ndarray]:
    index = [np.full(n, -1) for n in lengths]
    for position, cluster in enumerate(clusters):
        for sequence, keyframe in cluster.members:
            assert index[sequence][keyframe] == -1, "a keyframe is in two clusters"
            index[sequence][keyframe] = position
    return index


def assert_partition_in_order(clusters, sequences, strictly: bool = False) -> None:
    for per_sequence in cluster_of_each_keyframe(clusters, [len(s) for s in sequences]):
        assert np.all(per_sequence >= 0), "a keyframe is in no cluster"
        steps = np.diff(per_sequence)
        assert np.all(steps > 0) if strictly else np.all(steps >= 0), "a sequence runs backwards through the clusters"


def brute_force_assignment(cost: np.ndarray, one_per_cluster: bool) -> float:
    n, m = cost.shape
    ranges = (itertools.combinations(range(m), n) if one_per_cluster
              else itertools.combinations_with_replacement(range(m), n))
    return min(sum(cost[i, j] for i, j in enumerate(choice)) for choice in ranges)


@settings(max_examples=120, deadline=None)
@given(st.integers(1, 5), st.integers(1, 6), st.booleans(), st.integers(0, 10_000))
def test_ordered_assignment_is_the_exact_minimum_and_respects_the_order(n, m, one_per_cluster, seed):
    if one_per_cluster and n > m:
        with pytest.raises(ValueError, match="one cluster each"):
            ordered_assignment(np.zeros((n, m)), True)
        return
    cost = np.random.default_rng(seed).integers(0, 5, (n, m)).astype(float)
    indices, total = ordered_assignment(cost, one_per_cluster)
    assert total == pytest.approx(brute_force_assignment(cost, one_per_cluster))
    assert total == pytest.approx(cost[np.arange(n), indices].sum())
    assert np.all(np.diff(indices) > 0) if one_per_cluster else np.all(np.diff(indices) >= 0)
    assert 0 <= indices.min() and indices.max() < m


def test_ordered_split_separates_a_chain_along_a_curve_into_one_keyframe_per_sequence():
    # Two passes over one quarter circle, keyframes at different places: DTW
    # maps both ends of the short one onto the long one's middle, so
    # connected components make one cluster of the middle and the end.
    angles_a = np.radians([0, 30, 60, 90])
    angles_b = np.radians([0, 40, 90])
    a = 100 * np.column_stack([np.cos(angles_a), np.sin(angles_a)])
    b = 100 * np.column_stack([np.cos(angles_b), np.sin(angles_b)])
    sequences = [a, b]
    alignment = align_sequences(sequences)
    coarse = cluster_keyframes(alignment)
    assert max(np.bincount(c.members[:, 0]).max() for c in coarse) >= 2  # the chain
    split = split_to_one_per_sequence(alignment, coarse, sequences)
    assert_partition_in_order(split, sequences, strictly=True)
    for cluster in split:
        assert len(np.unique(cluster.members[:, 0])) == len(cluster.members)
    assert len(split) == 4
    # b's 40-degree keyframe pairs with the nearer of a's 30 and 60
    assert [c.members.tolist() for c in split] == [[[0, 0], [1, 0]], [[0, 1], [1, 1]], [[0, 2]], [[0, 3], [1, 2]]]


def test_ordered_split_leaves_clusters_with_one_keyframe_per_sequence_alone():
    sequence = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]])
    sequences = [sequence, sequence + 0.1]
    alignment = align_sequences(sequences)
    clusters = cluster_keyframes(alignment)
    assert split_to_one_per_sequence(alignment, clusters, sequences) == clusters


keyframe_sequences = st.lists(
    arrays(np.float64, st.tuples(st.integers(1, 6), st.just(2)), elements=st.floats(-5, 5)), min_size=1, max_size=4
)


@settings(max_examples=60, deadline=None)
@given(keyframe_sequences, st.sampled_from(CLUSTERINGS))
def test_every_clustering_partitions_the_keyframes_in_order(sequences, name):
    alignment = align_sequences(sequences)
    clusters = cluster_with(name, alignment, sequences)
    assert_partition_in_order(clusters, sequences)
    if name == "ordered-split":
        for cluster in clusters:
            assert len(np.unique(cluster.members[:, 0])) == len(cluster.members)
    if name.endswith("-count"):
        counts = [len(s) for s in sequences]
        assert len(clusters) == selected_count(counts, name.split("-")[0])


def test_graph_cut_breaks_a_chained_component_at_its_weakest_link():
    # The short sequence's middle keyframe sits between two of the long one's;
    # the 1/distance weights keep it with the near one.
    long = np.array([[0.0, 0.0], [10.0, 0.0], [11.0, 0.0], [20.0, 0.0]])
    short = np.array([[0.0, 0.0], [10.5, 0.0], [20.0, 0.0]])
    sequences = [long, short]
    alignment = align_sequences(sequences)
    assert any(np.bincount(c.members[:, 0]).max() >= 2 for c in cluster_keyframes(alignment))
    clusters = graph_cut_clusters(alignment, sequences)
    assert_partition_in_order(clusters, sequences)
    for cluster in clusters:
        assert len(np.unique(cluster.members[:, 0])) == len(cluster.members)
    assert len(clusters) == 4


def test_median_and_max_count_initialise_from_those_demonstrations_and_map_the_others_in_order():
    base = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    short = base[[0, 2, 3]] + 0.5
    extra = np.insert(base, 2, [[14.0, 0.0]], axis=0)  # one keyframe more, between 10 and 20
    sequences = [base, base + 1.0, short, extra]
    assert selected_count([4, 4, 3, 5], "median") == 4 and selected_count([5, 6, 7, 8], "median") == 6
    alignment = align_sequences(sequences)
    median = cluster_by_keyframe_count(alignment, sequences, "median")
    assert [c.members.tolist() for c in median] == [
        [[0, 0], [1, 0], [2, 0], [3, 0]],
        [[0, 1], [1, 1], [3, 1], [3, 2]],  # the extra 14 goes with 10.5, the nearer centre
        [[0, 2], [1, 2], [2, 1], [3, 3]],
        [[0, 3], [1, 3], [2, 2], [3, 4]],
    ]
    maximum = cluster_by_keyframe_count(alignment, sequences, "max")
    assert [len(c) for c in maximum] == [4, 3, 1, 4, 4]  # 14 alone: only the initialising sequence has it
    assert_partition_in_order(maximum, sequences)


def test_split_components_no_sequence_orders_follow_the_keyframes_phase():
    # Three sequences pass a vertical stroke with one keyframe each at
    # different heights, all aligned to one average point; the threshold
    # cuts them apart. Their order must follow time, not component numbers.
    down = [np.array([[0.0, 0.0], [0.0, y], [0.0, 100.0]]) for y in (60.0, 20.0, 40.0)]
    phases = [np.array([0.0, y / 100.0, 1.0]) for y in (60.0, 20.0, 40.0)]
    alignment = align_sequences(down)
    clusters = cluster_keyframes(alignment, distance_threshold=5.0, sequences=down, phases=phases)
    middle = [c.members.tolist() for c in clusters[1:-1]]
    assert middle == [[[1, 1]], [[2, 1]], [[0, 1]]]  # 20, 40, 60: along the stroke


def test_learning_config_takes_the_clustering_and_rejects_bad_combinations():
    assert LearningConfig().clustering == "connected"
    assert LearningConfig(clustering="graph-cut").clustering == "graph-cut"
    with pytest.raises(ValueError, match="LearningConfig.clustering"):
        LearningConfig(clustering="kmeans")
    with pytest.raises(ValueError, match="LearningConfig.clustering.*own stopping rule"):
        LearningConfig(clustering="median-count", cluster_distance_threshold=1.0)
    assert LearningConfig(clustering="ordered-split", cluster_distance_threshold=1.0).cluster_distance_threshold == 1.0


def _circle_drag(seed: int) -> Demonstration:
    """A circle of radius 80 drawn in about 2.5 s, minimum-jerk in angle,
    with slow drift of the radius, so keyframes land at different angles."""
    from klfd.demonstration import Demonstration

    rng = np.random.default_rng(seed)
    duration = 2.5 * float(np.exp(rng.normal(0.0, 0.15)))
    t = np.arange(0.0, duration, 1 / 60)
    tau = t / t[-1]
    angle = 2 * np.pi * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    radius = 80 + 6 * np.sin(angle * rng.uniform(1, 3) + rng.uniform(0, 2 * np.pi))
    return Demonstration(t, np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]))


@pytest.mark.parametrize("name", CLUSTERINGS)
def test_learning_with_each_clustering_keeps_the_start_and_end_and_records_the_choice(name):
    from klfd.learning import learn_stages

    demos = [_circle_drag(seed) for seed in range(4)]
    stages = learn_stages(demos, LearningConfig(threshold=4.0, clustering=name))
    spd = stages.spd
    assert spd.metadata["config"]["clustering"] == name
    reproduction = spd.reproduce()
    assert np.all(np.isfinite(reproduction.x))
    starts = np.mean([d.x[0] for d in stages.demonstrations], axis=0)
    ends = np.mean([d.x[-1] for d in stages.demonstrations], axis=0)
    assert np.linalg.norm(reproduction.x[0] - starts) < 5.0
    assert np.linalg.norm(reproduction.x[-1] - ends) < 5.0


def test_on_circles_connected_components_chain_and_the_one_per_demo_split_follows_the_curve():
    from klfd.learning import learn_stages
    from klfd.metrics import normalized_dtw_cost

    demos = [_circle_drag(seed) for seed in range(4)]
    angle = np.linspace(0.0, 2 * np.pi, 503)
    circle = 80 * np.column_stack([np.cos(angle), np.sin(angle)])
    connected = learn_stages(demos, LearningConfig(threshold=4.0))
    split = learn_stages(demos, LearningConfig(threshold=4.0, clustering="ordered-split"))
    counts = [s.n_keyframes for s in connected.keyframe_sequences]
    assert len(connected.clusters) < max(counts)
    assert any(np.bincount(c.members[:, 0]).max() > 1 for c in connected.clusters)
    assert len(split.clusters) >= max(counts)
    cost = {name: normalized_dtw_cost(stages.spd.reproduce().x, circle)
            for name, stages in (("connected", connected), ("split", split))}
    assert cost["split"] < cost["connected"]


@settings(max_examples=60, deadline=None)
@given(keyframe_sequences)
def test_connected_components_never_outnumber_the_shortest_sequence(sequences):
    # A cluster boundary needs every sequence to move on to its next keyframe.
    clusters = cluster_keyframes(align_sequences(sequences))
    assert len(clusters) <= min(len(s) for s in sequences)
