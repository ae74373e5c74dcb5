"""The GMM+GMR baseline (paper §6; Calinon, Guenter & Billard 2007).

The trajectory-based method the paper compares KLfD with: demonstrations are
aligned in time with DTW, a Gaussian mixture is fitted by EM on the
time-stamped states ``(t, x)``, and Gaussian mixture regression (GMR)
conditions it on time to give a mean trajectory with a covariance.

Notation: ``N`` demonstrations of ``d``-dimensional states; after alignment
all share the reference's ``m`` time stamps. The mixture lives on ``1 + d``
coordinates, time (s, from 0) first: ``K`` components with priors π_k,
means μ_k = (μ_t, μ_x) and covariances Σ_k = [[σ_tt, Σ_tx], [Σ_xt, Σ_xx]].

Decisions (the paper is silent; each is visible as a parameter or attribute):

- *Reference of the time alignment*: the demonstration with the lowest total
  DTW cost to all the others (the medoid; ties to the lowest index);
  ``reference_index``. Its time base, shifted to start at 0, is
  ``aligned_times``.
- *Warping onto the reference*: along the DTW path between the reference and
  a demonstration, the samples of the demonstration paired with one
  reference index are averaged (every reference index is paired with at
  least one sample). The reference itself is kept as it is.
- *What DTW compares*: the whole state, after quaternion sign continuity.
- *Orientation* (``quaternion_start``): the x-y-z-w unit quaternion at that
  index is made sign-continuous within each demonstration and onto the
  first demonstration's hemisphere (``klfd.preprocessing``, as for KLfD) and
  renormalised, before alignment and fitting. :meth:`GMMGMR.predict` returns the plain GMR mean;
  :meth:`GMMGMR.reproduce` renormalises the quaternion of that mean.
- *GMR covariance* (``gmr_covariance``): ``"mixture"`` (default) is the
  covariance of the conditional mixture, Σ_k h_k (Σ_k|t + δ_k δ_kᵀ) with
  δ_k the offset of component k's conditional mean from the GMR mean (law of
  total covariance); ``"calinon2007"`` is that paper's Σ_k h_k² Σ_k|t.
- The mixture itself: ``klfd.gmm_gmr.gaussian_mixture`` (initialisation,
  regularisation, convergence).

Input demonstrations are used as given (all samples, keyframe marks
ignored); pass smoothed trajectory demonstrations for the paper's baseline.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from klfd import quaternion
from klfd.atomic_files import write_text
from klfd.dtw.distance import dtw
from klfd.errors import ModelFormatError
from klfd.gmm_gmr.gaussian_mixture import fit_gaussian_mixture
from klfd.gmm_gmr.gmm_gmr_format import (
    DEFAULT_OPTIONS,
    FORMAT,
    GMR_COVARIANCES,
    VERSION,
    checked_options,
    read_document,
)
from klfd.json_limits import read_json
from klfd.preprocessing import quaternion_reference, with_continuous_quaternions
from klfd.trajectory import Trajectory


def prepare_states(demos: Sequence, quaternion_start: int | None) -> list[np.ndarray]:
    """The states (n_i, d) of ``demos``, copied; the quaternion at
    ``quaternion_start`` (if any) sign-continuous within each demonstration
    and onto the first one's hemisphere (``klfd.preprocessing``), then
    renormalised."""
    if quaternion_start is None:
        return [np.array(demo.x, dtype=float) for demo in demos]
    reference = quaternion_reference(demos[0], quaternion_start)
    part = slice(quaternion_start, quaternion_start + 4)
    states = []
    for demo in demos:
        x = with_continuous_quaternions(demo, quaternion_start, reference).x.copy()
        x[:, part] = quaternion.normalize(x[:, part])
        states.append(x)
    return states


def warp_along_path(states: np.ndarray, path: np.ndarray) -> np.ndarray:
    """``states`` (n, d) on the reference's time base, given a DTW path (L, 2)
    of (reference index, sample index) pairs: for each reference index, the
    mean of the samples paired with it. Returns shape (m, d), m the
    reference's length (path[-1, 0] + 1)."""
    starts = np.flatnonzero(np.diff(path[:, 0], prepend=-1))  # path[:, 0] is non-decreasing
    sums = np.add.reduceat(states[path[:, 1]], starts, axis=0)
    counts = np.diff(np.append(starts, path.shape[0]))
    return sums / counts[:, None]


def align_in_time(states: Sequence[np.ndarray]) -> tuple[int, np.ndarray]:
    """DTW time alignment of N state arrays (n_i, d) onto the medoid.

    DTW runs once per pair (cost and path together); the medoid's paths are
    then reused for the warping. Returns ``(reference_index, aligned)`` with
    ``aligned`` of shape (N, m, d), m the reference's length (see the module
    docstring).
    """
    count = len(states)
    costs = np.zeros((count, count))
    paths = {}
    for p in range(count):
        for q in range(p + 1, count):
            costs[p, q], paths[p, q] = dtw(states[p], states[q])
            costs[q, p] = costs[p, q]
    reference = int(np.argmin(costs.sum(axis=1)))

    def path_from_reference(i: int) -> np.ndarray:
        return paths[reference, i] if reference < i else paths[i, reference][:, ::-1]

    aligned = np.stack(
        [states[i] if i == reference else warp_along_path(states[i], path_from_reference(i)) for i in range(count)]
    )
    return reference, aligned


def gaussian_mixture_regression(
    priors: np.ndarray, means: np.ndarray, covariances: np.ndarray, t, covariance: str = "mixture"
) -> tuple[np.ndarray, np.ndarray]:
    """GMR: the mixture over (time, state) conditioned on time.

    Parameters
    ----------
    priors : ndarray, shape (K,)
    means : ndarray, shape (K, 1 + d)
    covariances : ndarray, shape (K, 1 + d, 1 + d)
        Coordinate 0 is time.
    t : array-like, shape (n,)
        Query times (s).
    covariance : {"mixture", "calinon2007"}
        How the output covariance is formed (module docstring).

    Returns
    -------
    mean : ndarray, shape (n, d)
    covariance : ndarray, shape (n, d, d)
    """
    if covariance not in GMR_COVARIANCES:
        raise ValueError(f"gaussian_mixture_regression: unknown covariance {covariance!r}; "
                         f"expected one of {GMR_COVARIANCES}")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError(f"gaussian_mixture_regression: expected times of shape (n,), got {t.shape}")
    mean_t, mean_x = means[:, 0], means[:, 1:]
    var_t, cross = covariances[:, 0, 0], covariances[:, 1:, 0]
    gain = cross / var_t[:, None]  # (K, d)
    conditional_cov = covariances[:, 1:, 1:] - gain[:, :, None] * cross[:, None, :]  # (K, d, d)

    offset = t[:, None] - mean_t[None, :]  # (n, K)
    with np.errstate(divide="ignore"):
        log_h = np.log(priors) - 0.5 * (np.log(2.0 * np.pi * var_t) + offset**2 / var_t)
    log_h -= log_h.max(axis=1, keepdims=True)
    h = np.exp(log_h)
    h /= h.sum(axis=1, keepdims=True)

    conditional_mean = mean_x[None] + offset[:, :, None] * gain[None]  # (n, K, d)
    mean = np.einsum("nk,nkd->nd", h, conditional_mean)
    n, (K, d) = t.size, mean_x.shape
    if covariance == "mixture":
        cov = (h @ conditional_cov.reshape(K, d * d)).reshape(n, d, d)
        deviation = conditional_mean - mean[:, None, :]
        cov += np.swapaxes(h[:, :, None] * deviation, 1, 2) @ deviation
    else:
        cov = ((h * h) @ conditional_cov.reshape(K, d * d)).reshape(n, d, d)
    return mean, cov


class GMMGMR:
    """GMM+GMR skill model (paper §6), fitted on DTW-aligned demonstrations.

    Parameters (keyword options; an unknown key raises ValueError)
    ----------
    n_components : int
        K Gaussians (default 10).
    seed : int
        Seed of the k-means++ initialisation.
    reg_covar : float
        Added to every covariance diagonal, state units squared (and s²).
    max_iter, tol : int, float
        EM stops after ``max_iter`` iterations or when the mean
        log-likelihood per sample improves by less than ``tol`` nats.
    init : {"kmeans", "time"}
        EM initialisation (``klfd.gmm_gmr.gaussian_mixture``).
    quaternion_start : int or None
        Index of an x-y-z-w unit quaternion in the state (3 for robot
        states), or None.
    gmr_covariance : {"mixture", "calinon2007"}
        Output covariance of GMR (module docstring).

    Attributes (after :meth:`fit` or :meth:`load`)
    ----------
    aligned_times : ndarray, shape (m,)
        Seconds from 0, the reference demonstration's time base.
    aligned_states : ndarray, shape (N, m, d)
        The time-aligned demonstrations.
    reference_index : int
    priors : ndarray, shape (K,)
    means : ndarray, shape (K, 1 + d)
    covariances : ndarray, shape (K, 1 + d, 1 + d)
        Time is coordinate 0.
    log_likelihoods : ndarray, shape (n_iter + 1,)
        EM's mean log-likelihood per sample (nats), initial and per iteration.
    """

    def __init__(
        self,
        n_components: int = DEFAULT_OPTIONS["n_components"],  # type: ignore[assignment]
        **options,
    ) -> None:
        self.options = checked_options({"n_components": n_components, **options})
        self._fitted: dict | None = None

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.options.items() if v != DEFAULT_OPTIONS[k] or k == "n_components"}
        return f"GMMGMR({', '.join(f'{k}={v!r}' for k, v in changed.items())})"

    # -- fitting -----------------------------------------------------------

    def fit(self, demos: Sequence) -> GMMGMR:
        """Align ``demos`` (klfd.Demonstration, common d) in time and fit the mixture.

        Raises ValueError on no demonstrations, differing dimensions, a
        quaternion index outside the state, or fewer samples than components.
        """
        demos = list(demos)
        if not demos:
            raise ValueError("GMMGMR.fit: expected at least one demonstration, got none")
        dims = {demo.n_dims for demo in demos}
        if len(dims) != 1:
            raise ValueError(f"GMMGMR.fit: demonstrations differ in state dimension: {sorted(dims)}")
        d = dims.pop()
        start = self.options["quaternion_start"]
        if start is not None and start + 4 > d:
            raise ValueError(f"GMMGMR: option 'quaternion_start' = {start} needs 4 components, but states have d = {d}")
        reference_index, aligned = align_in_time(prepare_states(demos, start))
        reference_t = demos[reference_index].t
        times = reference_t - reference_t[0]
        data = np.column_stack((np.tile(times, len(demos)), aligned.reshape(-1, d)))
        mixture = fit_gaussian_mixture(
            data,
            self.options["n_components"],
            seed=self.options["seed"],
            reg_covar=self.options["reg_covar"],
            max_iter=self.options["max_iter"],
            tol=self.options["tol"],
            init=self.options["init"],
        )
        self._fitted = {
            "aligned_times": times,
            "aligned_states": aligned,
            "reference_index": reference_index,
            "priors": mixture.priors,
            "means": mixture.means,
            "covariances": mixture.covariances,
            "log_likelihoods": mixture.log_likelihoods,
            "n_iter": mixture.n_iter,
            "converged": mixture.converged,
        }
        return self

    def _get(self, name: str):
        if self._fitted is None:
            raise RuntimeError(f"GMMGMR.{name}: the model is not fitted; call fit(demos) or GMMGMR.load(path)")
        return self._fitted[name]

    aligned_times = property(lambda self: self._get("aligned_times"))
    aligned_states = property(lambda self: self._get("aligned_states"))
    reference_index = property(lambda self: self._get("reference_index"))
    priors = property(lambda self: self._get("priors"))
    means = property(lambda self: self._get("means"))
    covariances = property(lambda self: self._get("covariances"))
    log_likelihoods = property(lambda self: self._get("log_likelihoods"))
    n_iter = property(lambda self: self._get("n_iter"))
    converged = property(lambda self: self._get("converged"))

    @property
    def log_likelihood(self) -> float:
        """Mean log-likelihood per sample of the fitted mixture on the aligned data (nats)."""
        return float(self.log_likelihoods[-1])

    # -- regression --------------------------------------------------------

    def predict(self, t) -> tuple[np.ndarray, np.ndarray]:
        """GMR at times ``t`` (n,) seconds from the start: mean (n, d) and
        covariance (n, d, d). The mean's quaternion is not renormalised."""
        return gaussian_mixture_regression(
            self.priors, self.means, self.covariances, t, self.options["gmr_covariance"]
        )

    def reproduce(self, rate_hz: float = 100.0, n_samples: int | None = None) -> Trajectory:
        """The GMR mean over the aligned duration ``[0, aligned_times[-1]]``.

        Times every ``1 / rate_hz`` seconds from 0, with the end time added
        when the step does not land on it (as ``klfd.SPD.reproduce``); or
        ``n_samples`` (≥ 2) evenly spaced times, ends included, when given.
        Velocity and acceleration are second-order finite differences
        (``numpy.gradient``) of the positions; the quaternion, if any, is
        renormalised before differencing. The covariance is GMR's (n, d, d).
        """
        duration = float(self.aligned_times[-1])
        if n_samples is not None:
            if n_samples < 2:
                raise ValueError(f"GMMGMR.reproduce: n_samples must be at least 2, got {n_samples}")
            t = np.linspace(0.0, duration, int(n_samples))
        else:
            if not (np.isfinite(rate_hz) and rate_hz > 0):
                raise ValueError(f"GMMGMR.reproduce: rate_hz must be a positive number, got {rate_hz!r}")
            t = np.arange(0.0, duration, 1.0 / rate_hz)
            if t.size == 0 or duration - t[-1] > 1e-9 * max(1.0, duration):
                t = np.append(t, duration)
        x, covariance = self.predict(t)
        start = self.options["quaternion_start"]
        if start is not None:
            x[:, start : start + 4] = quaternion.normalize(x[:, start : start + 4])
        edge = 2 if t.size >= 3 else 1
        velocity = np.gradient(x, t, axis=0, edge_order=edge)  # type: ignore[call-overload]
        acceleration = np.gradient(velocity, t, axis=0, edge_order=edge)  # type: ignore[call-overload]
        return Trajectory(t=t, x=x, velocity=velocity, acceleration=acceleration, covariance=covariance)

    # -- files ---------------------------------------------------------------

    def to_dict(self) -> dict:
        """The versioned JSON document (numbers as nested lists)."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "options": dict(self.options),
            "reference_index": self.reference_index,
            "aligned_times": self.aligned_times.tolist(),
            "aligned_states": self.aligned_states.tolist(),
            "priors": self.priors.tolist(),
            "means": self.means.tolist(),
            "covariances": self.covariances.tolist(),
            "log_likelihoods": self.log_likelihoods.tolist(),
            "n_iter": self.n_iter,
            "converged": self.converged,
        }

    def save(self, path) -> Path:
        """Write the model as JSON to ``path`` (a temporary file in the same
        directory, then renamed over it). Returns the path."""
        path = Path(path)
        return write_text(path, json.dumps(self.to_dict(), separators=(",", ":")))

    @classmethod
    def load(cls, path) -> GMMGMR:
        """Read a model written by :meth:`save`.

        Raises klfd.errors.ModelFormatError naming the file and the field on
        unreadable JSON, another format or version, a missing or unknown
        field, or arrays of the wrong shape or with non-finite values.
        """
        path = Path(path)
        document = read_json(path, "model file", ModelFormatError)
        options, fitted = read_document(document, str(path))
        model = cls(**options)
        model._fitted = fitted
        return model
