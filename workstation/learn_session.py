"""``klfd learn DIR``: learn both skills of a recorded session and log every
stage (paper §4, §5.2.2, §6).

::

    DIR/demos/NNN.mcap ──read_session──► usable demonstrations (object frame)
        ──klfd.learn_stages, the settings' learner (default "aligned": joint keyframes after a dense alignment)──► SPD
        ──klfd.learn_stages, learner "paper" (§4.1 conversion, §4.2 alignment + clusters, §4.3)──► SPD (paper)
        ──klfd.GMMGMR (trajectory demonstrations only)──► GMM+GMR
        ──klfd.learn_task_stages (a skill of several objects: frames base, bowl, cup)──► TP-SPD
        ──klfd.gmm_gmr.task_gmm_gmr.TaskGMMGMR (several objects, the same demonstrations and frames)──► TP-GMM+GMR
        ──► DIR/model/klfd.spd.json, DIR/model/klfd_paper.spd.json, DIR/model/gmm_gmr.json,
            DIR/model/klfd.task_spd.json, DIR/model/klfd_cup.spd.json, DIR/model/gmm_gmr.task.json
            (several objects only),
            DIR/learn.rrd (+ learn.rbl, learn.<view>.rbl)

Reading (``recorder.files.session_reader.read_session``): complete demonstrations,
and recovered or interrupted ones only where the manifest marks them usable;
a missing, truncated or corrupt file is skipped with a warning naming it.
Fewer than two usable demonstrations is an error. A LeRobot v3 dataset
(``klfd learn DATASET --out DIR``) is read by ``recorder.datasets.lerobot_reader``
into the same demonstrations (:func:`read_dataset_usable`); the results go to DIR.

Preprocessing (§5.2.2): the reader gives the tool pose in the goal object's
frame; ``klfd.learn_stages`` applies the Gaussian filter (``cutoff_hz``, 2 Hz)
and quaternion sign continuity.

Learning parameters: ``LearnSettings.learning``, by default the robot
preset (``workstation.presets.ROBOT``, whose docstring gives the choices:
state ``[px, py, pz, qx, qy, qz, qw]``, the aligned learner with threshold
1.25 mm, quaternion weight 0.1, keyframe speed 0.1 m/s). The paper's chain
is always learned beside it (``workstation.presets.paper_variant``,
the threshold of ``ROBOT_PAPER``, 2.5 mm) into ``model/klfd_paper.spd.json``, evaluated as
``klfd_paper``; when the settings' learner is the paper's, both files hold
the same model.

The outputs (``recorder.files.result_names.LEARN_OUTPUTS``) are written
whole into a staging folder first and swapped in only once all are
complete; the earlier ones (models,
``learn.rrd`` and its blueprints) then move together into ``DIR/earlier/N/``
(``recorder.files.earlier_results``), so a failed run (a full disk, an
error, Ctrl-C) leaves the current models where they were. One ``klfd learn``
or ``klfd evaluate`` per session directory at a time
(``recorder.files.results_lock``); ``model/`` may not be a symbolic link out
of the session.

A session of several objects (``scoop_pour``: every file records the
``object_frames`` fact) also gets the task-parameterised SPD
(``docs/task-parameters.md``): the tool poses in the robot base frame, the
frames ``base``, ``bowl`` and ``cup`` from each recording's object poses,
the settings' learning configuration; ``model/klfd.task_spd.json``
(``klfd.task_spd`` JSON, versioned, no pickle). Beside it, for the same
comparison on the same data (``recorder.files.result_names.PLACEMENT_MODEL_FILES``):
``model/klfd_cup.spd.json``, the one-frame KLfD in the cup's frame (the
task-parameterised model's cup statistics: what its learner gives with the
cup as the only frame; a plain ``klfd.spd`` file, metadata ``frame: cup``),
and ``model/gmm_gmr.task.json``, TP-GMM + GMR fitted on the TP-SPD's
preprocessed base-frame demonstrations and the same frames (K by BIC among
5, 10, 15, 20, seed ``gmm_seed``). The one-frame models above are learned
as for any session, in the goal object's (the bowl's) frame; one-object
sessions are learned exactly as before.

GMM+GMR is fitted on the trajectory demonstrations (TD) as used by KLfD
(same filter), when there are at least two; a keyframe-only or mostly
keyframe session skips it and says why (§6 compares on trajectories only).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.errors import UserError
from klfd.learning import LearningConfig
from recorder.files.earlier_results import describe_kept, staged_results
from recorder.files.result_names import LEARN_OUTPUTS, MODEL_FILES, PLACEMENT_MODEL_FILES
from recorder.files.results_lock import results_lock
from recorder.files.session_directory import refuse_links_out
from workstation.presets import ROBOT

ONE_FRAME_TASK_FRAME = "cup"
"""The object frame of ``klfd_cup``, the one-frame KLfD saved from the
task-parameterised model (the bowl's one-frame model is ``klfd`` itself)."""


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
    task_stages: object = None                         # klfd.task_learning.TaskLearningStages (several objects)
    task_gmm: object = None                            # klfd.gmm_gmr.task_gmm_gmr.TaskGMMGMR (several objects)

    def summary_lines(self) -> list[str]:
        """The short printed summary."""
        stages = self.stages
        lines = [f"demonstrations used: {len(self.used)} "
                 f"({', '.join(f'{r.path.name} {r.demonstration.kind}' for r in self.used)})"]
        if self.skipped:
            lines.append(f"skipped: {len(self.skipped)} file(s)")
        lines.append("keyframes per demonstration: " + ", ".join(str(s.n_keyframes) for s in stages.keyframe_sequences))
        spd = stages.spd
        learner = stages.learner if stages.learner == stages.config.learner else (
            f"{stages.config.learner} preset, the paper's chain on keyframe-only input")
        lines.append(f"SPD ({learner}): {spd.means.shape[0]} clusters, reproduction {float(spd.durations.sum()):.2f} s")
        if self.paper_stages is not None and self.paper_stages is not stages:
            paper = self.paper_stages.spd
            lines.append(f"SPD (paper): {paper.means.shape[0]} clusters, reproduction "
                         f"{float(paper.durations.sum()):.2f} s")
        if self.task_stages is not None:
            model = self.task_stages.model
            lines.append(f"TP-SPD (frames {', '.join(model.frame_names)}; tool poses in the base frame): "
                         f"{model.frame_model(model.frame_names[0]).means.shape[0]} clusters; "
                         f"one-frame KLfD in the {ONE_FRAME_TASK_FRAME}'s frame from its statistics there")
        if self.task_gmm is not None:
            lines.append(f"TP-GMM+GMR (frames {', '.join(self.task_gmm.frame_names)}): "
                         f"{self.task_gmm.n_components} components by BIC")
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


def check_session_directory(directory: Path) -> None:
    """Raise UserError naming ``directory`` unless it is a recorded session's folder."""
    if not directory.is_dir():
        what = "a file" if directory.exists() else "not found"
        raise UserError(f"{directory}: not a directory ({what}); expected a session directory "
                        "(with demos/ and manifest.json)")
    if not (directory / "demos").is_dir() and not (directory / "manifest.json").is_file():
        raise UserError(f"{directory}: no demos/ folder or manifest.json; not a recorded session")


def read_usable(directory: Path, minimum: int = 2):
    """Usable demonstrations of a session and the warnings about skipped
    files; fewer than ``minimum`` is an error (learning needs two)."""
    from recorder.files.session_reader import read_session

    check_session_directory(directory)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        recorded = read_session(directory)
    return _at_least(directory, recorded, [str(w.message) for w in caught], minimum)


def _at_least(source: Path, recorded, skipped: list[str], minimum: int = 2):
    recorded = sorted(recorded, key=lambda r: r.index)
    if len(recorded) < minimum:
        detail = f"; skipped: {'; '.join(skipped)}" if skipped else ""
        needed = {1: "at least one is needed",
                  2: "at least two are needed"}.get(minimum, f"at least {minimum} are needed")
        raise UserError(f"{source}: {len(recorded)} usable demonstration(s), {needed}{detail}")
    return recorded, skipped


def read_dataset_usable(dataset: Path, pose_column: str, pose_start: int = 0, object_column: str | None = None):
    """The episodes of a LeRobot v3 dataset as demonstrations
    (``recorder.datasets.lerobot_reader``) and the warnings about skipped ones."""
    from recorder.datasets.lerobot_reader import read_lerobot

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            recorded = read_lerobot(dataset, pose_column, pose_start, object_column)
        except ValueError as error:
            raise UserError(str(error)) from None
    return _at_least(dataset, recorded, [str(w.message) for w in caught])


def task_frames_of(used, learning: LearningConfig):
    """(demonstrations in the robot base frame, one dict of frame poses per
    demonstration) for the task-parameterised SPD (``klfd.task_learning``) of
    a skill of several objects, or None for a one-object session.

    The frames are ``base`` (the identity) and each object's, from the
    ``object_frames`` fact of its recording (``TeachingWorld.object_frames``:
    fixed during a demonstration); the tool poses are the recorded
    object-frame demonstration mapped to the base with the file's own
    ``object_frame`` (exactly ``/tool_pose/base``'s samples up to rounding,
    ``recorder.files.demo_file_checks.check_tool_frames``)."""
    from klfd.frames import demonstration_in_base

    frames = [getattr(recorded, "object_frames", None) for recorded in used]  # a dataset's have none
    if not all(frames):
        if any(frames):
            names = [r.path.name for r, f in zip(used, frames) if not f]
            raise UserError(f"{used[0].path.parent}: {', '.join(names)} record no object_frames; a session of "
                            "several objects needs each object's pose in every file")
        return None
    names = sorted(frames[0])
    for recorded, poses in zip(used, frames):
        if sorted(poses) != names:
            raise UserError(f"{recorded.path}: metadata object_frames names {sorted(poses)}, the session's first "
                            f"file {names}")
    identity = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    demonstrations = [demonstration_in_base(r.demonstration, r.object_frame, learning.quaternion_start) for r in used]
    return demonstrations, [{"base": identity, **poses} for poses in frames]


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


def one_frame_model(model, frame: str):
    """The one-frame KLfD in ``frame`` (a ``klfd.SPD``, metadata ``frame``)
    of a task-parameterised SPD: its statistics in that frame, which are
    exactly what ``klfd.learn_task_stages`` learns with ``frame`` as the only
    frame (the chain runs in the base frame either way)."""
    import dataclasses

    spd = model.frame_model(frame)
    return dataclasses.replace(spd, metadata={**spd.metadata, "frame": frame})


def fit_task_baseline(task_stages, frames, settings: LearnSettings):
    """TP-GMM + GMR (``klfd.gmm_gmr.task_gmm_gmr``) on the task-parameterised
    SPD's preprocessed base-frame demonstrations (``task_stages.stages``:
    filtered, quaternion signs continuous) and ``frames`` (one dict of fixed
    frame poses per demonstration); K by BIC among the default candidates."""
    from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR

    return TaskGMMGMR(seed=settings.gmm_seed, quaternion_start=settings.learning.quaternion_start).fit(
        task_stages.stages.demonstrations, frames)


def learn_session(directory, settings: LearnSettings | None = None, recording=None, read=None) -> LearnResult:
    """Learn SPD and GMM+GMR from the session in ``directory`` and write the
    models and the learning recording (module docstring); ``read``: a
    function returning (used, skipped) read elsewhere (a dataset's,
    :func:`read_dataset_usable`) instead of ``directory``'s recordings, the
    results still go to ``directory``. The recording is
    written by a second process (``workstation.learning_recording_process``), so
    importing rerun and logging overlap reading and learning; ``recording``
    is one already started (``klfd learn`` starts it before its imports),
    else one is started here (and one not needed is stopped)."""
    settings = settings or LearnSettings()
    if not settings.write_recording and recording is not None:
        recording.cancel()
        recording = None
    if settings.write_recording and recording is None:
        from workstation.learning_recording_process import RecordingProcess

        recording = RecordingProcess()
    directory = Path(directory)
    try:
        if read is None:
            check_session_directory(directory)
        else:  # a dataset: read it first, so a bad one leaves no results directory
            read = _read_once(read)
        with results_lock(directory, "klfd learn"):
            with staged_results(directory, "learn", LEARN_OUTPUTS) as staging:
                result = _learn(directory, settings, recording, staging, read)
            result.kept = staging.kept
            return result
    except BaseException:
        if recording is not None:
            recording.cancel()
        raise


def _read_once(read):
    """``read`` called now (it may raise), as a function returning its result."""
    done = read()
    return lambda: done


def _learn(directory: Path, settings: LearnSettings, recording, staging, read=None) -> LearnResult:
    from threadpoolctl import threadpool_limits

    from klfd import learn_stages
    from workstation.learning_recording_process import (
        PAPER_PREFIX,
        LearnedStages,
        RecordingEnd,
        RecordingStart,
        robot_of,
    )
    from workstation.presets import paper_variant

    result = LearnResult(directory=directory)
    clock = time.perf_counter()
    result.used, result.skipped = read_usable(directory) if read is None else read()
    result.seconds["read"] = time.perf_counter() - clock
    paper_separate = settings.learning.learner != "paper"
    if recording is not None:
        recording.send(RecordingStart(directory=str(staging.path.resolve()), used=[r.path.name for r in result.used],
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
        task_inputs = task_frames_of(result.used, settings.learning)
        if task_inputs is not None:
            from klfd.task_learning import learn_task_stages

            clock = time.perf_counter()
            result.task_stages = learn_task_stages(*task_inputs, settings.learning)
            result.seconds["TP-KLfD"] = time.perf_counter() - clock
            clock = time.perf_counter()
            result.task_gmm = fit_task_baseline(result.task_stages, task_inputs[1], settings)
            result.seconds["TP-GMM+GMR"] = time.perf_counter() - clock

    refuse_links_out(directory, "model")
    staged = [result.stages.spd.save(staging.path / MODEL_FILES["klfd"]),
              result.paper_stages.spd.save(staging.path / MODEL_FILES["klfd_paper"])]
    if result.gmm is not None:
        staged.append(result.gmm.save(staging.path / MODEL_FILES["gmm_gmr"]))
    if result.task_stages is not None:
        model = result.task_stages.model
        staged.append(model.save(staging.path / PLACEMENT_MODEL_FILES["klfd_task"]))
        staged.append(one_frame_model(model, ONE_FRAME_TASK_FRAME).save(staging.path
                                                                        / PLACEMENT_MODEL_FILES["klfd_cup"]))
    if result.task_gmm is not None:
        staged.append(result.task_gmm.save(staging.path / PLACEMENT_MODEL_FILES["gmm_task"]))
    if recording is not None:
        clock = time.perf_counter()
        recording.send(RecordingEnd(gmm=result.gmm, gmm_skipped=result.gmm_skipped, notes=list(result.notes)))
        staged += recording.result(staging.path)
        result.seconds["recording"] = time.perf_counter() - clock  # what did not overlap learning
    result.written = [staging.final(path) for path in staged]
    return result
