"""Counting the beans inside a box region of a frame (§5.2: grams scooped
and poured = beans in the spoon or the cup × 0.35 g).

pybullet reads body positions one call per body, about 1.5 µs a bean, so
reading all 450 beans costs more than the rest of a teaching step. A
:class:`BeanCounter` first asks the collision broadphase for the bodies
whose bounding boxes overlap the region's world-axis-aligned bounding box
widened by ``margin`` (one ``getOverlappingObjects`` call), reads only
those beans' positions and applies the exact region test in the region's
frame. The result equals testing every bean as long as no bean moves more
than ``margin`` in one physics step (the broadphase boxes may be a step
old): 2 cm, 4.8 m/s at 1/240 s, where beans pushed by a spoon or falling
from it move below 1 m/s (``tests/recorder/world/test_world.py`` compares both counts
along a scoop).
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from recorder.world.beans import positions_of
from recorder.world.objects import count_inside
from recorder.world.poses import matrix_from_quaternion

BROADPHASE_MARGIN = 0.005
"""Metres the query box is widened by on every side (see the module docstring)."""


class BeanCounter:
    """Counts the beans ``bean_ids`` of ``client`` inside regions.

    margin: metres added around a region's bounding box for the broadphase
    query (``BROADPHASE_MARGIN``)."""

    def __init__(self, client: int, bean_ids, margin: float = BROADPHASE_MARGIN) -> None:
        self.client = client
        self.bean_ids = list(bean_ids)
        self._beans = frozenset(self.bean_ids)
        self.margin = float(margin)

    def candidates(self, frame, region) -> list[int]:
        """Bean ids whose broadphase boxes overlap the widened world bounding
        box of ``region = (lower (3,), upper (3,))`` given in ``frame =
        (position (3,), quaternion (4,))`` (base = world frame), sorted."""
        position, quaternion = frame
        rotation = matrix_from_quaternion(quaternion)
        lower, upper = (np.asarray(v, dtype=float) for v in region)
        centre = np.asarray(position, dtype=float) + rotation @ (0.5 * (lower + upper))
        half = np.abs(rotation) @ (0.5 * (upper - lower)) + self.margin
        hits = p.getOverlappingObjects((centre - half).tolist(), (centre + half).tolist(),
                                       physicsClientId=self.client) or ()
        beans = self._beans
        return sorted({body for body, _ in hits if body in beans})

    def count(self, frame, region) -> int:
        """Beans whose centres lie inside ``region`` (lower (3,), upper (3,))
        of ``frame`` (position (3,), quaternion (4,)), corners included."""
        ids = self.candidates(frame, region)
        if not ids:
            return 0
        return count_inside(to_frame(frame, positions_of(self.client, ids)), region)

    def count_all(self, frame, region) -> int:
        """The same count from every bean's position (the reference the
        broadphase shortcut must equal)."""
        if not self.bean_ids:
            return 0
        return count_inside(to_frame(frame, positions_of(self.client, self.bean_ids)), region)


def to_frame(frame, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) in the base frame → coordinates (N, 3) in ``frame``
    (position (3,), quaternion (4,)): ``Rᵀ (x - p)`` for every row."""
    position, quaternion = frame
    return (np.asarray(points, dtype=float) - np.asarray(position, dtype=float)) @ matrix_from_quaternion(quaternion)
