"""The 2D letters experiment of the paper (§5.1, §6.1.1, §6.2.1, §6.3), and collecting mouse demonstrations.

``klfd letters --out DIR`` learns every letter (B, D, G, M, O, P) from
trajectory, keyframe and hybrid demonstrations with KLfD, and from
trajectories with GMM+GMR; scores demonstrations and reproductions against
the letter's skeleton; writes DIR/letters.csv, DIR/letters.parquet, the
figures (fig14a.png, fig14b.png, fig03/09/10/11 letter plots) and
DIR/letters.rrd (+ letters.rbl) with every learning stage; and prints the
two tables of Fig. 14 with which of the paper's findings held.

Sources: ``synthetic`` (the simulated mouse teacher, seeded), ``lasa``
(LASA handwriting, scored leave-one-out), or a directory of demonstrations
saved by ``klfd letters collect``.

``klfd letters collect --out DIR`` serves the demonstration page on
127.0.0.1: a click makes a keyframe, a drag a trajectory segment, "Save"
writes the demonstration into DIR.
"""

from __future__ import annotations

HELP = "the 2D letters experiment (and collecting mouse demonstrations)"

EXAMPLES = """examples:
  klfd letters --out runs/letters                        # simulated teacher, 6 letters x TD/KD/HD x 4 demos
  klfd letters --out runs/letters-s3 --seed 3
  klfd letters --out runs/lasa --source lasa             # LASA handwriting, leave-one-out
  klfd letters collect --out runs/my-demos               # then open the printed address
  klfd letters --out runs/mine --source runs/my-demos    # learn from what was collected
  klfd letters --out runs/quick --letters P,O --demos 2 --no-figures
  klfd letters --out runs/split --clustering connected,ordered-split,median-count   # paper's clustering and §4.2.1 alternatives
  klfd letters --out runs/paper --learner paper          # the paper's chain as the experiment's KLfD
"""

RESULT_FILES = ("letters.csv", "letters.parquet", "letters.rrd")


def configure(parser) -> None:
    from klfd.learning import LEARNERS
    from workstation.letters.experiment import ExperimentConfig

    parser.add_argument("action", nargs="?", choices=("run", "collect"), default="run",
                        help="run the experiment (default) or collect demonstrations in the browser")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="results directory (run) or where demonstrations are saved (collect)")
    parser.add_argument("--source", default="synthetic", metavar="synthetic|lasa|DIR",
                        help="demonstrations: the simulated teacher (default), LASA handwriting, or a directory of collected files")
    parser.add_argument("--seed", type=int, default=ExperimentConfig.seed,
                        help=f"seed of the simulated teacher and of GMM initialisation (default {ExperimentConfig.seed})")
    parser.add_argument("--letters", default=None, metavar="L,L", help="comma-separated subset of letters (default all of the source)")
    parser.add_argument("--demos", type=int, default=ExperimentConfig.n_demos,
                        help=f"simulated demonstrations per letter and type (default {ExperimentConfig.n_demos}, as in the paper)")
    parser.add_argument("--learner", default=None, choices=LEARNERS,
                        help="the experiment's KLfD: aligned (the letters preset's; joint keyframes after a dense "
                             "alignment) or paper (§4.1-§4.3 as published); the paper's is always scored too, as klfd:paper")
    parser.add_argument("--threshold", type=float, default=None, metavar="PX",
                        help="threshold of the experiment's learner in pixels (default: the preset's, 1 for aligned, 4 for paper)")
    parser.add_argument("--cluster-distance-threshold", type=float, default=None, metavar="PX",
                        help="split clusters whose keyframes are farther apart (§4.2.1; default off, as in the paper)")
    parser.add_argument("--clustering", default="connected", metavar="NAME[,NAME]",
                        help="keyframe clustering(s): connected (default, the paper's §4.2), ordered-split, graph-cut, "
                             "median-count, max-count (§4.2.1); the first is the experiment's KLfD, further ones are "
                             "scored as klfd:NAME and get their own tables")
    parser.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    parser.add_argument("--no-recording", action="store_true", help="do not write letters.rrd")
    parser.add_argument("--port", type=int, default=8765, help="collect: port on 127.0.0.1 (default 8765; 0 picks a free one)")


def _config(args):
    from klfd.errors import UserError
    from workstation.letters.experiment import ExperimentConfig

    letters = None if args.letters is None else tuple(p.strip().upper() for p in args.letters.split(",") if p.strip())
    if letters is not None and not letters:
        raise UserError("--letters: expected comma-separated letters, e.g. P,O")
    if args.source == "synthetic" and letters:
        from klfd.letters import LETTERS

        unknown = [letter for letter in letters if letter not in LETTERS]
        if unknown:
            raise UserError(f"--letters: {', '.join(unknown)} has no template; expected some of {', '.join(LETTERS)}")
    if args.source == "lasa" and letters:
        from klfd.letters.lasa import LASA_SHAPES

        unknown = [letter for letter in letters if letter not in LASA_SHAPES]
        if unknown:
            raise UserError(f"--letters: no LASA shape for {', '.join(unknown)}; expected some of {', '.join(LASA_SHAPES)}")
    from klfd.clustering.cluster_methods import CLUSTERINGS
    from workstation.cli.learning_options import with_options
    from workstation.presets import PAPER_PRESETS, PRESETS

    clusterings = tuple(p.strip() for p in args.clustering.split(",") if p.strip())
    unknown = [name for name in clusterings if name not in CLUSTERINGS]
    if not clusterings or unknown or len(set(clusterings)) != len(clusterings):
        raise UserError(f"--clustering: expected distinct names among {', '.join(CLUSTERINGS)}, got {args.clustering!r}")
    preset = (PAPER_PRESETS if args.learner == "paper" else PRESETS)["letters"]
    learning = with_options(preset, {
        "--clustering": ("clustering", clusterings[0]),
        "--threshold": ("threshold", args.threshold),
        "--cluster-distance-threshold": ("cluster_distance_threshold", args.cluster_distance_threshold),
    })
    return ExperimentConfig(letters=letters, n_demos=args.demos, seed=args.seed, learning=learning, clusterings=clusterings)


def run(args) -> int:
    import sys
    import time
    from pathlib import Path

    from klfd.errors import UserError

    clock = time.perf_counter()
    out = Path(args.out)
    if args.action == "collect":
        from workstation.letters.collect import serve

        try:
            serve(out, args.port)
        except KeyboardInterrupt:
            print("stopped")
        return 0

    from workstation.letters.experiment import run_experiment
    from workstation.letters.results_files import write_tables
    from workstation.letters.summary import format_summary

    if args.source not in ("synthetic", "lasa") and not Path(args.source).is_dir():
        raise UserError(f"--source: expected synthetic, lasa or a directory of demonstrations, got {args.source!r}")
    config = _config(args)
    existing = [name for name in RESULT_FILES if (out / name).exists()]
    if existing:
        raise UserError(f"--out {out}: already holds {', '.join(existing)}; choose a new directory (results are never overwritten)")
    out.mkdir(parents=True, exist_ok=True)

    result = run_experiment(args.source, config, progress=lambda line: print(f"  {line}", file=sys.stderr))
    for message in result.messages:
        print(f"klfd letters: warning: {message}", file=sys.stderr)
    if not len(result.rows):
        raise UserError(f"--source {args.source}: nothing could be scored")
    written = write_tables(result.rows, out)
    seconds = dict(result.seconds)
    if not args.no_figures:
        from workstation.letters.figures import write_figures

        started = time.perf_counter()
        written += write_figures(result, out)
        seconds["figures"] = time.perf_counter() - started
    if not args.no_recording:
        from viewer_blueprints.letters_log import write_letters_recording

        started = time.perf_counter()
        skeletons = None
        if result.scoring == "template":
            from klfd.letters.skeleton import ground_truth

            skeletons = {cell.letter: ground_truth(cell.letter).path for cell in result.cells}
        written += write_letters_recording(out / "letters.rrd", result, skeletons)
        seconds["recording"] = time.perf_counter() - started

    learner = config.learning.learner
    print(format_summary(result.rows, result.scoring, f"learner {learner}" + (
        f", clustering {config.clusterings[0]}" if learner == "paper" else "")))
    print()
    print(f"wrote {len(written)} files to {out}: {', '.join(path.name for path in written)}")
    total = time.perf_counter() - clock
    print(f"source {result.source}: {len(result.cells)} letter x input cells, {len(result.rows)} scored rows; "
          f"{total:.1f} s (" + ", ".join(f"{name} {value:.1f} s" for name, value in seconds.items()) + ")")
    return 0
