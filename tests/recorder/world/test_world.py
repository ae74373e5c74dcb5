"""The teaching world (recorder/world/world.py) in the real simulation, small
configurations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from recorder.world import assets, beans, objects
from recorder.world.poses import (
    quaternion_conjugate,
    quaternion_from_euler,
    quaternion_multiply,
    rotvec_from_quaternion,
)
from recorder.world.world import REST_POSE_OBJECT, TeachingWorld, WorldConfig


def _world(**kw) -> TeachingWorld:
    kw.setdefault("n_beans", 0)
    kw.setdefault("settle_time", 0.0)
    return TeachingWorld(WorldConfig(**kw))


def _angle(q_a, q_b) -> float:
    return float(np.linalg.norm(rotvec_from_quaternion(quaternion_multiply(q_a, quaternion_conjugate(q_b)))))


def test_world_exposes_the_contract_attributes():
    with _world() as w:
        assert len(w.joint_names) == 7 and w.time == 0.0 and w.time_step == pytest.approx(1 / 240)
        assert w.urdf_path.endswith(".urdf") and "spoon" in open(w.urdf_path).read()
        assert w.object_frame[0].shape == (3,) and w.object_frame[1].shape == (4,)
        assert isinstance(w.tool_link, int) and isinstance(w.arm, int) and isinstance(w.client, int)
        s = w.state()
        assert s.q.shape == s.qd.shape == s.effort.shape == (7,)
        assert s.tool_pose_base.shape == s.tool_pose_object.shape == (7,) and s.hand_wrench.shape == (6,)
        assert s.hand_target is None and s.block_position is None
        np.testing.assert_allclose(s.tool_pose_object[:3], REST_POSE_OBJECT["scoop"][0], atol=1e-6)


def test_urdf_mesh_paths_are_absolute_and_joint_damping_is_off():
    text = assets.robot_urdf_text("holder")
    meshes = [part.split('"')[0] for part in text.split('filename="')[1:]]
    assert meshes and all(m.startswith("/") for m in meshes)
    assert 'damping="0.5"' not in text


def test_gravity_compensation_holds_the_arm_still():
    with _world(mode="replay") as w:
        q0 = w.state().q
        for _ in range(240):
            w.step()
        assert np.abs(w.state().q - q0).max() < 1e-6
        assert w.time == pytest.approx(1.0)


def test_the_hand_moves_the_tool_to_its_target():
    with _world() as w:
        p0, q0 = w.tool_pose()
        target = (p0 + np.array([0.03, -0.02, 0.03]), quaternion_multiply(quaternion_from_euler(0, 0.3, 0.2), q0))
        for _ in range(480):
            w.step(hand_target=target)
        s = w.state()
        assert np.linalg.norm(s.tool_pose_base[:3] - target[0]) < 0.005
        assert _angle(s.tool_pose_base[3:], target[1]) < math.radians(4)
        np.testing.assert_allclose(s.hand_target[:3], target[0])
        w.step()  # hand let go: no wrench any more
        assert not np.any(w.state().hand_wrench) and w.state().hand_target is None


def test_the_contact_error_reduction_scales_with_the_step_squared():
    assert WorldConfig(time_step=1.0 / 240.0).contact_erp == 0.08  # pybullet's own, exactly
    assert WorldConfig(time_step=1.0 / 120.0).contact_erp == pytest.approx(0.32)
    assert WorldConfig(time_step=0.01, contact_erp_per_s2=1e5).contact_erp == 1.0
    with pytest.raises(ValueError, match="contact_erp_per_s2"):
        WorldConfig(contact_erp_per_s2=0.0)


def test_a_settled_pile_presses_its_lowest_beans_as_deep_at_either_step():
    """contactERP ∝ step²: at 1/120 s with pybullet's 0.08 the bowl's lowest
    beans sat 1.5 mm in the ground (centres at 3.5 mm), against 0.4 mm at 1/240 s."""
    lowest = {}
    for time_step in (1.0 / 240.0, 1.0 / 120.0):
        with _world(n_beans=450, settle_time=1.0, goal_xy=(0.74, -0.08), time_step=time_step) as w:
            lowest[time_step] = float(np.min(w.bean_positions()[:, 2]))
    assert min(lowest.values()) > beans.BEAN_RADIUS - 0.001
    assert abs(lowest[1.0 / 120.0] - lowest[1.0 / 240.0]) < 0.0005


def test_the_hand_force_is_capped():
    with _world() as w:
        p0, q0 = w.tool_pose()
        w.step(hand_target=(p0 + np.array([0.0, 0.0, 0.5]), q0))
        assert np.linalg.norm(w.state().hand_wrench[:3]) == pytest.approx(w.config.hand.max_force)


def test_same_seed_gives_identical_runs_and_another_seed_does_not():
    def run(seed):
        with _world(n_beans=30, settle_time=0.2, seed=seed) as w:
            p0, q0 = w.tool_pose()
            for k in range(120):
                w.step(hand_target=(p0 + np.array([0.0, 0.0, -0.0005 * k]), q0))
            return w.state().q, w.bean_positions()

    qa, ba = run(3)
    qb, bb = run(3)
    _, bc = run(4)
    assert np.array_equal(qa, qb) and np.array_equal(ba, bb)
    assert not np.array_equal(ba, bc)


def test_reset_reproduces_a_fresh_world():
    with _world(n_beans=20, settle_time=0.1, seed=1) as w:
        first = w.bean_positions()
        for _ in range(30):
            w.step()
        w.reset(1)
        assert w.time == 0.0
        assert np.array_equal(w.bean_positions(), first)


def test_scoop_beans_settle_inside_the_bowl():
    with _world(n_beans=60, settle_time=0.5) as w:
        pts = w.bean_positions()
        assert pts.shape == (60, 3)
        rel = pts - w.object_frame[0]
        assert np.all(np.abs(rel[:, :2]).max(axis=0) < np.array(objects.BOWL_INNER).max() / 2 + 1e-3)
        assert np.all(rel[:, 2] < 0.03) and np.all(rel[:, 2] > 0.0)
        assert w.state().beans_in_spoon == 0


def test_pour_starts_with_the_same_spoon_load_at_every_cup():
    counts = []
    for goal in [(0.68, 0.22), (0.72, -0.1)]:
        with _world(skill="pour", goal_xy=goal, spoon_load=20, settle_time=0.2) as w:
            s = w.state()
            counts.append((s.beans_in_spoon, s.beans_in_cup, len(w.bean_positions())))
            assert s.grams_in_spoon == pytest.approx(s.beans_in_spoon * 0.35)
    load = len(beans.spoon_load_positions(20, tuple(REST_POSE_OBJECT["pour"][1]), 1 / 240, 20))
    assert load >= 18
    assert counts == [(load, 0, load)] * 2


def test_the_spoon_load_does_not_depend_on_the_worlds_built_before_it_in_the_process():
    # pybullet's contact breaking threshold is one value per process (docs/bean-world-speed.md):
    # the load's settle sets the world's own, so a world built before with another changes nothing
    settle = beans.spoon_load_positions.__wrapped__
    quaternion = tuple(REST_POSE_OBJECT["pour"][1])
    loads = []
    for before in (0.001, 0.02, 0.001):
        with _world(skill="pour", spoon_load=0, contact_breaking_threshold=before, settle_time=0.0):
            pass
        loads.append(settle(40, quaternion, 1 / 240, 10, contact_breaking_threshold=0.001, cone_friction=False))
    np.testing.assert_array_equal(loads[0], loads[1])
    np.testing.assert_array_equal(loads[0], loads[2])


def test_each_seed_offsets_the_spoon_load_by_a_hundredth_of_a_millimetre_reproducibly():
    def load(seed):
        with _world(skill="pour", goal_xy=(0.68, 0.16), spoon_load=20, seed=seed) as w:
            return w.bean_positions()

    first, again, other = load(1), load(1), load(2)
    np.testing.assert_array_equal(first, again)
    offset = np.linalg.norm(first - other, axis=1)
    assert offset.max() > 0.0
    assert offset.max() < 1e-4  # the same arrangement, well under a bean's 5 mm radius


def test_released_block_lands_near_the_target():
    with _world(skill="place", goal_xy=(0.62, -0.05)) as w:
        p0, q0 = w.tool_pose()
        goal = w.object_frame[0] + np.array([0.0, 0.0, assets.BLOCK_SIZE[2] / 2 + 0.01])
        for k in range(480):
            a = min(1.0, k / 300)
            w.step(hand_target=((1 - a) * p0 + a * goal, q0))
        assert w.state().block_held
        assert w.release_block() and not w.release_block()
        for _ in range(240):
            w.step(hand_target=(goal, q0))
        s = w.state()
        assert not s.block_held
        assert np.linalg.norm(s.block_position[:2] - w.object_frame[0][:2]) < 0.01
        assert s.block_position[2] == pytest.approx(assets.BLOCK_SIZE[2] / 2, abs=2e-3)
        names = [child for child, *_ in w.link_poses()]
        assert "tool" in names and "block" in names and "object" in names


def test_beans_are_counted_by_their_centre_inside_the_region():
    lower, upper = objects.CUP_REGION
    inside = (lower + upper) / 2
    points = np.array([inside, lower, upper, upper + 1e-4, [0.0, 0.0, -0.001], [0.2, 0.0, 0.01]])
    assert objects.count_inside(points, objects.CUP_REGION) == 3
    assert objects.count_inside(np.zeros((0, 3)), objects.SPOON_REGION) == 0


def test_bad_configuration_is_rejected_with_the_field_name():
    with pytest.raises(ValueError, match="skill"):
        WorldConfig(skill="stir")
    with pytest.raises(ValueError, match="mode"):
        WorldConfig(mode="play")
    with pytest.raises(ValueError, match="hand"):
        WorldConfig(hand={"stiffness": 3.0})
    assert WorldConfig(hand={"kp": 500.0}).hand.kp == 500.0
    with pytest.raises(ValueError, match="reach"):
        _world(goal_xy=(2.0, 0.0))


def _play(world, script, every: int, check) -> None:
    """Step through a teacher script (zero-order hold), calling ``check()`` every ``every`` steps."""
    times = script.t.tolist()
    targets = [(tuple(p), tuple(q)) for p, q in zip(script.position.tolist(), script.quaternion.tolist())]
    k = 0
    for step in range(int(script.duration / world.time_step)):
        while k + 1 < len(times) and times[k + 1] <= world.time + 1e-9:
            k += 1
        world.step(hand_target=targets[k])
        if step % every == 0:
            check()


@pytest.mark.parametrize("skill, goal, beans_kw", [("scoop", (0.74, -0.08), {"n_beans": 200}),
                                                   ("pour", (0.72, 0.08), {"spoon_load": 40})])
def test_bean_counts_from_the_broadphase_equal_counting_every_bean(skill, goal, beans_kw):
    """The counts in ``state()`` read only the beans the broadphase finds near
    the spoon or cup; along a whole demonstration they equal testing every
    bean, and beans do get counted."""
    from recorder.teacher.virtual_teacher import teacher_script

    with _world(skill=skill, goal_xy=goal, settle_time=0.3, **beans_kw) as w:
        counter = w._counter
        seen = []

        def check():
            state = w.state()
            tool = (state.tool_pose_base[:3], state.tool_pose_base[3:])
            spoon = counter.count_all(tool, objects.SPOON_REGION)
            cup = counter.count_all(w.object_frame, objects.CUP_REGION) if skill == "pour" else 0
            assert (state.beans_in_spoon, state.beans_in_cup) == (spoon, cup), state.t
            seen.append((spoon, cup, len(counter.candidates(tool, objects.SPOON_REGION))))

        _play(w, teacher_script(skill, "trajectory", w.object_frame, seed=3, tempo=3.0), 3, check)
    assert max(s for s, _, _ in seen) >= 5
    assert min(n for _, _, n in seen) < len(counter.bean_ids)  # the shortcut did skip beans
    if skill == "pour":
        assert max(c for _, c, _ in seen) >= 5


def test_state_without_counting_repeats_the_last_counts():
    with _world(skill="pour", goal_xy=(0.72, 0.08), spoon_load=20, settle_time=0.2) as w:
        first = w.state()
        assert first.beans_in_spoon > 0 and first.beans_counted_at == first.t == 0.0
        for _ in range(5):
            w.step()
        later = w.state(count_beans=False)
        assert later.t > 0 and later.beans_counted_at == 0.0
        assert (later.beans_in_spoon, later.grams_in_spoon) == (first.beans_in_spoon, first.grams_in_spoon)
        fresh = w.state()
        assert fresh.beans_counted_at == fresh.t
        np.testing.assert_array_equal(fresh.packed[:7], fresh.q)
        np.testing.assert_array_equal(fresh.packed[-6:], fresh.hand_wrench)


def test_state_has_the_block_pose():
    with _world(skill="place", goal_xy=(0.62, -0.05)) as w:
        s = w.state()
        links = {child: (p, q) for child, _, p, q in w.link_poses()}
        np.testing.assert_array_equal(s.block_position, links["block"][0])
        np.testing.assert_array_equal(s.block_orientation, links["block"][1])
        assert np.linalg.norm(s.block_orientation) == pytest.approx(1.0)
    with _world() as w:
        assert w.state().block_orientation is None and w.state().block_position is None
