"""The paper's letters experiment (§6.1.1, §6.2.1, §6.3): learn, reproduce, score.

For each letter and input type (TD, KD, HD) the demonstrations are learned
into an SPD (KLfD, ``klfd.learn_stages``) and, for TD, into the GMM+GMR
baseline (fitted on the same smoothed demonstrations KLfD uses, as the
paper aligns trajectories with DTW before GMM+GMR). Every demonstration and
every reproduction is scored.

Two ways of scoring, by source:

- ``"template"`` (the simulated teacher, or a directory of collected
  demonstrations): ``klfd.normalized_dtw_cost`` of the path against the
  letter's ground-truth skeleton path (§5.1.1). Rows: one per
  demonstration (``method="demos"``, ``demo`` its index) and one per model
  (``demo`` empty).
- ``"leave-one-out"`` (LASA, which has no template): for each held-out
  demonstration ``i``, models learned on the others are scored against it,
  and ``demos`` is the mean cost of the other demonstrations against it;
  the reference is the held-out demonstration resampled at 1 px like the
  skeleton path. Rows: one per held-out ``i`` and method, ``demo = i``.

The learning parameters are the experiment's, fixed for every letter
(``ExperimentConfig.learning``, by default the letters preset of
``workstation.presets``); the paper says only that they were chosen
empirically, per domain.

Learners and clusterings. ``ExperimentConfig.learning`` is *the* KLfD of
the experiment: ``method="klfd"`` rows, the figures and the recording;
by default the letters preset, the ``aligned`` learner
(``klfd.aligned_learning``). Every further variant is learned from the same
demonstrations and scored the same way under ``method="klfd:<name>"``
(:meth:`ExperimentConfig.variants`):

- ``klfd:paper``: the paper's chain (§4.1 per demonstration, §4.2 pool
  alignment and the first of ``clusterings``, §4.3) with the paper's
  threshold (``workstation.presets.paper_variant``), when the experiment's
  learner is another;
- ``klfd:keyframe-velocities``: the experiment's learner with velocities
  estimated at keyframe clusters (``LearningConfig.keyframe_velocities``;
  §4.3 sets them to zero), for keyframe and hybrid input, when
  ``compare_keyframe_velocities``;
- ``klfd:<clustering>``: the paper's chain with each further clustering of
  ``clusterings`` (``klfd.clustering.cluster_methods``: the §4.2.1
  alternatives), e.g. ``klfd:ordered-split``;
- ``klfd:covariance``: the experiment's own SPD (not learned again)
  reproduced covariance-aware (§4.3.1, ``klfd.covariance_reproduction``,
  with the learning's ``covariance_jerk_weight``), for every input type,
  when ``compare_covariance``.

Parameters are chosen once per domain (``docs/learning-parameters.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.learning import LearningConfig
from klfd.letters import INPUT_TYPES, LETTERS
from klfd.letters.mouse_teacher import MouseTeacherModel
from workstation.presets import LETTERS as LETTERS_PRESET

COLUMNS = ("letter", "input", "method", "demo", "cost")
METHODS = ("demos", "klfd", "gmm_gmr")
ALTERNATIVE_PREFIX = "klfd:"
COVARIANCE_VARIANT = "covariance"
"""Variant name of the experiment's SPD reproduced covariance-aware (``klfd:covariance`` rows)."""


def alternative_method(clustering: str) -> str:
    """The ``method`` of rows learned with a further clustering, e.g. ``klfd:graph-cut``."""
    return ALTERNATIVE_PREFIX + clustering


@dataclass(frozen=True)
class ExperimentConfig:
    """Parameters of the letters experiment.

    Attributes
    ----------
    letters : tuple of str or None
        Letters to run; None = every letter of the source.
    n_demos : int
        Simulated demonstrations per letter and type (the paper: 4).
    seed : int
        Seed of the simulated teacher and of GMM initialisation.
    learning : klfd.LearningConfig
        The learning parameters, the same for every letter; default the
        letters preset (``workstation.presets.LETTERS``: the aligned
        learner, threshold 1 px, keyframe speed 250 px/s, the letters
        domain's filter ``workstation.presets.LETTERS_CUTOFF_HZ``, no cluster
        distance threshold). Its ``clustering`` gives way
        to each of ``clusterings`` in turn, and its
        ``cluster_distance_threshold`` (pixels) goes only to the clusterings
        that take one ("connected", "ordered-split").
    clusterings : tuple of str
        Keyframe clusterings of the paper's chain (module docstring); the
        first is the experiment's KLfD's (when it is the paper's) or the
        paper variant's. Default ("connected",), the paper's §4.2.
    compare_keyframe_velocities : bool
        Also score the experiment's learner with keyframe velocities
        (``klfd:keyframe-velocities`` rows).
    compare_covariance : bool
        Also score the experiment's SPD reproduced covariance-aware
        (``klfd:covariance`` rows, :data:`COVARIANCE_VARIANT`).
    gmm_components : tuple of int
        Candidate numbers of components of the GMM+GMR baseline; the one
        with the lowest BIC on the aligned data is kept, as Calinon et al.
        (2007) select it (:func:`fit_gmm_gmr`).
    gmm_init : str
        EM initialisation of the baseline: ``"time"``, equal time slices.
        k-means on raw (t [s], x [px], y [px]) clusters by position alone
        (pixels dwarf seconds) and joins strokes far apart in time, such as
        the two passes over B's middle bar.
    teacher : MouseTeacherModel
        Parameters of the simulated teacher.
    """

    letters: tuple[str, ...] | None = None
    n_demos: int = 4
    seed: int = 0
    learning: LearningConfig = LETTERS_PRESET
    clusterings: tuple[str, ...] = ("connected",)
    compare_keyframe_velocities: bool = True
    compare_covariance: bool = False
    gmm_components: tuple[int, ...] = (5, 10, 15, 20, 25, 30, 40)
    gmm_init: str = "time"
    teacher: MouseTeacherModel = field(default_factory=MouseTeacherModel)

    def __post_init__(self) -> None:
        if self.n_demos < 1:
            raise ValueError(f"ExperimentConfig.n_demos: expected at least 1, got {self.n_demos}")
        if self.letters is not None:
            object.__setattr__(self, "letters", tuple(str(letter).upper() for letter in self.letters))
        clusterings = (self.clusterings,) if isinstance(self.clusterings, str) else tuple(self.clusterings)
        if not clusterings or len(set(clusterings)) != len(clusterings):
            raise ValueError(f"ExperimentConfig.clusterings: expected distinct clustering names, got {clusterings!r}")
        from klfd.clustering.cluster_methods import check_clustering

        for clustering in clusterings:
            check_clustering(clustering, None, "ExperimentConfig.clusterings")
        object.__setattr__(self, "clusterings", clusterings)

    def learning_config(self, clustering: str | None = None) -> LearningConfig:
        """The ``klfd.LearningConfig`` of ``clustering`` (default the first of
        ``clusterings``): :attr:`learning` with that clustering, and its
        distance threshold only for clusterings that take one."""
        from klfd.clustering.cluster_methods import WITH_DISTANCE_THRESHOLD

        clustering = self.clusterings[0] if clustering is None else clustering
        threshold = self.learning.cluster_distance_threshold if clustering in WITH_DISTANCE_THRESHOLD else None
        return self.learning.replace(clustering=clustering, cluster_distance_threshold=threshold)

    def variants(self) -> dict:
        """Further variant name -> ``klfd.LearningConfig``, in scoring order
        (module docstring); the experiment's own KLfD is not among them."""
        from workstation.presets import paper_variant

        found = {}
        if self.learning.learner != "paper":
            found["paper"] = paper_variant(self.learning_config(), "letters")
        if self.compare_keyframe_velocities:
            found["keyframe-velocities"] = self.learning_config().replace(keyframe_velocities=True)
        for clustering in self.clusterings[1:]:
            found[clustering] = paper_variant(self.learning_config(clustering), "letters")
        return found


@dataclass(eq=False)
class Cell:
    """One letter and input type: its demonstrations and what was learned.

    Attributes
    ----------
    letter, input : str
    demos : list of klfd.Demonstration
    labels : list of str
        Where each demonstration came from (file name or teacher seed).
    stages : klfd.LearningStages or None
    klfd : klfd.Trajectory or None
        The SPD's reproduction (x in pixels).
    gmm : klfd.GMMGMR or None
    gmm_trajectory : klfd.Trajectory or None
    alternatives : dict
        Further variant name (:meth:`ExperimentConfig.variants`) ->
        (klfd.LearningStages, klfd.Trajectory).
    """

    letter: str
    input: str
    demos: list
    labels: list
    stages: object = None
    klfd: object = None
    gmm: object = None
    gmm_trajectory: object = None
    alternatives: dict = field(default_factory=dict)


@dataclass(eq=False)
class ExperimentResult:
    """Rows ``letter, input, method, demo, cost`` and the learned cells."""

    source: str
    scoring: str
    rows: object  # pandas.DataFrame with COLUMNS
    cells: list
    messages: list
    config: ExperimentConfig
    seconds: dict


def gmm_gmr_bic(model) -> float:
    """Bayesian information criterion of a fitted ``klfd.GMMGMR`` on its
    aligned data: ``-2 N LL + p ln N`` with N the aligned samples and p the
    free parameters of K full-covariance Gaussians in 1 + d dimensions."""
    from klfd.gmm_gmr.gaussian_mixture import mixture_bic

    n_demos, m, d = model.aligned_states.shape
    return mixture_bic(model.log_likelihood, n_demos * m, len(model.priors), 1 + d)


def fit_gmm_gmr(demos, config: ExperimentConfig):
    """The GMM+GMR baseline with K chosen by BIC among ``config.gmm_components``
    (candidates with more components than aligned samples are skipped)."""
    from klfd.gmm_gmr.gmm_gmr import GMMGMR

    best, best_bic = None, np.inf
    for k in config.gmm_components:
        if best is not None and k > best.aligned_states.shape[1]:
            break
        model = GMMGMR(k, seed=config.seed, init=config.gmm_init).fit(demos)
        bic = gmm_gmr_bic(model)
        if bic < best_bic:
            best, best_bic = model, bic
    return best


def learn_cell(cell: Cell, config: ExperimentConfig) -> Cell:
    """Learn the SPD (and for TD the GMM+GMR) of a cell, in place."""
    from klfd.learning import learn_stages

    cell.stages = learn_stages(cell.demos, config.learning_config())
    cell.klfd = cell.stages.spd.reproduce()
    for name, learning in config.variants().items():
        if name == "keyframe-velocities" and cell.input == "TD":
            continue  # no keyframe cluster to change
        stages = learn_stages(cell.demos, learning)
        cell.alternatives[name] = (stages, stages.spd.reproduce())
    if config.compare_covariance:  # the same SPD, another reproduction (§4.3.1)
        cell.alternatives[COVARIANCE_VARIANT] = (cell.stages, cell.stages.spd.reproduce(method="covariance"))
    if cell.input == "TD":
        cell.gmm = fit_gmm_gmr(cell.stages.demonstrations, config)
        cell.gmm_trajectory = cell.gmm.reproduce()
    return cell


def _row(letter, kind, method, demo, cost) -> dict:
    return {"letter": letter, "input": kind, "method": method, "demo": demo, "cost": float(cost)}


def _model_rows(learned: Cell, demo, reference) -> list[dict]:
    """Rows of every model ``learned`` holds (KLfD, further clusterings,
    GMM+GMR), each scored against ``reference`` (r, 2) and tagged ``demo``."""
    from klfd.metrics import normalized_dtw_cost

    models = [("klfd", learned.klfd)]
    models += [(alternative_method(name), trajectory) for name, (_, trajectory) in learned.alternatives.items()]
    models.append(("gmm_gmr", learned.gmm_trajectory))
    return [_row(learned.letter, learned.input, method, demo, normalized_dtw_cost(trajectory.x, reference))
            for method, trajectory in models if trajectory is not None]


def score_against_template(cell: Cell) -> list[dict]:
    """Rows of a learned cell scored against its letter's skeleton path."""
    from klfd.letters.skeleton import ground_truth
    from klfd.metrics import normalized_dtw_cost

    reference = ground_truth(cell.letter).path
    rows = [_row(cell.letter, cell.input, "demos", i, normalized_dtw_cost(d.x, reference))
            for i, d in enumerate(cell.demos)]
    return rows + _model_rows(cell, None, reference)


def score_leave_one_out(cell: Cell, config: ExperimentConfig) -> list[dict]:
    """Rows of a cell scored by leave-one-out (module docstring); needs at
    least three demonstrations (two to learn from)."""
    from klfd.metrics import normalized_dtw_cost, resample_by_arc_length

    rows = []
    for i, held_out in enumerate(cell.demos):
        reference = resample_by_arc_length(held_out.x, 1.0)
        others = [d for j, d in enumerate(cell.demos) if j != i]
        fold = learn_cell(Cell(cell.letter, cell.input, others, []), config)
        rows.append(_row(cell.letter, cell.input, "demos", i,
                         np.mean([normalized_dtw_cost(d.x, reference) for d in others])))
        rows += _model_rows(fold, i, reference)
    return rows


def synthetic_cells(config: ExperimentConfig) -> list[Cell]:
    """Demonstrations of the simulated teacher for every letter and type."""
    from klfd.letters.mouse_teacher import demonstration_seed, demonstrations

    cells = []
    for letter in config.letters or LETTERS:
        for kind in INPUT_TYPES:
            demos = demonstrations(letter, kind, config.n_demos, config.seed, config.teacher)
            labels = [f"teacher seed {demonstration_seed(config.seed, letter, kind, i)}" for i in range(config.n_demos)]
            cells.append(Cell(letter, kind, demos, labels))
    return cells


def directory_cells(directory, config: ExperimentConfig) -> tuple[list[Cell], list[str]]:
    """Cells from collected demonstration files; problems name the files."""
    from klfd.letters.demo_files import read_directory

    found, problems = read_directory(directory)
    wanted = config.letters or LETTERS
    cells = [
        Cell(letter, kind, [demo for _, demo in found[letter, kind]], [path.name for path, _ in found[letter, kind]])
        for letter in LETTERS
        for kind in INPUT_TYPES
        if letter in wanted and (letter, kind) in found
    ]
    if not cells:
        problems.append(f"{directory}: no usable demonstrations of {', '.join(wanted)}")
    return cells, problems


def lasa_cells(config: ExperimentConfig) -> list[Cell]:
    """LASA shapes as trajectory-demonstration cells."""
    from klfd.letters.lasa import LASA_SHAPES, load_shape

    letters = config.letters or tuple(LASA_SHAPES)
    return [Cell(letter, "TD", load_shape(letter), [f"LASA {LASA_SHAPES[letter]} #{i}" for i in range(7)])
            for letter in letters]


def run_experiment(source: str = "synthetic", config: ExperimentConfig | None = None,
                   progress=None) -> ExperimentResult:
    """Run the experiment on ``source``: ``"synthetic"``, ``"lasa"`` or a
    directory of collected demonstrations.

    ``progress``, if given, is called with one line per learned cell. A cell
    that cannot be learned (collected data) is reported in ``messages`` and
    its demonstrations are still scored.
    """
    import pandas as pd
    from threadpoolctl import threadpool_limits

    config = config or ExperimentConfig()
    say = progress or (lambda line: None)
    clock = time.perf_counter()
    messages: list[str] = []
    if source == "synthetic":
        cells, scoring = synthetic_cells(config), "template"
    elif source == "lasa":
        cells, scoring = lasa_cells(config), "leave-one-out"
    else:
        cells, messages = directory_cells(Path(source), config)
        scoring = "template"
    seconds = {"demonstrations": time.perf_counter() - clock}
    clock = time.perf_counter()
    rows: list[dict] = []
    with threadpool_limits(1):  # small linear algebra: threads only contend
        for cell in cells:
            try:
                learn_cell(cell, config)
                if scoring == "leave-one-out":
                    rows += score_leave_one_out(cell, config)
            except ValueError as error:
                messages.append(f"{cell.letter} {cell.input}: could not learn from {len(cell.demos)} demonstration(s): "
                                f"{error}")
            if scoring == "template":
                rows += score_against_template(cell)
            say(f"{cell.letter} {cell.input}: {len(cell.demos)} demonstrations learned")
    seconds["learning and scoring"] = time.perf_counter() - clock
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    table["demo"] = table["demo"].astype("Int64")
    return ExperimentResult(str(source), scoring, table, cells, messages, config, seconds)
