"""TP-GMM + GMR (Calinon 2016), the task-parameterised peer of the GMM+GMR
baseline, on the same frames and the same time alignment.

1. *Alignment* as ``klfd.GMMGMR``: quaternion sign continuity, DTW of the
   whole base-frame states onto the medoid demonstration
   (``klfd.gmm_gmr.gmm_gmr.align_in_time``), on its time base.
2. *Frames*: every aligned sample of demonstration i is expressed in every
   frame j with demonstration i's (fixed) pose of j (``klfd.frames``); each
   frame's quaternions are put on one hemisphere (each demonstration's
   sequence flipped whole when its mean points away from the first's).
3. *Mixture*: one EM (``klfd.gmm_gmr.gaussian_mixture``, unchanged) on the
   stacked data [t, x⁽¹⁾, …, x⁽ᶠ⁾]; component k's Gaussian in frame j is the
   marginal of its joint Gaussian on [t, x⁽ʲ⁾]. (Calinon's EM multiplies the
   per-frame densities, i.e. a block-diagonal joint with time repeated per
   frame; the full joint also keeps cross-frame correlations and lets the
   project's one EM serve both models.) K by the lowest BIC among
   ``components`` (``mixture_bic``), as the baseline's K is chosen.
4. *Reproduction* for new frame poses: GMR per frame at each time step
   (``gaussian_mixture_regression``), each frame's output mapped to the base,
   and the F Gaussians fused per time step by their product
   (``klfd.gaussian_product``, the same fusion as task-parameterised KLfD,
   floor and shrinkage included). Velocities and accelerations are finite
   differences of the fused path, as ``GMMGMR.reproduce``'s.

Frames must be fixed per demonstration here (a pose per sample would need
the warping paths; task-parameterised KLfD takes either).

File: JSON ``{"format": "klfd.task_gmm_gmr", "version": 1, "frames": [...],
"components": [...], "options": {...}, "quaternion_start": int|null,
"covariance_floor": {...}, "n_components": K, "bic": {K: value},
"priors": (K,), "frame_means": {name: (K, 1 + d)}, "frame_covariances":
{name: (K, 1 + d, 1 + d)}, "aligned_times": (m,)}``, no pickle.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from klfd import quaternion
from klfd.atomic_files import write_text
from klfd.errors import ModelFormatError
from klfd.frames import as_frame_pose, check_frames, check_state_layout, to_frame
from klfd.gaussian_product import CovarianceFloor, FusedGaussians, fuse_gaussians
from klfd.gmm_gmr.gaussian_mixture import fit_gaussian_mixture, mixture_bic
from klfd.gmm_gmr.gmm_gmr import align_in_time, gaussian_mixture_regression, prepare_states
from klfd.trajectory import Trajectory
from klfd.versioned_documents import check_header

DEFAULT_COMPONENTS = (5, 10, 15, 20)
FORMAT = "klfd.task_gmm_gmr"
VERSION = 1


class TaskGMMGMR:
    """TP-GMM + GMR (module docstring).

    Parameters
    ----------
    components : tuple of int
        Candidate K; the lowest BIC wins (candidates above the aligned
        sample count are skipped).
    seed, reg_covar, max_iter, tol, init
        As ``klfd.GMMGMR`` (``init`` default "time": equal time slices).
    quaternion_start : int or None
    covariance_floor : klfd.gaussian_product.CovarianceFloor
    """

    def __init__(self, components: Sequence[int] = DEFAULT_COMPONENTS, *, seed: int = 0, reg_covar: float = 1e-6,
                 max_iter: int = 200, tol: float = 1e-4, init: str = "time", quaternion_start: int | None = None,
                 covariance_floor: CovarianceFloor | None = None) -> None:
        components = tuple(int(k) for k in components)
        if not components or min(components) < 1:
            raise ValueError(f"TaskGMMGMR.components: expected positive integers, got {components}")
        self.components = components
        self.options: dict[str, Any] = {"seed": seed, "reg_covar": reg_covar, "max_iter": max_iter, "tol": tol,
                                        "init": init}
        self.quaternion_start = quaternion_start
        self.covariance_floor = CovarianceFloor() if covariance_floor is None else covariance_floor
        self.frame_names: tuple = ()
        self.bic: dict[int, float] = {}

    def fit(self, demos, frames) -> TaskGMMGMR:
        """Fit on base-frame demonstrations and their frame poses (one dict
        per demonstration, frame name -> fixed (position (3,), quaternion (4,)))."""
        demos = list(demos)
        if not demos:
            raise ValueError("TaskGMMGMR.fit: expected at least one demonstration, got none")
        names = check_frames(frames, len(demos))
        d = demos[0].n_dims
        q0 = self.quaternion_start
        check_state_layout(d, q0)
        reference_index, aligned = align_in_time(prepare_states(demos, q0))
        times = demos[reference_index].t - demos[reference_index].t[0]
        m = len(times)
        zeros = np.zeros((m, d))
        columns = [np.tile(times, len(demos))[:, None]]
        for name in names:
            in_frame = []
            for i, poses in enumerate(frames):
                pose = as_frame_pose(poses[name], f"frames[{i}][{name!r}]")
                in_frame.append(to_frame(aligned[i], zeros, zeros, [pose] * m, q0)[0])
            if q0 is not None:
                part = slice(q0, q0 + 4)
                first = in_frame[0][:, part].mean(axis=0)
                for x in in_frame:
                    if float(x[:, part].mean(axis=0) @ first) < 0.0:
                        x[:, part] *= -1.0
            columns.append(np.concatenate(in_frame))
        data = np.hstack(columns)
        best = None
        for k in sorted(self.components):
            if k > data.shape[0]:
                break
            mixture = fit_gaussian_mixture(data, k, **self.options)
            self.bic[k] = mixture_bic(float(mixture.log_likelihoods[-1]), data.shape[0], k, data.shape[1])
            if best is None or self.bic[k] < self.bic[best[0]]:
                best = (k, mixture)
        if best is None:
            raise ValueError(f"TaskGMMGMR.fit: every candidate of {self.components} has more components than the "
                             f"{data.shape[0]} samples")
        self.n_components, mixture = best
        self.frame_names = names
        self.priors = mixture.priors
        self.frame_means, self.frame_covariances = {}, {}
        for j, name in enumerate(names):
            index = np.concatenate(([0], 1 + j * d + np.arange(d)))
            self.frame_means[name] = np.ascontiguousarray(mixture.means[:, index])
            self.frame_covariances[name] = np.ascontiguousarray(mixture.covariances[:, index][:, :, index])
        self.aligned_times = times
        self.n_dims = d
        return self

    def predict(self, t, frame_poses: dict) -> FusedGaussians:
        """The fused GMR Gaussian at times ``t`` (n,) s for ``frame_poses``
        (a dict of every frame's (position (3,), quaternion (4,)))."""
        if not self.frame_names:
            raise RuntimeError("TaskGMMGMR.predict: the model is not fitted; call fit(demos, frames)")
        if set(frame_poses) != set(self.frame_names):
            raise ValueError(f"frame poses: expected exactly the frames {list(self.frame_names)}, "
                             f"got {sorted(frame_poses)}")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        means, covariances = [], []
        for name in self.frame_names:
            mean, covariance = gaussian_mixture_regression(self.priors, self.frame_means[name],
                                                           self.frame_covariances[name], t)
            T, c = as_frame_pose(frame_poses[name],
                                 f"frame poses[{name!r}]").state_map(self.n_dims, self.quaternion_start)
            means.append(mean @ T.T + c)
            covariances.append(T @ covariance @ T.T)
        zeros = np.zeros((len(self.frame_names), t.size, self.n_dims))
        return fuse_gaussians(np.stack(means), np.stack(covariances), zeros, zeros, self.quaternion_start,
                              self.covariance_floor, self.options["reg_covar"])

    def reproduce(self, frame_poses: dict, rate_hz: float = 100.0) -> Trajectory:
        """The fused mean over the aligned duration, every ``1 / rate_hz`` s
        (end added), quaternion renormalised, derivatives by finite
        differences; covariance the fused one (n, d, d)."""
        duration = float(self.aligned_times[-1])
        t = np.arange(0.0, duration, 1.0 / rate_hz)
        if t.size == 0 or duration - t[-1] > 1e-9 * max(1.0, duration):
            t = np.append(t, duration)
        fused = self.predict(t, frame_poses)
        x = fused.mean.copy()
        q0 = self.quaternion_start
        if q0 is not None:
            x[:, q0 : q0 + 4] = quaternion.make_continuous(quaternion.normalize(x[:, q0 : q0 + 4]))
        if t.size >= 3:
            velocity = np.gradient(x, t, axis=0, edge_order=2)
            acceleration = np.gradient(velocity, t, axis=0, edge_order=2)
        else:
            velocity = np.gradient(x, t, axis=0, edge_order=1)
            acceleration = np.gradient(velocity, t, axis=0, edge_order=1)
        return Trajectory(t=t, x=x, velocity=velocity, acceleration=acceleration, covariance=fused.covariance)

    # -- files ---------------------------------------------------------------

    def to_dict(self) -> dict:
        if not self.frame_names:
            raise RuntimeError("TaskGMMGMR.to_dict: the model is not fitted")
        return {
            "format": FORMAT,
            "version": VERSION,
            "frames": list(self.frame_names),
            "components": list(self.components),
            "options": dict(self.options),
            "quaternion_start": self.quaternion_start,
            "covariance_floor": asdict(self.covariance_floor),
            "n_components": self.n_components,
            "bic": {str(k): v for k, v in self.bic.items()},
            "priors": self.priors.tolist(),
            "frame_means": {n: self.frame_means[n].tolist() for n in self.frame_names},
            "frame_covariances": {n: self.frame_covariances[n].tolist() for n in self.frame_names},
            "aligned_times": self.aligned_times.tolist(),
        }

    def save(self, path) -> Path:
        """Write the model as JSON (temporary file, then rename)."""
        return write_text(Path(path), json.dumps(self.to_dict(), allow_nan=False, separators=(",", ":")))

    @classmethod
    def load(cls, path) -> TaskGMMGMR:
        """Read a model written by :meth:`save`; klfd.errors.ModelFormatError
        names the file and the field otherwise."""
        path = Path(path)
        source = str(path)
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
        except OSError as error:
            raise ModelFormatError(f"{path}: cannot read model ({error.strerror or error})") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ModelFormatError(f"{path}: not a JSON model ({error})") from None
        check_header(document, source, FORMAT, VERSION)
        try:
            names = tuple(document["frames"])
            model = cls(document["components"], quaternion_start=document["quaternion_start"],
                        covariance_floor=CovarianceFloor(**document["covariance_floor"]), **document["options"])
            model.frame_names = names
            model.n_components = int(document["n_components"])
            model.bic = {int(k): float(v) for k, v in document["bic"].items()}
            model.priors = np.array(document["priors"], dtype=float)
            model.frame_means = {n: np.array(document["frame_means"][n], dtype=float) for n in names}
            model.frame_covariances = {n: np.array(document["frame_covariances"][n], dtype=float) for n in names}
            model.aligned_times = np.array(document["aligned_times"], dtype=float)
        except (KeyError, TypeError, ValueError) as error:
            raise ModelFormatError(f"{source}: field {error.args[0] if error.args else ''!r}: "
                                   "missing or malformed") from None
        K = model.n_components
        model.n_dims = model.frame_means[names[0]].shape[-1] - 1 if names else 0
        shapes: dict[str, tuple[np.ndarray, tuple[int, ...]]] = {"priors": (model.priors, (K,))}
        for n in names:
            shapes[f"frame_means[{n!r}]"] = (model.frame_means[n], (K, 1 + model.n_dims))
            shapes[f"frame_covariances[{n!r}]"] = (model.frame_covariances[n], (K, 1 + model.n_dims, 1 + model.n_dims))
        for name, (array, shape) in shapes.items():
            if array.shape != shape or not np.all(np.isfinite(array)):
                raise ModelFormatError(f"{source}: field {name}: expected finite numbers of shape {shape}, "
                                       f"got {array.shape}")
        return model
