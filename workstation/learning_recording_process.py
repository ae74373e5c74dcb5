"""``DIR/learn.rrd`` and its blueprints, written by a second process while
``klfd learn`` reads and learns (``docs/cold-start.md``).

Importing rerun and logging every stage cost a first ``klfd learn`` about as
much as reading and learning; both are single-threaded and the machine has
at least two cores. So :class:`RecordingProcess` starts
``python -m workstation.learning_recording_process`` first (``klfd learn`` before
its own imports); the child imports rerun while the parent reads and learns,
and logs each result as it comes. Messages, pickled on the child's stdin (by
a thread of the parent, which so never waits for the child to read):

1. :class:`RecordingStart` once the files are read (the robot and its
   motion, the names of the demonstrations): the child saves the default
   blueprint and logs the robot;
2. :class:`LearnedStages` of the learner, then of the paper's chain when it
   is a different one: their demonstrations, conversion, alignment,
   clusters and reproduction, while the parent fits the baseline;
3. :class:`RecordingEnd` once the models are written: the GMM+GMR
   baseline and the decision log; the child completes ``learn.rrd``, writes
   the blueprints and answers with one JSON line ``{"written": [names]}`` on
   its stdout, or exits non-zero with the reason on its stderr.

pyarrow imports pandas (half a CPU second) the first time it converts a
Python list, only to ask whether it is a pandas object; nothing here logs
pandas objects, so the child makes pandas unimportable (pyarrow then skips
the check).

The contents are those of the in-process recording (the same
``viewer_blueprints.learning_recording`` functions), in another order;
:func:`write_recording` writes it in one process.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

PAPER_PREFIX = "learn_paper"
"""Entity prefix of the paper chain's stages in ``learn.rrd`` (when it is not the learner under ``learn``)."""


@dataclass
class RecordingStart:
    """What the recording needs from the session files (sent once they are read).

    Attributes
    ----------
    directory : str, the session directory, absolute (``learn.rrd`` goes there; the child runs elsewhere).
    used, skipped : names of the demonstration files learned from, warning lines about the others.
    cutoff_hz : the Gaussian filter's cut-off (for the notes).
    compare_paper : whether the paper's chain is logged beside the learner (under :data:`PAPER_PREFIX`).
    urdf : bytes of the first demonstration's URDF attachment, or None (no robot shown).
    times : (n,) seconds; joint_positions : (n, joints) radians, replayed on ``time``.
    object_frame : (position (3,), quaternion xyzw (4,)) or None.
    """

    directory: str
    used: list[str]
    skipped: list[str] = field(default_factory=list)
    cutoff_hz: float = 2.0
    compare_paper: bool = True
    urdf: bytes | None = None
    times: object = None
    joint_positions: object = None
    object_frame: tuple | None = None


@dataclass
class LearnedStages:
    """One learning's ``klfd.LearningStages`` (sent as soon as it is learned),
    logged under ``prefix``; ``notes``: its decision lines when nothing more
    comes for it (the paper's chain), None for the learner, whose decisions
    wait for the baseline."""

    prefix: str
    stages: object
    notes: list[str] | None = None


@dataclass
class RecordingEnd:
    """The GMM+GMR baseline of the learner (or why it was skipped) and further
    warning lines (sent once the models are written)."""

    gmm: object = None
    gmm_skipped: str | None = None
    notes: list[str] = field(default_factory=list)


class RecordingFailed(OSError):
    """The recording process exited without writing the recording (the
    command line prints it as one line; the run's new models are not swapped
    in, ``recorder.files.earlier_results``)."""


class RecordingProcess:
    """The parent's side: start the child, send it the two messages, wait for
    the files (module docstring)."""

    def __init__(self) -> None:
        code_root = str(Path(__file__).resolve().parents[1])  # the child runs this very code
        path = os.environ.get("PYTHONPATH")
        env = {**os.environ, "PYTHONPATH": code_root + (os.pathsep + path if path else "")}
        self._process = subprocess.Popen([sys.executable, "-m", "workstation.learning_recording_process"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         env=env, cwd=tempfile.gettempdir())  # a checkout in the cwd is not imported
        self._writers: list[threading.Thread] = []

    def send(self, message) -> None:
        """Pickle ``message`` now and write it to the child from a thread."""
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        previous = self._writers[-1] if self._writers else None

        def write() -> None:
            if previous is not None:
                previous.join()
            try:
                self._process.stdin.write(data)
                self._process.stdin.flush()
            except (BrokenPipeError, ValueError, OSError):
                pass  # the child ended early; result() reports why

        writer = threading.Thread(target=write, name="learning-recording-writer", daemon=True)
        writer.start()
        self._writers.append(writer)

    def result(self, directory) -> list[Path]:
        """Wait for the child; the files it wrote into the session ``directory``
        (as the parent names it). Raises RecordingFailed with the child's last
        error line."""
        for writer in self._writers:
            writer.join()
        out, err = self._process.communicate()
        lines = err.decode("utf-8", "replace").strip().splitlines()
        if self._process.returncode != 0:
            raise RecordingFailed("learn.rrd not written: "
                                  f"{lines[-1] if lines else f'exit code {self._process.returncode}'}")
        for line in lines:  # the child's warnings, as they would have appeared in process
            print(line, file=sys.stderr)
        return [Path(directory) / name for name in json.loads(out.decode("utf-8").strip().splitlines()[-1])["written"]]

    def cancel(self) -> None:
        """Stop the child (learning failed) and remove its unfinished file."""
        if self._process.poll() is None:
            self._process.kill()
        self._process.wait()
        for stream in (self._process.stdin, self._process.stdout, self._process.stderr):
            try:
                stream.close()
            except OSError:
                pass


def robot_of(recorded) -> dict:
    """The :class:`RecordingStart` robot fields of a ``RecordedDemonstration``
    (no robot when its file has no URDF or no joint positions)."""
    from recorder.files.record_names import URDF_ATTACHMENT

    urdf = recorded.attachments.get(URDF_ATTACHMENT)
    if urdf is None or recorded.joint_positions.size == 0:
        return {}
    return {"urdf": bytes(urdf), "times": recorded.times, "joint_positions": recorded.joint_positions,
            "object_frame": recorded.object_frame}


class LearningRecordingWriter:
    """The child's side: the recording of one ``klfd learn``, begun from a
    :class:`RecordingStart` and completed by :meth:`finish`."""

    def __init__(self, start: RecordingStart) -> None:
        from viewer_blueprints.learning_layout import dimension_names
        from viewer_blueprints.learning_recording import RobotContext, log_robot
        from viewer_blueprints.learning_views import learning_blueprints
        from viewer_blueprints.recording_files import new_recording, partial_path, session_application_id
        from viewer_blueprints.robot_model import RobotModel

        self.start = start
        self.learner = None  # (stages, info) of the learner, logged until its baseline comes
        self.path = Path(start.directory) / "learn.rrd"
        self.temporary = partial_path(self.path)
        robot = None
        if start.urdf is not None:
            with tempfile.NamedTemporaryFile("wb", suffix=".urdf", delete=False) as handle:
                handle.write(start.urdf)
            robot = RobotContext(handle.name, start.times, start.joint_positions, start.object_frame)
        try:
            robot_name = RobotModel(robot.urdf_path).name if robot is not None else None
            compared = {"Clusters (paper)": PAPER_PREFIX} if start.compare_paper else None
            self.default, self.views = learning_blueprints("learn", dimension_names(7, 3), robot_name,
                                                           compared=compared)
            self.app_id = session_application_id("learn", start.directory)
            self.rec = new_recording("learn", app_id=self.app_id)
            self.rec.save(str(self.temporary), default_blueprint=self.default)
            if robot is not None:
                try:
                    log_robot(self.rec, "learn", robot)
                except BaseException:
                    self.abandon()
                    raise
        finally:
            if robot is not None:
                Path(robot.urdf_path).unlink(missing_ok=True)

    def log(self, learned: LearnedStages) -> None:
        """Log one learning's stages (and its decisions when it is complete)."""
        from viewer_blueprints.learning_recording import log_baseline_and_decisions, log_stages

        try:
            info = log_stages(self.rec, learned.stages, learned.prefix)
            if learned.notes is None:
                self.learner = (learned.stages, info)
            else:
                log_baseline_and_decisions(self.rec, learned.stages, info, notes=learned.notes,
                                           gmm_skipped="logged under learn")
        except BaseException:
            self.abandon()
            raise

    def finish(self, end: RecordingEnd) -> list[Path]:
        """Log the learner's baseline and decisions, complete ``learn.rrd`` and
        write the blueprints; the files written."""
        from viewer_blueprints.learning_recording import log_baseline_and_decisions
        from viewer_blueprints.recording_files import finish, save_blueprints

        start = self.start
        notes = [f"learned from {', '.join(start.used)} (object frame, {start.cutoff_hz} Hz Gaussian filter)"
                 + (f"; robot shown replaying {start.used[0]}" if start.urdf is not None else "")]
        notes += [f"warning: {line}" for line in start.skipped + list(end.notes)]
        try:
            if self.learner is None:
                raise RuntimeError("the learner's stages never came")
            stages, info = self.learner
            log_baseline_and_decisions(self.rec, stages, info, end.gmm, notes=notes, gmm_skipped=end.gmm_skipped)
        except BaseException:
            self.abandon()
            raise
        finish(self.rec, self.temporary, self.path)
        return [self.path, *save_blueprints(self.path, self.app_id, self.default, self.views)]

    def abandon(self) -> None:
        """Close the recording and remove its unfinished file."""
        self.rec.disconnect()
        self.temporary.unlink(missing_ok=True)


def write_recording(start: RecordingStart, learned: list[LearnedStages], end: RecordingEnd) -> list[Path]:
    """Write the learning recording in this process (every message at once)."""
    writer = LearningRecordingWriter(start)
    for message in learned:
        writer.log(message)
    return writer.finish(end)


class _NoPandas:
    """Import hook making ``pandas`` unimportable (module docstring)."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError("pandas is not used by the learning recording", name=name)
        return None


def serve(stdin, stdout) -> int:
    """The child: read the messages from ``stdin``, write the recording,
    answer on ``stdout``; 0 when written, 1 when the parent went away first."""
    sys.meta_path.insert(0, _NoPandas)
    import rerun  # noqa: F401 - the slow import, made while the parent reads

    import viewer_blueprints.learning_recording  # noqa: F401
    import viewer_blueprints.learning_views  # noqa: F401

    writer = None
    try:
        writer = LearningRecordingWriter(pickle.load(stdin))
        import klfd.learning  # noqa: F401 - the classes of the next messages, imported while the parent learns

        while True:
            message = pickle.load(stdin)
            if isinstance(message, RecordingEnd):
                break
            writer.log(message)
    except EOFError:
        if writer is not None:
            writer.abandon()
        return 1
    written = writer.finish(message)
    stdout.write(json.dumps({"written": [path.name for path in written]}) + "\n")
    stdout.flush()
    return 0


if __name__ == "__main__":
    # the module's own name, not __main__: the pickled messages name its classes so
    from workstation.learning_recording_process import serve as serve_here

    sys.exit(serve_here(sys.stdin.buffer, sys.stdout))
