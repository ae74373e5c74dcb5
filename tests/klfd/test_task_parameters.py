"""Task-parameterised KLfD (``klfd.task_learning``, ``klfd.task_spd``): one
frame is today's SPD bit for bit; two objects moved independently are each
followed by the phases that sit on them; files round-trip and old files load."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from klfd.errors import ModelFormatError
from klfd.frames import FramePose
from klfd.learning import LearningConfig, learn_stages
from klfd.quaternion import log_map
from klfd.spd.model import SPD
from klfd.task_learning import learn_task_stages
from klfd.task_spd import TaskParameterisedSPD
from klfd.two_object_demonstrations import (
    ABOVE,
    DOWN,
    SCOOP,
    TEACHING_BOWLS,
    TEACHING_CUPS,
    in_base,
    two_object_set,
    yaw_pose,
)
from tests.klfd.test_pour_tilt import pour_demonstrations
from workstation.presets import ROBOT, ROBOT_PAPER

DATA = Path(__file__).resolve().parents[1] / "data"
IDENTITY = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
NEW_PAIRS = [  # (bowl, cup) placements (x, y, yaw), none of them taught, several outside the taught yaws
    ((0.60, -0.12, 0.45), (0.40, 0.34, -0.40)),
    ((0.42, -0.34, -0.50), (0.60, 0.14, 0.50)),
    ((0.50, -0.25, 0.00), (0.45, 0.28, 0.30)),
    ((0.58, -0.30, 0.20), (0.55, 0.20, -0.25)),
]


def _spd_arrays_equal(a: SPD, b: SPD) -> bool:
    names = ("means", "covariances", "velocities", "accelerations", "durations", "member_counts")
    return all(np.array_equal(getattr(a, n), getattr(b, n)) for n in names) and a.quaternion_start == b.quaternion_start


@pytest.mark.parametrize("config", [ROBOT, ROBOT_PAPER, ROBOT.replace(keyframe_velocities=True)],
                         ids=["aligned", "paper", "kfv"])
def test_one_frame_model_file_and_reproduction_are_todays_bit_for_bit_on_recorded_pours(config, tmp_path):
    demos = pour_demonstrations()  # recorded tool poses, in the cup's frame
    today = learn_stages(demos, config).spd
    model = learn_task_stages(demos, [{"object": IDENTITY} for _ in demos], config).model
    frame_model = model.frame_model("object")
    assert _spd_arrays_equal(frame_model, today) and frame_model.metadata == today.metadata
    today.save(tmp_path / "today.json")
    model.save(tmp_path / "task.json")
    assert (tmp_path / "task.json").read_bytes() == (tmp_path / "today.json").read_bytes()
    reproduced = model.reproduce({"object": IDENTITY})
    expected = today.reproduce()
    for name in ("t", "x", "velocity", "acceleration"):
        assert np.array_equal(getattr(reproduced.trajectory, name), getattr(expected, name))
    assert np.all(reproduced.position_weights == 1.0)


def test_a_one_frame_model_of_the_recorded_pours_is_the_file_the_code_before_task_frames_wrote(tmp_path):
    # tests/data/pour_spd_before_task_frames.json: ROBOT on the recorded pours, learned and saved before task frames
    # existed
    demos = pour_demonstrations()
    model = learn_task_stages(demos, [{"object": IDENTITY} for _ in demos], ROBOT).model
    model.save(tmp_path / "pour.json")
    written = json.loads((tmp_path / "pour.json").read_text())
    before = json.loads((DATA / "pour_spd_before_task_frames.json").read_text())
    # Same keys, strings, counts and shapes; floats equal up to the last bits a
    # different CPU's floating point kernels may change (the file was written on another machine).
    _assert_same_file_content(written, before, where="pour.json")


def _assert_same_file_content(written, before, where: str) -> None:
    if isinstance(before, dict):
        assert isinstance(written, dict) and sorted(written) == sorted(before), where
        for key in before:
            _assert_same_file_content(written[key], before[key], f"{where}.{key}")
    elif isinstance(before, list):
        assert isinstance(written, list) and len(written) == len(before), where
        for index, (a, b) in enumerate(zip(written, before)):
            _assert_same_file_content(a, b, f"{where}[{index}]")
    elif isinstance(before, float):
        assert isinstance(written, float) and np.isclose(written, before, rtol=1e-9, atol=1e-12), where
    else:
        assert type(written) is type(before) and written == before, where


def test_a_file_written_before_task_frames_loads_as_a_one_frame_model_and_saves_back_identically(tmp_path):
    path = DATA / "spd_file_before_task_frames.json"
    model = TaskParameterisedSPD.load(path, single_frame_name="cup")
    assert model.frame_names == ("cup",)
    assert _spd_arrays_equal(model.frame_model("cup"), SPD.load(path))
    model.save(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()
    trajectory = model.reproduce({"cup": IDENTITY}).trajectory
    assert np.array_equal(trajectory.x, SPD.load(path).reproduce().x)


def test_default_configuration_writes_no_new_fields_into_the_model_metadata():
    config = LearningConfig().to_dict()
    assert "reproduction" not in config and "covariance_jerk_weight" not in config
    assert LearningConfig(reproduction="covariance").to_dict()["reproduction"] == "covariance"


@pytest.fixture(scope="module")
def two_object_model():
    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS, seed=0)
    return demos, frames, learn_task_stages(demos, frames, ROBOT).model


def _nearest_cluster(spd: SPD, position: np.ndarray) -> int:
    return int(np.argmin(np.linalg.norm(spd.means[:, :3] - position, axis=1)))


@pytest.mark.parametrize("bowl, cup", NEW_PAIRS)
def test_the_point_on_each_object_is_reproduced_on_that_object_wherever_the_other_goes(two_object_model, bowl, cup):
    _, _, model = two_object_model
    bowl_pose, cup_pose = yaw_pose(*bowl), yaw_pose(*cup)
    result = model.reproduce({"base": IDENTITY, "bowl": bowl_pose, "cup": cup_pose})
    for pose, frame in ((bowl_pose, "bowl"), (cup_pose, "cup")):
        position, orientation = in_base(pose, ABOVE[None], DOWN[None])
        k = _nearest_cluster(result.spd, position[0])
        assert np.linalg.norm(result.spd.means[k, :3] - position[0]) < 2e-3
        assert np.linalg.norm(log_map(result.spd.means[k, 3:], orientation[0])) < 0.01
        weights = dict(zip(result.frame_names, result.position_weights[k]))
        assert max(weights, key=weights.get) == frame
    bottom = in_base(bowl_pose, SCOOP[1:2], DOWN[None])[0][0]  # the scoop's lowest point, on the bowl
    assert np.min(np.linalg.norm(result.trajectory.x[:, :3] - bottom, axis=1)) < 3e-3
    start = result.spd.means[0, :3]  # the start pose sits in the base
    assert np.linalg.norm(start - np.array([0.35, 0.0, 0.45])) < 2e-3


def test_a_single_object_frame_cannot_follow_the_other_object(two_object_model):
    demos, frames, _ = two_object_model
    bowl_only = learn_task_stages(demos, [{"bowl": f["bowl"]} for f in frames], ROBOT).model
    bowl_pose, cup_pose = yaw_pose(*NEW_PAIRS[0][0]), yaw_pose(*NEW_PAIRS[0][1])
    spd = bowl_only.reproduce({"bowl": bowl_pose}).spd
    above_cup = in_base(cup_pose, ABOVE[None], DOWN[None])[0][0]
    assert np.linalg.norm(spd.means[_nearest_cluster(spd, above_cup), :3] - above_cup) > 0.03


def test_per_sample_frame_poses_equal_to_the_fixed_ones_give_the_same_model(two_object_model):
    demos, frames, model = two_object_model
    per_sample = [{name: (np.tile(p, (demo.n_samples, 1)), np.tile(q, (demo.n_samples, 1)))
                   for name, (p, q) in f.items()}
                  for demo, f in zip(demos, frames)]
    again = learn_task_stages(demos, per_sample, ROBOT).model
    for name in model.frame_names:
        np.testing.assert_allclose(again.frame_model(name).means, model.frame_model(name).means, atol=1e-12)


def test_chain_stages_learned_elsewhere_give_the_same_model_and_must_be_of_the_same_demonstrations(
        two_object_model):
    demos, frames, model = two_object_model
    given = learn_task_stages(demos, frames, ROBOT, stages=learn_stages(demos, ROBOT)).model
    assert json.dumps(given.to_json_dict(), sort_keys=True, default=str) == json.dumps(
        model.to_json_dict(), sort_keys=True, default=str)
    with pytest.raises(ValueError, match="stages: learned from 2 demonstrations, given 3"):
        learn_task_stages(demos[:3], frames[:3], ROBOT, stages=learn_stages(demos[:2], ROBOT))


def test_two_frame_model_round_trips_through_its_file(two_object_model, tmp_path):
    _, _, model = two_object_model
    path = model.save(tmp_path / "scoop_pour.json")
    assert json.loads(path.read_text())["format"] == "klfd.task_spd"
    loaded = TaskParameterisedSPD.load(path)
    assert loaded.frame_names == model.frame_names and loaded.covariance_floor == model.covariance_floor
    poses = {"base": IDENTITY, "bowl": yaw_pose(*NEW_PAIRS[1][0]), "cup": yaw_pose(*NEW_PAIRS[1][1])}
    assert np.array_equal(loaded.reproduce(poses).trajectory.x, model.reproduce(poses).trajectory.x)


def test_bad_frames_and_files_are_named(two_object_model, tmp_path):
    demos, frames, model = two_object_model
    with pytest.raises(ValueError, match=r"frames\[1\]: expected the frames"):
        learn_task_stages(demos, [frames[0], {"bowl": frames[1]["bowl"]}] + frames[2:], ROBOT)
    with pytest.raises(ValueError, match="frame poses: expected exactly the frames"):
        model.reproduce({"bowl": IDENTITY})
    with pytest.raises(ValueError, match="positions: expected shape"):
        learn_task_stages(demos, [{**f, "cup": (np.zeros((2, 3)), f["cup"][1])} for f in frames], ROBOT)
    broken = tmp_path / "broken.json"
    document = model.to_json_dict()
    del document["models"]["cup"]
    broken.write_text(json.dumps(document))
    with pytest.raises(ModelFormatError, match="broken.json: field 'models'"):
        TaskParameterisedSPD.load(broken)
    with pytest.raises(ValueError, match="frame pose"):
        FramePose([0.0, 0.0], [0.0, 0.0, 0.0, 1.0])


def test_the_configuration_selects_the_covariance_aware_reproduction_and_keeps_quintics_by_default(two_object_model):
    demos, frames, model = two_object_model
    poses = {"base": IDENTITY, "bowl": yaw_pose(*NEW_PAIRS[0][0]), "cup": yaw_pose(*NEW_PAIRS[0][1])}
    assert np.array_equal(model.reproduce(poses).trajectory.x, model.reproduce(poses, method="quintic").trajectory.x)
    covariance_model = learn_task_stages(demos, frames, ROBOT.replace(reproduction="covariance")).model
    by_config = covariance_model.reproduce(poses).trajectory.x
    assert np.array_equal(by_config, model.reproduce(poses, method="covariance").trajectory.x)
    assert not np.array_equal(by_config, model.reproduce(poses).trajectory.x)
    bottom = in_base(yaw_pose(*NEW_PAIRS[0][0]), SCOOP[1:2], DOWN[None])[0][0]
    assert np.min(np.linalg.norm(by_config[:, :3] - bottom, axis=1)) < 3e-3
