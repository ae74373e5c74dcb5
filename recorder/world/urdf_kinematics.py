"""Link transforms for ``/tf`` from joint positions and the URDF, in batches.

What ROS's robot_state_publisher does: every joint of the URDF gives its
child link's frame relative to its parent link's frame,
``T = Trans(origin xyz) · Rot(origin rpy) · Rot(axis, q)`` for a revolute
joint at angle ``q`` and ``Trans · Rot(rpy)`` for a fixed one (URDF rpy:
``Rz(yaw)·Ry(pitch)·Rx(roll)``). Computed with numpy for many samples at
once, so recording ``/tf`` costs nothing per physics step: the writer keeps
the joint positions it records anyway and turns them into transforms when it
flushes. The frames are the URDF link frames, the same that pybullet reports
(``getLinkState(...)[4:6]``) and ``TeachingWorld.link_poses()`` returns; the
arm's base link is fixed at the world origin.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import numpy as np

from klfd.quaternion import multiply as _quaternion_multiply


def _rpy_quaternion(roll: float, pitch: float, yaw: float) -> np.ndarray:
    def axis(i, angle):
        q = np.zeros(4)
        q[i], q[3] = np.sin(angle / 2), np.cos(angle / 2)
        return q

    return _quaternion_multiply(axis(2, yaw), _quaternion_multiply(axis(1, pitch), axis(0, roll)))


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


class UrdfKinematics:
    """The joint tree of a URDF.

    Parameters
    ----------
    urdf_text : str
    joint_names : sequence of str
        The moving joints in the order of the recorded joint positions.
    world_frame : str
        Parent name of the root link's transform (identity).
    """

    def __init__(self, urdf_text: str, joint_names, world_frame: str = "world") -> None:
        root = ElementTree.fromstring(urdf_text)
        column = {name: k for k, name in enumerate(joint_names)}
        children = set()
        self._joints = []  # (child, parent, xyz (3,), rpy quaternion (4,), axis (3,) or None, column or None)
        for joint in root.iter("joint"):
            kind = joint.get("type")
            parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
            origin = joint.find("origin")
            xyz = _floats(None if origin is None else origin.get("xyz"), "0 0 0")
            rpy = _floats(None if origin is None else origin.get("rpy"), "0 0 0")
            moving = kind in ("revolute", "continuous")
            if moving and joint.get("name") not in column:
                raise ValueError(f"URDF joint {joint.get('name')!r} is not among the recorded joints")
            if kind not in ("revolute", "continuous", "fixed"):
                raise ValueError(f"URDF joint {joint.get('name')!r}: type {kind!r} is not supported for /tf")
            axis = _floats(joint.find("axis").get("xyz") if joint.find("axis") is not None else None, "1 0 0")
            self._joints.append((child, parent, xyz, _rpy_quaternion(*rpy), axis / np.linalg.norm(axis) if moving
                                 else None, column[joint.get("name")] if moving else None))
            children.add(child)
        roots = [link.get("name") for link in root.iter("link") if link.get("name") not in children]
        if len(roots) != 1:
            raise ValueError(f"URDF: expected one root link, found {roots}")
        self.root = roots[0]
        self.world_frame = world_frame
        self.frames = [(self.root, world_frame)] + [(child, parent) for child, parent, *_ in self._joints]
        """(child, parent) of every transform, in the order :meth:`transforms` returns them."""
        self._prepare()

    def transforms(self, q: np.ndarray) -> np.ndarray:
        """Parent-relative transforms of every frame for joint positions ``q``.

        q : (n, n_joints) radians. Returns (n, len(frames), 7) rows
        [x, y, z, qx, qy, qz, qw] (m, unit quaternion).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = q.shape[0]
        out = np.empty((n, len(self.frames), 7))
        out[:] = self._fixed
        if self._moving.size:  # Rot(rpy) ⊗ Rot(axis, q) = cos(q/2)·rpy + sin(q/2)·(rpy ⊗ [axis, 0]), all joints at once
            half = 0.5 * q[:, self._columns]
            out[:, self._moving, 3:] = (np.cos(half)[..., None] * self._rpys
                                        + np.sin(half)[..., None] * self._rpy_axes)
        return out

    def _prepare(self) -> None:
        """Constant parts of :meth:`transforms`: rows of the fixed frames,
        and for every moving joint its frame index, column, origin rotation
        ``rpy`` and ``rpy ⊗ [axis, 0]``."""
        self._fixed = np.empty((len(self.frames), 7))
        self._fixed[0] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        moving = []
        for k, (_, _, xyz, rpy, axis, column) in enumerate(self._joints, start=1):
            self._fixed[k, :3] = xyz
            self._fixed[k, 3:] = rpy
            if axis is not None:
                moving.append((k, column, rpy, axis))
        self._moving = np.array([m[0] for m in moving], dtype=np.intp)
        self._columns = np.array([m[1] for m in moving], dtype=np.intp)
        self._rpys = np.array([m[2] for m in moving]).reshape(-1, 4)
        axes = np.array([m[3] for m in moving]).reshape(-1, 3)
        self._rpy_axes = _quaternion_multiply(self._rpys, np.hstack((axes, np.zeros((len(axes), 1)))))
