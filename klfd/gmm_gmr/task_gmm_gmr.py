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
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from klfd import quaternion
from klfd.frames import as_frame_pose, check_frames, check_state_layout, to_frame
from klfd.gaussian_product import CovarianceFloor, FusedGaussians, fuse_gaussians
from klfd.gmm_gmr.gaussian_mixture import fit_gaussian_mixture, mixture_bic
from klfd.gmm_gmr.gmm_gmr import align_in_time, gaussian_mixture_regression, prepare_states
from klfd.trajectory import Trajectory

DEFAULT_COMPONENTS = (5, 10, 15, 20)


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
        self.options = {"seed": seed, "reg_covar": reg_covar, "max_iter": max_iter, "tol": tol, "init": init}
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
        self.n_components, mixture = best
        self.frame_names = names
        self.priors = mixture.priors
        self.frame_means, self.frame_covariances = {}, {}
        for j, name in enumerate(names):
            index = np.concatenate(([0], 1 + j * d + np.arange(d)))
            self.frame_means[name] = mixture.means[:, index]
            self.frame_covariances[name] = mixture.covariances[:, index][:, :, index]
        self.aligned_times = times
        self.n_dims = d
        return self

    def predict(self, t, frame_poses: dict) -> FusedGaussians:
        """The fused GMR Gaussian at times ``t`` (n,) s for ``frame_poses``
        (a dict of every frame's (position (3,), quaternion (4,)))."""
        if not self.frame_names:
            raise RuntimeError("TaskGMMGMR.predict: the model is not fitted; call fit(demos, frames)")
        if set(frame_poses) != set(self.frame_names):
            raise ValueError(f"frame poses: expected exactly the frames {list(self.frame_names)}, got {sorted(frame_poses)}")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        means, covariances = [], []
        for name in self.frame_names:
            mean, covariance = gaussian_mixture_regression(self.priors, self.frame_means[name], self.frame_covariances[name], t)
            T, c = as_frame_pose(frame_poses[name], f"frame poses[{name!r}]").state_map(self.n_dims, self.quaternion_start)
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
        edge = 2 if t.size >= 3 else 1
        velocity = np.gradient(x, t, axis=0, edge_order=edge)
        acceleration = np.gradient(velocity, t, axis=0, edge_order=edge)
        return Trajectory(t=t, x=x, velocity=velocity, acceleration=acceleration, covariance=fused.covariance)
