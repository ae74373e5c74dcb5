"""A snapshot of the teaching world, as returned by ``TeachingWorld.state()``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PACKED_FIELDS = (("q", 7), ("qd", 7), ("effort", 7), ("tool_pose_base", 7), ("tool_pose_object", 7),
                 ("hand_wrench", 6))
"""(field, width) of ``WorldState.packed`` in order."""
PACKED_SLICES = {}
_start = 0
for _name, _width in PACKED_FIELDS:
    PACKED_SLICES[_name] = slice(_start, _start + _width)
    _start += _width
PACKED_SIZE = _start
"""``PACKED_SLICES[field]``: where a field lies in ``WorldState.packed`` (41 values)."""


@dataclass(frozen=True)
class WorldState:
    """World state at time ``t`` (s since reset).

    q, qd (7,): joint angles (rad) and velocities (rad/s). effort (7,): the
    joint torque commanded in the last step (N m; gravity compensation +
    damping, or the given torque; friction motors not included).
    tool_pose_base, tool_pose_object (7,): tool frame [px, py, pz, qx, qy,
    qz, qw] in the base and in the object frame (m). hand_wrench (6,): the
    teacher's hand [force (N), torque (N m)] in the world frame, zero when
    no hand. hand_target (7,) base frame, or None. beans_in_spoon,
    beans_in_cup: counts (regions in ``recorder.world.objects``); grams_*: count ×
    0.35 g. block_position (3,) base frame or None (no block);
    block_held: the block is still attached; block_orientation (4,) x-y-z-w
    base frame or None. beans_counted_at: world time (s) of the bean counts
    (``t`` unless the state was taken with ``count_beans=False``, which
    repeats the last counts).

    packed: None, or (41,) the per-step fields in one array, ``PACKED_FIELDS``
    order, of which those fields are views (``TeachingWorld.state()`` builds
    it so that a recorder stacks many states with one call). A state is a
    snapshot: do not modify its arrays.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    tool_pose_base: np.ndarray
    tool_pose_object: np.ndarray
    hand_wrench: np.ndarray
    hand_target: np.ndarray | None
    beans_in_spoon: int
    beans_in_cup: int
    grams_in_spoon: float
    grams_in_cup: float
    block_position: np.ndarray | None
    block_held: bool = False
    block_orientation: np.ndarray | None = None
    beans_counted_at: float | None = None
    packed: np.ndarray | None = None
