"""TP-GMM + GMR (``klfd.gmm_gmr.task_gmm_gmr``) on the two-object case with
a known answer: the scoop is reproduced on the bowl and the pour over the
cup wherever the other object goes."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR
from klfd.two_object_demonstrations import (
    DOWN,
    POUR_AT,
    SCOOP,
    TEACHING_BOWLS,
    TEACHING_CUPS,
    in_base,
    two_object_set,
    yaw_pose,
)

IDENTITY = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))


@pytest.fixture(scope="module")
def fitted():
    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS, seed=0)
    with threadpool_limits(1):
        return TaskGMMGMR(components=(5, 10), quaternion_start=3).fit(demos, frames)


def test_components_are_chosen_by_the_lowest_bic(fitted):
    assert set(fitted.bic) == {5, 10}
    assert fitted.n_components == min(fitted.bic, key=fitted.bic.get)


@pytest.mark.parametrize("bowl, cup",
                         [((0.60, -0.12, 0.45), (0.40, 0.34, -0.40)), ((0.42, -0.34, -0.50), (0.60, 0.14, 0.50))])
def test_the_scoop_follows_the_bowl_and_the_pour_the_cup(fitted, bowl, cup):
    bowl_pose, cup_pose = yaw_pose(*bowl), yaw_pose(*cup)
    path = fitted.reproduce({"base": IDENTITY, "bowl": bowl_pose, "cup": cup_pose})
    bottom = in_base(bowl_pose, SCOOP[1:2], DOWN[None])[0][0]
    pour = in_base(cup_pose, POUR_AT[None], DOWN[None])[0][0]
    assert np.min(np.linalg.norm(path.x[:, :3] - bottom, axis=1)) < 5e-3
    assert np.min(np.linalg.norm(path.x[:, :3] - pour, axis=1)) < 5e-3
    assert np.allclose(np.linalg.norm(path.x[:, 3:], axis=1), 1.0)
    assert path.covariance.shape == (len(path.t), 7, 7)


def test_frames_must_be_fixed_per_demonstration_and_named_alike(fitted):
    demos, frames = two_object_set(TEACHING_BOWLS[:1], TEACHING_CUPS[:2], seed=1)
    with pytest.raises(ValueError, match=r"frames\[1\]"):
        TaskGMMGMR(components=(2,), quaternion_start=3).fit(demos, [frames[0], {"bowl": frames[1]["bowl"]}])
    with pytest.raises(ValueError, match="frame poses: expected exactly the frames"):
        fitted.predict([0.0], {"bowl": IDENTITY})


def test_the_model_round_trips_through_its_file(fitted, tmp_path):
    path = fitted.save(tmp_path / "tp_gmm.json")
    loaded = TaskGMMGMR.load(path)
    poses = {"base": IDENTITY, "bowl": yaw_pose(0.5, -0.2, 0.1), "cup": yaw_pose(0.5, 0.3, -0.1)}
    assert np.array_equal(loaded.reproduce(poses).x, fitted.reproduce(poses).x)
    document = fitted.to_dict()
    document["priors"] = document["priors"][:-1]
    (tmp_path / "bad.json").write_text(__import__("json").dumps(document))
    from klfd.errors import ModelFormatError

    with pytest.raises(ModelFormatError, match="bad.json: field priors"):
        TaskGMMGMR.load(tmp_path / "bad.json")
