"""Entry point of the ``klfd`` command.

Every sub-command lives in its own module ``workstation.cli.<name>`` exposing

- ``HELP``: one line for ``klfd --help``;
- ``configure(parser)``: adds its arguments (with an example in the epilog);
- ``run(args) -> int``: does the work, returns the exit code.

- ``PARAMETER_FLAGS`` (optional): the option of each parameter of a lower
  layer whose name differs from the option's (``--`` and the name with
  hyphens otherwise).

A command's work is a function of a configuration (``workstation.stages``);
``configure`` and ``run`` only build that configuration from the arguments
(``workstation.config_options``) and call it. Errors a user can cause are
printed as one line naming the command, with exit code 2
(``workstation.command_errors``); ``--debug`` shows the traceback instead.

Examples::

    klfd run --out runs/quick
    klfd teach sessions/scoop.toml --out runs/scoop
    klfd learn runs/scoop
    klfd view runs/scoop/learn.rrd --web
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from workstation.command_errors import exit_code_of

COMMANDS = {
    "run": "the whole chain on the default sessions, with a report",
    "teach": "run a scripted teaching session against the daemon",
    "daemon": "hold the simulated world and serve the teaching API on 127.0.0.1",
    "station": "teach the arm by hand from a browser page on 127.0.0.1",
    "demo": "send one command to a running daemon (start, keyframe, end, ...)",
    "learn": "learn SPD and GMM+GMR skills from a recorded session",
    "evaluate": "replay learned skills at a held-out goal and measure them",
    "letters": "the 2D letters experiment (and collecting mouse demonstrations)",
    "view": "open a .rrd recording with its blueprint",
    "inspect": "summarise a session directory, an MCAP file or a model",
    "export": "export a session as a LeRobot v3 dataset or a robomimic HDF5 file",
}


def _build_root_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="klfd",
        allow_abbrev=False,
        description="Keyframe-based Learning from Demonstration workstation.",
        epilog="Run 'klfd COMMAND --help' for a command's options and an example.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, summary in COMMANDS.items():
        sub.add_parser(name, help=summary, add_help=False, allow_abbrev=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("RERUN_DISABLE_ANALYTICS", "1")
    debug = "--debug" in argv
    if debug:
        argv.remove("--debug")
    root = _build_root_parser()
    if not argv or argv[0] in ("-h", "--help"):
        root.print_help()
        return 0 if argv else 2
    name = argv[0]
    if name not in COMMANDS:
        print(f"klfd: unknown command {name!r}; expected one of: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"workstation.cli.{name}")
    # a command may start work that overlaps its own imports (klfd learn's recording process)
    early = module.early_start(argv[1:]) if hasattr(module, "early_start") else None
    try:
        parser = argparse.ArgumentParser(
            prog=f"klfd {name}",
            allow_abbrev=False,  # "--smal" is an error, not "--small"
            description=(module.__doc__ or COMMANDS[name]).strip().split("\n\n")[0],
            epilog=getattr(module, "EXAMPLES", None),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.configure(parser)
        args = parser.parse_args(argv[1:])
    except BaseException:
        if early is not None:
            early.cancel()
        raise
    args.debug = debug
    args.early_start = early
    return exit_code_of(name, lambda: module.run(args), debug=debug, flags=getattr(module, "PARAMETER_FLAGS", None))


if __name__ == "__main__":
    sys.exit(main())
