"""Computed torque follows a joint spline through IK solutions: the tool stays
within a fraction of a millimetre of its planned path in free space, the plan
starts and ends at rest, and the approach joins the arm's current joints."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from evaluation.tracking_controller import ComputedTorque, execute, plan_joint_motion
from recorder.world.inverse_kinematics import IIWA_FLANGE_LINK, IIWA_URDF, InverseKinematics

TIME_STEP = 1.0 / 240.0
Q_HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])


@pytest.fixture()
def torque_arm():
    """The bare iiwa under torque control: default motors off, URDF damping off."""
    client = pybullet.connect(pybullet.DIRECT)
    arm = pybullet.loadURDF(IIWA_URDF, useFixedBase=True, physicsClientId=client)
    pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
    pybullet.setPhysicsEngineParameter(fixedTimeStep=TIME_STEP, physicsClientId=client)
    joints = list(range(7))
    for j in joints:
        pybullet.changeDynamics(arm, j, jointDamping=0.0, linearDamping=0.0, angularDamping=0.0,
                                physicsClientId=client)
    pybullet.setJointMotorControlArray(arm, joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * 7,
                                       physicsClientId=client)

    def step(torque):
        pybullet.setJointMotorControlArray(arm, joints, pybullet.TORQUE_CONTROL, forces=torque.tolist(),
                                           physicsClientId=client)
        pybullet.stepSimulation(physicsClientId=client)

    yield client, arm, step
    pybullet.disconnect(client)


def _skill(n=151, duration=3.0):
    """A rest-to-rest tool path (minimum-jerk timing) near the home pose, with its IK."""
    with InverseKinematics() as ik:
        home = ik.tool_pose(Q_HOME)
        t = np.linspace(0.0, duration, n)
        tau = t / duration
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        position = home[:3] + np.c_[0.12 * s, 0.10 * np.sin(np.pi * s), -0.08 * s]
        targets = np.hstack([position, np.tile(home[3:], (n, 1))])
        result = ik.solve(targets, Q_HOME)
    assert result.ok
    return t, result.q, position


def test_plan_starts_and_ends_at_rest_and_joins_current_joints():
    t, q, position = _skill()
    plan = plan_joint_motion(t, q, position, TIME_STEP, q_current=np.zeros(7), hold_s=0.5)
    np.testing.assert_allclose(plan.q[0], np.zeros(7))
    np.testing.assert_allclose(plan.q[plan.skill_start], q[0], atol=1e-9)
    np.testing.assert_allclose(plan.q[plan.skill_stop - 1], q[-1], atol=1e-4)
    np.testing.assert_allclose(plan.q[-1], q[-1], atol=1e-4)  # this skill ends (almost) at rest: little brake travel
    assert np.abs(plan.qd[0]).max() == 0.0 and np.abs(plan.qd[-1]).max() == 0.0
    assert np.isnan(plan.tool_position[: plan.skill_start]).all()
    assert np.isnan(plan.tool_position[plan.skill_stop:]).all()
    assert np.isfinite(plan.tool_position[plan.skill_start: plan.skill_stop]).all()
    assert plan.skill_duration == pytest.approx(3.0, abs=2 * TIME_STEP)
    # velocity and acceleration are the derivatives of position, with no jump between the parts
    numeric = np.gradient(plan.q, TIME_STEP, axis=0)
    assert np.abs(numeric - plan.qd)[1:-1].max() < 2e-2
    numeric = np.gradient(plan.qd, TIME_STEP, axis=0)
    assert np.abs(numeric - plan.qdd)[1:-1].max() < 0.5


def test_a_skill_that_starts_and_ends_moving_is_joined_smoothly():
    t, q, position = _skill()
    middle = slice(30, 120)  # cut out of the middle: moving at both ends
    plan = plan_joint_motion(t[middle], q[middle], position[middle], TIME_STEP, q_current=np.zeros(7), brake_s=0.3)
    speed = np.abs(np.gradient(q[middle], t[middle], axis=0))
    assert np.abs(plan.qd[plan.skill_start]).max() > 0.5 * speed[0].max()
    assert np.abs(plan.qd[-1]).max() == 0.0
    # without the brake the last sample's speed would have to vanish within one step
    assert np.abs(plan.qdd).max() < 30.0


def test_computed_torque_tracks_a_joint_spline_in_free_space(torque_arm):
    client, arm, step = torque_arm
    t, q, position = _skill()
    plan = plan_joint_motion(t, q, position, TIME_STEP, q_current=np.zeros(7), hold_s=0.5)
    log = execute(plan, ComputedTorque(client, arm, range(7)), step, IIWA_FLANGE_LINK)
    assert log.tracking_error_mean_m < 1e-4
    assert log.tracking_error_max_m < 1e-3
    q_end = np.array([s[0] for s in pybullet.getJointStates(arm, range(7), physicsClientId=client)])
    assert np.abs(q_end - q[-1]).max() < 1e-3
    assert log.observed_q.shape == (len(log.observed_t), 7)
    assert set(log.timings) == {"physics", "control"}


def test_weak_gains_track_worse(torque_arm):
    """The error measure responds to the controller: gains 100x lower lag more."""
    client, arm, step = torque_arm
    t, q, position = _skill()
    errors = []
    for kp, kd in ((400.0, 40.0), (4.0, 4.0)):
        for j in range(7):
            pybullet.resetJointState(arm, j, 0.0, 0.0, physicsClientId=client)
        plan = plan_joint_motion(t, q, position, TIME_STEP, q_current=np.zeros(7), hold_s=0.2)
        errors.append(execute(plan, ComputedTorque(client, arm, range(7), kp=kp, kd=kd), step,
                              IIWA_FLANGE_LINK).tracking_error_mean_m)
    assert errors[1] > 5 * errors[0]


def test_plan_rejects_non_increasing_times():
    with pytest.raises(ValueError, match="increasing"):
        plan_joint_motion(np.array([0.0, 0.0]), np.zeros((2, 7)), np.zeros((2, 3)), TIME_STEP)
