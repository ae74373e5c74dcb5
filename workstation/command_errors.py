"""How a ``klfd`` command ends: its exit code and the one line it prints.

Errors a user can cause (:class:`klfd.errors.UserError`, ``ValueError``,
``OSError``) are printed as ``klfd COMMAND: <message>`` with exit code 2
(with ``debug``, raised for the traceback instead); a function's
:class:`klfd.errors.ParameterError` names the option the user typed
(``workstation.config_options.translated``); Ctrl-C prints ``klfd COMMAND:
interrupted`` and gives :data:`INTERRUPTED`. The command line
(``workstation.cli.main``) and ``klfd run``'s stages (``workstation.chain``)
end alike.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from klfd.errors import ParameterError, UserError

INTERRUPTED = 130
"""Exit code of a command stopped by Ctrl-C."""

USER_ERROR = 2
"""Exit code of a command refused for its input."""


def exit_code_of(command: str, work: Callable[[], int | None], *, debug: bool = False,
                 flags: dict[str, str] | None = None) -> int:
    """Run ``work()`` for the command ``command``; its exit code (module docstring)."""
    from workstation.config_options import translated

    try:
        return int(work() or 0)
    except KeyboardInterrupt:
        print(f"klfd {command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except (UserError, ValueError, OSError) as error:
        if debug:
            raise
        if isinstance(error, ParameterError):
            error = translated(error, flags)
        print(f"klfd {command}: {error}", file=sys.stderr)
        return USER_ERROR
