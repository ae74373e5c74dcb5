"""Killing the process that runs trials leaves no worker behind
(evaluation/parent_watch.py): a local pool's workers, and the ``dask
scheduler`` / ``dask worker`` processes of evaluation/dask_processes.py with
the processes their nanny starts, all end within a few seconds of their
parent's SIGKILL. A real ``klfd evaluate`` is killed the same way."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

REPO = Path(__file__).resolve().parents[2]
GRACE_S = 5.0


def _environment() -> dict:
    path = os.environ.get("PYTHONPATH")
    return {**os.environ, "PYTHONPATH": str(REPO) + (os.pathsep + path if path else "")}


def _wait_for_descendants(process: subprocess.Popen, count: int, timeout_s: float) -> list[psutil.Process]:
    deadline = time.monotonic() + timeout_s
    parent = psutil.Process(process.pid)
    while time.monotonic() < deadline:
        children = parent.children(recursive=True)
        if len(children) >= count:
            time.sleep(0.5)  # let the last ones start their own
            return parent.children(recursive=True)
        if process.poll() is not None:
            break
        time.sleep(0.1)
    out, err = process.communicate(timeout=5) if process.poll() is not None else ("", "")
    pytest.fail(f"{count} descendants did not appear within {timeout_s} s (exit {process.poll()}): {err!r}")


def _survivors(processes: list[psutil.Process], timeout_s: float) -> list[str]:
    deadline = time.monotonic() + timeout_s
    while True:
        alive = []
        for child in processes:
            try:
                if child.is_running() and child.status() != psutil.STATUS_ZOMBIE:
                    alive.append(f"{child.pid} {' '.join(child.cmdline())[:120]}")
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)


def _kill_and_check(process: subprocess.Popen, descendants: list[psutil.Process]) -> None:
    try:
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
        survivors = _survivors(descendants, GRACE_S)
    finally:
        for child in descendants:  # never leave them behind, even when the test fails
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass
    assert not survivors, f"still running {GRACE_S} s after their parent's SIGKILL: {survivors}"


POOL_SCRIPT = textwrap.dedent("""
    import time
    import evaluation.executors as executors

    def busy(spec):
        end = time.monotonic() + 120
        while time.monotonic() < end:  # a trial using a core
            pass

    executors.run_trial = busy
    executors.run_local(list(range(4)), workers=2, progress=False)
""")


def test_local_pool_workers_die_when_their_parent_is_killed():
    process = subprocess.Popen([sys.executable, "-c", POOL_SCRIPT], env=_environment(), cwd=REPO,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    descendants = _wait_for_descendants(process, 2, timeout_s=60)
    _kill_and_check(process, descendants)


DASK_SCRIPT = textwrap.dedent("""
    import time
    from evaluation.dask_processes import worker_processes

    with worker_processes(1) as address:
        print(address, flush=True)
        time.sleep(600)
""")


@pytest.mark.slow  # a dask scheduler and worker start in about ten seconds
def test_dask_processes_die_when_their_parent_is_killed():
    process = subprocess.Popen([sys.executable, "-c", DASK_SCRIPT], env=_environment(), cwd=REPO,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    address = process.stdout.readline()  # every worker has joined
    assert address.startswith("tcp://"), process.stderr.read() if process.poll() is not None else address
    descendants = psutil.Process(process.pid).children(recursive=True)
    assert len(descendants) >= 2  # the scheduler and the worker (with its nanny's process)
    _kill_and_check(process, descendants)


@pytest.mark.slow  # uses the recorded small scooping session (tests/conftest.py)
def test_a_killed_klfd_evaluate_leaves_no_worker(learned_small_scoop):
    command = [sys.executable, "-m", "workstation.cli.main", "evaluate", str(learned_small_scoop), "--methods",
               "klfd", "--trials", "4", "--workers", "2", "--quiet", "--no-recording"]
    process = subprocess.Popen(command, env=_environment(), cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    descendants = _wait_for_descendants(process, 2, timeout_s=120)
    _kill_and_check(process, descendants)
    from recorder.files.results_lock import results_lock

    with results_lock(learned_small_scoop, "test"):  # the dead command's lock is taken over
        pass
