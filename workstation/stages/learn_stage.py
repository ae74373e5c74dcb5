"""``klfd learn`` as a function: SPD (both KLfD learners) and GMM+GMR from a
recorded session (``workstation.learn_session``), with its printed summary."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from klfd.learning import LEARNERS, LearningConfig
from recorder.datasets.lerobot_reader import DEFAULT_POSE_COLUMN
from workstation.config_options import option
from workstation.learn_session import LearnSettings


@dataclass(frozen=True)
class LearnConfig:
    """Learning one session.

    ``learner`` picks the robot preset (``workstation.presets``: ``ROBOT``,
    or ``ROBOT_PAPER`` for "paper"); ``learning``, if given, is the whole
    learning configuration instead (the options of ``klfd.LearningConfig``
    replace fields of the preset, ``workstation.config_options``).
    """

    directory: Path = option(help="session directory (with demos/ and manifest.json)", positional=True,
                             metavar="DIR")
    learner: str | None = option(None, choices=LEARNERS,
                                 help="learner of model/klfd.spd.json: aligned (the preset's) or paper; the paper's "
                                      "is always written to model/klfd_paper.spd.json")
    gmm_components: int = option(LearnSettings.gmm_components, help="GMM components")
    seed: int = option(LearnSettings.gmm_seed, help="seed of the GMM initialisation")
    no_recording: bool = option(False, help="do not write learn.rrd")
    out: Path | None = option(None, help="when DIR is a LeRobot v3 dataset (it has meta/info.json): the directory for "
                                         "the models and learn.rrd (required for a dataset)")
    pose_column: str = option(DEFAULT_POSE_COLUMN, help="dataset frame column holding the tool pose "
                                                        "[px py pz qx qy qz qw]")
    pose_start: int = option(0, help="index of px within that column (e.g. 7 for klfd's observation.state)")
    object_column: str | None = option(None, help="dataset frame column with the object's pose in the same frame; "
                                                  "the poses are then expressed in the object's pose at each "
                                                  "episode's first frame (default: poses already in the object frame)")
    learning: LearningConfig | None = field(default=None, metadata={"overrides_of": "preset"})

    def preset(self) -> LearningConfig:
        """The robot preset of ``learner``."""
        from workstation.presets import ROBOT, ROBOT_PAPER

        return ROBOT_PAPER if self.learner == "paper" else ROBOT

    def learning_config(self) -> LearningConfig:
        return self.preset() if self.learning is None else self.learning


def learn_main(config: LearnConfig, recording=None) -> int:
    """Learn ``config``'s session and print the summary; returns the exit
    code (0). ``recording``: a learning recording process already started
    (``klfd learn`` starts it before its imports), else one is started."""
    from klfd.errors import UserError
    from workstation.learn_session import learn_session

    try:
        settings = LearnSettings(learning=config.learning_config(), gmm_components=config.gmm_components,
                                 gmm_seed=config.seed, write_recording=not config.no_recording)
    except ValueError as error:  # the only field LearnSettings itself checks
        raise UserError(f"--gmm-components: {error}") from None
    directory, read = _dataset_input(config)
    result = learn_session(directory, settings, recording=recording, read=read)
    for line in result.skipped:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.notes:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.summary_lines():
        print(line)
    return 0


def _dataset_input(config: LearnConfig):
    """(directory for the results, a function reading the dataset's
    demonstrations) where ``config.directory`` is a LeRobot v3 dataset
    (``recorder.datasets.lerobot_reader``), else (the session directory, None)."""
    from klfd.errors import UserError
    from recorder.datasets.lerobot_reader import is_lerobot_dataset
    from workstation.learn_session import read_dataset_usable

    dataset = Path(config.directory)
    if not is_lerobot_dataset(dataset):
        if config.out is not None:
            raise UserError(f"--out: only for a LeRobot dataset; {dataset} has no meta/info.json "
                            "(a session's results go into the session)")
        return config.directory, None
    if config.out is None:
        raise UserError(f"{dataset}: a LeRobot dataset; give --out DIR for the models and learn.rrd")
    out = Path(config.out)
    if out.resolve() == dataset.resolve():
        raise UserError(f"--out {out}: the dataset itself; give another directory")

    def read():
        demonstrations = read_dataset_usable(dataset, config.pose_column, config.pose_start, config.object_column)
        out.mkdir(parents=True, exist_ok=True)  # once the dataset has been read: a bad one leaves no --out
        return demonstrations

    return out, read
