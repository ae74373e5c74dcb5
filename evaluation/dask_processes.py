"""A Dask cluster of separate processes on this machine, as a deployment has
it: one ``dask scheduler`` and ``n`` ``dask worker`` processes started from
the command line (not a ``LocalCluster`` inside this process).

:func:`worker_processes` starts them on 127.0.0.1 (``python -m dask``, the
same program as the ``dask`` command, with this interpreter), waits until
every worker has joined, yields the scheduler address for
``evaluation.executors.run_dask`` and stops the processes it started on
exit. Workers get ``--nthreads 1`` (a trial is one single-threaded pybullet
world) and the caller's environment, with this checkout first on
``PYTHONPATH`` so they import the same trial code. Each is started through
``python -m evaluation.parent_watch``, so if this process is killed they
end too (with the worker processes the Dask nanny started).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _start(arguments: list[str], env: dict, log) -> subprocess.Popen:
    """``python -m dask ARGUMENTS`` in a session of its own, ended with its
    children when this process ends (``evaluation.parent_watch``)."""
    return subprocess.Popen([sys.executable, "-m", "evaluation.parent_watch", str(os.getpid()), "dask", *arguments],
                            env=env, stdout=log, stderr=log, start_new_session=True)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


@contextlib.contextmanager
def worker_processes(n_workers: int, timeout_s: float = 120.0):
    """``dask scheduler`` + ``n_workers`` ``dask worker`` processes on
    127.0.0.1; yields the scheduler address ("tcp://127.0.0.1:PORT").
    Raises RuntimeError (with the processes' log) if they do not come up
    within ``timeout_s``."""
    if n_workers < 1:
        raise ValueError(f"n_workers: expected a positive number, got {n_workers}")
    from distributed import Client

    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env = {**os.environ, "PYTHONPATH": path}
    processes: list[subprocess.Popen] = []
    with tempfile.TemporaryDirectory() as directory:
        scheduler_file = Path(directory) / "scheduler.json"
        log_path = Path(directory) / "dask.log"
        with open(log_path, "wb") as log:
            try:
                processes.append(_start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                         "--scheduler-file", str(scheduler_file)], env, log))
                deadline = time.monotonic() + timeout_s
                while not scheduler_file.exists() or not scheduler_file.read_text().strip():
                    if time.monotonic() > deadline or processes[0].poll() is not None:
                        raise RuntimeError(f"dask scheduler did not start:\n{log_path.read_text()[-2000:]}")
                    time.sleep(0.1)
                address = json.loads(scheduler_file.read_text())["address"]
                for _ in range(n_workers):
                    processes.append(_start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                             "--nworkers", "1", "--no-dashboard", "--memory-limit", "0"], env, log))
                with Client(address, timeout=f"{timeout_s}s") as client:
                    try:
                        client.wait_for_workers(n_workers, timeout=max(1.0, deadline - time.monotonic()))
                    except TimeoutError:
                        raise RuntimeError(f"{n_workers} dask workers did not join:\n"
                                           f"{log_path.read_text()[-2000:]}") from None
                yield address
            finally:
                for process in reversed(processes):
                    _stop(process)
