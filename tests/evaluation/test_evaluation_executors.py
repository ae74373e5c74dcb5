"""Local process pool and Dask give the same table for the same seeds,
whatever order trials finish in; results come back in table order."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evaluation.executors import run_dask, run_local
from evaluation.metrics_table import metrics_frame
from evaluation.nominal_paths import nominal_path
from evaluation.trials import TrialSettings, TrialSpec, trial_seed
from klfd.errors import ParameterError

SETTINGS = TrialSettings(approach_min_s=0.3, hold_s=0.3)


#: (skill, goal, beans, method, trial), submitted out of table order on purpose.
TRIALS = (("place", (0.66, 0.05), 0, "klfd", 1), ("place", (0.66, 0.05), 0, "klfd", 0),
          ("scoop", (0.76, 0.0), 60, "gmm_gmr", 0), ("scoop", (0.76, 0.0), 60, "klfd", 1),
          ("scoop", (0.76, 0.0), 60, "klfd", 0))


def _specs():
    specs = []
    for skill, goal, beans, method, trial in TRIALS:
        t, x = nominal_path(skill, speed=2.0)
        specs.append(TrialSpec(skill=skill, method=method, location="held-out", goal_xy=goal, trial=trial,
                               seed=trial_seed(7, skill, "held-out", trial), t=t, x=x, n_beans=beans,
                               world_options={"settle_time": 0.3}, settings=SETTINGS))
    return specs


def _table(results):
    return metrics_frame([r.row for r in results], versions={})


def _same(results, reference):
    pd.testing.assert_frame_equal(_table(results), _table(reference))
    for result, expected in zip(results, reference):  # the whole final bean state, not only the counts
        np.testing.assert_array_equal(result.series["bean_positions"], expected.series["bean_positions"])


@pytest.fixture(scope="module")
def local_results():
    return run_local(_specs(), workers=2, progress=False)


@pytest.mark.slow
def test_local_pool_returns_rows_in_table_order(local_results):
    table = _table(local_results)
    assert list(table["skill"]) == ["scoop"] * 3 + ["place"] * 2
    assert list(table["method"]) == ["klfd", "klfd", "gmm_gmr", "klfd", "klfd"]
    assert list(table["trial"]) == [0, 1, 0, 0, 1]
    assert table["completed"].all(), list(table["reason"])
    # trials 0 of both scoop methods share a seed (paired comparison), trial 1 differs
    assert table["seed"][0] == table["seed"][2] != table["seed"][1]


@pytest.mark.slow
def test_in_process_run_gives_the_same_table(local_results):
    _same(run_local(_specs(), workers=1, progress=False), local_results)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(local_results):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster:
        _same(run_dask(_specs(), cluster.scheduler_address, progress=False), local_results)


def test_bad_worker_count_and_unreachable_scheduler_are_reported():
    with pytest.raises(ParameterError, match="^workers: expected a positive number, got 0"):  # its own name
        run_local(_specs()[:1], workers=0, progress=False)
    with pytest.raises(OSError, match="Dask scheduler at tcp://127.0.0.1:9"):
        run_dask(_specs()[:1], "tcp://127.0.0.1:9", progress=False, connect_timeout_s=1.0)


@pytest.mark.slow
def test_dask_scheduler_and_worker_processes_give_the_same_table(local_results):
    pytest.importorskip("distributed")
    from distributed import Client

    from evaluation.dask_processes import worker_processes

    with worker_processes(2) as address:
        with Client(address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
        _same(run_dask(_specs(), address, progress=False), local_results)
