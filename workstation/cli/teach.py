"""Run a scripted teaching session end to end: a daemon holds the world, a
virtual teacher guides the arm through the same API a person would use, and
every demonstration is recorded to DIR/demos/NNN.mcap (with DIR/manifest.json).

Prints one line per demonstration and the real-time factor. A DIR that
already holds a session is refused (nothing is mixed or overwritten);
--append adds to it only when the session's settings are the same.
"""

from __future__ import annotations

HELP = "run a scripted teaching session against the daemon"

EXAMPLES = """examples:
  klfd teach sessions/scoop.toml --out runs/scoop
  klfd teach sessions/place.toml --out runs/place-small --small      # few beans, short demos
  klfd teach sessions/scoop.toml --out runs/scoop-200 --beans 200     # a lighter bowl
  klfd teach sessions/pour.toml --out runs/pour --subprocess         # daemon as a separate process
  klfd teach sessions/scoop.toml --out runs/scoop --append           # more demonstrations, same settings
"""


def configure(parser) -> None:
    from workstation.config_options import add_options
    from workstation.stages.teach_stage import TeachConfig

    add_options(parser, TeachConfig)


def run(args) -> int:
    from workstation.config_options import config_from
    from workstation.stages.teach_stage import TeachConfig, teach_main

    return teach_main(config_from(TeachConfig, args))
