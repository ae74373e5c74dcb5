"""Static objects of the teaching world (§5.2, Fig. 7/8): the bowl of beans,
the cup, the target area for the block, and the block itself.

Every goal object stands on the ground (z = 0) at its *object frame*: origin
at the object's centre on the ground, x axis pointing away from the robot
base (the object is turned by ``yaw`` about z), z up. Bowl and cup are
static compounds of boxes whose floor is the ground itself.

Counting regions (documented decision; the paper weighs the beans):
- in the cup: bean centre inside the cup's inner box, ``|x|, |y| <= inner/2``
  and ``0 <= z <= CUP_HEIGHT`` in the cup frame;
- in the spoon: see ``SPOON_REGION`` — bean centre inside the scoop's inner
  rectangle widened by one bean radius, from one radius below the floor to
  ``SPOON_REGION_TOP`` above it (a heap above the walls counts) in the tool
  frame.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from recorder.world import assets

BOWL_INNER = (0.18, 0.09)
"""Inner length (along the object x axis) and width of the bowl (m): long
and narrow, so that 450 beans lie about 2.5 cm deep and one 9 cm pass of
the spoon gathers what the paper's demonstrations did (38 g); a 16 × 11 cm
bowl gave about 32 g."""
BOWL_WALL_HEIGHT = 0.07
BOWL_WALL_THICKNESS = 0.01
CUP_INNER = (0.09, 0.09)
CUP_HEIGHT = 0.08
CUP_WALL_THICKNESS = 0.006
TARGET_SIZE = 0.08
"""Edge length (m) of the square target area drawn for the place skill."""
BLOCK_MASS = 0.05
OBJECT_FRICTION = 0.5

OBJECT_TURN_SYMMETRY_DEG = {"bowl": 180.0, "cup": 0.0, "target": 0.0}
"""Turns of a skill about one of its objects' vertical axis that leave what
the skill does there, as measured, unchanged (deg; every multiple of the
angle; 0: any turn; an object not listed: none). None of the objects is
round (decisions, ``docs/goal-map.md``):

- bowl: an 18 × 9 cm box and the scoop's pass runs along its length, so
  only a half turn maps the task onto itself (180);
- cup: a 9 × 9 cm box (a quarter turn maps it onto itself), and the learned
  pour drops the beans near its centre: turned by ±30° and ±60° at the
  teaching and held-out goals it poured 18.6–23.1 g (12 trials), as taught
  20.3–22.4 g, same seeds (``docs/goal-map.md``), so any turn (0), the grams
  measured at each goal saying whether it worked;
- target (place): the target area has no collision shape and the placement
  error is the distance from its centre; the block is a cube: any turn (0).

A skill of two objects (``scoop_pour``) turns each object's part about that
object (``evaluation.skill_turn.candidate_object_turns``)."""

SKILL_TURN_SYMMETRY_DEG = {"scoop": OBJECT_TURN_SYMMETRY_DEG["bowl"], "pour": OBJECT_TURN_SYMMETRY_DEG["cup"],
                           "place": OBJECT_TURN_SYMMETRY_DEG["target"]}
"""The turns (:data:`OBJECT_TURN_SYMMETRY_DEG`) of a skill of one object
about its goal object (deg; a skill not listed: none; a skill of several
objects turns per object instead)."""

BEAN_RADIUS = 0.005
SPOON_REGION_TOP = assets.SCOOP_WALL_HEIGHT + 3.0 * BEAN_RADIUS
SPOON_REGION = (
    np.array([-assets.SCOOP_LENGTH / 2 - BEAN_RADIUS, -assets.SCOOP_WIDTH / 2 - BEAN_RADIUS, -BEAN_RADIUS]),
    np.array([assets.SCOOP_LENGTH / 2 + BEAN_RADIUS, assets.SCOOP_WIDTH / 2 + BEAN_RADIUS, SPOON_REGION_TOP]),
)
"""(lower (3,), upper (3,)) corners, tool frame, of the in-spoon region (m)."""
CUP_REGION = (
    np.array([-CUP_INNER[0] / 2, -CUP_INNER[1] / 2, 0.0]),
    np.array([CUP_INNER[0] / 2, CUP_INNER[1] / 2, CUP_HEIGHT]),
)
"""(lower (3,), upper (3,)) corners, cup frame, of the in-cup region (m)."""


def _walled_box(client: int, position, orientation, inner, height, thickness, rgba) -> int:
    """A static open box (four walls on the ground) centred at ``position``."""
    lx, ly = inner
    t = thickness
    half = [
        [lx / 2 + t, t / 2, height / 2],
        [lx / 2 + t, t / 2, height / 2],
        [t / 2, ly / 2, height / 2],
        [t / 2, ly / 2, height / 2],
    ]
    offsets = [
        [0.0, ly / 2 + t / 2, height / 2],
        [0.0, -ly / 2 - t / 2, height / 2],
        [lx / 2 + t / 2, 0.0, height / 2],
        [-lx / 2 - t / 2, 0.0, height / 2],
    ]
    col = p.createCollisionShapeArray(
        [p.GEOM_BOX] * 4, halfExtents=half, collisionFramePositions=offsets, physicsClientId=client
    )
    vis = p.createVisualShapeArray(
        [p.GEOM_BOX] * 4, halfExtents=half, visualFramePositions=offsets, rgbaColors=[rgba] * 4,
        physicsClientId=client,
    )
    body = p.createMultiBody(0.0, col, vis, list(position), list(orientation), useMaximalCoordinates=True,
                             physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=OBJECT_FRICTION, restitution=0.0, physicsClientId=client)
    return body


def create_bowl(client: int, position, orientation) -> int:
    """The bowl (inner ``BOWL_INNER``, walls ``BOWL_WALL_HEIGHT`` high); body id."""
    return _walled_box(client, position, orientation, BOWL_INNER, BOWL_WALL_HEIGHT, BOWL_WALL_THICKNESS,
                       (0.85, 0.85, 0.9, 1.0))


def create_cup(client: int, position, orientation) -> int:
    """The cup (inner ``CUP_INNER``, ``CUP_HEIGHT`` high); body id."""
    return _walled_box(client, position, orientation, CUP_INNER, CUP_HEIGHT, CUP_WALL_THICKNESS,
                       (0.9, 0.6, 0.3, 1.0))


def create_target(client: int, position, orientation) -> int:
    """The target area: a 1 mm thin square without collision; body id."""
    vis = p.createVisualShape(
        p.GEOM_BOX, halfExtents=[TARGET_SIZE / 2, TARGET_SIZE / 2, 0.0005], rgbaColor=[0.1, 0.7, 0.2, 1.0],
        physicsClientId=client,
    )
    pos = [position[0], position[1], position[2] + 0.0005]
    return p.createMultiBody(0.0, -1, vis, pos, list(orientation), physicsClientId=client)


def create_block(client: int, position, orientation) -> int:
    """The block (``assets.BLOCK_SIZE``, ``BLOCK_MASS`` kg); body id."""
    half = [s / 2 for s in assets.BLOCK_SIZE]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.15, 0.15, 1.0], physicsClientId=client)
    body = p.createMultiBody(BLOCK_MASS, col, vis, list(position), list(orientation), physicsClientId=client)
    p.changeDynamics(body, -1, lateralFriction=0.8, restitution=0.0, physicsClientId=client)
    return body


def count_inside(points_local: np.ndarray, region) -> int:
    """Number of points (N, 3), given in a region's frame, inside the
    axis-aligned ``region = (lower (3,), upper (3,))``."""
    if len(points_local) == 0:
        return 0
    lower, upper = region
    return int(np.count_nonzero(np.all((points_local >= lower) & (points_local <= upper), axis=1)))
