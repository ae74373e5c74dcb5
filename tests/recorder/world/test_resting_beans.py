"""Resting beans become static far from the tool and dynamic again near it
or under a moving bean; a woken bean still lies on the static ones."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from recorder.world.beans import BEAN_RADIUS, create_beans
from recorder.world.resting_beans import RestingBeans, RestingConfig, closer_than

DT = 1.0 / 240.0


@pytest.fixture
def scene():
    client = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    p.setPhysicsEngineParameter(fixedTimeStep=DT, deterministicOverlappingPairs=1, physicsClientId=client)
    ground = p.createCollisionShape(p.GEOM_BOX, halfExtents=[1, 1, 0.05], physicsClientId=client)
    p.createMultiBody(0.0, ground, -1, [0, 0, -0.05], useMaximalCoordinates=True, physicsClientId=client)
    # a row of beans on the ground far apart, one bean stacked on the first (exactly above: balanced)
    row = [[0.1 * k, 0.0, BEAN_RADIUS] for k in range(4)]
    beans = create_beans(client, np.array(row + [[0.0, 0.0, 3 * BEAN_RADIUS + 0.0001]]))
    # the "tool": a static box far away, moved by the test
    box = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.01, 0.01, 0.01], physicsClientId=client)
    tool = p.createMultiBody(0.0, box, -1, [0.0, 1.0, 0.5], useMaximalCoordinates=True, physicsClientId=client)
    resting = RestingBeans(client, beans, [(tool, -1)], DT, RestingConfig())
    yield client, beans, tool, resting
    p.disconnect(client)


def _run(client, resting, steps):
    for _ in range(steps):
        p.stepSimulation(physicsClientId=client)
        resting.after_step()


def _mass(client, body):
    return p.getDynamicsInfo(body, -1, physicsClientId=client)[0]


def test_resting_beans_become_static_and_wake_near_the_tool(scene):
    client, beans, tool, resting = scene
    _run(client, resting, 120)
    assert resting.n_dynamic == 0
    assert all(_mass(client, b) == 0.0 for b in beans)
    top = p.getBasePositionAndOrientation(beans[4], physicsClientId=client)[0]
    p.resetBasePositionAndOrientation(tool, [0.1, 0.0, 0.05], [0, 0, 0, 1], physicsClientId=client)
    _run(client, resting, 4)
    assert bool(resting.dynamic[1]) and _mass(client, beans[1]) > 0  # under the tool's widened box
    assert not resting.dynamic[3]  # 30 cm away
    # the stacked bean is static; woken, it stays on the static bean under it
    p.resetBasePositionAndOrientation(tool, [0.0, 0.0, 0.06], [0, 0, 0, 1], physicsClientId=client)
    _run(client, resting, 4)
    assert resting.dynamic[4]
    _run(client, resting, 120)
    now = p.getBasePositionAndOrientation(beans[4], physicsClientId=client)[0]
    assert now[2] == pytest.approx(top[2], abs=2e-4)


def test_a_moving_bean_wakes_the_static_bean_it_falls_on(scene):
    client, beans, tool, resting = scene
    _run(client, resting, 120)
    assert resting.n_dynamic == 0
    falling = create_beans(client, np.array([[0.2, 0.0, 0.08]]))[0]
    resting.track([falling])
    woke = False
    for _ in range(60):
        _run(client, resting, 1)
        woke = woke or bool(resting.dynamic[2])
    assert woke
    z = p.getBasePositionAndOrientation(falling, physicsClientId=client)[0][2]
    assert z > 2 * BEAN_RADIUS  # it lies on the bean it fell on, not through it


def test_the_checks_come_every_sixtieth_of_a_second_at_any_step():
    assert [RestingBeans(-1, [], [], dt).check_every for dt in (1 / 240, 1 / 120, 1 / 60, 1 / 30)] == [4, 2, 1, 1]


def test_near_tool_is_every_bean_the_widened_tool_box_overlaps(scene):
    client, beans, tool, resting = scene
    # the widened box reaches x = 0.06 m: the bean at 0 and the one stacked on it, not the one at 0.1 m (its
    # box widened by pybullet's contact breaking threshold, a global that other worlds set, starts at 0.075)
    p.resetBasePositionAndOrientation(tool, [0.02, 0.0, 0.02], [0, 0, 0, 1], physicsClientId=client)
    _run(client, resting, 1)
    margin = resting.config.tool_margin
    lower, upper = p.getAABB(tool, -1, physicsClientId=client)
    hits = p.getOverlappingObjects([v - margin for v in lower], [v + margin for v in upper], physicsClientId=client)
    expected = sorted(beans.index(b) for b, _ in hits if b in beans)
    assert expected == [0, 4]
    assert resting.near_tool().tolist() == expected
    p.resetBasePositionAndOrientation(tool, [0.0, 1.0, 0.5], [0, 0, 0, 1], physicsClientId=client)
    _run(client, resting, 1)
    assert resting.near_tool().tolist() == []


def test_closer_than_is_the_every_pair_test():
    rng = np.random.default_rng(3)
    reach = 2.0 * BEAN_RADIUS + RestingConfig().neighbour_margin
    for n, m, spread in ((300, 150, 0.1), (50, 400, 0.1), (200, 20, 0.3), (1, 1, 0.01), (0, 5, 0.1), (5, 0, 0.1)):
        points, others = rng.uniform(0.0, spread, (n, 3)), rng.uniform(0.0, spread, (m, 3))
        if m:
            others[: m // 2, 0] += 0.2  # a cluster away from the rest
        d = points[:, None, :] - others[None, :, :]
        every_pair = (np.einsum("ijk,ijk->ij", d, d).min(axis=1) < reach * reach) if n and m else np.zeros(n, bool)
        got = closer_than(points, others, reach)
        assert got.tolist() == every_pair.tolist(), (n, m)
    # exactly at reach along one axis is not closer; a hair inside is
    assert closer_than(np.array([[0.0, 0, 0], [0.0, 1, 0]]), np.array([[reach, 0, 0], [0.0, 1 + reach * 0.999, 0]]),
                       reach).tolist() == [False, True]
