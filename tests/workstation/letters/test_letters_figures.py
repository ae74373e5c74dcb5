"""PNG figures after Figs. 3, 9, 10, 11 and 14, with and without a template underneath."""

import dataclasses

import numpy as np
import pytest
from matplotlib.image import imread

from workstation.letters.experiment import ExperimentConfig, run_experiment
from workstation.letters.figures import write_figures


@pytest.fixture(scope="module")
def result():
    return run_experiment("synthetic", ExperimentConfig(letters=("D",), n_demos=2, seed=2))


def _grey_pixels(path):
    pixels = (imread(path)[..., :3] * 255).round()
    return int((np.abs(pixels - 211) <= 2).all(axis=-1).sum())


@pytest.mark.slow
def test_every_figure_is_written_for_a_full_result(result, tmp_path):
    names = [p.name for p in write_figures(result, tmp_path)]
    assert names == ["fig14a.png", "fig14b.png", "fig09_trajectory.png", "fig10_keyframe.png", "fig11_hybrid.png",
                     "fig03_stages_D.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)  # no temporary left
    assert _grey_pixels(tmp_path / "fig09_trajectory.png") > 2000


@pytest.mark.slow
def test_without_a_template_only_trajectory_figures_and_no_grey_letter(result, tmp_path):
    trajectories = dataclasses.replace(result, scoring="leave-one-out",
                                       rows=result.rows[result.rows["input"] == "TD"],
                                       cells=[c for c in result.cells if c.input == "TD"])
    names = [p.name for p in write_figures(trajectories, tmp_path)]
    assert names == ["fig14a.png", "fig09_trajectory.png", "fig03_stages_D.png"]
    assert _grey_pixels(tmp_path / "fig09_trajectory.png") < 200
