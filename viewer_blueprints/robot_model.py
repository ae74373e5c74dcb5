"""The robot in a recording: its URDF logged once (static), its joints
animated by transform columns.

The URDF is loaded with Rerun's own URDF loader (``rerun.urdf.UrdfTree``);
meshes become ``/<robot>/visual_geometries/**`` and
``/<robot>/collision_geometries/**`` (blueprints hide the collision ones,
which z-fight with the visuals). Joint motion is sent as ``Transform3D``
rows between named link frames, one entity per joint under
:data:`JOINT_TRANSFORMS`, computed by Rerun from the joint values and sent
as columns. The URDF root link frame is tied to the recording's root frame
by an identity transform, so everything logged in the robot base frame under
``/world`` lines up with the arm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
from rerun.urdf import UrdfTree

from klfd.errors import UserError

#: Parent entity of the per-joint transforms (``/robot_joints/<joint name>``).
JOINT_TRANSFORMS = "/robot_joints"
#: Entity that ties the URDF root link frame to the recording's root.
ROBOT_ROOT = "/robot_root"


class RobotModel:
    """A URDF, logged to one recording.

    Parameters
    ----------
    urdf_path : path
        URDF with absolute (or resolvable relative) mesh paths.
    joint_names : sequence of str, optional
        Names of the joints whose values will be given, in that order
        (e.g. ``TeachingWorld.joint_names``). Default: every movable joint of
        the URDF in file order.
    """

    def __init__(self, urdf_path: str | Path, joint_names=None) -> None:
        path = Path(urdf_path)
        if not path.is_file():
            raise UserError(f"{path}: URDF file not found")
        self.urdf_path = path
        self.tree = UrdfTree.from_file_path(path)
        movable = [j for j in self.tree.joints() if j.joint_type != "fixed"]
        if joint_names is None:
            self.joints = movable
        else:
            by_name = {j.name: j for j in self.tree.joints()}
            missing = [n for n in joint_names if n not in by_name]
            if missing:
                raise UserError(f"{path}: joints {missing} not in the URDF (it has {sorted(by_name)})")
            self.joints = [by_name[n] for n in joint_names]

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

    def log_joint_positions(self, rec: rr.RecordingStream, index: rr.TimeColumn, q: np.ndarray) -> None:
        """Send joint values ``q`` (n, n_joints), radians, as transform columns
        on the time column ``index`` (n rows).

        Only over time: Rerun refuses a second *static* transform for a link
        frame the URDF loader already defined statically (its zero pose), so a
        fixed pose is logged as one temporal row.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != len(self.joints):
            raise ValueError(f"joint positions: expected {len(self.joints)} columns ({self.joint_names}), got shape {q.shape}")
        for k, joint in enumerate(self.joints):
            columns = joint.compute_transform_columns(q[:, k].tolist(), clamp=False)
            rec.send_columns(f"{JOINT_TRANSFORMS}/{joint.name}", indexes=[index], columns=columns)
