"""LASA handwriting as trajectory demonstrations, and leave-one-out scoring on it."""

import numpy as np
import pytest

from klfd.errors import UserError
from workstation.letters.experiment import Cell, ExperimentConfig, score_leave_one_out
from klfd.letters.lasa import LASA_LETTERS, lasa_directory, load_shape, read_shape_mm


def test_the_data_files_ship_with_the_installed_package():
    directory = lasa_directory()
    for name in LASA_LETTERS.values():
        assert (directory / f"{name}.mat").is_file()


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
    assert [(r["method"], r["demo"]) for r in rows] == [(m, i) for i in range(3) for m in ("demos", "klfd", "gmm_gmr")]
    costs = np.array([r["cost"] for r in rows])
    # handwriting repeats itself to within a few pixels on a 220-px shape
    assert np.all(np.isfinite(costs)) and np.all(costs > 0) and np.all(costs < 30)
