"""Learning options of the command line applied to a domain's preset.

A sub-command starts from its domain's ``klfd.LearningConfig`` preset
(``workstation.presets``) and replaces the fields whose options were given;
``LearningConfig`` checks every value (the command line checks none itself),
and a bad one becomes a one-line error naming the option.
"""

from __future__ import annotations

from klfd.errors import UserError
from klfd.learning import LearningConfig


def with_options(preset: LearningConfig, options: dict[str, tuple[str, object]]) -> LearningConfig:
    """``preset`` with each given option's field replaced, in order.

    ``options`` maps an option to (``LearningConfig`` field, value), e.g.
    ``{"--threshold": ("threshold", 0.01)}``; a value of None means the option
    was not given. Raises :class:`UserError` ``"--option: <the check's
    message>"`` on the first value ``LearningConfig`` rejects.
    """
    config = preset
    for option, (name, value) in options.items():
        if value is None:
            continue
        try:
            config = config.replace(**{name: value})
        except ValueError as error:
            raise UserError(f"{option}: {error}") from None
    return config
