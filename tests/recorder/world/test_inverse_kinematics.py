"""Iterative IK: converges to ~1e-5 m, stays inside joint limits, warm-starts
along a trajectory, reports unreachable samples with their index and error,
and places object-frame poses correctly in the base frame."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from klfd.errors import UserError
from recorder.world.inverse_kinematics import InverseKinematics, orientation_error, place_in_base

Q_HOME = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def ik():
    solver = InverseKinematics(limit_margin_rad=0.0)  # the URDF limits as written
    yield solver
    solver.close()


def _circle(ik, n=120):
    home = ik.tool_pose(Q_HOME)
    s = np.linspace(0.0, 2 * np.pi, n)
    position = home[:3] + np.c_[0.08 * np.sin(s), 0.08 * (np.cos(s) - 1.0), 0.04 * np.sin(2 * s)]
    tilt = Rotation.from_rotvec(np.c_[0.3 * np.sin(s), np.zeros(n), np.zeros(n)])
    orientation = (tilt * Rotation.from_quat(home[3:])).as_quat()
    return np.hstack([position, orientation])


def test_iterative_ik_converges_on_every_sample_of_a_trajectory(ik):
    targets = _circle(ik)
    result = ik.solve(targets, Q_HOME)
    assert result.ok
    assert result.position_error.max() < 2e-5
    assert result.orientation_error.max() < 1e-3
    for q, target in zip(result.q[::10], targets[::10]):
        assert np.linalg.norm(ik.tool_pose(q)[:3] - target[:3]) < 2e-5


def test_solutions_respect_joint_limits_and_stay_on_one_branch(ik):
    result = ik.solve(_circle(ik), Q_HOME)
    assert np.all(result.q >= ik.lower) and np.all(result.q <= ik.upper)
    assert result.within_limits.all()
    # warm starts keep neighbouring solutions close: no jumps between IK branches
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.2


def test_warm_start_needs_few_rounds(ik):
    result = ik.solve(_circle(ik), Q_HOME)
    assert np.median(result.rounds[1:]) <= 3


def test_unreachable_samples_are_reported_with_index_and_error(ik):
    targets = _circle(ik)
    targets[40:43, :3] = [1.6, 0.0, 0.4]  # beyond the arm's 1.3 m reach
    result = ik.solve(targets, Q_HOME)
    assert not result.ok
    assert list(result.unreachable_indices) == [40, 41, 42]
    assert result.position_error[40] > 0.1
    message = result.describe_unreachable()
    assert "3 of 120 samples unreachable" in message and "first sample 40" in message and "mm" in message
    # the samples after the gap are solved again
    assert result.reachable[43:].all()


def test_limits_are_kept_and_a_margin_admits_poses_just_past_them(ik):
    """Poses made with joint 7 a little past its stop: without a margin every
    answer stays inside the URDF limits (the bounded fallback finds one or the
    sample is reported); with a margin they are solved."""
    upper7 = ik.upper[6]
    q = Q_HOME.copy()
    targets = []
    for angle in np.linspace(upper7 - 0.1, upper7 + 0.04, 15):
        q[6] = angle
        targets.append(ik.tool_pose(q))
    q_start = Q_HOME.copy()
    q_start[6] = upper7 - 0.1
    strict = ik.solve(np.array(targets), q_start)
    inside = strict.reachable
    assert np.all(strict.q[inside] <= ik.upper + 1e-9) and np.all(strict.q[inside] >= ik.lower - 1e-9)
    with InverseKinematics(limit_margin_rad=np.radians(4.0)) as loose:
        assert loose.upper[6] == pytest.approx(upper7 + np.radians(4.0))
        result = loose.solve(np.array(targets), q_start)
    assert result.ok and result.position_error.max() < 1e-4


def test_place_in_base_composes_frame_and_pose():
    rotation = Rotation.from_euler("z", 90, degrees=True)
    pose_object = np.array([[0.1, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0]])
    placed = place_in_base(pose_object, [0.7, 0.1, 0.0], rotation.as_quat())
    np.testing.assert_allclose(placed[0, :3], [0.7, 0.2, 0.05], atol=1e-12)
    assert orientation_error(placed[0, 3:], rotation.as_quat()) < 1e-9


def test_place_in_base_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r"\(n, 7\)"):
        place_in_base(np.zeros((4, 3)), [0, 0, 0], [0, 0, 0, 1])


def test_missing_urdf_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="missing.urdf"):
        InverseKinematics(str(tmp_path / "missing.urdf"))


# -- the pour at goals close to the base (the learned pour of sessions/pour.toml) ---------------------------------
POUR_MODEL = __import__("pathlib").Path(__file__).parent / "data" / "pour.klfd.spd.json"
"""The KLfD model 'klfd teach sessions/pour.toml && klfd learn' wrote (session seed 2000)."""


def _pour_world(goal_xy):
    from recorder.world.world import TeachingWorld, WorldConfig

    return TeachingWorld(WorldConfig(skill="pour", goal_xy=goal_xy, mode="replay", spoon_load=1, settle_time=0.0))


def _naive_solution(world, targets, start):
    """pybullet's IK without limits, 20 rounds per sample, warm-started from the previous sample (n, 7)."""
    import pybullet

    q, out = list(start), []
    for target in targets:
        for _ in range(20):
            for joint, value in zip(range(7), q):
                pybullet.resetJointState(world.arm, joint, value, 0.0, physicsClientId=world.client)
            q = list(pybullet.calculateInverseKinematics(world.arm, world.tool_link, list(target[:3]), list(target[3:]),
                                                         maxNumIterations=50, residualThreshold=1e-6,
                                                         physicsClientId=world.client))[:7]
        out.append(q)
    return np.array(out)


def _learned_pour(rate_hz=50.0):
    import klfd
    from evaluation.trials import resample_poses

    trajectory = klfd.SPD.load(POUR_MODEL).reproduce(rate_hz=100.0)
    return resample_poses(np.asarray(trajectory.t), np.asarray(trajectory.x), rate_hz)


def test_the_pours_start_pose_near_the_base_is_solved_inside_the_limits():
    """At (0.66, 0.12) the world's own IK used to stop with 'joint limits broken'
    (joint 4 at -2.160 rad, 3.8° past its -2.094 rad stop): the one solver
    takes it inside the soft allowance and puts the tool exactly there."""
    with _pour_world((0.66, 0.12)) as world:
        state = world.state()
        with InverseKinematics(world.urdf_path, world.tool_link) as ik:
            assert np.all(world.rest_q >= ik.lower) and np.all(world.rest_q <= ik.upper)
        assert world.rest_q[3] < -2.094
        np.testing.assert_allclose(state.tool_pose_base[:3], world.rest_pose[0], atol=1e-3)


@pytest.mark.slow
def test_a_learned_pour_whose_naive_solution_breaks_a_limit_stays_inside_on_one_branch():
    t, x = _learned_pour()
    with _pour_world((0.67, 0.24)) as world:
        targets = place_in_base(x, *world.object_frame)
        start = world.state().q
        naive = _naive_solution(world, targets, start)
        with InverseKinematics(world.urdf_path, world.tool_link) as ik:
            result = ik.solve(targets, start)
            urdf_lower, urdf_upper = ik.urdf_lower, ik.urdf_upper
    assert np.any(naive[:, 1] > urdf_upper[1] + 0.1)  # the shoulder (joint 2) drifts 6° and more past its stop
    assert result.ok and result.position_error.max() < 1e-3
    assert np.all(result.q >= urdf_lower - 1e-9) and np.all(result.q <= urdf_upper + 1e-9)
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.2


def test_an_unreachable_goal_gives_one_line_naming_the_goal_sample_joint_and_limit():
    from recorder.world.inverse_kinematics import UnreachablePose

    with pytest.raises(UnreachablePose) as caught:
        _pour_world((0.62, 0.24))
    message = str(caught.value)
    assert "\n" not in message and "goal (0.620, 0.240)" in message
    assert "lbr_iiwa_joint_4" in message and "-2.094 rad" in message


@pytest.mark.slow
def test_a_trial_at_an_unreachable_goal_names_the_sample_and_the_joint():
    from evaluation.trials import TrialSpec, run_trial

    t, x = _learned_pour(rate_hz=100.0)
    spec = TrialSpec(skill="pour", method="klfd", location="held-out (0.660, 0.100)", goal_xy=(0.66, 0.10), trial=0,
                     seed=1, t=t, x=x, n_beans=0, world_options={"spoon_load": 1, "settle_time": 0.0})
    row = run_trial(spec).row
    assert not row["completed"]
    reason = row["reason"]
    assert "\n" not in reason and reason.startswith("unreachable at goal (0.660, 0.100)")
    assert "sample" in reason and " s)" in reason and "lbr_iiwa_joint_4" in reason and "limit -2.094 rad" in reason


GMM_POUR_PATH = __import__("pathlib").Path(__file__).parent / "data" / "pour.gmm_gmr.path.json"
"""The GMM+GMR pour of 'klfd teach sessions/pour.toml && klfd learn' (session seed 2000), as the evaluation
resamples it for IK (50 Hz, object frame), and the session's held-out goal."""


def _gmm_pour():
    import json

    document = json.loads(GMM_POUR_PATH.read_text())
    return np.array(document["t"]), np.array(document["x"]), tuple(document["held_out_goal"])


def test_a_pour_is_solved_inside_the_urdf_limits_where_it_can_be_before_the_soft_allowance():
    """While the beans leave this pour, pybullet's answer drifts 4° past the
    shoulder's (joint 2) stop, inside the soft allowance, and the elbow
    (joint 4) 2° past its stop; the bounded tier reaches the same poses
    inside both limits and is preferred (the arm cannot follow a plan past
    them). Joint 7 alone still needs the allowance, as the teacher's own
    pours do."""
    t, x, goal = _gmm_pour()
    with _pour_world(goal) as world:
        targets = place_in_base(x, *world.object_frame)
        with InverseKinematics(world.urdf_path, world.tool_link) as ik:
            result = ik.solve(targets, world.state().q)
            urdf_lower, urdf_upper = ik.urdf_lower, ik.urdf_upper
    assert result.ok
    for joint in (1, 3):
        assert np.all(result.q[:, joint] >= urdf_lower[joint] - 1e-9)
        assert np.all(result.q[:, joint] <= urdf_upper[joint] + 1e-9)
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.25  # one branch (the solver's max_joint_step_rad)


@pytest.mark.slow
def test_the_pour_keeps_its_path_and_its_beans_while_they_leave():
    """The same pour executed with 20 beans: planned past the shoulder's
    stop, the arm was held there and the tool left its path by 25 mm while
    the beans left (0-1 of 7 g reached the cup)."""
    from evaluation.trials import TrialSpec, run_trial

    t, x, goal = _gmm_pour()
    spec = TrialSpec(skill="pour", method="gmm_gmr", location="held-out", goal_xy=goal, trial=0, seed=1, t=t, x=x,
                     n_beans=0, world_options={"spoon_load": 20, "settle_time": 0.3})
    result = run_trial(spec)
    row = result.row
    assert row["completed"], row["reason"]
    assert row["tracking_error_max_m"] < 0.01
    loaded = float(result.series["grams_in_spoon"][0])
    assert loaded > 5.0 and row["grams"] >= 0.7 * loaded


WRIST_FLIP_POUR_MODEL = __import__("pathlib").Path(__file__).parent / "data" / "pour.klfd.546c8ea.spd.json"
"""The KLfD model of 'klfd teach sessions/pour.toml && klfd learn' at commit 546c8ea (session seed 2000)."""


def test_a_pour_whose_only_answers_inside_the_limits_leave_the_branch_is_reported_not_taken():
    """At the teaching goal (0.72, 0.08) this pour's branch needs the
    shoulder (joint 2) at +2.206 rad, past its soft limit; the answers inside
    the limits flip the wrist (joints 5 and 7 by 2.0 rad between two samples
    20 ms apart), which the solver used to take as reached. The sample is
    unreachable on the branch, named by joint 2; at the held-out goal
    (0.68, 0.16) the same pour stays reachable on one branch."""
    import klfd
    from evaluation.trials import resample_poses

    trajectory = klfd.SPD.load(WRIST_FLIP_POUR_MODEL).reproduce(rate_hz=100.0)
    t, x = resample_poses(np.asarray(trajectory.t), np.asarray(trajectory.x), 50.0)
    results = {}
    for goal in ((0.72, 0.08), (0.68, 0.16)):
        with _pour_world(goal) as world:
            with InverseKinematics(world.urdf_path, world.tool_link) as ik:
                results[goal] = ik.solve(place_in_base(x, *world.object_frame), world.state().q,
                                         stop_at_unreachable=True)
                max_step = ik.max_joint_step_rad
    for result in results.values():
        reached = result.q[result.reachable]
        assert np.abs(np.diff(reached, axis=0)).max() <= max_step + 1e-9
    flipped, held_out = results[(0.72, 0.08)], results[(0.68, 0.16)]
    assert not flipped.ok
    message = flipped.describe_unreachable()
    assert "\n" not in message and "lbr_iiwa_joint_2" in message and "+2.094 rad" in message
    assert "leaves the branch" in message
    assert held_out.ok


# -- the elbow swivel: a single pose at the edge of the joint limits --------------------------------------------------
EDGE_Q = np.array([-1.557, 2.039, 0.765, -1.745, 1.129, 2.059, -2.443])
"""Joints inside the URDF limits, joint 2 and joint 6 at 97-98 % of theirs: from
the world's seed posture pybullet's answer reaches the tool pose with joint 6
at -3.10 rad, and the centring and bounded tiers find nothing inside."""


def _spoon_solver():
    """The world's start-pose solver on the arm with the spoon (its tolerances: 1e-7 converged,
    1 mm / 0.01 rad reached)."""
    import pybullet

    from recorder.world import assets

    urdf = str(assets.robot_urdf_path("spoon"))
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(urdf, useFixedBase=True, physicsClientId=client)
    links = [pybullet.getJointInfo(body, j, physicsClientId=client)[12].decode()
             for j in range(pybullet.getNumJoints(body, physicsClientId=client))]
    pybullet.disconnect(client)
    return InverseKinematics(urdf, links.index("tool"), converge_tolerance_m=1e-7, converge_tolerance_rad=1e-7,
                             max_rounds=100, residual_threshold=1e-9, reach_tolerance_m=1e-3, reach_tolerance_rad=0.01)


def test_a_pose_at_the_joint_limits_edge_is_solved_through_the_elbow_swivel():
    """It used to be reported out of reach ('joint 6 needs -3.100 rad', 264 mm
    short); walking the elbow swivel from pybullet's answer finds joints inside
    every URDF limit. The elbow keeps its angle: the tool pose sets it."""
    import math

    from recorder.world.world import IK_SEED_POSTURE

    with _spoon_solver() as solver:
        pose = solver.tool_pose(EDGE_Q)
        seed = np.array(IK_SEED_POSTURE["spoon"])
        seed[0] = math.atan2(pose[1], pose[0])
        q = solver.solve_pose(pose[:3], pose[3:], seed)
        assert np.all(q >= solver.urdf_lower) and np.all(q <= solver.urdf_upper)
        reached = solver.tool_pose(q)
        assert np.linalg.norm(reached[:3] - pose[:3]) < 1e-6 and orientation_error(reached[3:], pose[3:]) < 1e-5
        assert q[3] == pytest.approx(EDGE_Q[3], abs=1e-4)  # the swivel leaves the elbow where the pose puts it
        assert np.abs(q - EDGE_Q).max() > 0.1  # another configuration than the one the pose was made from


def test_an_elbow_the_pose_folds_past_its_limit_is_named_as_beyond_any_swivel():
    """The pour's start pose at (0.62, 0.24): joint 4 needs -2.177 rad, 1.3 mm
    short at the allowance; the reason says no swivel helps (the skill is
    turned about the cup instead, ``evaluation.skill_turn``)."""
    from recorder.world.inverse_kinematics import UnreachablePose

    with pytest.raises(UnreachablePose) as error:
        _pour_world((0.62, 0.24)).close()
    message = str(error.value)
    assert "lbr_iiwa_joint_4 needs -2.177 rad" in message and "1.3 mm" in message
    assert "no elbow swivel reaches it" in message and "\n" not in message
