"""Where the default KLfD learner's reproduction differs from GMM+GMR's on
the letters experiment (§5.1 measure), per shape or letter.

    python benchmarks/letters_diagnostics.py [--source lasa|synthetic] [--seed S] [--set FIELD=VALUE ...]
        [--letters A,B]

Both models are learned as ``klfd letters`` learns them
(``workstation.letters.experiment``: the letters preset, GMM+GMR fitted on
the same prepared demonstrations, K by BIC); LASA by leave-one-out against
the held-out demonstration, the synthetic teacher's trajectory input against
the skeleton path. ``--set`` replaces fields of the preset's
``klfd.LearningConfig`` (numbers, or ``none``), e.g. ``--set threshold=0.5
--set alignment_velocity_weight=0.4``; ``cutoff_hz`` changes both methods,
since GMM+GMR is fitted on the learner's prepared demonstrations.

Columns (LASA: means over the seven folds):

- ``klfd``, ``gmm``: the §5.1 cost (``klfd.normalized_dtw_cost``, px), and
  their ratio;
- ``Lk``, ``Lg``: arc length of each reproduction over the mean arc length
  of the prepared (smoothed) training demonstrations; ``Lref``: the
  reference's arc length over the same (LASA: the raw held-out
  demonstration);
- ``n/m k``, ``n/m g``: points of the 1-px resampled reproduction over the
  reference's points; below 1 the DTW path has more steps than the
  reproduction has points, and §5.1's division by the reproduction's
  points charges the difference;
- ``step k``, ``step g``: the DTW cost over the number of steps of the
  warping path, a per-pairing distance that does not depend on which of
  the two paths is longer (a diagnostic, not the paper's measure);
- ``end k``, ``end g``: distance of the reproduction's last point from the
  mean last point of the training demonstrations (px);
- ``K``: clusters of the KLfD model.

The last lines count the shapes where KLfD is at most GMM+GMR by §5.1's cost
and by the per-step distance, with geometric-mean ratios and geometric-mean
costs of each method.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from threadpoolctl import threadpool_limits

from klfd.dtw.distance import dtw
from klfd.learning import learn_stages
from klfd.metrics import resample_by_arc_length
from workstation.letters.experiment import ExperimentConfig, fit_gmm_gmr, lasa_cells, synthetic_cells


def arc_length(path: np.ndarray) -> float:
    """Arc length of a polyline (n, d), in its units."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def compare(demos, reference: np.ndarray, config: ExperimentConfig) -> list[float]:
    """The columns of the module docstring for one training set and one
    reference path (r, 2) px, in order."""
    stages = learn_stages(demos, config.learning_config())
    klfd_path = stages.spd.reproduce().x
    gmm_path = fit_gmm_gmr(stages.demonstrations, config).reproduce().x
    mean_length = np.mean([arc_length(demo.x) for demo in stages.demonstrations])
    mean_end = np.mean([demo.x[-1] for demo in stages.demonstrations], axis=0)
    row = []
    for path in (klfd_path, gmm_path):
        resampled = resample_by_arc_length(path, 1.0)
        cost, warping = dtw(resampled, reference)
        row.append([cost / len(resampled), arc_length(path) / mean_length, len(resampled) / len(reference),
                    cost / len(warping), float(np.linalg.norm(path[-1] - mean_end))])
    (ck, lk, nk, sk, ek), (cg, lg, ng, sg, eg) = row
    return [ck, cg, lk, lg, arc_length(reference) / mean_length, nk, ng, sk, sg, ek, eg, float(stages.spd.n_clusters)]


def lasa_rows(config: ExperimentConfig) -> dict[str, np.ndarray]:
    rows = {}
    for cell in lasa_cells(config):
        folds = []
        for i, held_out in enumerate(cell.demos):
            others = [demo for j, demo in enumerate(cell.demos) if j != i]
            folds.append(compare(others, resample_by_arc_length(held_out.x, 1.0), config))
        rows[cell.letter] = np.mean(folds, axis=0)
    return rows


def synthetic_rows(config: ExperimentConfig) -> dict[str, np.ndarray]:
    from klfd.letters.skeleton import ground_truth

    return {cell.letter: np.array(compare(cell.demos, ground_truth(cell.letter).path, config))
            for cell in synthetic_cells(config) if cell.input == "TD"}


def _geometric_mean(values: np.ndarray) -> float:
    return math.exp(float(np.mean(np.log(values))))


def _override(item: str) -> tuple[str, float | int | None]:
    """``FIELD=VALUE`` of ``--set`` as (field, number or None; digits alone an integer)."""
    field, _, value = item.partition("=")
    try:
        if value.lower() == "none":
            return field, None
        return field, int(value) if value.lstrip("+-").isdigit() else float(value)  # counts stay integers
    except ValueError:
        raise SystemExit(f"--set {item}: expected FIELD=NUMBER or FIELD=none") from None


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--source", choices=("lasa", "synthetic"), default="lasa")
    parser.add_argument("--seed", type=int, default=0, help="synthetic teacher's and GMM's seed")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="replace a field of the letters preset (a number or none)")
    parser.add_argument("--letters", default=None, help="comma-separated subset")
    args = parser.parse_args(argv)
    try:
        learning = ExperimentConfig().learning.replace(**dict(_override(item) for item in args.set))
    except ValueError as error:
        raise SystemExit(f"--set: {error}") from None
    letters = None if args.letters is None else tuple(args.letters.split(","))
    config = ExperimentConfig(letters=letters, seed=args.seed, learning=learning)
    with threadpool_limits(1):
        rows = lasa_rows(config) if args.source == "lasa" else synthetic_rows(config)
    print(f"{'shape':17s} {'klfd':>6s} {'gmm':>6s} {'ratio':>6s} {'Lk':>6s} {'Lg':>6s} {'Lref':>6s}"
          f" {'n/m k':>6s} {'n/m g':>6s} {'step k':>6s} {'step g':>6s} {'end k':>5s} {'end g':>5s} {'K':>3s}")
    for name, r in rows.items():
        print(f"{name:17s} {r[0]:6.2f} {r[1]:6.2f} {r[0] / r[1]:6.3f} {r[2]:6.3f} {r[3]:6.3f} {r[4]:6.3f}"
              f" {r[5]:6.3f} {r[6]:6.3f} {r[7]:6.2f} {r[8]:6.2f} {r[9]:5.1f} {r[10]:5.1f} {r[11]:3.0f}")
    table = np.array(list(rows.values()))
    for label, k, g in (("§5.1 cost", 0, 1), ("per-step distance", 7, 8)):
        ratio = table[:, k] / table[:, g]
        print(f"{label}: KLfD at most GMM+GMR on {int((ratio <= 1.0).sum())} of {len(ratio)},"
              f" geometric-mean ratio {math.exp(float(np.mean(np.log(ratio)))):.4f}"
              f" (KLfD {_geometric_mean(table[:, k]):.3f}, GMM+GMR {_geometric_mean(table[:, g]):.3f})")


if __name__ == "__main__":
    main()
