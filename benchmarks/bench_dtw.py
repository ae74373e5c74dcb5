"""klfd.dtw beside dtaidistance, in one run, single-threaded.

    python benchmarks/bench_dtw.py            # default repetitions
    python benchmarks/bench_dtw.py --quick    # fewer repetitions

Both sides compute the same DTW (sum of Euclidean distances along the
optimal path): ``dtaidistance.dtw_cc.warping_path_ndim(x, y, ndim=d,
include_distance=True, inner_dist='euclidean')`` for the path,
``dtw_cc.distance_ndim(..., inner_dist='euclidean')`` for the cost only and
``dtw_ndim.distance_matrix(..., use_c=True, parallel=False,
inner_dist='euclidean')`` for all pairs. Inputs are seeded random walks
(d = 7), which behave like trajectories; one row uses white noise, the
worst case for klfd's kernel (its branches become unpredictable). Costs
must agree exactly; the script exits 1 when they do not.
Both sides are warmed up first (compilation and caches are not timed), and
calls are interleaved so machine load affects both alike. Ratio =
klfd / dtaidistance (below 1 means klfd is faster).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from dtaidistance import dtw_cc, dtw_ndim
from threadpoolctl import threadpool_limits

from klfd.dtw import dtw, dtw_cost, pairwise_dtw_costs

SEED = 0
D = 7


def random_walk(rng: np.random.Generator, length: int) -> np.ndarray:
    return np.ascontiguousarray(np.cumsum(rng.standard_normal((length, D)), axis=0))


def interleaved_medians(functions, repetitions: int) -> list[float]:
    """Median seconds per call of each function, calls interleaved."""
    samples = [[] for _ in functions]
    for _ in range(repetitions):
        for index, function in enumerate(functions):
            start = time.perf_counter()
            function()
            samples[index].append(time.perf_counter() - start)
    return [float(np.median(s)) for s in samples]


def cases(rng: np.random.Generator):
    """(name, klfd call, dtaidistance call, repetitions at full scale)."""
    for n, repetitions in ((20, 20000), (1000, 60)):
        x, y = random_walk(rng, n), random_walk(rng, n)
        yield (
            f"path n=m={n}",
            lambda x=x, y=y: dtw(x, y)[0],
            lambda x=x, y=y: dtw_cc.warping_path_ndim(x, y, ndim=D, include_distance=True, inner_dist="euclidean")[1],
            repetitions,
        )
    x, y = rng.standard_normal((1000, D)), rng.standard_normal((1000, D))
    yield (
        "path 1000, white noise",
        lambda: dtw(x, y)[0],
        lambda: dtw_cc.warping_path_ndim(x, y, ndim=D, include_distance=True, inner_dist="euclidean")[1],
        60,
    )
    x, y = random_walk(rng, 1000), random_walk(rng, 1000)
    yield (
        "cost only n=m=1000",
        lambda: dtw_cost(x, y),
        lambda: dtw_cc.distance_ndim(x, y, inner_dist="euclidean"),
        60,
    )
    sequences = [random_walk(rng, 1000) for _ in range(6)]
    yield (
        "pairwise 6 x 1000",
        lambda: pairwise_dtw_costs(sequences),
        lambda: dtw_ndim.distance_matrix(sequences, ndim=D, use_c=True, parallel=False, inner_dist="euclidean"),
        10,
    )


def format_seconds(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:9.2f} µs"
    return f"{seconds * 1e3:9.2f} ms"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a tenth of the repetitions")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(SEED)
    print(f"DTW with Euclidean local cost, d = {D}, seed {SEED}, single-threaded; medians")
    print(f"{'case':<22}{'klfd':>13}{'dtaidistance':>15}{'ratio':>8}  costs")
    all_identical = True
    with threadpool_limits(1):
        for name, ours, theirs, repetitions in cases(rng):
            our_cost, their_cost = ours(), theirs()  # warm-up (compilation, caches)
            identical = np.array_equal(np.asarray(our_cost), np.asarray(their_cost))
            all_identical &= identical
            if args.quick:
                repetitions = max(3, repetitions // 10)
            our_time, their_time = interleaved_medians([ours, theirs], repetitions)
            verdict = "identical" if identical else f"DIFFER by {np.max(np.abs(np.asarray(our_cost) - their_cost)):.3g}"
            print(
                f"{name:<22}{format_seconds(our_time):>13}{format_seconds(their_time):>15}"
                f"{our_time / their_time:>8.3f}  {verdict}"
            )
    return 0 if all_identical else 1


if __name__ == "__main__":
    sys.exit(main())
