"""``klfd letters`` as a function: the 2D letters experiment
(``workstation.letters.experiment``) with its tables, figures, recording and
printed summary, or the collection page (``workstation.letters.collect``)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from klfd.learning import LEARNERS, LearningConfig
from workstation.config_options import option
from workstation.letters.experiment import ExperimentConfig

RESULT_FILES = ("letters.csv", "letters.parquet", "letters.rrd")


@dataclass(frozen=True)
class LettersConfig:
    """One letters experiment (or a collection page, ``action`` "collect").

    ``learner`` picks the letters preset (``workstation.presets``);
    ``learning``, if given, is the whole learning configuration instead
    (its ``clustering`` is the first of ``clustering``).
    """

    out: Path = option(metavar="DIR", help="results directory (run) or where demonstrations are saved (collect)")
    action: str = option("run", positional=True, choices=("run", "collect"),
                         help="run the experiment (default) or collect demonstrations in the browser")
    seed: int = option(ExperimentConfig.seed, always=True,
                       help="seed of the simulated teacher and of GMM initialisation")
    letters: str | None = option(None, metavar="L,L", help="comma-separated subset of letters (default all of the "
                                                           "source)")
    demos: int = option(ExperimentConfig.n_demos, help="simulated demonstrations per letter and type (as in the "
                                                       "paper)")
    source: str = option("synthetic", metavar="synthetic|lasa|DIR",
                         help="demonstrations: the simulated teacher (default), LASA handwriting, or a directory "
                              "of collected files")
    learner: str | None = option(None, choices=LEARNERS,
                                 help="the experiment's KLfD: aligned (the letters preset's; joint keyframes after a "
                                      "dense alignment) or paper (§4.1-§4.3 as published); the paper's is always "
                                      "scored too, as klfd:paper")
    clustering: str = option("connected", metavar="NAME[,NAME]",
                             help="keyframe clustering(s): connected (default, the paper's §4.2), ordered-split, "
                                  "graph-cut, median-count, max-count (§4.2.1); the first is the experiment's KLfD, "
                                  "further ones are scored as klfd:NAME and get their own tables")
    compare_covariance: bool = option(False, help="also score the experiment's KLfD reproduced covariance-aware "
                                                  "(§4.3.1; jerk weight --covariance-jerk-weight) as "
                                                  "klfd:covariance, with a table beside the quintics and GMM+GMR")
    no_figures: bool = option(False, help="do not write the PNG figures")
    no_recording: bool = option(False, help="do not write letters.rrd")
    port: int = option(8765, help="collect: port on 127.0.0.1 (0 picks a free one)")
    learning: LearningConfig | None = field(default=None, metadata={"overrides_of": "preset"})

    def preset(self) -> LearningConfig:
        """The letters preset of ``learner``, with the first clustering."""
        from workstation.presets import PAPER_PRESETS, PRESETS

        preset = (PAPER_PRESETS if self.learner == "paper" else PRESETS)["letters"]
        return preset.replace(clustering=self.clusterings()[0]) if self.clusterings() else preset

    def clusterings(self) -> tuple[str, ...]:
        return tuple(p.strip() for p in self.clustering.split(",") if p.strip())

    def learning_config(self) -> LearningConfig:
        return self.preset() if self.learning is None else self.learning


def experiment_config(config: LettersConfig) -> ExperimentConfig:
    """The experiment of ``config``; a bad letter or clustering raises
    :class:`UserError` naming the option."""
    from klfd.errors import UserError

    letters = None if config.letters is None else tuple(
        p.strip().upper() for p in config.letters.split(",") if p.strip())
    if letters is not None and not letters:
        raise UserError("--letters: expected comma-separated letters, e.g. P,O")
    if config.source == "synthetic" and letters:
        from klfd.letters import LETTERS

        unknown = [letter for letter in letters if letter not in LETTERS]
        if unknown:
            raise UserError(f"--letters: {', '.join(unknown)} has no template; expected some of {', '.join(LETTERS)}")
    if config.source == "lasa" and letters:
        from klfd.letters.lasa import LASA_SHAPES

        unknown = [letter for letter in letters if letter not in LASA_SHAPES]
        if unknown:
            raise UserError(f"--letters: no LASA shape for {', '.join(unknown)}; expected some of "
                            f"{', '.join(LASA_SHAPES)}")
    clusterings = check_clusterings(config.clustering)
    return ExperimentConfig(letters=letters, n_demos=config.demos, seed=config.seed,
                            learning=config.learning_config(), clusterings=clusterings,
                            compare_covariance=config.compare_covariance)


def check_clusterings(text: str) -> tuple[str, ...]:
    """The distinct clusterings of ``--clustering`` or :class:`UserError`."""
    from klfd.clustering.cluster_methods import CLUSTERINGS
    from klfd.errors import UserError

    clusterings = tuple(p.strip() for p in text.split(",") if p.strip())
    unknown = [name for name in clusterings if name not in CLUSTERINGS]
    if not clusterings or unknown or len(set(clusterings)) != len(clusterings):
        raise UserError(f"--clustering: expected distinct names among {', '.join(CLUSTERINGS)}, got {text!r}")
    return clusterings


def letters_main(config: LettersConfig) -> int:
    """Run the experiment (or serve the collection page) of ``config``;
    returns the exit code (0)."""
    from klfd.errors import UserError

    clock = time.perf_counter()
    out = Path(config.out)
    if config.action == "collect":
        from workstation.letters.collect import serve

        try:
            serve(out, config.port)
        except KeyboardInterrupt:
            print("stopped")
        return 0

    from workstation.letters.experiment import run_experiment
    from workstation.letters.results_files import write_tables
    from workstation.letters.summary import format_summary

    if config.source not in ("synthetic", "lasa") and not Path(config.source).is_dir():
        raise UserError(f"--source: expected synthetic, lasa or a directory of demonstrations, got {config.source!r}")
    experiment = experiment_config(config)
    existing = [name for name in RESULT_FILES if (out / name).exists()]
    if existing:
        raise UserError(f"--out {out}: already holds {', '.join(existing)}; choose a new directory (results are "
                        "never overwritten)")
    out.mkdir(parents=True, exist_ok=True)

    result = run_experiment(config.source, experiment, progress=lambda line: print(f"  {line}", file=sys.stderr))
    for message in result.messages:
        print(f"klfd letters: warning: {message}", file=sys.stderr)
    if not len(result.rows):
        raise UserError(f"--source {config.source}: nothing could be scored")
    written = write_tables(result.rows, out)
    seconds = dict(result.seconds)
    if not config.no_figures:
        from workstation.letters.figures import write_figures

        started = time.perf_counter()
        written += write_figures(result, out)
        seconds["figures"] = time.perf_counter() - started
    if not config.no_recording:
        from viewer_blueprints.letters_log import write_letters_recording

        started = time.perf_counter()
        skeletons = None
        if result.scoring == "template":
            from klfd.letters.skeleton import ground_truth

            skeletons = {cell.letter: ground_truth(cell.letter).path for cell in result.cells}
        written += write_letters_recording(out / "letters.rrd", result, skeletons)
        seconds["recording"] = time.perf_counter() - started

    learner = experiment.learning.learner
    print(format_summary(result.rows, result.scoring, f"learner {learner}" + (
        f", clustering {experiment.clusterings[0]}" if learner == "paper" else "")))
    print()
    print(f"wrote {len(written)} files to {out}: {', '.join(path.name for path in written)}")
    total = time.perf_counter() - clock
    print(f"source {result.source}: {len(result.cells)} letter x input cells, {len(result.rows)} scored rows; "
          f"{total:.1f} s (" + ", ".join(f"{name} {value:.1f} s" for name, value in seconds.items()) + ")")
    return 0
