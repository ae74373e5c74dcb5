"""The robot in a recording (viewer_blueprints/robot_model.py): the URDF's
meshes static, the root link tied to the recording's root, and joint
transforms computed in one batch equal to Rerun's own per-joint ones."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from klfd.errors import UserError
from recorder.world import assets
from viewer_blueprints.display_geometry import quaternion_to_matrix
from viewer_blueprints.recording_files import finish, new_recording, partial_path
from viewer_blueprints.robot_model import JOINT_TRANSFORMS, ROBOT_ROOT, RobotModel
from viewer_blueprints.rrd_contents import STATIC, column_values, entity_rows


@pytest.fixture(scope="module")
def model():
    return RobotModel(assets.robot_urdf_path("spoon"))


def test_batched_transforms_equal_rerun_urdf_joint_transforms(model):
    q = np.random.default_rng(0).uniform(-2.5, 2.5, (6, len(model.joints)))
    translation, quaternion = model.joint_transforms(q)
    for n in range(q.shape[0]):
        for k, joint in enumerate(model.joints):
            reference = joint.compute_transform(float(q[n, k]), clamp=False)
            t_ref = np.asarray(reference.translation.as_arrow_array().to_pylist()[0])
            q_ref = np.asarray(reference.quaternion.as_arrow_array().to_pylist()[0])
            np.testing.assert_allclose(translation[n, k], t_ref, atol=1e-6)
            np.testing.assert_allclose(quaternion_to_matrix(quaternion[n, k]), quaternion_to_matrix(q_ref), atol=1e-6)


def test_static_model_and_joint_rows_in_a_recording(model, tmp_path):
    path = tmp_path / "robot.rrd"
    rec = new_recording("teach")
    rec.save(str(partial_path(path)))
    model.log_static(rec)
    t = np.linspace(0.0, 1.0, 25)
    q = np.outer(np.sin(t), np.linspace(0.1, 0.7, len(model.joints)))
    model.log_joint_positions(rec, rr.TimeColumn("sim_time", duration=t), q)
    finish(rec, partial_path(path), path)
    static = entity_rows(path, STATIC)
    assert any(e.startswith(f"/{model.name}/visual_geometries/") for e in static)
    assert any(e.startswith(f"/{model.name}/collision_geometries/") for e in static)
    _, parents = column_values(path, ROBOT_ROOT, "Transform3D:parent_frame")
    _, children = column_values(path, ROBOT_ROOT, "Transform3D:child_frame")
    assert parents == [["tf#/"]] and children == [[model.root_link]]
    times, frames = column_values(path, JOINT_TRANSFORMS, "Transform3D:child_frame", "sim_time")
    assert len(frames) == len(t) * len(model.joints)
    np.testing.assert_allclose(times, np.repeat(t, len(model.joints)), atol=1e-9)
    assert [f[0] for f in frames[: len(model.joints)]] == [j.child_link for j in model.joints]


def test_joint_names_select_and_order_the_columns(model):
    reordered = RobotModel(model.urdf_path, list(reversed(model.joint_names)))
    assert reordered.joint_names == list(reversed(model.joint_names))
    with pytest.raises(UserError, match="not in the URDF"):
        RobotModel(model.urdf_path, ["elbow"])
    with pytest.raises(UserError, match="URDF file not found"):
        RobotModel(model.urdf_path.parent / "missing.urdf")


def test_wrong_number_of_joint_values_is_refused(model, tmp_path):
    rec = new_recording("teach")
    rec.save(str(tmp_path / "x.rrd"))
    with pytest.raises(ValueError, match="joint positions: expected"):
        model.log_joint_positions(rec, rr.TimeColumn("sim_time", duration=[0.0]), np.zeros((1, 3)))
    rec.disconnect()
