"""GMM+GMR baseline speed beside gmr and scikit-learn (paper §6 baseline).

Data: 6 robot-like trajectory demonstrations, 10 s at 240 Hz (2400 samples),
state [px, py, pz, qx, qy, qz, qw] (metres, unit quaternion), each with its
own time warp, offset and sensor noise. K = 10 full-covariance Gaussians on
(t, x), all libraries single-threaded (threadpoolctl).

Rows:
- klfd GMMGMR.fit: DTW time alignment (medoid reference) + EM, the whole
  fit, and the alignment alone;
- EM only, on the same aligned (t, x) matrix for every library: klfd
  (k-means init, and time-slice init), scikit-learn GaussianMixture (k-means
  init), gmr.GMM.from_samples (its own init, fixed iterations);
- GMR prediction of the mean (and for klfd the covariance) at 2400 times.
Log-likelihoods are the mean per sample (nats) of each fitted mixture on the
aligned data, all evaluated by one function.

Run: python benchmarks/bench_gmm.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from threadpoolctl import threadpool_limits

import klfd
from klfd import quaternion
from klfd.gmm_gmr.gaussian_mixture import fit_gaussian_mixture, mixture_log_likelihood
from klfd.gmm_gmr.gmm_gmr import align_in_time, prepare_states

RATE_HZ = 240.0
DURATION_S = 10.0
N_DEMOS = 6
K = 10


def axis_angle_quaternions(axis, angles: np.ndarray) -> np.ndarray:
    """x-y-z-w quaternions (n, 4) of rotations by ``angles`` (n,) rad about ``axis`` (3,)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = 0.5 * angles
    return np.column_stack((np.sin(half)[:, None] * axis, np.cos(half)))


def robot_like_demos(n_demos: int = N_DEMOS, seed: int = 0) -> list[klfd.Demonstration]:
    """Scoop-like demonstrations: each (2400, 7), 10 s at 240 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(DURATION_S * RATE_HZ)) / RATE_HZ
    demos = []
    for _ in range(n_demos):
        u = t / DURATION_S
        phase = u + rng.uniform(-0.04, 0.04) * np.sin(2 * np.pi * u) + rng.uniform(-0.02, 0.02) * np.sin(4 * np.pi * u)
        position = np.column_stack(
            (
                0.35 + 0.20 * phase,
                -0.05 + 0.10 * np.sin(np.pi * phase),
                0.25 - 0.12 * np.sin(2 * np.pi * phase) ** 2,
            )
        )
        position += rng.normal(0.0, 0.01, 3) + rng.normal(0.0, 5e-4, position.shape)
        tilt = axis_angle_quaternions([0, 1, 0], 0.9 * np.sin(np.pi * phase) + rng.normal(0, 0.03))
        roll = axis_angle_quaternions([1, 0, 0], 0.3 * np.sin(2 * np.pi * phase) + rng.normal(0, 0.03))
        q = quaternion.normalize(quaternion.multiply(tilt, roll) + rng.normal(0.0, 2e-3, (t.size, 4)))
        demos.append(klfd.Demonstration(t=t, x=np.column_stack((position, q))))
    return demos


def median_seconds(function, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    from gmr import GMM
    from sklearn.mixture import GaussianMixture

    demos = robot_like_demos()
    query = np.linspace(0.0, DURATION_S - 1 / RATE_HZ, int(DURATION_S * RATE_HZ))
    rows = []
    with threadpool_limits(1):
        model = klfd.GMMGMR(n_components=K, quaternion_start=3).fit(demos)  # compiles DTW once
        data = np.column_stack((np.tile(model.aligned_times, N_DEMOS), model.aligned_states.reshape(-1, 7)))

        def ll(priors, means, covariances):
            return mixture_log_likelihood(data, priors, means, covariances)

        seconds, model = median_seconds(lambda: klfd.GMMGMR(n_components=K, quaternion_start=3).fit(demos),
                                        args.repeats)
        rows.append(("klfd GMMGMR.fit (DTW align + EM, defaults)", seconds, model.log_likelihood, model.n_iter))
        states = prepare_states(demos, 3)
        seconds, _ = median_seconds(lambda: align_in_time(states), args.repeats)
        rows.append(("  of which DTW time alignment (15 pairs)", seconds, None, None))
        settings = dict(max_iter=100, tol=1e-3, reg_covar=1e-6)
        for init in ("kmeans", "time"):
            seconds, fit = median_seconds(lambda: fit_gaussian_mixture(data, K, seed=0, init=init, **settings),
                                          args.repeats)
            rows.append((f"klfd EM, init={init}, tol 1e-3", seconds, fit.log_likelihood, fit.n_iter))
        seconds, fit = median_seconds(lambda: fit_gaussian_mixture(data, K, seed=0), args.repeats)
        rows.append(("klfd EM, defaults (kmeans, tol 1e-4)", seconds, fit.log_likelihood, fit.n_iter))
        seconds, sk = median_seconds(
            lambda: GaussianMixture(K, covariance_type="full", random_state=0, **settings).fit(data), args.repeats
        )
        rows.append(("scikit-learn GaussianMixture, kmeans, tol 1e-3", seconds,
                     ll(sk.weights_, sk.means_, sk.covariances_), sk.n_iter_))
        seconds, gm = median_seconds(lambda: GMM(K, random_state=0).from_samples(data, n_iter=100), args.repeats)
        rows.append(("gmr GMM.from_samples (100 iterations max)", seconds, ll(gm.priors, gm.means, gm.covariances),
                     None))

        predict_klfd, _ = median_seconds(lambda: model.predict(query), args.repeats * 4)
        predict_gmr, _ = median_seconds(lambda: gm.predict(np.array([0]), query[:, None]), args.repeats * 4)

    sk_seconds = next(seconds for name, seconds, *_ in rows if name.startswith("scikit-learn"))
    print(f"{N_DEMOS} demos x {query.size} samples x 7 dims, K = {K}, full covariances, single thread; "
          f"medians of {args.repeats}")
    print(f"{'fit':50s} {'median s':>9s} {'/ sklearn':>9s} {'log-lik':>9s} {'iter':>5s}")
    for name, seconds, loglik, n_iter in rows:
        print(f"{name:50s} {seconds:9.4f} {seconds / sk_seconds:9.2f} {'' if loglik is None else f'{loglik:9.4f}':>9} "
              f"{'' if n_iter is None else n_iter:>5}")
    print(f"{'GMR predict at 2400 times':50s} {'median ms':>9s} {'/ gmr':>9s}")
    print(f"{'klfd predict (mean + covariance)':50s} {predict_klfd * 1e3:9.3f} {predict_klfd / predict_gmr:9.2f}")
    print(f"{'gmr GMM.predict (mean only)':50s} {predict_gmr * 1e3:9.3f} {1.0:9.2f}")


if __name__ == "__main__":
    main()
