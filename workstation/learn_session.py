"""``klfd learn DIR``: learn both skills of a recorded session and log every
stage (paper §4, §5.2.2, §6).

::

    DIR/demos/NNN.mcap ──read_session──► usable demonstrations (object frame)
        ──klfd.learn_stages, the settings' learner (default "aligned": joint keyframes after a dense alignment)──► SPD
        ──klfd.learn_stages, learner "paper" (§4.1 conversion, §4.2 alignment + clusters, §4.3)──► SPD (paper)
        ──klfd.GMMGMR (trajectory demonstrations only)──► GMM+GMR
        ──► DIR/model/klfd.spd.json, DIR/model/klfd_paper.spd.json, DIR/model/gmm_gmr.json,
            DIR/learn.rrd (+ learn.rbl, learn.<view>.rbl)

Reading (``recorder.files.session_reader.read_session``): complete demonstrations,
and recovered or interrupted ones only where the manifest marks them usable;
a missing, truncated or corrupt file is skipped with a warning naming it.
Fewer than two usable demonstrations is an error.

Preprocessing (§5.2.2): the reader gives the tool pose in the goal object's
frame; ``klfd.learn_stages`` applies the Gaussian filter (``cutoff_hz``, 2 Hz)
and quaternion sign continuity.

Learning parameters: ``LearnSettings.learning``, by default the robot
preset (``workstation.presets.ROBOT``, whose docstring gives the choices:
state ``[px, py, pz, qx, qy, qz, qw]``, the aligned learner with threshold
1.25 mm, quaternion weight 0.1, keyframe speed 0.1 m/s). The paper's chain
is always learned beside it (``workstation.presets.paper_variant``,
threshold 5 mm) into ``model/klfd_paper.spd.json``, evaluated as
``klfd_paper``; when the settings' learner is the paper's, both files hold
the same model.

Earlier results (models, ``learn.rrd`` and its blueprints) are moved into
``DIR/earlier/N/`` before the new ones are written
(``recorder.files.earlier_results``), and ``model/`` may not be a symbolic link
out of the session.

GMM+GMR is fitted on the trajectory demonstrations (TD) as used by KLfD
(same filter), when there are at least two; a keyframe-only or mostly
keyframe session skips it and says why (§6 compares on trajectories only).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from klfd.errors import UserError
from klfd.learning import LearningConfig
from recorder.files.earlier_results import describe_kept, keep_earlier
from recorder.files.session_directory import refuse_links_out
from workstation.presets import ROBOT

LEARN_OUTPUTS = ("model/klfd.spd.json", "model/gmm_gmr.json", "learn.rrd", "learn.rbl", "learn.*.rbl")
"""Files ``klfd learn`` writes (relative to the session directory)."""


@dataclass(frozen=True)
class LearnSettings:
    """Parameters of ``klfd learn``: the learning configuration of the SPD
    (``learning``, the robot preset by default), the GMM+GMR baseline's
    largest number of components and its seed, and whether to write
    ``learn.rrd``; checked on creation."""

    learning: LearningConfig = ROBOT
    gmm_components: int = 10
    gmm_seed: int = 0
    write_recording: bool = True

    def __post_init__(self) -> None:
        count = self.gmm_components
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"LearnSettings.gmm_components: expected a positive integer, got {count!r}")


@dataclass
class LearnResult:
    """What ``learn_session`` did."""

    directory: Path
    used: list = field(default_factory=list)           # RecordedDemonstration, in learning order
    skipped: list[str] = field(default_factory=list)   # warning lines naming skipped files
    notes: list[str] = field(default_factory=list)     # other warnings
    stages: object = None
    paper_stages: object = None                        # the paper's chain (``stages`` too when learner is paper)
    gmm: object = None
    gmm_skipped: str | None = None
    written: list[Path] = field(default_factory=list)
    seconds: dict = field(default_factory=dict)
    kept: Path | None = None                           # DIR/earlier/N/ holding the results this run replaced

    def summary_lines(self) -> list[str]:
        """The short printed summary."""
        stages = self.stages
        lines = [f"demonstrations used: {len(self.used)} "
                 f"({', '.join(f'{r.path.name} {r.demonstration.kind}' for r in self.used)})"]
        if self.skipped:
            lines.append(f"skipped: {len(self.skipped)} file(s)")
        lines.append("keyframes per demonstration: " + ", ".join(str(s.n_keyframes) for s in stages.keyframe_sequences))
        spd = stages.spd
        lines.append(f"SPD ({stages.learner}): {spd.means.shape[0]} clusters, reproduction {float(spd.durations.sum()):.2f} s")
        if self.paper_stages is not None and self.paper_stages is not stages:
            paper = self.paper_stages.spd
            lines.append(f"SPD (paper): {paper.means.shape[0]} clusters, reproduction {float(paper.durations.sum()):.2f} s")
        if self.gmm is not None:
            lines.append(f"GMM+GMR: {len(self.gmm.priors)} components on {self.gmm.aligned_states.shape[0]} "
                         f"trajectory demonstrations")
        else:
            lines.append(f"GMM+GMR: skipped ({self.gmm_skipped})")
        lines.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items()))
        kept = describe_kept(self.directory, self.kept)
        if kept:
            lines.append(kept)
        lines.append("wrote " + ", ".join(str(p) for p in self.written))
        return lines


def read_usable(directory: Path):
    """Usable demonstrations of a session and the warnings about skipped files."""
    from recorder.files.session_reader import read_session

    if not directory.is_dir():
        raise UserError(f"{directory}: not a directory (expected a session directory with demos/)")
    if not (directory / "demos").is_dir() and not (directory / "manifest.json").is_file():
        raise UserError(f"{directory}: no demos/ folder or manifest.json; not a recorded session")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        recorded = read_session(directory)
    skipped = [str(w.message) for w in caught]
    recorded = sorted(recorded, key=lambda r: r.index)
    if len(recorded) < 2:
        detail = f"; skipped: {'; '.join(skipped)}" if skipped else ""
        raise UserError(f"{directory}: {len(recorded)} usable demonstration(s), at least two are needed{detail}")
    return recorded, skipped


def baseline_plan(stages, settings: LearnSettings):
    """(unfitted GMMGMR, its trajectory demonstrations) or (None, reason it
    is skipped): what :func:`fit_baseline` fits, for a fit elsewhere (the
    teaching station fits it in a separate process)."""
    from klfd import GMMGMR

    trajectories = [demo for demo in stages.demonstrations if demo.kind == "TD"]
    if len(trajectories) < 2:
        kinds = sorted({demo.kind for demo in stages.demonstrations})
        what = "a keyframe-only session" if kinds == ["KD"] else f"{len(trajectories)} trajectory demonstration(s)"
        return None, f"GMM+GMR needs at least two trajectory demonstrations; this is {what} ({'/'.join(kinds)})"
    samples = min(demo.n_samples for demo in trajectories)
    components = max(1, min(settings.gmm_components, samples // 2))
    return GMMGMR(n_components=components, seed=settings.gmm_seed,
                  quaternion_start=settings.learning.quaternion_start), trajectories


def fit_baseline(stages, settings: LearnSettings):
    """(GMMGMR or None, reason it was skipped or None)."""
    model, trajectories = baseline_plan(stages, settings)
    if model is None:
        return None, trajectories
    return model.fit(trajectories), None


def learn_session(directory, settings: LearnSettings | None = None, recording=None) -> LearnResult:
    """Learn SPD and GMM+GMR from the session in ``directory`` and write the
    models and the learning recording (module docstring). The recording is
    written by a second process (``workstation.learning_recording``), so
    importing rerun and logging overlap reading and learning; ``recording``
    is one already started (``klfd learn`` starts it before its imports),
    else one is started here (and one not needed is stopped)."""
    settings = settings or LearnSettings()
    if not settings.write_recording and recording is not None:
        recording.cancel()
        recording = None
    if settings.write_recording and recording is None:
        from workstation.learning_recording import RecordingProcess

        recording = RecordingProcess()
    try:
        return _learn(Path(directory), settings, recording)
    except BaseException:
        if recording is not None:
            recording.cancel()
            (Path(directory) / "learn.rrd.part").unlink(missing_ok=True)
        raise


def _learn(directory: Path, settings: LearnSettings, recording) -> LearnResult:
    from threadpoolctl import threadpool_limits

    from klfd import learn_stages
    from workstation.learning_recording import PAPER_PREFIX, LearnedStages, RecordingEnd, RecordingStart, robot_of
    from workstation.presets import paper_variant

    result = LearnResult(directory=directory)
    clock = time.perf_counter()
    result.used, result.skipped = read_usable(directory)
    result.seconds["read"] = time.perf_counter() - clock
    paper_separate = settings.learning.learner != "paper"
    if recording is not None:
        recording.send(RecordingStart(directory=str(directory.resolve()), used=[r.path.name for r in result.used],
                                      skipped=list(result.skipped), cutoff_hz=settings.learning.cutoff_hz,
                                      compare_paper=paper_separate, **robot_of(result.used[0])))

    demonstrations = [r.demonstration for r in result.used]
    with threadpool_limits(1):  # small linear algebra: threads only contend (docs/cold-start.md)
        clock = time.perf_counter()
        result.stages = learn_stages(demonstrations, settings.learning)
        result.seconds["KLfD"] = time.perf_counter() - clock
        if recording is not None:
            recording.send(LearnedStages("learn", result.stages))
        result.paper_stages = result.stages
        if paper_separate:
            clock = time.perf_counter()
            result.paper_stages = learn_stages(demonstrations, paper_variant(settings.learning, "robot"))
            result.seconds["KLfD paper"] = time.perf_counter() - clock
            if recording is not None:
                recording.send(LearnedStages(PAPER_PREFIX, result.paper_stages,
                                             notes=["the paper's chain, saved as model/klfd_paper.spd.json"]))
        clock = time.perf_counter()
        result.gmm, result.gmm_skipped = fit_baseline(result.stages, settings)
        result.seconds["GMM+GMR"] = time.perf_counter() - clock

    models = directory / "model"
    refuse_links_out(directory, "model")
    result.kept = keep_earlier(directory, LEARN_OUTPUTS)
    models.mkdir(exist_ok=True)
    result.written.append(result.stages.spd.save(models / "klfd.spd.json"))
    result.written.append(result.paper_stages.spd.save(models / "klfd_paper.spd.json"))
    if result.gmm is not None:
        result.written.append(result.gmm.save(models / "gmm_gmr.json"))
    if recording is not None:
        clock = time.perf_counter()
        recording.send(RecordingEnd(gmm=result.gmm, gmm_skipped=result.gmm_skipped, notes=list(result.notes)))
        result.written += recording.result(directory)
        result.seconds["recording"] = time.perf_counter() - clock  # what did not overlap learning
    return result
