"""Relearning the session's skill in the background after every
demonstration, from the demonstrations in memory (paper §4; no file is
read again).

Incremental, and exactly what ``klfd learn`` would learn from the same
demonstrations: preprocessing (quaternion hemisphere of the first
demonstration, 2 Hz filter) depends on one demonstration alone, so it is
done once, when its demonstration arrives
(``klfd.preprocessing.prepare_demonstration``), and so is the paper chain's
per-demonstration §4.1 conversion (``klfd.learning.convert_demonstration``)
when the preset's learner is ``paper``; keyframes chosen jointly (the
aligned learner), alignment, clustering and statistics (§4.2, §4.3) run over
all of them (``klfd.learning.learn_from_prepared``); each demonstration's own part
of the dense alignment (thinning, features, DTW costs between pairs) is kept
too (``klfd.aligned_learning.AlignmentInputs``). GMM+GMR (§6's baseline) is
fitted after the SPD is published, when there are two trajectory
demonstrations, in a separate lower-priority process
(``workstation.station.baseline_fitter``): a newer demonstration cancels a
fit still running.

A skill of several objects (``scoop_pour``) also gets the task-parameterised
SPD after every demonstration, as ``klfd learn`` learns it
(``klfd.task_learning.learn_task_stages`` on the inputs
``workstation.learn_session.task_frames_of`` prepares from the demonstrations
with their objects' frames: tool poses in the base frame, frames ``base``,
``bowl``, ``cup``), its chain over the base-frame demonstrations kept
incremental as the one-frame chain is (its own :class:`IncrementalLearner`,
``learn_task_stages(..., stages=...)``), and the one-frame KLfD in the cup's
frame from its statistics (``learn_session.one_frame_model``).

Models go to ``DIR/model/klfd.spd.json``, ``DIR/model/gmm_gmr.json`` and, for
several objects, ``DIR/model/klfd.task_spd.json`` and
``DIR/model/klfd_cup.spd.json`` (written to a temporary name and renamed,
``klfd.atomic_files``). Learning
parameters: the robot preset (``workstation.presets.ROBOT`` through
``workstation.learn_session.LearnSettings``), the same as ``klfd learn``.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.aligned_learning import AlignmentInputs
from klfd.learning import convert_demonstration, learn_from_prepared
from klfd.preprocessing import prepare_demonstration, quaternion_reference


@dataclass
class LearnedSkill:
    """One relearning's outcome.

    ``spd``: ``klfd.SPD``; ``reproduction`` (m, 7) object frame poses of
    ``spd.reproduce()`` with times ``reproduction_t`` (m,) s; ``gmm`` and
    ``gmm_reproduction`` likewise (None without two trajectory
    demonstrations, ``gmm_skipped`` says why); ``task_model``: the
    task-parameterised SPD (``klfd.task_spd.TaskParameterisedSPD``) of a
    skill of several objects, else None; ``seconds``: wall seconds of
    "klfd" (conversion of the new demonstration plus the §4.2/§4.3 stages),
    "klfd_task" (the task-parameterised SPD from its inputs to its model) and
    "gmm_gmr"; ``cpu_seconds``: the learning thread's CPU seconds
    (``time.thread_time``) of "klfd" and "klfd_task", which the simulation's
    thread and other processes do not inflate; ``files``: the model files
    written."""

    demonstrations: int
    keyframes: list[int]
    clusters: int
    spd: object
    reproduction_t: np.ndarray
    reproduction: np.ndarray
    gmm: object = None
    gmm_reproduction: np.ndarray | None = None
    gmm_skipped: str | None = None
    task_model: object = None
    seconds: dict = field(default_factory=dict)
    cpu_seconds: dict = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    def summary(self) -> dict:
        """What the page shows."""
        return {"demonstrations": self.demonstrations, "keyframes": self.keyframes, "clusters": self.clusters,
                "reproduction_s": float(self.reproduction_t[-1]) if len(self.reproduction_t) else 0.0,
                "gmm_gmr": self.gmm is not None, "gmm_skipped": self.gmm_skipped,
                "task_frames": None if self.task_model is None else list(self.task_model.frame_names),
                "milliseconds": {k: round(1000 * v, 1) for k, v in self.seconds.items()},
                "cpu_milliseconds": {k: round(1000 * v, 1) for k, v in self.cpu_seconds.items()},
                "files": [str(p) for p in self.files]}


class IncrementalLearner:
    """The demonstrations converted so far and the SPD over all of them.

    ``config``: ``klfd.LearningConfig`` (robot states, quaternion at column 3)."""

    def __init__(self, config) -> None:
        self.config = config
        self.demos: list = []
        self.prepared: list = []
        self.converted: list = []
        self._reference = None
        self.alignment_inputs = AlignmentInputs()

    def add(self, demonstration) -> None:
        """Prepare one more ``klfd.Demonstration`` (and convert it, for the paper's chain)."""
        config = self.config
        if self._reference is None and config.quaternion_start is not None:
            self._reference = quaternion_reference(demonstration, config.quaternion_start)
        prepared = prepare_demonstration(demonstration, config.cutoff_hz, config.quaternion_start, self._reference)
        if config.learner == "paper":  # only the paper's chain converts each demonstration alone (§4.1)
            self.converted.append(convert_demonstration(prepared, config))
        self.prepared.append(prepared)
        self.demos.append(demonstration)

    def copy(self) -> IncrementalLearner:
        """Another learner holding the same demonstrations (shared, unchanged arrays)."""
        other = IncrementalLearner(self.config)
        other.demos, other.prepared, other.converted = list(self.demos), list(self.prepared), list(self.converted)
        other._reference = self._reference
        other.alignment_inputs = self.alignment_inputs  # keyed by demonstration: shared safely
        return other

    def stages(self):
        """``klfd.LearningStages`` over every demonstration added."""
        converted = self.converted if self.config.learner == "paper" else None
        return learn_from_prepared(self.demos, self.prepared, self.config, converted=converted,
                                   alignment_inputs=self.alignment_inputs)


def warm_up(config) -> None:
    """Learn once from two made-up demonstrations so the compiled parts
    (numba's DTW) are ready before the first real one arrives."""
    from klfd.demonstration import Demonstration

    t = np.linspace(0.0, 1.0, 60)
    d = config.quaternion_start
    width = 3 if d is None else d + 4
    learner = IncrementalLearner(config)
    for offset in (0.0, 0.01):
        x = np.zeros((t.size, width))
        x[:, 0] = t + offset
        if d is not None:
            x[:, d + 3] = 1.0
        learner.add(Demonstration(t, x))
    learner.stages().spd.reproduce()


class LiveLearner:
    """Background relearning: :meth:`submit` a ``LiveDemonstration``; each
    result goes to ``on_result(LearnedSkill)`` (first without GMM+GMR, then
    again with it when one is fitted), each failure to ``on_error(message)``."""

    def __init__(self, model_dir, on_result=None, on_error=None, settings=None) -> None:
        from workstation.learn_session import LearnSettings
        from workstation.station.baseline_fitter import BaselineFitter

        self.settings = settings or LearnSettings(write_recording=False)
        self.learner = IncrementalLearner(self.settings.learning)
        self.model_dir = Path(model_dir)
        self.on_result = on_result or (lambda result: None)
        self.on_error = on_error or (lambda message: None)
        self.latest: LearnedSkill | None = None
        self.placed: list = []  # the demonstrations with their objects' frames (several objects only)
        self.task_learner = IncrementalLearner(self.settings.learning)  # their chain, in the base frame
        self.fitter = BaselineFitter(self._on_baseline, self._on_baseline_failed)
        self._queue: queue.Queue = queue.Queue()
        self._idle = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="klfd-station-learn", daemon=True)
        self._thread.start()
        self._queue.put("ready")

    def submit(self, live) -> None:
        self._idle.clear()
        self._queue.put(live)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until everything submitted is learned, GMM+GMR included; True if it was."""
        deadline = None if timeout is None else time.monotonic() + timeout
        if not self._idle.wait(timeout):
            return False
        return self.fitter.wait_idle(None if deadline is None else max(0.0, deadline - time.monotonic()))

    def baseline_status(self) -> dict:
        """What the GMM+GMR fit is doing (``BaselineFitter.status``)."""
        return self.fitter.status()

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join(timeout=10)
        self.fitter.close()

    def _loop(self) -> None:
        warm_up(self.learner.config)
        while True:
            live = self._queue.get()
            if live is None:
                return
            if live == "ready":  # warmed up
                if self._queue.empty():
                    self._idle.set()
                continue
            try:
                self.relearn(live.demonstration, live if live.object_frames is not None else None)
            except Exception as error:  # noqa: BLE001 - the station keeps teaching
                traceback.print_exc(file=sys.stderr)
                self.on_error(f"relearning after demonstration {live.index} failed: {type(error).__name__}: {error}")
            finally:
                if self._queue.empty():
                    self._idle.set()

    def relearn(self, demonstration, placed=None) -> LearnedSkill:
        """Add ``demonstration`` (``klfd.Demonstration``, object frame) and
        learn again (called on the learning thread); GMM+GMR goes to the
        background process. ``placed``: the same demonstration with its
        objects' frames (a ``LiveDemonstration`` of a world of several
        objects: ``demonstration``, ``object_frame``, ``object_frames``,
        ``path``), for the task-parameterised SPD (module docstring)."""
        from workstation.learn_session import baseline_plan

        started, cpu = time.perf_counter(), time.thread_time()
        self.learner.add(demonstration)
        stages = self.learner.stages()
        trajectory = stages.spd.reproduce()
        seconds = {"klfd": time.perf_counter() - started}
        cpu_seconds = {"klfd": time.thread_time() - cpu}
        task_model = None
        if placed is not None:
            started, cpu = time.perf_counter(), time.thread_time()
            task_model = self._task_model(placed)
            seconds["klfd_task"] = time.perf_counter() - started
            cpu_seconds["klfd_task"] = time.thread_time() - cpu
        self.model_dir.mkdir(parents=True, exist_ok=True)
        files = [stages.spd.save(self.model_dir / "klfd.spd.json")]
        if task_model is not None:
            files += self._save_task_model(task_model)
        result = LearnedSkill(
            demonstrations=len(self.learner.demos), keyframes=[s.n_keyframes for s in stages.keyframe_sequences],
            clusters=int(stages.spd.n_clusters), spd=stages.spd, reproduction_t=np.asarray(trajectory.t),
            reproduction=np.asarray(trajectory.x), task_model=task_model, seconds=seconds, cpu_seconds=cpu_seconds,
            files=files,
        )
        model, trajectories = baseline_plan(stages, self.settings)
        if model is None:
            result.gmm_skipped = trajectories
            self.fitter.skip(trajectories)
        self.latest = result
        self.on_result(result)
        if model is not None:
            self.fitter.submit(result.demonstrations, model, trajectories, self.model_dir / "gmm_gmr.json")
        return result

    def _task_model(self, placed):
        """Add ``placed`` to :attr:`placed`; the task-parameterised SPD of
        them all (``klfd.task_spd.TaskParameterisedSPD``), as ``klfd learn``
        learns it, the base-frame chain relearned incrementally."""
        from klfd.task_learning import learn_task_stages
        from workstation.learn_session import task_frames_of

        config = self.settings.learning
        demos, frames = task_frames_of([*self.placed, placed], config)
        self.task_learner.add(demos[-1])
        self.placed.append(placed)
        return learn_task_stages(demos, frames, config, stages=self.task_learner.stages()).model

    def _save_task_model(self, model) -> list[Path]:
        """Write ``model`` and its one-frame KLfD in the cup's frame where ``klfd learn`` writes them."""
        from recorder.files.result_names import PLACEMENT_MODEL_FILES
        from workstation.learn_session import ONE_FRAME_TASK_FRAME, one_frame_model

        directory = self.model_dir.parent
        return [model.save(directory / PLACEMENT_MODEL_FILES["klfd_task"]),
                one_frame_model(model, ONE_FRAME_TASK_FRAME).save(directory / PLACEMENT_MODEL_FILES["klfd_cup"])]

    def _on_baseline(self, generation: int, model, reproduction, seconds: float) -> None:
        result = self.latest
        if result is None or result.demonstrations != generation:
            return  # a newer demonstration's relearning is under way
        result.gmm, result.gmm_reproduction = model, reproduction
        result.seconds["gmm_gmr"] = seconds
        result.files.append(self.model_dir / "gmm_gmr.json")
        self.on_result(result)

    def _on_baseline_failed(self, generation: int, message: str) -> None:
        self.on_error(f"after demonstration {generation}: {message}")
