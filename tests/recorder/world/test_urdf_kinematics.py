"""Link transforms from joint positions and the URDF (recorder/world/urdf_kinematics.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from recorder.world.urdf_kinematics import UrdfKinematics

ARM = """<robot name="two">
  <link name="base"/><link name="upper"/><link name="lower"/><link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0.3 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="tool" type="fixed"><parent link="lower"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>"""


def test_transforms_follow_origin_then_joint_rotation():
    kinematics = UrdfKinematics(ARM, ["elbow", "shoulder"])
    assert kinematics.frames == [("base", "world"), ("upper", "base"), ("lower", "upper"), ("tip", "lower")]
    rows = kinematics.transforms(np.array([[0.4, math.pi / 2], [0.0, 0.0]]))
    assert rows.shape == (2, 4, 7)
    np.testing.assert_allclose(rows[0, 0], [0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(rows[0, 1], [0, 0, 0.5, 0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    # rpy roll 90 deg, then 0.4 rad about the rotated z axis: q = qx(90) * qz(0.4)
    a, s, c = math.sqrt(0.5), math.sin(0.2), math.cos(0.2)
    expected = [a * c, -a * s, a * s, a * c]
    np.testing.assert_allclose(rows[0, 2, 3:], expected, atol=1e-12)
    np.testing.assert_allclose(rows[1, 3], [0.2, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(np.linalg.norm(rows[..., 3:], axis=-1), 1.0)


def test_unsupported_or_unrecorded_joints_are_rejected():
    with pytest.raises(ValueError, match="'elbow' is not among the recorded joints"):
        UrdfKinematics(ARM, ["shoulder"])
    with pytest.raises(ValueError, match="prismatic"):
        UrdfKinematics(ARM.replace('name="elbow" type="revolute"', 'name="elbow" type="prismatic"'), ["shoulder"])
