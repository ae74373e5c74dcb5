"""The DTW kernels compiled ahead of time (klfd.dtw.compiled): the same
results bit for bit as numba's, used only for the kernel source, CPU and
numpy they were built for, and no numba import at run time."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from klfd.dtw import compiled as compiled_dtw
from klfd.dtw import kernels as dtw_kernels


def _load(path):
    name = path.name.split(".")[0]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


STALE = f"{compiled_dtw.MODULE_PREFIX}0000000000000000.cpython-311-x86_64-linux-gnu.so"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A folder holding a stale build of another key, then the build of the current key."""
    folder = tmp_path_factory.mktemp("compiled")
    (folder / STALE).write_bytes(b"not a module")
    compiled_dtw.build(folder)
    return folder


@pytest.fixture(scope="module")
def built(folder):
    return _load(next(folder.glob(compiled_dtw.module_name() + ".*")))


def test_same_results_as_numba_bit_for_bit(built):
    rng = np.random.default_rng(7)
    cases = [(np.cumsum(rng.normal(size=(n, d)), axis=0), np.cumsum(rng.normal(size=(m, d)), axis=0))
             for n, m, d in ((1, 1, 1), (1, 9, 3), (40, 37, 7), (300, 251, 7), (5, 5, 2))]
    cases.append((np.zeros((6, 2)), np.zeros((4, 2))))  # ties everywhere: the preference order decides
    for a, b in cases:
        cost, path = built.dtw_path_kernel(a, b)
        expected_cost, expected_path = dtw_kernels.dtw_path_kernel(a, b)
        assert cost == expected_cost
        assert np.array_equal(path, expected_path) and path.dtype == np.int64
        assert built.dtw_cost_kernel(a, b) == dtw_kernels.dtw_cost_kernel(a, b) == expected_cost
    assert np.isnan(built.dtw_cost_kernel(np.zeros((3, 2)), np.zeros((3, 3))))  # mismatched d: NaN, as numba's


def test_build_is_named_by_the_key_and_replaces_other_keys(folder, built):
    assert [path.name.split(".")[0] for path in folder.iterdir()] == [compiled_dtw.module_name()]
    assert built.dtw_cost_kernel(np.zeros((2, 1)), np.ones((3, 1))) == 3.0


def test_key_follows_the_kernel_source(tmp_path, monkeypatch):
    name = compiled_dtw.module_name()
    edited = tmp_path / "dtw_kernels.py"
    edited.write_bytes(compiled_dtw.KERNEL_SOURCE.read_bytes() + b"\n# edited\n")
    monkeypatch.setattr(compiled_dtw, "KERNEL_SOURCE", edited)
    assert compiled_dtw.module_name() != name
    monkeypatch.setattr(compiled_dtw, "_loaded", None)
    assert compiled_dtw.ahead_of_time_module() is None  # an edited source never runs a stale build
    assert compiled_dtw.kernels() == (dtw_kernels.dtw_path_kernel, dtw_kernels.dtw_cost_kernel)


def test_threaded_pairs_use_the_kernels_that_release_the_gil():
    assert compiled_dtw.kernels(threaded=True) == (dtw_kernels.dtw_path_kernel, dtw_kernels.dtw_cost_kernel)


def test_installed_build_runs_without_numba():
    if compiled_dtw.ahead_of_time_module() is None:
        pytest.skip("no ahead-of-time build for this checkout (install.sh builds it: python -m klfd.dtw.compiled)")
    code = ("import sys; from klfd.dtw.distance import dtw, dtw_cost; import numpy as np; "
            "c, p = dtw(np.zeros((5, 2)), np.ones((4, 2))); dtw_cost(np.zeros((5, 2)), np.ones((4, 2))); "
            "assert 'numba' not in sys.modules, 'numba imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
