"""Resting beans far from the tool become static, so the solver skips them
(the bean world in real time, §5.2's scooping and pouring with a full bowl).

The cost of a bean world is the constraint solver over every bean contact;
pybullet skips contacts between two static bodies (mass 0) and builds no
island across them. Most of a 450-bean bowl lies still while the spoon works
one end of it, so a :class:`RestingBeans` keeps only the beans that can move
dynamic:

- every ``check_interval`` s (rounded to whole physics steps) it reads the
  velocities of the
  dynamic beans (about 3 µs a bean; the static ones do not move), and the
  positions of those moving fast or about to become static;
- a dynamic bean that stayed slower than ``rest_speed`` for ``rest_time`` s,
  farther than ``tool_margin`` from the tool's links, becomes static: its
  velocity is zeroed, its mass set to 0 (``changeDynamics``) and its
  collision filter to ``STATIC_GROUP``/``STATIC_MASK``, so the broadphase
  makes no pairs between static beans (nor with the bowl);
- a static bean becomes dynamic again (mass ``BEAN_MASS``, velocity 0, which
  it had) when its bounding box comes within ``tool_margin`` of the
  bounding box of a tool link (one broadphase query per link,
  ``getOverlappingObjects``), or its centre within
  ``2 · BEAN_RADIUS + neighbour_margin`` of a dynamic bean moving faster
  than ``wake_speed`` (a bean falling on it, the support taken from under
  it).

A static bean still collides with every dynamic body (the spoon, moving
beans): it only cannot move. A late wake-up therefore never lets anything
pass through it; it holds it fixed for at most ``check_interval``
(1/60 s). The tool margin covers what the spoon travels in that time
(below 0.5 m/s: 8 mm against 30 mm). The decisions depend only on the
simulated state, so equal seeds still give bit-identical worlds.
``benchmarks/bench_beans.py`` measures the speed and the grams beside the
all-dynamic world; the pybullet facts used here are in
``docs/bean-world-speed.md`` (and the earlier lever table in
``docs/simulation.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from recorder.world.beans import BEAN_MASS, BEAN_RADIUS, positions_of, rows3

DYNAMIC_GROUP, DYNAMIC_MASK = 1, -1
"""Collision filter of a dynamic bean: pybullet's default for a body with mass."""
STATIC_GROUP, STATIC_MASK = 2, 1
"""Collision filter of a static bean: it is in the static group and collides
only with the default (dynamic) group, so the broadphase drops its pairs with
other static beans and the bowl (``(group_a & mask_b) and (group_b & mask_a)``)."""


@dataclass(frozen=True)
class RestingConfig:
    """Thresholds of :class:`RestingBeans` (see the module docstring).

    check_interval: s between checks (the nearest whole number of physics
    steps, at least one: 4 at 1/240 s, 2 at 1/120 s). rest_speed: m/s below which
    a bean counts as resting; rest_time: s it must rest before it becomes
    static. wake_speed: m/s above which a dynamic bean wakes the static
    beans it is about to touch; neighbour_margin: m added to the contact
    distance for that. tool_margin: m around the tool links' bounding boxes
    within which every bean is dynamic."""

    check_interval: float = 1.0 / 60.0
    rest_speed: float = 0.01
    rest_time: float = 0.1
    wake_speed: float = 0.02
    neighbour_margin: float = 0.01
    tool_margin: float = 0.03


class RestingBeans:
    """Makes resting beans far from the tool links static and wakes them.

    client: pybullet client; bean_ids: body ids of the beans (all dynamic
    now); tool_links: ``(body, link index)`` pairs whose bounding boxes wake
    beans; time_step: s of one physics step."""

    def __init__(self, client: int, bean_ids, tool_links, time_step: float,
                 config: RestingConfig | None = None) -> None:
        self.client = client
        self.config = config or RestingConfig()
        self.ids = np.asarray(list(bean_ids), dtype=np.int64)
        self._index_of_body = _index_table(self.ids)
        self.tool_links = list(tool_links)
        self.dynamic = np.ones(len(self.ids), dtype=bool)
        self.positions = np.zeros((len(self.ids), 3))
        self._rest_checks = np.zeros(len(self.ids), dtype=np.int64)
        cfg = self.config
        self.check_every = max(1, int(round(cfg.check_interval / time_step)))  # physics steps between checks
        self._checks_to_rest = max(1, int(round(cfg.rest_time / (self.check_every * time_step))))
        self._steps = 0
        self.changes = 0

    def track(self, bean_ids) -> None:
        """Also manage ``bean_ids``, beans created later (dynamic now)."""
        new = np.asarray(list(bean_ids), dtype=np.int64)
        self.ids = np.concatenate([self.ids, new])
        self._index_of_body = _index_table(self.ids)
        self.dynamic = np.concatenate([self.dynamic, np.ones(len(new), dtype=bool)])
        self.positions = np.vstack([self.positions, np.zeros((len(new), 3))])
        self._rest_checks = np.concatenate([self._rest_checks, np.zeros(len(new), dtype=np.int64)])

    def _read_positions(self, indices: np.ndarray) -> None:
        """Refresh ``positions`` of the beans ``indices``."""
        if len(indices):
            self.positions[indices] = positions_of(self.client, self.ids[indices].tolist())

    def _make_static(self, body: int) -> None:
        c = self.client
        p.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=c)
        p.changeDynamics(body, -1, mass=0.0, physicsClientId=c)
        p.setCollisionFilterGroupMask(body, -1, STATIC_GROUP, STATIC_MASK, physicsClientId=c)

    def _make_dynamic(self, body: int) -> None:
        c = self.client
        p.changeDynamics(body, -1, mass=BEAN_MASS, physicsClientId=c)
        p.setCollisionFilterGroupMask(body, -1, DYNAMIC_GROUP, DYNAMIC_MASK, physicsClientId=c)

    @property
    def n_dynamic(self) -> int:
        return int(self.dynamic.sum())

    def after_step(self) -> None:
        """Call after every ``stepSimulation``; checks every ``check_every`` steps (``check_interval``)."""
        self._steps += 1
        if self._steps % self.check_every:
            return
        self.check()

    def near_tool(self) -> np.ndarray:
        """Indices of the beans whose bounding boxes are within ``tool_margin``
        of a tool link's bounding box (broadphase, sorted, unique)."""
        c, margin, table = self.client, self.config.tool_margin, self._index_of_body
        found = []
        for body, link in self.tool_links:
            lower, upper = p.getAABB(body, link, physicsClientId=c)
            hits = p.getOverlappingObjects([v - margin for v in lower], [v + margin for v in upper],
                                           physicsClientId=c)
            if hits:
                bodies = np.array([hit[0] for hit in hits], dtype=np.int64)
                index = table[bodies[bodies < len(table)]]
                found.append(index[index >= 0])
        return np.unique(np.concatenate(found)) if found else np.zeros(0, dtype=np.int64)

    def check(self) -> None:
        """One check: read the dynamic beans, make resting ones static, wake
        the static ones the tool or a moving bean comes near."""
        c, cfg = self.client, self.config
        moving = np.flatnonzero(self.dynamic)
        fast = moving[:0]
        if len(moving):
            get_velocity = p.getBaseVelocity
            velocity = rows3([get_velocity(b, c)[0] for b in self.ids[moving].tolist()])
            speed = np.sqrt(np.einsum("ij,ij->i", velocity, velocity))
            self._rest_checks[moving] = np.where(speed < cfg.rest_speed, self._rest_checks[moving] + 1, 0)
            fast = moving[speed > cfg.wake_speed]
        wake = np.zeros(len(self.ids), dtype=bool)
        wake[self.near_tool()] = True
        still = np.flatnonzero(~self.dynamic)
        if len(fast) and len(still):
            self._read_positions(fast)
            reach = 2.0 * BEAN_RADIUS + cfg.neighbour_margin
            wake[still[closer_than(self.positions[still], self.positions[fast], reach)]] = True
        to_wake = np.flatnonzero(wake & ~self.dynamic)
        to_rest = np.flatnonzero(self.dynamic & ~wake & (self._rest_checks >= self._checks_to_rest))
        for i in to_wake.tolist():
            self._make_dynamic(int(self.ids[i]))
        self._read_positions(to_rest)
        for i in to_rest.tolist():
            self._make_static(int(self.ids[i]))
        self.dynamic[to_wake] = True
        self._rest_checks[to_wake] = 0
        self.dynamic[to_rest] = False
        self.changes += len(to_wake) + len(to_rest)


def _index_table(ids: np.ndarray) -> np.ndarray:
    """Body id → index into ``ids`` (int64 array over 0..max id, -1 where a
    body is not among ``ids``): one array lookup per broadphase hit."""
    table = np.full(int(ids.max()) + 1 if len(ids) else 0, -1, dtype=np.int64)
    table[ids] = np.arange(len(ids))
    return table


def closer_than(points: np.ndarray, others: np.ndarray, reach: float) -> np.ndarray:
    """Boolean (n,): which ``points`` (n, 3) m have one of ``others`` (m, 3)
    closer than ``reach`` m (squared distances, as every pair would give
    them). Only the pairs that are within reach along every axis can be:
    the points inside the others' bounding box widened by reach, against
    the others inside theirs."""
    close = np.zeros(len(points), dtype=bool)
    if len(points) == 0 or len(others) == 0:
        return close
    inside = np.flatnonzero(_inside(points, others, reach))
    if len(inside) == 0:
        return close
    near = others[_inside(others, points[inside], reach)]
    if len(near) == 0:
        return close
    d = points[inside, None, :] - near[None, :, :]
    close[inside] = np.einsum("ijk,ijk->ij", d, d).min(axis=1) < reach * reach
    return close


def _inside(points: np.ndarray, others: np.ndarray, reach: float) -> np.ndarray:
    """Boolean (n,): which ``points`` (n, 3) lie in the bounding box of
    ``others`` (m >= 1, 3) widened by ``reach`` (m, and a billionth of it
    for rounding) on every side; a point outside is farther than ``reach``
    from every one of ``others`` along some axis."""
    widen = reach * (1.0 + 1e-9)
    lower, upper = others.min(axis=0) - widen, others.max(axis=0) + widen
    return np.all((points > lower) & (points < upper), axis=1)
