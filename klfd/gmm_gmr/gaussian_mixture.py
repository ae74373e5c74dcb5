"""Gaussian mixture models fitted by expectation-maximisation (EM).

The density model under the GMM+GMR baseline (paper §6, after Calinon et al.
2007). Pure numpy functions on a data matrix; :class:`klfd.GMMGMR` wraps them.

Notation: ``N`` samples of dimension ``D``; ``K`` components with priors π_k,
means μ_k and full covariances Σ_k. Log-likelihoods are reported as the
*mean per sample*, ``(1/N) Σ_n log Σ_k π_k N(x_n | μ_k, Σ_k)`` (nats), the
same quantity scikit-learn's ``GaussianMixture.score`` returns.

Decisions (the paper is silent; each is a parameter):

- ``reg_covar`` is added to the diagonal of every covariance after each
  M-step (data units squared), so components that collapse onto few samples
  or onto a line stay positive definite. The M-step is then no longer the
  exact maximiser, so near convergence the log-likelihood can fall by tiny
  amounts (about 1e-7 nats per sample at 1e-6 in the tests); with
  ``reg_covar=0`` it never falls.
- Convergence: EM stops when the mean log-likelihood per sample improves by
  less than ``tol`` nats, or after ``max_iter`` iterations.
- Initialisation ``"kmeans"`` (default): k-means++ seeding from
  ``numpy.random.default_rng(seed)`` then Lloyd iterations, on the raw data
  (for time-stamped trajectories, time in seconds usually dominates, so
  clusters are close to time slices); ``"time"``: ``K`` consecutive slices of
  equal sample count along column 0 (deterministic). Hard assignments then
  give the first M-step.

Speed: the data are centred on their mean and held dimension-major with
the products x_i x_j (i ≤ j) formed once. Each E-step is then one product
``(K, D(D+1)/2) @ (D(D+1)/2, N)`` (the Mahalanobis term expanded as
xᵀΛx − 2(Λμ)ᵀx + μᵀΛμ) and each M-step two products with the
responsibilities (K, N); no per-component loop touches the samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

INITIALISATIONS = ("kmeans", "time")

_LOG_2PI = float(np.log(2.0 * np.pi))
_EMPTY_WEIGHT = 10.0 * np.finfo(float).eps  # keeps an emptied component's mean finite


@dataclass(frozen=True, eq=False)
class GaussianMixtureFit:
    """The outcome of :func:`fit_gaussian_mixture`.

    Attributes
    ----------
    priors : ndarray, shape (K,)
        Mixing weights π_k, summing to 1.
    means : ndarray, shape (K, D)
    covariances : ndarray, shape (K, D, D)
        Regularised full covariances (``reg_covar`` on the diagonal).
    log_likelihoods : ndarray, shape (n_iter + 1,)
        Mean log-likelihood per sample (nats) of the initial parameters and
        after each EM iteration; the last entry is that of the returned
        parameters.
    n_iter : int
        EM iterations run after initialisation.
    converged : bool
        True when the last improvement was below ``tol``.
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    log_likelihoods: np.ndarray = field(repr=False)
    n_iter: int
    converged: bool

    @property
    def log_likelihood(self) -> float:
        """Mean log-likelihood per sample of the returned parameters (nats)."""
        return float(self.log_likelihoods[-1])


class _Features:
    """The centred data in the layouts the EM products want.

    ``xt`` (D, N) are the centred samples; ``pairs`` (D(D+1)/2, N) the
    products x_i x_j for i ≤ j (the upper triangle of x xᵀ).
    """

    def __init__(self, centred: np.ndarray) -> None:
        self.dim = centred.shape[1]
        self.upper = np.triu_indices(self.dim)
        self.xt = np.ascontiguousarray(centred.T)
        self.pairs = self.xt[self.upper[0]] * self.xt[self.upper[1]]


def _log_weighted_densities(
    features: _Features, priors: np.ndarray, means: np.ndarray, covariances: np.ndarray
) -> np.ndarray:
    """``log π_k + log N(x_n | μ_k, Σ_k)``, shape (K, N).

    The Mahalanobis term is expanded as ``xᵀΛx - 2 (Λμ)ᵀx + μᵀΛμ`` with
    Λ = Σ⁻¹, which is one product with the pair features.
    """
    dim = features.dim
    try:
        lower = np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError:
        raise ValueError("Gaussian mixture: a covariance is not positive definite; increase reg_covar") from None
    inverse_lower = np.linalg.solve(lower, np.broadcast_to(np.eye(dim), covariances.shape))
    precision = np.swapaxes(inverse_lower, 1, 2) @ inverse_lower
    log_det = 2.0 * np.log(np.diagonal(lower, axis1=1, axis2=2)).sum(axis=1)
    pair_weights = (precision * (2.0 - np.eye(dim)))[:, features.upper[0], features.upper[1]]
    linear = np.einsum("kij,kj->ki", precision, means)
    mahalanobis = pair_weights @ features.pairs
    mahalanobis -= 2.0 * (linear @ features.xt)
    mahalanobis += np.einsum("ki,ki->k", linear, means)[:, None]
    np.maximum(mahalanobis, 0.0, out=mahalanobis)
    with np.errstate(divide="ignore"):
        offset = np.log(priors) - 0.5 * (dim * _LOG_2PI + log_det)
    mahalanobis *= -0.5
    mahalanobis += offset[:, None]
    return mahalanobis


def _expectation(
    features: _Features, priors: np.ndarray, means: np.ndarray, covariances: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """E-step, log-sum-exp stable: responsibilities (K, N) (columns sum to 1)
    and ``log p(x_n)`` (N,) under the mixture (nats)."""
    weighted = _log_weighted_densities(features, priors, means, covariances)
    peak = weighted.max(axis=0)
    weighted -= peak
    np.exp(weighted, out=weighted)
    total = weighted.sum(axis=0)
    weighted /= total
    return weighted, np.log(total) + peak


def _maximisation(
    features: _Features, resp: np.ndarray, reg_covar: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M-step from responsibilities (K, N): priors, means, regularised covariances."""
    dim = features.dim
    weight = resp.sum(axis=1) + _EMPTY_WEIGHT
    means = (resp @ features.xt.T) / weight[:, None]
    second = (resp @ features.pairs.T) / weight[:, None]
    covariances = np.empty((weight.size, dim, dim))
    covariances[:, features.upper[0], features.upper[1]] = second
    covariances[:, features.upper[1], features.upper[0]] = second
    covariances -= means[:, :, None] * means[:, None, :]
    covariances[:, np.arange(dim), np.arange(dim)] += reg_covar
    return weight / resp.shape[1], means, covariances


def mixture_log_likelihood(
    data: np.ndarray, priors: np.ndarray, means: np.ndarray, covariances: np.ndarray
) -> float:
    """Mean log-likelihood per sample of ``data`` (N, D) under the mixture
    with ``priors`` (K,), ``means`` (K, D), ``covariances`` (K, D, D) (nats)."""
    data = np.asarray(data, dtype=float)
    centre = data.mean(axis=0)
    features = _Features(data - centre)
    return float(_expectation(features, np.asarray(priors, float), np.asarray(means, float) - centre,
                              np.asarray(covariances, float))[1].mean())


def kmeans_labels(data: np.ndarray, n_components: int, seed: int, max_iter: int = 100, tol: float = 1e-4) -> np.ndarray:
    """Hard k-means assignment (N,) int of ``data`` (N, D).

    k-means++ seeding from ``numpy.random.default_rng(seed)``, then Lloyd
    iterations until the labels stop changing, the centres move less than
    ``tol`` times the mean per-dimension variance (squared), or ``max_iter``.
    An emptied cluster takes the sample farthest from its own centre.
    """
    rng = np.random.default_rng(seed)
    n_samples = data.shape[0]
    xt = np.ascontiguousarray(data.T)
    norms = np.einsum("dn,dn->n", xt, xt)

    def squared_distances(centres: np.ndarray) -> np.ndarray:  # (k, N)
        distances = nearest_scores(centres)
        distances += norms
        return np.maximum(distances, 0.0, out=distances)

    def nearest_scores(centres: np.ndarray) -> np.ndarray:  # (k, N): ‖c‖² - 2 cᵀx
        scores = centres @ xt
        scores *= -2.0
        scores += np.einsum("kd,kd->k", centres, centres)[:, None]
        return scores

    centres = np.empty((n_components, data.shape[1]))
    centres[0] = data[rng.integers(n_samples)]
    nearest = squared_distances(centres[:1])[0]
    for k in range(1, n_components):
        total = nearest.sum()
        index = rng.choice(n_samples, p=nearest / total) if total > 0 else rng.integers(n_samples)
        centres[k] = data[index]
        nearest = np.minimum(nearest, squared_distances(centres[k : k + 1])[0])

    shift_tol = tol * float(data.var(axis=0).mean())
    labels = np.full(n_samples, -1)
    columns = np.arange(n_samples)
    for _ in range(max_iter):
        new_labels = nearest_scores(centres).argmin(axis=0)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        counts = np.bincount(labels, minlength=n_components)
        for empty in np.flatnonzero(counts == 0):
            own = squared_distances(centres)[labels, columns]
            own[counts[labels] <= 1] = -1.0  # never empty another cluster
            labels[int(own.argmax())] = empty
            counts = np.bincount(labels, minlength=n_components)
        one_hot = np.zeros((n_components, n_samples))
        one_hot[labels, columns] = 1.0
        new_centres = (one_hot @ data) / counts[:, None]
        shift = float(np.square(new_centres - centres).sum())
        centres = new_centres
        if shift <= shift_tol:
            labels = nearest_scores(centres).argmin(axis=0)
            break
    return labels


def time_slice_labels(times: np.ndarray, n_components: int) -> np.ndarray:
    """Hard assignment (N,) int of samples to ``K`` consecutive time slices of
    equal sample count (ties in time broken by sample order)."""
    order = np.argsort(times, kind="stable")
    labels = np.empty(times.size, dtype=int)
    labels[order] = (np.arange(times.size) * n_components) // times.size
    return labels


def fit_gaussian_mixture(
    data: np.ndarray,
    n_components: int,
    *,
    seed: int = 0,
    reg_covar: float = 1e-6,
    max_iter: int = 200,
    tol: float = 1e-4,
    init: str = "kmeans",
) -> GaussianMixtureFit:
    """Fit a full-covariance Gaussian mixture by EM.

    Parameters
    ----------
    data : array-like, shape (N, D)
        Samples; for the baseline, column 0 is time (s) and the rest the state.
    n_components : int
        K, at most N.
    seed : int
        Seed of the k-means++ initialisation (unused by ``init="time"``).
    reg_covar : float
        Added to every covariance diagonal (data units squared), ≥ 0.
    max_iter : int
        Most EM iterations after initialisation, ≥ 0.
    tol : float
        Stop when the mean log-likelihood per sample improves by less (nats).
    init : {"kmeans", "time"}
        Initial hard assignment (see the module docstring).

    Returns
    -------
    GaussianMixtureFit
    """
    if init not in INITIALISATIONS:
        raise ValueError(f"fit_gaussian_mixture: unknown init {init!r}; expected one of {INITIALISATIONS}")
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[0] == 0 or data.shape[1] == 0:
        raise ValueError(f"fit_gaussian_mixture: expected data of shape (N, D), got {data.shape}")
    if not np.all(np.isfinite(data)):
        raise ValueError("fit_gaussian_mixture: data contain NaN or infinite values")
    n_samples, dim = data.shape
    if not 1 <= n_components <= n_samples:
        raise ValueError(f"fit_gaussian_mixture: n_components must be in 1..{n_samples} (samples), got {n_components}")

    centre = data.mean(axis=0)
    centred = data - centre
    features = _Features(centred)

    if init == "kmeans":
        labels = kmeans_labels(centred, n_components, seed)
    else:
        labels = time_slice_labels(data[:, 0], n_components)
    resp = np.zeros((n_components, n_samples))
    resp[labels, np.arange(n_samples)] = 1.0

    priors, means, covariances = _maximisation(features, resp, reg_covar)
    resp, log_density = _expectation(features, priors, means, covariances)
    history = [float(log_density.mean())]
    converged = False
    for _ in range(max_iter):
        priors, means, covariances = _maximisation(features, resp, reg_covar)
        resp, log_density = _expectation(features, priors, means, covariances)
        history.append(float(log_density.mean()))
        if abs(history[-1] - history[-2]) < tol:
            converged = True
            break
    return GaussianMixtureFit(
        priors=priors,
        means=means + centre,
        covariances=covariances,
        log_likelihoods=np.asarray(history),
        n_iter=len(history) - 1,
        converged=converged,
    )


def mixture_bic(mean_log_likelihood: float, n_samples: int, n_components: int, dim: int) -> float:
    """Bayesian information criterion ``-2 N LL + p ln N`` of a fitted
    mixture of K full-covariance Gaussians in D dimensions (``LL`` the mean
    log-likelihood per sample, nats; p = K (D + D (D + 1) / 2) + K - 1 free
    parameters), the criterion Calinon et al. (2007) choose K by."""
    parameters = n_components * (dim + dim * (dim + 1) / 2) + (n_components - 1)
    return float(-2.0 * n_samples * mean_log_likelihood + parameters * np.log(n_samples))
