"""The pose the page moves: the virtual hand's target (the tool frame pose
the teacher's hand pulls towards, base frame), never the joints (§5.2: the
teacher guides the gravity-compensated arm kinesthetically).

The page sends increments: a translation (m) and a rotation vector (rad),
both in the base frame; :meth:`HandTarget.move` adds them to the held
target. ``grab`` starts from where the tool is (no jump when the hand takes
hold); ``let_go`` puts the target where the tool is, so the arm stays where
it was let go instead of catching up with a target it lagged behind.
Targets stay inside a reach sphere about the arm's base and above the table.
"""

from __future__ import annotations

import threading

import numpy as np

from klfd.quaternion import from_rotation_vector, multiply

#: Farthest target from the arm's base (m); the arm reaches about 1.2 m.
MAX_REACH_M = 1.0
#: Lowest target height (m): the table top.
MIN_HEIGHT_M = 0.0
#: Largest single increment accepted (m, rad): a page sends small steps.
MAX_STEP = 0.2


class HandTarget:
    """Thread-safe hand target: ``pose()`` gives (7,) [px, py, pz, qx, qy, qz, qw]."""

    def __init__(self, pose) -> None:
        self._lock = threading.Lock()
        self._pose = np.asarray(pose, dtype=float).copy()
        self.grabbed = False

    def pose(self) -> np.ndarray:
        with self._lock:
            return self._pose.copy()

    def place(self, pose) -> None:
        """Put the target at ``pose`` (7,), e.g. the tool pose after a reset."""
        with self._lock:
            self._pose = _clamped(np.asarray(pose, dtype=float).copy())

    def grab(self, tool_pose) -> None:
        """The hand takes hold of the tool at ``tool_pose`` (7,)."""
        self.place(tool_pose)
        self.grabbed = True

    def let_go(self, tool_pose) -> None:
        """The hand lets go: the target stays where the tool is."""
        self.place(tool_pose)
        self.grabbed = False

    def move(self, translation, rotation) -> np.ndarray:
        """Add ``translation`` (3,) m and turn by the rotation vector
        ``rotation`` (3,) rad, both base frame; returns the new pose (7,).
        Raises ValueError on a non-finite or too large increment."""
        d = np.asarray(translation, dtype=float).reshape(3)
        r = np.asarray(rotation, dtype=float).reshape(3)
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(r))):
            raise ValueError("move: expected finite numbers")
        if np.max(np.abs(d)) > MAX_STEP or np.max(np.abs(r)) > MAX_STEP or \
                np.linalg.norm(d) > MAX_STEP or np.linalg.norm(r) > MAX_STEP:
            raise ValueError(f"move: steps of at most {MAX_STEP} m and {MAX_STEP} rad per message")
        with self._lock:
            pose = self._pose.copy()
            pose[:3] += d
            if np.any(r):
                pose[3:] = multiply(from_rotation_vector(r), pose[3:])
            self._pose = _clamped(pose)
            return self._pose.copy()


def _clamped(pose: np.ndarray) -> np.ndarray:
    pose[2] = max(pose[2], MIN_HEIGHT_M)
    reach = float(np.linalg.norm(pose[:3]))
    if reach > MAX_REACH_M:
        pose[:3] *= MAX_REACH_M / reach
    pose[3:] /= np.linalg.norm(pose[3:])
    return pose
