"""Running many trials: a local process pool or a Dask distributed cluster.

Both executors take the same :class:`~evaluation.trials.TrialSpec` list and
return the results sorted by :attr:`TrialSpec.key`, so the same seeds give
the same table whichever executor ran them and in whatever order trials
finished. Progress is shown with tqdm as trials complete.

- Local (default): ``concurrent.futures.ProcessPoolExecutor`` with
  ``workers`` processes (default: the machine's cores). Each trial holds its
  own pybullet client; BLAS is limited to one thread inside workers.
  ``workers=1`` runs in this process (no pool), which is handy for debugging.
  Workers die with this process, even when it is killed
  (``evaluation.parent_watch``).
- Dask: ``distributed.Client(address)``; the workers need this project
  importable (installed, or run from the checkout). Trials are submitted
  with ``pure=False`` so none is skipped as a duplicate.
"""

from __future__ import annotations

import os
from typing import Callable, Iterable

from evaluation.trials import TrialResult, TrialSpec, run_trial
from klfd.errors import ParameterError


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def _worker_init(parent_pid: int | None = None) -> None:
    """A worker: BLAS on one thread; a pool worker (``parent_pid`` given) dies
    with its parent (``evaluation.parent_watch``)."""
    if parent_pid is not None:
        from evaluation.parent_watch import die_with_parent

        die_with_parent(parent_pid)
    for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[variable] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        pass


def _progress(total: int, enabled: bool, description: str):
    from tqdm import tqdm

    return tqdm(total=total, disable=not enabled, desc=description, unit="trial", dynamic_ncols=True)


def _finish(pairs: list[tuple[int, TrialResult]], specs: list[TrialSpec]) -> list[TrialResult]:
    ordered = sorted(pairs, key=lambda pair: specs[pair[0]].key)
    return [result for _, result in ordered]


def run_local(specs: Iterable[TrialSpec], workers: int | None = None, *, progress: bool = True,
              on_result: Callable[[TrialSpec, TrialResult], None] | None = None) -> list[TrialResult]:
    """Run trials on ``workers`` local processes; results in :attr:`TrialSpec.key` order."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    specs = list(specs)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ParameterError("workers", f"expected a positive number, got {workers}")
    pairs: list[tuple[int, TrialResult]] = []
    with _progress(len(specs), progress, f"trials ({workers} worker{'s' if workers > 1 else ''})") as bar:
        if workers == 1 or len(specs) <= 1:
            for index, spec in enumerate(specs):
                pairs.append((index, run_trial(spec)))
                _report(bar, spec, pairs[-1][1], on_result)
        else:
            with ProcessPoolExecutor(max_workers=min(workers, len(specs)), initializer=_worker_init,
                                     initargs=(os.getpid(),)) as pool:
                futures = {pool.submit(run_trial, spec): index for index, spec in enumerate(specs)}
                for future in as_completed(futures):
                    index = futures[future]
                    pairs.append((index, future.result()))
                    _report(bar, specs[index], pairs[-1][1], on_result)
    return _finish(pairs, specs)


def run_dask(specs: Iterable[TrialSpec], address: str, *, progress: bool = True, connect_timeout_s: float = 10.0,
             on_result: Callable[[TrialSpec, TrialResult], None] | None = None) -> list[TrialResult]:
    """Run trials on the Dask cluster at ``address``; results in :attr:`TrialSpec.key` order."""
    from distributed import Client, as_completed

    specs = list(specs)
    try:
        client = Client(address, timeout=f"{connect_timeout_s}s")
    except (OSError, TimeoutError) as error:
        raise OSError(f"cannot connect to the Dask scheduler at {address} ({error})") from None
    pairs: list[tuple[int, TrialResult]] = []
    try:
        client.run(_worker_init)
        futures = client.map(run_trial, specs, pure=False)
        index_of = {future.key: index for index, future in enumerate(futures)}
        with _progress(len(specs), progress, "trials (dask)") as bar:
            for future in as_completed(futures):
                index = index_of[future.key]
                pairs.append((index, future.result()))
                future.release()
                _report(bar, specs[index], pairs[-1][1], on_result)
    finally:
        client.close()
    return _finish(pairs, specs)


def run_trials(specs: Iterable[TrialSpec], *, workers: int | None = None, dask_address: str | None = None,
               progress: bool = True,
               on_result: Callable[[TrialSpec, TrialResult], None] | None = None) -> list[TrialResult]:
    """Dispatch to :func:`run_dask` when an address is given, else :func:`run_local`."""
    if dask_address:
        return run_dask(specs, dask_address, progress=progress, on_result=on_result)
    return run_local(specs, workers, progress=progress, on_result=on_result)


def _report(bar, spec: TrialSpec, result: TrialResult, on_result) -> None:
    row = result.row
    value = row["grams"] if spec.skill != "place" else row["placement_error_m"]
    bar.set_postfix_str(f"{spec.method} {spec.location} #{spec.trial}: "
                        f"{'ok' if row['completed'] else 'not completed'} {value:.3g}", refresh=False)
    bar.update(1)
    if on_result is not None:
        on_result(spec, result)
