"""Task-parameterised SPD: a skill's cluster statistics in every candidate
frame, fused for new frame poses by a product of Gaussians (Calinon 2016
applied to the paper's §4.2 SPD; ``docs/task-parameters.md``).

The model holds one :class:`klfd.SPD` per frame (same clusters, durations
and member counts; means, covariances, velocities and accelerations of the
keyframes expressed in that frame). For frame poses (a dict frame name ->
``(position (3,), quaternion (4,))`` in the base frame), each frame's
cluster Gaussians are mapped to the base (``klfd.frames``) and fused per
cluster (``klfd.gaussian_product``): the result is an ordinary SPD in the
base frame, reproduced by quintics or covariance-aware
(``klfd.covariance_reproduction``).

Files: JSON ``{"format": "klfd.task_spd", "version": 1, "frames": [names],
"models": {name: <klfd.spd document>}, "covariance_floor": {...},
"metadata": {...}}``, loadable without pickle. A model of ONE frame is
written as that frame's plain ``klfd.spd`` document, byte for byte today's
file; :meth:`TaskParameterisedSPD.load` reads both formats (a ``klfd.spd``
file becomes a one-frame model named ``single_frame_name``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from klfd.atomic_files import write_text
from klfd.errors import ModelFormatError
from klfd.frames import as_frame_pose
from klfd.gaussian_product import CovarianceFloor, fuse_gaussians
from klfd.quaternion import continuity_signs
from klfd.spd.model import SPD, _json_value
from klfd.trajectory import Trajectory
from klfd.versioned_documents import check_header

FORMAT = "klfd.task_spd"
VERSION = 1


@dataclass(frozen=True, eq=False)
class TaskReproduction:
    """A reproduction for given frame poses.

    Attributes
    ----------
    spd : klfd.SPD
        The fused skill in the base frame.
    trajectory : klfd.Trajectory
    position_weights, orientation_weights : ndarray (K, F)
        Per cluster, each frame's share (``klfd.gaussian_product``), frames
        in ``frame_names`` order.
    frame_names : tuple of str
    """

    spd: SPD
    trajectory: Trajectory
    position_weights: np.ndarray
    orientation_weights: np.ndarray
    frame_names: tuple


@dataclass(frozen=True, eq=False)
class TaskParameterisedSPD:
    """Per-frame SPDs of one skill (module docstring).

    Attributes
    ----------
    frame_names : tuple of str
        F candidate frames, in the order the caller gave them.
    frame_models : dict str -> klfd.SPD
        The clusters' statistics in each frame.
    covariance_floor : klfd.gaussian_product.CovarianceFloor
    metadata : dict
    """

    frame_names: tuple
    frame_models: dict
    covariance_floor: CovarianceFloor = field(default_factory=CovarianceFloor)
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(self.frame_names)
        if not names or len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"TaskParameterisedSPD.frame_names: expected distinct non-empty names, got {list(names)}")
        if set(self.frame_models) != set(names):
            raise ValueError(f"TaskParameterisedSPD.frame_models: expected models of {list(names)}, got "
                             f"{sorted(self.frame_models)}")
        first = self.frame_models[names[0]]
        for name in names[1:]:
            other = self.frame_models[name]
            if (other.means.shape != first.means.shape or not np.array_equal(other.durations, first.durations)
                    or other.quaternion_start != first.quaternion_start):
                raise ValueError(f"TaskParameterisedSPD.frame_models[{name!r}]: "
                                 f"clusters, durations or layout differ from {names[0]!r}")
        object.__setattr__(self, "frame_names", names)

    @property
    def n_frames(self) -> int:
        return len(self.frame_names)

    def frame_model(self, name: str) -> SPD:
        return self.frame_models[name]

    def _poses(self, frame_poses: dict) -> list:
        if not isinstance(frame_poses, dict):
            raise ValueError(f"frame poses: expected a dict of {list(self.frame_names)}")
        missing = [n for n in self.frame_names if n not in frame_poses]
        extra = sorted(set(frame_poses) - set(self.frame_names))
        if missing or extra:
            raise ValueError(f"frame poses: expected exactly the frames {list(self.frame_names)}, "
                             f"missing {missing}, unknown {extra}")
        return [as_frame_pose(frame_poses[n], f"frame poses[{n!r}]") for n in self.frame_names]

    def fuse(self, frame_poses: dict) -> tuple[SPD, np.ndarray, np.ndarray]:
        """The fused SPD in the base frame for ``frame_poses`` and the
        per-cluster frame weights (K, F) for position and orientation."""
        poses = self._poses(frame_poses)
        first = self.frame_models[self.frame_names[0]]
        K, d = first.means.shape
        q0 = first.quaternion_start
        mapped = []
        for name, pose in zip(self.frame_names, poses):
            model = self.frame_models[name]
            if pose.is_identity:
                mapped.append((model.means, model.covariances, model.velocities, model.accelerations))
                continue
            T, c = pose.state_map(d, q0)
            mapped.append((model.means @ T.T + c, T @ model.covariances @ T.T, model.velocities @ T.T,
                           model.accelerations @ T.T))
        means, covariances, velocities, accelerations = (np.stack(part) for part in zip(*mapped))
        regularization = float(first.metadata.get("config", {}).get("covariance_regularization", 1e-6))
        fused = fuse_gaussians(means, covariances, velocities, accelerations, q0, self.covariance_floor, regularization)
        mean, covariance, velocity, acceleration = fused.mean, fused.covariance, fused.velocity, fused.acceleration
        if q0 is not None and self.n_frames > 1:
            signs = continuity_signs(mean[:, q0 : q0 + 4])
            flip = np.ones((K, d))
            flip[:, q0 : q0 + 4] = signs[:, None]
            mean, velocity, acceleration = mean * flip, velocity * flip, acceleration * flip
            covariance = covariance * flip[:, :, None] * flip[:, None, :]
        metadata = dict(first.metadata)
        if self.n_frames > 1:
            metadata["frames"] = list(self.frame_names)
            metadata["frame_poses"] = {n: [p.position.tolist(), p.quaternion.tolist()]
                                       for n, p in zip(self.frame_names, poses)}
        spd = SPD(means=mean, covariances=covariance, velocities=velocity, accelerations=acceleration,
                  durations=first.durations, member_counts=first.member_counts, quaternion_start=q0, metadata=metadata)
        return spd, fused.position_weights, fused.orientation_weights

    def reproduce(self, frame_poses: dict, rate_hz: float | None = None, method: str | None = None) -> TaskReproduction:
        """The skill for ``frame_poses`` (module docstring); ``method`` as
        :meth:`klfd.SPD.reproduce` (default: the learning configuration's)."""
        spd, position_weights, orientation_weights = self.fuse(frame_poses)
        return TaskReproduction(spd=spd, trajectory=spd.reproduce(rate_hz, method=method),
                                position_weights=position_weights,
                                orientation_weights=orientation_weights, frame_names=self.frame_names)

    # ------------------------------------------------------------------ files

    def to_json_dict(self) -> dict:
        if self.n_frames == 1:
            return self.frame_models[self.frame_names[0]].to_json_dict()
        return {
            "format": FORMAT,
            "version": VERSION,
            "frames": list(self.frame_names),
            "models": {name: self.frame_models[name].to_json_dict() for name in self.frame_names},
            "covariance_floor": asdict(self.covariance_floor),
            "metadata": self.metadata,
        }

    def save(self, path) -> Path:
        """Write the model as JSON (temporary file, then rename); one frame:
        exactly :meth:`klfd.SPD.save`'s file."""
        if self.n_frames == 1:
            return self.frame_models[self.frame_names[0]].save(path)
        text = json.dumps(self.to_json_dict(), allow_nan=False, indent=1, default=_json_value)
        return write_text(Path(path), text + "\n")

    @classmethod
    def load(cls, path, single_frame_name: str = "object") -> TaskParameterisedSPD:
        """Read a file of :meth:`save` or a plain ``klfd.spd`` file.

        Raises klfd.errors.ModelFormatError naming the file and the field."""
        path = Path(path)
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
        except OSError as error:
            raise ModelFormatError(f"{path}: cannot read model ({error.strerror or error})") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ModelFormatError(f"{path}: not a JSON model ({error})") from None
        return cls.from_json_dict(document, str(path), single_frame_name)

    @classmethod
    def from_json_dict(cls, document, source: str = "task-parameterised SPD", single_frame_name: str = "object"):
        if isinstance(document, dict) and document.get("format") == "klfd.spd":
            model = SPD.from_json_dict(document, source)
            return cls(frame_names=(single_frame_name,), frame_models={single_frame_name: model},
                       metadata=dict(model.metadata))
        check_header(document, source, FORMAT, VERSION)
        names = document.get("frames")
        models = document.get("models")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise ModelFormatError(f"{source}: field 'frames': expected a non-empty list of names")
        if not isinstance(models, dict) or set(models) != set(names):
            raise ModelFormatError(f"{source}: field 'models': expected one model per frame of {names}")
        frame_models = {name: SPD.from_json_dict(models[name], f"{source} models[{name!r}]") for name in names}
        floor = document.get("covariance_floor", {})
        try:
            covariance_floor = CovarianceFloor(**{k: float(v) for k, v in floor.items()})
        except (TypeError, ValueError, AttributeError):
            raise ModelFormatError(f"{source}: field 'covariance_floor': "
                                   "expected position, orientation, other numbers") from None
        metadata = document.get("metadata", {})
        if not isinstance(metadata, dict):
            raise ModelFormatError(f"{source}: field 'metadata': expected an object")
        try:
            return cls(frame_names=tuple(names), frame_models=frame_models, covariance_floor=covariance_floor,
                       metadata=metadata)
        except ValueError as error:
            raise ModelFormatError(f"{source}: {error}") from None
