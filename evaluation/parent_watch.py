"""Worker processes die with the process that started them.

``klfd evaluate`` runs trials in worker processes; killed (SIGKILL, a closed
terminal), it cannot stop them, and a worker re-parented to PID 1 would go on
using a core for minutes. :func:`die_with_parent`, called first thing in a
worker, makes that impossible two ways:

- on Linux, ``prctl(PR_SET_PDEATHSIG, signal)`` (through ``ctypes``): the
  kernel sends the worker ``signal`` the moment its parent ends;
- everywhere, a daemon thread that checks every ``interval_s`` whether the
  parent is still the one it started with (``os.getppid()``) and otherwise
  ends the worker (``os._exit``), or its whole process group
  (``kill_group=True``: a Dask scheduler or worker started in a session of
  its own, whose own children go with it).

The owner's pid is passed in too, so an owner that died before the worker
got this far is noticed as well.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
"""``linux/prctl.h``."""
CHECK_INTERVAL_S = 0.25


def _set_parent_death_signal(number: int) -> bool:
    """Ask Linux to send ``number`` to this process when its parent dies; False elsewhere or on failure."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, number, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _end(kill_group: bool) -> None:
    if kill_group:
        try:
            os.killpg(os.getpgrp(), signal.SIGKILL)
        except OSError:
            pass
    os._exit(1)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def die_with_parent(parent_pid: int | None = None, *, kill_group: bool = False,
                    interval_s: float = CHECK_INTERVAL_S) -> None:
    """End this process (or its process group) when its parent ends (module
    docstring). Returns at once.

    The parent watched is this process's parent now (a pool's fork server,
    where there is one, which ends with the pool's owner); ``parent_pid``,
    the pid of the process that asked for this worker, catches an owner that
    died before the worker got here.
    """
    if not kill_group:  # a group's other members need the watchdog's killpg, not a signal to this process only
        _set_parent_death_signal(signal.SIGKILL)
    watched = os.getppid()
    if parent_pid is not None and watched != parent_pid and not _alive(parent_pid):
        _end(kill_group)

    def watch() -> None:
        while True:
            time.sleep(interval_s)
            if os.getppid() != watched:
                _end(kill_group)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def run_module_bound_to_parent(argv: list[str]) -> None:
    """``python -m evaluation.parent_watch PARENT_PID MODULE ARGS...``: run
    ``MODULE`` as ``python -m MODULE ARGS...`` would, its process group ended
    when ``PARENT_PID`` is no longer the parent (used for the ``dask``
    processes of ``evaluation.dask_processes``)."""
    import runpy

    parent_pid, module, *arguments = argv
    die_with_parent(int(parent_pid), kill_group=True)
    sys.argv = [module, *arguments]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    run_module_bound_to_parent(sys.argv[1:])
