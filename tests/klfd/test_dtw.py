"""DTW (klfd.dtw): exact cost = sum of Euclidean distances along the optimal
warping path; the path is monotone and covers both ends."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from klfd.dtw.distance import dtw, dtw_cost, pairwise_dtw_costs


def brute_force_dtw_cost(a: np.ndarray, b: np.ndarray) -> float:
    """Minimum over every monotone path (enumerated, no dynamic programming)."""
    n, m = len(a), len(b)
    distance = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    best = np.inf

    def walk(i, j, total):
        nonlocal best
        total += distance[i, j]
        if (i, j) == (n - 1, m - 1):
            best = min(best, total)
            return
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            if i + di < n and j + dj < m:
                walk(i + di, j + dj, total)

    walk(0, 0, 0.0)
    return best


def dynamic_programming_dtw_cost(a: np.ndarray, b: np.ndarray) -> float:
    """Textbook full-matrix recursion in plain Python."""
    n, m = len(a), len(b)
    accumulated = np.full((n + 1, m + 1), np.inf)
    accumulated[0, 0] = 0.0
    for i in range(n):
        for j in range(m):
            step = min(accumulated[i, j], accumulated[i, j + 1], accumulated[i + 1, j])
            accumulated[i + 1, j + 1] = np.linalg.norm(a[i] - b[j]) + step
    return float(accumulated[n, m])


def assert_valid_path(path: np.ndarray, n: int, m: int) -> None:
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == (0, 0)
    assert tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert {tuple(s) for s in steps} <= {(1, 0), (0, 1), (1, 1)}


def path_sum(a: np.ndarray, b: np.ndarray, path: np.ndarray) -> float:
    return float(np.linalg.norm(a[path[:, 0]] - b[path[:, 1]], axis=1).sum())


small_sequences = st.integers(1, 4).flatmap(
    lambda d: st.tuples(
        *(
            arrays(np.float64, st.tuples(st.integers(1, 9), st.just(d)), elements=st.floats(-100, 100, width=32))
            for _ in range(2)
        )
    )
)


def test_matches_exhaustive_enumeration_of_paths_on_small_random_inputs():
    rng = np.random.default_rng(3)
    for n, m, d in itertools.product((1, 2, 5), (1, 3, 6), (1, 3)):
        a = rng.standard_normal((n, d))
        b = rng.standard_normal((m, d))
        cost, path = dtw(a, b)
        assert cost == pytest.approx(brute_force_dtw_cost(a, b), rel=1e-12)
        assert_valid_path(path, n, m)


def test_matches_plain_dynamic_programming_on_random_inputs():
    rng = np.random.default_rng(4)
    for _ in range(30):
        n, m, d = rng.integers(1, 25, size=3)
        a = rng.standard_normal((n, d))
        b = rng.standard_normal((m, d))
        assert dtw(a, b)[0] == pytest.approx(dynamic_programming_dtw_cost(a, b), rel=1e-12)


def test_time_warped_copy_by_exact_duplication_costs_zero_and_maps_each_copy_to_its_original():
    rng = np.random.default_rng(5)
    original = np.cumsum(rng.standard_normal((40, 3)), axis=0)
    repeats = rng.integers(1, 4, size=len(original))
    warped_index = np.repeat(np.arange(len(original)), repeats)
    warped = original[warped_index]
    cost, path = dtw(original, warped)
    assert cost == 0.0
    assert np.array_equal(path[:, 0], warped_index)
    assert np.array_equal(path[:, 1], np.arange(len(warped)))


def test_warped_sampling_of_a_curve_costs_less_than_the_unwarped_comparison():
    times = np.linspace(0.0, 1.0, 60)
    curve = np.column_stack([np.sin(2 * np.pi * times), np.cos(2 * np.pi * times)])
    warped_times = times**1.5
    warped = np.column_stack([np.sin(2 * np.pi * warped_times), np.cos(2 * np.pi * warped_times)])
    diagonal_cost = float(np.linalg.norm(curve - warped, axis=1).sum())
    assert dtw(curve, warped)[0] < 0.5 * diagonal_cost


def test_same_cost_as_dtaidistance_euclidean_warping_path():
    dtw_cc = pytest.importorskip("dtaidistance.dtw_cc")
    rng = np.random.default_rng(6)
    for n, m in ((20, 20), (50, 37)):
        a = rng.standard_normal((n, 7))
        b = rng.standard_normal((m, 7))
        _, reference = dtw_cc.warping_path_ndim(a, b, ndim=7, include_distance=True, inner_dist="euclidean")
        assert dtw(a, b)[0] == reference
        assert dtw_cost(a, b) == reference


@settings(max_examples=150, deadline=None)
@given(small_sequences)
def test_cost_is_symmetric_and_equals_the_sum_along_its_path(pair):
    a, b = pair
    cost, path = dtw(a, b)
    reverse_cost, reverse_path = dtw(b, a)
    assert cost == reverse_cost == dtw_cost(a, b) == dtw_cost(b, a)
    assert_valid_path(path, len(a), len(b))
    assert_valid_path(reverse_path, len(b), len(a))
    assert max(len(a), len(b)) <= len(path) <= len(a) + len(b) - 1
    assert path_sum(a, b, path) == pytest.approx(cost, rel=1e-9, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 12), st.integers(1, 4)), elements=st.floats(-1e3, 1e3)))
def test_identical_input_costs_zero_along_the_diagonal(a):
    cost, path = dtw(a, a.copy())
    assert cost == 0.0
    assert np.array_equal(path, np.column_stack([np.arange(len(a))] * 2))


def test_one_dimensional_input_is_treated_as_one_column():
    a = np.array([0.0, 1.0, 3.0, 2.0])
    b = np.array([0.0, 2.0, 2.0])
    cost, path = dtw(a, b)
    column_cost, column_path = dtw(a[:, None], b[:, None])
    assert cost == column_cost == dtw_cost(a, b)
    assert np.array_equal(path, column_path)
    assert cost == pytest.approx(brute_force_dtw_cost(a[:, None], b[:, None]))


def test_strided_integer_and_float32_inputs_give_the_same_result_as_contiguous_float64():
    rng = np.random.default_rng(7)
    a = rng.integers(-5, 5, size=(30, 6)).astype(np.float64)
    b = rng.integers(-5, 5, size=(20, 6)).astype(np.float64)
    expected_cost, expected_path = dtw(a[::2, ::2], b[:, ::2].copy())
    for a_variant, b_variant in (
        (a[::2, ::2], b[:, ::2]),
        (a[::2, ::2].astype(np.int64), b[:, ::2].astype(np.float32)),
        (np.asfortranarray(a[::2, ::2]), b[:, ::2].tolist()),
    ):
        cost, path = dtw(a_variant, b_variant)
        assert cost == expected_cost
        assert np.array_equal(path, expected_path)
        assert dtw_cost(a_variant, b_variant) == expected_cost


@pytest.mark.parametrize(
    ("a", "b", "named"),
    [
        (np.zeros((0, 2)), np.zeros((3, 2)), "a:"),
        (np.zeros((3, 2)), np.zeros((0, 2)), "b:"),
        (np.zeros((3, 0)), np.zeros((3, 0)), "a:"),
        ([], [1.0], "a:"),
        (np.zeros((3, 2)), np.zeros((4, 3)), "b:"),
        (np.zeros((3, 2, 1)), np.zeros((3, 2)), "a:"),
        (np.zeros((3, 2)), np.zeros((3, 2, 1)), "b:"),
    ],
)
def test_bad_shapes_raise_value_error_naming_the_argument(a, b, named):
    for function in (dtw, dtw_cost):
        with pytest.raises(ValueError, match=named):
            function(a, b)


def test_non_finite_samples_raise_value_error():
    a = np.zeros((5, 2))
    b = np.ones((4, 2))
    b[2, 1] = np.nan
    for function in (dtw, dtw_cost):
        with pytest.raises(ValueError, match="NaN or inf"):
            function(a, b)
    b[2, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        dtw(a, b)


def test_pairwise_costs_are_symmetric_with_zero_diagonal_and_match_single_calls():
    rng = np.random.default_rng(8)
    sequences = [rng.standard_normal((length, 3)) for length in (5, 9, 1, 14)]
    matrix = pairwise_dtw_costs(sequences)
    assert matrix.shape == (4, 4)
    assert np.array_equal(matrix, matrix.T)
    assert np.all(np.diag(matrix) == 0.0)
    for p, q in itertools.combinations(range(4), 2):
        assert matrix[p, q] == dtw_cost(sequences[p], sequences[q]) > 0.0
    assert np.array_equal(pairwise_dtw_costs(sequences, n_threads=2), matrix)


def test_pairwise_costs_of_one_sequence_is_a_single_zero():
    assert np.array_equal(pairwise_dtw_costs([np.ones((3, 2))]), np.zeros((1, 1)))


def test_pairwise_costs_reject_empty_lists_mismatched_dimensions_and_bad_thread_counts():
    with pytest.raises(ValueError, match="sequences"):
        pairwise_dtw_costs([])
    with pytest.raises(ValueError, match=r"sequences\[2\]"):
        pairwise_dtw_costs([np.zeros((3, 2)), np.zeros((4, 2)), np.zeros((4, 3))])
    with pytest.raises(ValueError, match=r"sequences\[1\]"):
        pairwise_dtw_costs([np.zeros((3, 2)), np.zeros((0, 2))])
    with pytest.raises(ValueError, match="n_threads"):
        pairwise_dtw_costs([np.zeros((3, 2))], n_threads=0)
