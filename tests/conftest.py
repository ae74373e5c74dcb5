"""Test-wide settings: small linear algebra single-threaded, no analytics."""

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(variable, "1")
os.environ.setdefault("RERUN_DISABLE_ANALYTICS", "1")
