"""The teaching daemon as a process of its own: ``python -m recorder.daemon``.

Serves :class:`recorder.daemon.serve.DaemonSettings` (each option is the
field of the same name) until a ``shutdown`` request, SIGTERM or Ctrl-C.
``--attach MODULE:FUNCTION`` names a function called with the daemon before
it serves (the caller's observer, e.g. the workstation's live teaching
recording); this layer imports no module above it by itself.
:func:`recorder.teacher.teach_session.teach_session` starts this process
for a daemon apart from the teacher's; a person uses ``klfd daemon``.

Example::

    python -m recorder.daemon --directory runs/mine --session-file sessions/place.toml --port 0 --pace fast
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from klfd.errors import UserError
from recorder.daemon.serve import DaemonSettings, serve_daemon

PROGRAM = "python -m recorder.daemon"


def parse_settings(argv: list[str]) -> tuple[DaemonSettings, str | None]:
    """The settings and the ``--attach`` name of a command line."""
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0], allow_abbrev=False)
    parser.add_argument("--directory", required=True, type=Path)
    parser.add_argument("--session-file", type=Path, default=None)
    parser.add_argument("--small", action="store_true")
    parser.add_argument("--skill", default=None)
    parser.add_argument("--n-beans", type=int, default=None)
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--socket-path", type=Path, default=None)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--pace", default="realtime")
    parser.add_argument("--idle-timeout", type=float, default=None)
    parser.add_argument("--attach", default=None, metavar="MODULE:FUNCTION")
    args = vars(parser.parse_args(argv))
    attach = args.pop("attach")
    if args["idle_timeout"] is None:
        del args["idle_timeout"]
    return DaemonSettings(**args), attach


def _load(name: str):
    module, _, function = name.partition(":")
    if not module or not function:
        raise UserError(f"--attach {name!r}: expected MODULE:FUNCTION")
    return getattr(importlib.import_module(module), function)


def main(argv: list[str] | None = None) -> int:
    settings, attach = parse_settings(sys.argv[1:] if argv is None else argv)
    try:
        return serve_daemon(settings, attach=_load(attach) if attach else None,
                            report=lambda line: print(f"daemon: {line}", file=sys.stderr, flush=True))
    except (UserError, ValueError, OSError) as error:
        print(f"{PROGRAM}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
