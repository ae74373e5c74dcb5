"""Covariance-aware reproduction (§4.3.1) beside the quintics (§4.3) and
GMM+GMR on the letters, and the rule that chooses its jerk weight ρ.

    python benchmarks/letters_covariance.py report [--jerk-weight RHO] [--seeds 0,1,2] [--sources synthetic,lasa]
        [--letters A,B]
    python benchmarks/letters_covariance.py choose [--source synthetic|lasa] [--seeds 0,1,2] [--letters A,B]

``report``: the letters experiment (``workstation.letters.experiment``, the
letters preset's default learner, ``klfd letters --compare-covariance``) on
the synthetic teacher's seeds (trajectory input, cost against the skeleton,
Fig. 14a) and on all 30 LASA shapes (leave-one-out against the held-out
demonstration); per letter GMM+GMR, the quintics and the covariance-aware
path of the same SPD, with ratios (``workstation.letters.summary.
format_reproductions``), then one line per source.

``choose``: the rule for ρ. For every ρ of :data:`GRID`, the §5.1 cost of
the covariance-aware reproduction learned from all but one *training*
demonstration, against the one left out (1 px arc-length resampled, as
LASA is scored), geometric mean over the letters, seeds and folds; the
quintics' figure beside it. On the synthetic teacher (seeds 0-2, trajectory
input) this chooses ρ (the lowest geometric mean; the skeleton is never
looked at); ``--source lasa`` gives the same figures on LASA as a check of
the choice (LASA is held-out human data: it never chooses ρ).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from threadpoolctl import threadpool_limits

from klfd.covariance_reproduction import DEFAULT_JERK_WEIGHT, covariance_aware_spd
from klfd.learning import learn_stages
from klfd.metrics import normalized_dtw_cost, resample_by_arc_length
from workstation.letters.experiment import ExperimentConfig, lasa_cells, run_experiment, synthetic_cells
from workstation.letters.summary import format_reproductions, reproductions_table

GRID = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
"""Candidate jerk weights ρ (``LearningConfig.covariance_jerk_weight``, no unit)."""


def _geometric_mean(values) -> float:
    values = np.asarray(values, dtype=float)
    return math.exp(float(np.mean(np.log(values))))


def leave_one_demonstration_out(demos, config: ExperimentConfig, grid=GRID) -> np.ndarray:
    """Costs (folds, 1 + len(grid)) px: per left-out demonstration, the
    quintic reproduction's cost and the covariance-aware one's for each ρ,
    each learned from the other demonstrations and scored against the
    left-out one."""
    rows = []
    for i, held_out in enumerate(demos):
        reference = resample_by_arc_length(held_out.x, 1.0)
        spd = learn_stages([d for j, d in enumerate(demos) if j != i], config.learning_config()).spd
        rows.append([normalized_dtw_cost(spd.reproduce().x, reference)]
                    + [normalized_dtw_cost(covariance_aware_spd(spd, rho).reproduce().x, reference) for rho in grid])
    return np.array(rows)


def choose(source: str, seeds: list[int], letters) -> None:
    costs = []
    clock = time.perf_counter()
    with threadpool_limits(1):
        for seed in seeds if source == "synthetic" else [0]:
            config = ExperimentConfig(letters=letters, seed=seed)
            cells = synthetic_cells(config) if source == "synthetic" else lasa_cells(config)
            for cell in cells:
                if cell.input == "TD":
                    costs.append(leave_one_demonstration_out(cell.demos, config))
    table = np.concatenate(costs)
    means = [_geometric_mean(table[:, c]) for c in range(table.shape[1])]
    print(f"{source}: leave-one-demonstration-out on {len(costs)} training sets ({table.shape[0]} folds), "
          f"geometric-mean §5.1 cost, px ({time.perf_counter() - clock:.0f} s)")
    print(f"  quintics (§4.3): {means[0]:.3f}")
    for rho, value in zip(GRID, means[1:]):
        wins = int(np.sum(table[:, 1 + GRID.index(rho)] <= table[:, 0]))
        print(f"  covariance-aware rho {rho:g}: {value:.3f} (ratio to quintics {value / means[0]:.3f}; "
              f"at most the quintics' cost on {wins} of {table.shape[0]} folds)")
    best = GRID[int(np.argmin(means[1:]))]
    print(f"  lowest: rho = {best:g}")


def report(rho: float, seeds: list[int], sources: list[str], letters) -> None:
    learning = ExperimentConfig().learning.replace(covariance_jerk_weight=rho)
    lines = []
    for source in sources:
        for seed in seeds if source == "synthetic" else [0]:
            config = ExperimentConfig(letters=letters, seed=seed, learning=learning, compare_covariance=True,
                                      compare_keyframe_velocities=False)
            clock = time.perf_counter()
            result = run_experiment(source, config)
            name = f"synthetic seed {seed}" if source == "synthetic" else "LASA"
            print(f"=== {name}, rho {rho:g} ({time.perf_counter() - clock:.0f} s) ===")
            print(format_reproductions(result.rows, "KLfD (aligned)"))
            print()
            table = reproductions_table(result.rows).dropna()
            lines.append(
                f"{name}: geometric-mean cost GMM+GMR {_geometric_mean(table['gmm_gmr']):.3f}, quintic "
                f"{_geometric_mean(table['quintic']):.3f}, covariance-aware {_geometric_mean(table['covariance']):.3f}"
                f"; at most GMM+GMR's: quintic {int((table['quintic_ratio'] <= 1).sum())}, covariance-aware "
                f"{int((table['covariance_ratio'] <= 1).sum())} of {len(table)}; covariance / quintic "
                f"{_geometric_mean(table['covariance_to_quintic']):.3f}")
    print("\n".join(lines))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("report", "choose"))
    parser.add_argument("--jerk-weight", type=float, default=DEFAULT_JERK_WEIGHT, help="report: rho")
    parser.add_argument("--seeds", default="0,1,2", help="synthetic teacher's seeds")
    parser.add_argument("--sources", default="synthetic,lasa", help="report: synthetic and/or lasa")
    parser.add_argument("--source", choices=("synthetic", "lasa"), default="synthetic", help="choose: data")
    parser.add_argument("--letters", default=None, help="comma-separated subset")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    letters = None if args.letters is None else tuple(args.letters.split(","))
    if args.action == "choose":
        choose(args.source, seeds, letters)
    else:
        report(args.jerk_weight, seeds, [s.strip() for s in args.sources.split(",") if s.strip()], letters)


if __name__ == "__main__":
    main()
