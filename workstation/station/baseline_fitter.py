"""The teaching station's GMM+GMR baseline (paper §6) fitted in a separate,
lower-priority process, so the fit never takes CPU time or the GIL from the
station's simulation.

The fit (DTW alignment of the trajectory demonstrations, then EM) takes tens
of seconds for minute-long demonstrations; in the station's own process it
slowed the arm. Here one worker process (``python -m
workstation.station.baseline_fitter``: a fresh interpreter sharing no
pybullet state, and not re-running the caller's main module as
``multiprocessing``'s spawn would) lowers its priority by
:data:`NICE_INCREMENT` (``os.nice``), uses one BLAS thread, and fits one
model at a time: it receives the unfitted ``klfd.GMMGMR`` and its
demonstrations (pickled over its standard input), writes the model file
(``GMMGMR.save``: temporary name, then renamed) and sends back the fitted
model and its reproduction over its standard output.

A newer demonstration makes a running fit stale: :meth:`BaselineFitter.submit`
ends the worker (SIGKILL; nothing half-written is renamed into place) and
starts a fresh one for the new fit. :meth:`BaselineFitter.status` says what
is going on for the page: fitting (for how long), fitted (in how long),
cancelled (by which demonstration), failed (why).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import time
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[2]

#: Added to the worker's nice value: the scheduler prefers the simulation.
NICE_INCREMENT = 10


class _Pipe:
    """Pickled messages over a pair of binary streams."""

    def __init__(self, reading, writing) -> None:
        self.reading, self.writing = reading, writing

    def send(self, message) -> None:
        pickle.dump(message, self.writing, protocol=pickle.HIGHEST_PROTOCOL)
        self.writing.flush()

    def recv(self):
        return pickle.load(self.reading)  # EOFError at the end


def _worker(connection, nice_increment: int) -> None:
    """The worker process: fit each job received, until None or EOF."""
    os.nice(nice_increment)
    import numpy as np
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        while True:
            try:
                job = connection.recv()
            except (EOFError, OSError, pickle.UnpicklingError):
                return
            if job is None:
                return
            generation, model, trajectories, path = job
            started = time.perf_counter()
            try:
                model.fit(trajectories)
                reproduction = np.asarray(model.reproduce().x)
                model.save(path)
                connection.send(("fitted", generation, model, reproduction, time.perf_counter() - started))
            except Exception as error:  # noqa: BLE001 - reported to the station
                connection.send(("failed", generation, f"{type(error).__name__}: {error}", None,
                                 time.perf_counter() - started))


class BaselineFitter:
    """Fits GMM+GMR models off the station's process.

    ``on_fitted(generation, model, reproduction (m, d), seconds)`` and
    ``on_failed(generation, message)`` are called on a reader thread, for
    the newest job only. ``generation``: the number of demonstrations the
    job was made from (a newer one cancels an older one)."""

    def __init__(self, on_fitted, on_failed, nice_increment: int = NICE_INCREMENT) -> None:
        self.on_fitted = on_fitted
        self.on_failed = on_failed
        self.nice_increment = int(nice_increment)
        self._lock = threading.Lock()
        self._idle = threading.Event()
        self._idle.set()
        self._job: int | None = None  # generation being fitted
        self._started = 0.0
        self._status: dict = {"state": "waiting", "message": "GMM+GMR: waiting for two trajectory demonstrations"}
        self.cancelled = 0
        self._closed = False
        self._process = None
        self._connection = None
        self._start_worker()

    def _start_worker(self) -> None:
        path = os.environ.get("PYTHONPATH")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPOSITORY), *([path] if path else [])])}
        process = subprocess.Popen([sys.executable, "-m", "workstation.station.baseline_fitter",
                                    str(self.nice_increment)],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, cwd=str(REPOSITORY))
        connection = _Pipe(process.stdout, process.stdin)
        self._process, self._connection = process, connection
        threading.Thread(target=self._read, args=(process, connection), name="klfd-station-gmm-reader",
                         daemon=True).start()

    def _end_worker(self) -> None:
        process = self._process
        self._process = self._connection = None
        if process is not None:
            process.kill()
            process.wait(timeout=5)
            for stream in (process.stdin, process.stdout):
                try:
                    stream.close()
                except OSError:
                    pass

    # ------------------------------------------------------------ jobs
    def submit(self, generation: int, model, trajectories, path) -> None:
        """Fit ``model`` (unfitted ``klfd.GMMGMR``) on ``trajectories`` and
        write it to ``path``; a fit still running is cancelled."""
        with self._lock:
            if self._closed:
                return
            if self._job is not None:
                self.cancelled += 1
                self._status = {"state": "cancelled", "message": f"GMM+GMR: the fit on {self._job} demonstration(s) "
                                f"was cancelled when demonstration {generation} arrived"}
                self._end_worker()
                self._start_worker()
            self._job, self._started = generation, time.monotonic()
            self._idle.clear()
            self._count = len(trajectories)
            self._connection.send((generation, model, list(trajectories), Path(path)))

    def skip(self, reason: str) -> None:
        """No fit for now (e.g. fewer than two trajectory demonstrations)."""
        with self._lock:
            if self._job is None:
                self._status = {"state": "skipped", "message": reason}

    def status(self) -> dict:
        """``state`` (waiting, fitting, fitted, cancelled, failed, skipped) and a ``message`` for the page."""
        with self._lock:
            if self._job is not None:
                return {"state": "fitting", "seconds": round(time.monotonic() - self._started, 1),
                        "message": f"GMM+GMR: fitting on {self._count} trajectory demonstration(s) in a background "
                                   f"process ({time.monotonic() - self._started:.0f} s)"}
            return dict(self._status)

    def wait_idle(self, timeout: float | None = None) -> bool:
        return self._idle.wait(timeout)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._job = None
            self._end_worker()
            self._idle.set()

    # ------------------------------------------------------------ results
    def _read(self, process, connection) -> None:
        while True:
            try:
                kind, generation, payload, reproduction, seconds = connection.recv()
            except (EOFError, OSError, ValueError, pickle.UnpicklingError):
                with self._lock:
                    ended_by_itself = self._process is process and not self._closed
                    generation = self._job if ended_by_itself else None
                    if ended_by_itself:
                        self._job = None
                        self._status = {"state": "failed", "message": "GMM+GMR: the fitting process ended "
                                        f"(exit code {process.poll()})"}
                        self._end_worker()
                        self._start_worker()
                        self._idle.set()
                if generation is not None:
                    self.on_failed(generation, self._status["message"])
                return
            with self._lock:
                current = self._process is process and self._job == generation
                if current:
                    self._job = None
                    self._status = ({"state": "fitted", "seconds": round(seconds, 1),
                                     "message": f"GMM+GMR: fitted on {self._count} trajectory demonstration(s) "
                                                f"in {seconds:.1f} s (background process)"}
                                    if kind == "fitted" else {"state": "failed", "message": f"GMM+GMR: {payload}"})
            if not current:
                continue
            try:
                if kind == "fitted":
                    self.on_fitted(generation, payload, reproduction, seconds)
                else:
                    self.on_failed(generation, f"GMM+GMR: {payload}")
            finally:
                with self._lock:
                    if self._job is None:
                        self._idle.set()


def _main() -> None:
    """The worker's messages go out on the original standard output alone:
    anything a library prints goes to standard error."""
    channel = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    _worker(_Pipe(sys.stdin.buffer, channel), int(sys.argv[1]) if len(sys.argv) > 1 else NICE_INCREMENT)


if __name__ == "__main__":
    _main()
