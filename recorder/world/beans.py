"""Coffee beans (§5.2: the success measure of scooping and pouring is the
weight of beans moved, in grams).

A bean is a sphere of radius ``BEAN_RADIUS`` and mass ``BEAN_MASS``
(0.35 g: the bulk-density equivalent of a coffee bean of that size, so grams =
count × 0.35). All beans of a world are created in one
``createMultiBody(batchPositions=...)`` call.

The pour skill starts with the same spoon load every time (§5.2.1, "the
initial content of the spoon is always the same"). ``spoon_load_positions``
computes that load once per configuration: beans dropped into a static copy of
the scoop, held at the pour start orientation, settled, and kept if they
stayed in the spoon; their positions in the tool frame are cached and placed
into the spoon at every reset. Because the start orientation relative to
gravity is the same for every cup location, the load is an equilibrium
everywhere and identical in count and arrangement.
"""

from __future__ import annotations

import functools
from itertools import chain

import numpy as np
import pybullet as p

from recorder.world import assets, objects
from recorder.world.poses import quaternion_conjugate, rotate

BEAN_RADIUS = objects.BEAN_RADIUS
BEAN_MASS = 0.00035
"""kg per bean."""
BEAN_DYNAMICS = dict(
    lateralFriction=0.5, rollingFriction=0.002, spinningFriction=0.001, restitution=0.0,
    linearDamping=0.04, angularDamping=0.04,
)
BEAN_SPACING = 2.0 * BEAN_RADIUS + 0.001
"""Spacing (m) of the grid beans are dropped from."""


def create_beans(client: int, positions: np.ndarray) -> list[int]:
    """Create one bean per row of ``positions`` (N, 3) m; returns body ids."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    if len(positions) == 0:
        return []
    shape = p.createCollisionShape(p.GEOM_SPHERE, radius=BEAN_RADIUS, physicsClientId=client)
    ids = p.createMultiBody(
        BEAN_MASS, shape, -1, batchPositions=positions.tolist(), useMaximalCoordinates=True,
        physicsClientId=client,
    )
    ids = [ids] if isinstance(ids, int) else list(ids)
    for body in ids:
        p.changeDynamics(body, -1, physicsClientId=client, **BEAN_DYNAMICS)
    return ids


def rows3(rows: list) -> np.ndarray:
    """``rows``, a list of n 3-tuples of floats (pybullet's per-body
    reads), as an (n, 3) array: the same values as ``np.array(rows)``, in
    half its time."""
    return np.fromiter(chain.from_iterable(rows), dtype=float, count=3 * len(rows)).reshape(-1, 3)


def positions_of(client: int, ids: list[int]) -> np.ndarray:
    """Centres (N, 3) m of the beans ``ids`` in the world (= base) frame."""
    get = p.getBasePositionAndOrientation
    return rows3([get(b, client)[0] for b in ids])


def grid_in_box(n: int, size_xy, z0: float, rng: np.random.Generator, jitter: float = 0.0008) -> np.ndarray:
    """``n`` drop positions (n, 3) in a box frame: a square grid of pitch
    ``BEAN_SPACING`` filling the inner ``size_xy`` (m) layer by layer from
    height ``z0``, each jittered by up to ``jitter`` m in x and y (seeded)."""
    nx = max(1, int((size_xy[0] - 2 * BEAN_RADIUS) // BEAN_SPACING) + 1)
    ny = max(1, int((size_xy[1] - 2 * BEAN_RADIUS) // BEAN_SPACING) + 1)
    xs = (np.arange(nx) - (nx - 1) / 2) * BEAN_SPACING
    ys = (np.arange(ny) - (ny - 1) / 2) * BEAN_SPACING
    layers = -(-n // (nx * ny))
    zs = z0 + np.arange(layers) * BEAN_SPACING
    z, y, x = np.meshgrid(zs, ys, xs, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)[:n]
    pts[:, :2] += rng.uniform(-jitter, jitter, size=(len(pts), 2))
    return pts


@functools.lru_cache(maxsize=8)
def spoon_load_positions(
    n: int, tool_quaternion: tuple[float, float, float, float], time_step: float,
    solver_iterations: int, settle_time: float = 1.5, contact_erp: float | None = None,
    contact_breaking_threshold: float | None = None, cone_friction: bool | None = None,
) -> np.ndarray:
    """Settled positions (m, tool frame) of the pour skill's spoon load.

    ``n`` beans are dropped into a static scoop whose tool frame has
    orientation ``tool_quaternion`` (x-y-z-w, relative to a z-up gravity
    frame) and settled for ``settle_time`` s in a private DIRECT client;
    beans that left the spoon region are dropped. Returns (m, 3), m <= n,
    the same for equal arguments (deterministic, cached). contact_erp,
    contact_breaking_threshold (m) and cone_friction are the world's
    (``WorldConfig``); None leaves pybullet's. The contact breaking threshold
    is one value for the whole process in pybullet, so it is set here too:
    otherwise the load would depend on which world the process built last
    (``docs/bean-world-speed.md``)."""
    client = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        world_parameters = {"contactERP": contact_erp, "contactBreakingThreshold": contact_breaking_threshold,
                            "enableConeFriction": None if cone_friction is None else int(cone_friction)}
        p.setPhysicsEngineParameter(
            fixedTimeStep=time_step, numSolverIterations=solver_iterations, deterministicOverlappingPairs=1,
            **{name: value for name, value in world_parameters.items() if value is not None}, physicsClientId=client,
        )
        boxes = assets.scoop_boxes()
        col = p.createCollisionShapeArray(
            [p.GEOM_BOX] * len(boxes), halfExtents=[[s / 2 for s in size] for _, size in boxes],
            collisionFramePositions=[list(c) for c, _ in boxes], physicsClientId=client,
        )
        origin = np.array([0.0, 0.0, 1.0])
        scoop = p.createMultiBody(0.0, col, -1, origin.tolist(), list(tool_quaternion), useMaximalCoordinates=True,
                                  physicsClientId=client)
        p.changeDynamics(scoop, -1, lateralFriction=objects.OBJECT_FRICTION, physicsClientId=client)
        rng = np.random.default_rng(0)
        local = grid_in_box(n, (assets.SCOOP_LENGTH, assets.SCOOP_WIDTH), BEAN_RADIUS + 0.0005, rng)
        ids = create_beans(client, origin + rotate(np.asarray(tool_quaternion), local))
        for _ in range(int(round(settle_time / time_step))):
            p.stepSimulation(physicsClientId=client)
        settled = rotate(quaternion_conjugate(tool_quaternion), positions_of(client, ids) - origin)
    finally:
        p.disconnect(client)
    lower, upper = objects.SPOON_REGION
    keep = np.all((settled >= lower) & (settled <= upper), axis=1)
    out = settled[keep]
    out.setflags(write=False)
    return out
