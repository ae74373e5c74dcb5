"""KeyframeSequence, one demonstration's keyframes (§3, §4.1)."""

import numpy as np
import pytest

from klfd.keyframes import KeyframeSequence


def _fields(k=3, d=2):
    return dict(
        t=np.arange(k, dtype=float),
        x=np.zeros((k, d)),
        velocity=np.zeros((k, d)),
        acceleration=np.zeros((k, d)),
        from_trajectory=np.ones(k, bool),
        timed_interval=np.ones(k - 1, bool),
        sample_index=np.arange(k) * 10,
    )


def test_a_sequence_reports_its_size_and_durations():
    sequence = KeyframeSequence(**{**_fields(), "t": [0.0, 0.5, 2.0]})
    assert sequence.n_keyframes == len(sequence) == 3 and sequence.n_dims == 2
    np.testing.assert_allclose(sequence.durations, [0.5, 1.5])
    assert sequence.sample_index.dtype == np.int64 and sequence.from_trajectory.dtype == bool


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("velocity", np.zeros((2, 2)), r"velocity: expected shape \(3, 2\)"),
        ("timed_interval", np.ones(3, bool), r"timed_interval: expected shape \(2,\)"),
        ("t", [0.0, 1.0, 1.0], "times must increase"),
        ("x", np.full((3, 2), np.nan), "x: NaN"),
        ("sample_index", np.arange(2), "sample_index"),
    ],
)
def test_inconsistent_fields_are_rejected_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        KeyframeSequence(**{**_fields(), field: value})


def test_a_single_keyframe_is_a_valid_sequence():
    sequence = KeyframeSequence(**_fields(k=1))
    assert sequence.durations.shape == (0,)
