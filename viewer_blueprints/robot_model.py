"""The robot in a recording: its URDF logged once (static), its joints
animated by transform columns.

The URDF is loaded with Rerun's own URDF loader (``rerun.urdf.UrdfTree``);
meshes become ``/<robot>/visual_geometries/**`` and
``/<robot>/collision_geometries/**`` (blueprints hide the collision ones,
which z-fight with the visuals). Joint motion is sent as ``Transform3D``
rows between the named link frames (parent link → child link), all joints
on one entity, :data:`JOINT_TRANSFORMS`, in one ``send_columns`` call per
batch: each joint's transform is its URDF origin (xyz, rpy) followed by the
motion about (revolute, continuous) or along (prismatic) its axis, the same
as ``rerun.urdf.UrdfJoint.compute_transform`` (the tests compare them), but
computed for every joint and time at once in numpy, which is ~10× cheaper
than one Rerun call per joint. The URDF root link frame is tied to the
recording's root frame by an identity transform, so everything logged in
the robot base frame lines up with the arm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.urdf import UrdfTree

from klfd.errors import UserError
from viewer_blueprints.display_geometry import matrices_to_quaternions

#: Entity carrying every joint's transform over time (rows per time: one per joint).
JOINT_TRANSFORMS = "/robot_joints/transforms"
#: Entity that ties the URDF root link frame to the recording's root.
ROBOT_ROOT = "/robot_root"


class RobotModel:
    """A URDF, logged to one recording.

    Parameters
    ----------
    urdf_path : path
        URDF with absolute (or resolvable relative) mesh paths, or with
        ``package://`` URIs of the shipped ROS packages (``ros_packages``).
    joint_names : sequence of str, optional
        Names of the joints whose values will be given, in that order
        (e.g. ``TeachingWorld.joint_names``). Default: every movable joint of
        the URDF in file order.
    """

    def __init__(self, urdf_path: str | Path, joint_names=None) -> None:
        path = Path(urdf_path)
        if not path.is_file():
            raise UserError(f"{path}: URDF file not found")
        self.source_path = path
        self.urdf_path = _with_package_files(path)
        """The URDF Rerun loads: ``urdf_path`` itself, or a copy whose
        ``package://`` URIs of the shipped ROS packages are absolute paths."""
        self.tree = UrdfTree.from_file_path(self.urdf_path)
        movable = [j for j in self.tree.joints() if j.joint_type != "fixed"]
        if joint_names is None:
            self.joints = movable
        else:
            by_name = {j.name: j for j in self.tree.joints()}
            missing = [n for n in joint_names if n not in by_name]
            if missing:
                raise UserError(f"{path}: joints {missing} not in the URDF (it has {sorted(by_name)})")
            self.joints = [by_name[n] for n in joint_names]
        for joint in self.joints:
            if joint.joint_type not in ("revolute", "continuous", "prismatic"):
                raise UserError(f"{path}: joint {joint.name!r} is {joint.joint_type}; only revolute, continuous "
                                f"and prismatic joints can be animated")
        self._origin_t = np.array([j.origin_xyz for j in self.joints], dtype=float).reshape(-1, 3)
        self._origin_r = np.array([_rpy_matrix(*j.origin_rpy) for j in self.joints]).reshape(-1, 3, 3)
        axes = np.array([j.axis for j in self.joints], dtype=float).reshape(-1, 3)
        self._axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
        self._prismatic = np.array([j.joint_type == "prismatic" for j in self.joints])
        self._children = [j.child_link for j in self.joints]
        self._parents = [j.parent_link for j in self.joints]

    @property
    def name(self) -> str:
        return self.tree.name

    @property
    def root_link(self) -> str:
        return self.tree.root_link().name

    @property
    def collision_paths(self) -> str:
        """Entity path expression of the collision geometries (to hide)."""
        return f"/{self.name}/collision_geometries/**"

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    def log_static(self, rec: rr.RecordingStream) -> None:
        """Log meshes and the URDF's own (zero-angle) transforms as static
        data, and tie the root link to the recording root frame."""
        rec.log_file_from_path(self.urdf_path, static=True)
        rec.log(ROBOT_ROOT, rr.Transform3D(parent_frame="tf#/", child_frame=self.root_link), static=True)

    def joint_transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parent-to-child transforms of every joint at joint values ``q``
        (n, n_joints): translations (n, n_joints, 3) and x-y-z-w quaternions
        (n, n_joints, 4)."""
        q = np.asarray(q, dtype=float)
        n, J = q.shape
        angle = np.where(self._prismatic, 0.0, q)
        shift = np.where(self._prismatic, q, 0.0)
        motion = _axis_angle_matrices(np.broadcast_to(self._axes, (n, J, 3)), angle)
        rotation = np.einsum("jab,njbc->njac", self._origin_r, motion)
        translation = self._origin_t + np.einsum("jab,jb,nj->nja", self._origin_r, self._axes, shift)
        quaternion = matrices_to_quaternions(rotation)
        return translation, quaternion

    def log_joint_positions(self, rec: rr.RecordingStream, index, q: np.ndarray) -> None:
        """Send joint values ``q`` (n, n_joints), radians (metres for
        prismatic joints), as transform columns on the time column ``index``
        (or a list of time columns of one length; n rows; n × n_joints rows
        are sent on :data:`JOINT_TRANSFORMS`).

        Only over time: Rerun refuses a second *static* transform for a link
        frame the URDF loader already defined statically (its zero pose), so a
        fixed pose is logged as one temporal row.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != len(self.joints):
            raise ValueError(f"joint positions: expected {len(self.joints)} columns ({self.joint_names}), "
                             f"got shape {q.shape}")
        n, J = q.shape
        translation, quaternion = self.joint_transforms(q)
        indexes = [_repeat_time_column(column, J)
                   for column in (index if isinstance(index, (list, tuple)) else [index])]
        rec.send_columns(JOINT_TRANSFORMS, indexes=indexes, columns=rr.Transform3D.columns(
            translation=translation.reshape(-1, 3), quaternion=quaternion.reshape(-1, 4),
            child_frame=self._children * n, parent_frame=self._parents * n))


def _with_package_files(path: Path) -> Path:
    """``path``, or, if its URDF names files by ``package://`` URIs (a
    recording's ``robot.urdf``), a copy in the asset cache with the URIs of
    the shipped packages (``ros_packages``) resolved to absolute paths:
    Rerun's URDF loader finds ``package://`` files only through
    ``ROS_PACKAGE_PATH``, which need not be set."""
    from recorder.world.assets import cached_urdf
    from ros_packages import resolve_package_uris

    text = path.read_text()
    if "package://" not in text:
        return path
    return cached_urdf(path.stem, resolve_package_uris(text))


def _repeat_time_column(index: rr.TimeColumn, count: int) -> rr.TimeColumn:
    """The time column with every value repeated ``count`` times in a row."""
    values = index.as_arrow_array()
    raw = np.repeat(values.cast(pa.int64()).to_numpy(zero_copy_only=False), count)
    name = index.timeline_name()
    if pa.types.is_duration(values.type):
        return rr.TimeColumn(name, duration=raw.astype("timedelta64[ns]"))
    if pa.types.is_timestamp(values.type):
        return rr.TimeColumn(name, timestamp=raw.astype("datetime64[ns]"))
    return rr.TimeColumn(name, sequence=raw)


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _axis_angle_matrices(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations (..., 3, 3) by ``angles`` (...) about unit ``axes`` (..., 3)."""
    x, y, z = axes[..., 0], axes[..., 1], axes[..., 2]
    c, s = np.cos(angles), np.sin(angles)
    C = 1 - c
    return np.stack([
        np.stack([c + x * x * C, x * y * C - z * s, x * z * C + y * s], axis=-1),
        np.stack([y * x * C + z * s, c + y * y * C, y * z * C - x * s], axis=-1),
        np.stack([z * x * C - y * s, z * y * C + x * s, c + z * z * C], axis=-1),
    ], axis=-2)
