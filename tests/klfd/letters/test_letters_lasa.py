"""LASA handwriting as trajectory demonstrations, and leave-one-out scoring on it."""

import numpy as np
import pytest

from klfd.errors import UserError
from klfd.letters.lasa import LASA_LETTERS, LASA_SHAPES, lasa_directory, load_shape, read_shape_mm
from workstation.letters.experiment import Cell, ExperimentConfig, score_leave_one_out


def test_the_data_files_ship_with_the_installed_package():
    directory = lasa_directory()
    assert len(LASA_SHAPES) == 30 and set(LASA_LETTERS.items()) <= set(LASA_SHAPES.items())
    assert sorted(LASA_SHAPES.values()) == sorted(path.stem for path in directory.glob("*.mat"))


def test_a_shape_has_seven_demonstrations_of_1000_samples_in_millimetres():
    raw = read_shape_mm("GShape")
    assert len(raw) == 7
    assert all(t.shape == (1000,) and pos.shape == (1000, 2) for t, pos in raw)
    np.testing.assert_allclose(raw[0][1][-1], [0.0, 0.0], atol=1e-6)  # LASA motions end at the origin


def test_loaded_shape_is_scaled_onto_the_canvas_with_y_down():
    raw = read_shape_mm("LShape")
    demos = load_shape("L")
    points = np.concatenate([d.x for d in demos])
    extent = points.max(axis=0) - points.min(axis=0)
    assert extent.max() == pytest.approx(220.0, abs=1.0)
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    np.testing.assert_allclose(centre, [160, 160], atol=1.0)
    # millimetres up are pixels down: L starts at its top (largest y in mm) and ends at its bottom right
    assert raw[0][1][0, 1] > raw[0][1][-1, 1] and demos[0].x[0, 1] < demos[0].x[-1, 1]


def test_demonstrations_are_trajectories_from_time_zero_at_60_hz():
    raw = read_shape_mm("CShape")
    for (t, _), demo in zip(raw, load_shape("C")):
        assert demo.kind == "TD" and demo.t[0] == 0.0
        assert demo.duration == pytest.approx(t[-1] - t[0])
        np.testing.assert_allclose(np.diff(demo.t)[:-1], 1 / 60)


def test_unknown_letter_names_the_shapes():
    with pytest.raises(UserError, match="no shape for 'Q'"):
        load_shape("Q")


def test_leave_one_out_scores_every_held_out_demonstration():
    demos = load_shape("J")[:3]
    rows = score_leave_one_out(Cell("J", "TD", demos, ["a", "b", "c"]), ExperimentConfig(gmm_components=(5,)))
    assert [(r["method"], r["demo"]) for r in rows] == [(m, i) for i in range(3)
                                                        for m in ("demos", "klfd", "klfd:paper", "gmm_gmr")]
    costs = np.array([r["cost"] for r in rows])
    # handwriting repeats itself to within a few pixels on a 220-px shape
    assert np.all(np.isfinite(costs)) and np.all(costs > 0) and np.all(costs < 30)


def test_multi_models_reproduction_follows_one_way_into_the_end():
    """Regression: on MULTI_MODELS_1 (ways from the left, the top and the right into
    one end) the aligned learner averaged across the ways, a short path from the
    centroid of the starts that cost 100 px against the held-out right-hand way."""
    from klfd.learning import learn_stages
    from klfd.metrics import normalized_dtw_cost, resample_by_arc_length
    from workstation.presets import LETTERS

    demos = load_shape("MULTI_MODELS_1")
    held_out, others = demos[0], demos[1:]
    reference = resample_by_arc_length(held_out.x, 1.0)
    stages = learn_stages(others, LETTERS)
    averaged = learn_stages(others, LETTERS.replace(mode_gap=None))
    assert len(np.unique(stages.dense_alignment.modes)) == 3
    followed = stages.dense_alignment.followed
    assert all(sorted(m[:, 0].tolist()) == followed.tolist() for m in stages.cluster_members)
    modes_cost = normalized_dtw_cost(stages.spd.reproduce().x, reference)
    averaged_cost = normalized_dtw_cost(averaged.spd.reproduce().x, reference)
    assert averaged_cost > 90.0 and modes_cost < 0.7 * averaged_cost
    # the reproduction starts where the followed way's demonstrations start, not between the ways
    starts = np.array([others[i].x[0] for i in followed])
    assert np.linalg.norm(stages.spd.reproduce().x[0] - starts.mean(axis=0)) < 5.0
