"""``klfd learn`` as a function: SPD (both KLfD learners) and GMM+GMR from a
recorded session (``workstation.learn_session``), with its printed summary."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from klfd.learning import LEARNERS, LearningConfig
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
    result = learn_session(config.directory, settings, recording=recording)
    for line in result.skipped:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.notes:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.summary_lines():
        print(line)
    return 0
