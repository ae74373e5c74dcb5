"""One ``klfd learn`` or ``klfd evaluate`` per session directory at a time.

Both read what the other writes (evaluation reads the models learning
replaces) and both move the current results into ``DIR/earlier/N/``, so a
second one on the same directory is refused with one line naming the
holder's command and pid instead of interleaving with the first.

``DIR/.results.lock`` holds ``flock`` for the command's life and says who
holds it (``"<pid> <command>"``). The operating system releases the lock
when its process ends, even by SIGKILL, so a lock file left by a dead
process is simply taken over. The holder removes the file when it is done
(while still holding it); a process that opened the removed file locks the
one now at the path instead, so two never both hold it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from klfd.errors import UserError

LOCK_NAME = ".results.lock"


class SessionBusy(UserError):
    """Another learn or evaluate holds the session directory."""


def _holder(handle) -> str:
    handle.seek(0)
    text = handle.read(200).strip()
    pid, _, command = text.partition(" ")
    return f"{command or 'another klfd command'} (pid {pid})" if pid.isdigit() else "another klfd command"


@contextlib.contextmanager
def results_lock(directory, command: str) -> Iterator[Path]:
    """Hold ``directory/.results.lock`` for ``command`` (e.g. "klfd learn");
    raises :class:`SessionBusy` naming the holder when another process has it."""
    directory = Path(directory)
    path = directory / LOCK_NAME
    while True:
        handle = open(path, "a+", encoding="utf-8")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _holder(handle)
            handle.close()
            raise SessionBusy(f"{directory}: {holder} is writing results here; one klfd learn or evaluate per "
                              f"session directory at a time (lock {path})") from None
        try:
            same = os.path.samestat(os.fstat(handle.fileno()), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        handle.close()  # the file we locked was removed meanwhile; lock the one now there
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()} {command}\n")
        handle.flush()
        yield path
    finally:
        with contextlib.suppress(OSError):
            path.unlink()  # still held: a process that opened it sees it replaced and locks afresh
        handle.close()
