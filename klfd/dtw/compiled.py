"""The DTW kernels compiled ahead of time (``docs/cold-start.md``).

``klfd.dtw.kernels`` holds the kernels as numba functions. Compiled with
``numba.njit`` they cost every new process about 1.4 CPU seconds before the
first DTW (importing numba, then loading its on-disk cache, which imports
and registers numba's whole code generator), more than the rest of a
6-demonstration ``klfd learn``. :func:`build` compiles the same functions
once, at install time, with ``numba.pycc`` into an extension module next to
this file; importing it takes under a millisecond and needs no numba.

The module's name carries a key of what it was compiled from: the text of
``klfd/dtw/kernels.py``, the CPU it was compiled for (machine code for this
host's instruction set) and the numpy version. :func:`kernels` imports the
module of the current key, so an edited kernel file, another CPU or another
numpy never runs a stale build: it falls back to the numba functions (and
``python -m klfd.dtw.compiled`` builds the module again). The results are
the same bit for bit either way (same source, same LLVM, no fast-math).

Exception: the ahead-of-time functions keep the GIL, so
``klfd.dtw.pairwise_dtw_costs(..., n_threads > 1)`` uses the numba ones.

Usage::

    python -m klfd.dtw.compiled          # build (install.sh runs it)
"""

from __future__ import annotations

import hashlib
import importlib
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
KERNEL_SOURCE = HERE / "kernels.py"
MODULE_PREFIX = "_dtw_ahead_"

_loaded: tuple | None = None


def _cpu_identity() -> str:
    """This CPU's model and instruction-set flags (Linux), else the platform's names."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
            lines = [line for line in info.read(65536).splitlines() if line.startswith(("model name", "flags"))][:2]
        if lines:
            return "\n".join(lines)
    except OSError:
        pass
    return f"{platform.machine()} {platform.processor()}"


def module_name() -> str:
    """Name of the ahead-of-time module for the current kernels, CPU and numpy."""
    import numpy

    key = hashlib.sha256()
    for part in (KERNEL_SOURCE.read_bytes(), _cpu_identity().encode(), numpy.__version__.encode()):
        key.update(part)
        key.update(b"\0")
    return MODULE_PREFIX + key.hexdigest()[:16]


def ahead_of_time_module():
    """The compiled module for the current key, or None when it is not built."""
    try:
        return importlib.import_module(f"{__package__}.{module_name()}")
    except ImportError:
        return None


def kernels(threaded: bool = False) -> tuple:
    """(path kernel, cost kernel): ``(a, b) -> (cost, path)`` and ``(a, b) -> cost``
    for C-contiguous float64 ``a`` (n, d) and ``b`` (m, d) (``klfd.dtw.kernels``).

    The ahead-of-time build when it exists for the current key, else the numba
    functions; ``threaded=True`` always gives the numba ones (they release the GIL).
    """
    global _loaded
    if threaded:
        from klfd.dtw import kernels as dtw_kernels

        return dtw_kernels.dtw_path_kernel, dtw_kernels.dtw_cost_kernel
    if _loaded is None:
        module = ahead_of_time_module()
        if module is not None:
            _loaded = (module.dtw_path_kernel, module.dtw_cost_kernel)
        else:
            _loaded = kernels(threaded=True)
    return _loaded


def build(output_dir: Path = HERE) -> Path:
    """Compile ``klfd.dtw.kernels`` into ``output_dir/<module_name()>.<suffix>``
    (host CPU), remove builds of other keys there, and return the new file.
    Needs numba and a C compiler; takes about 10 CPU seconds."""
    import warnings

    from klfd.dtw import kernels as dtw_kernels

    name = module_name()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc announces its own (pending) deprecation
        from numba.pycc import CC

        compiler = CC(name)
        compiler.output_dir = str(output_dir)
        compiler.target_cpu = "host"
        compiler.verbose = False
        compiler.export("dtw_path_kernel",
                        "Tuple((f8, i8[:, :]))(f8[:, ::1], f8[:, ::1])")(dtw_kernels.dtw_path_kernel.py_func)
        compiler.export("dtw_cost_kernel", "f8(f8[:, ::1], f8[:, ::1])")(dtw_kernels.dtw_cost_kernel.py_func)
        compiler.compile()
    built = [path for path in Path(output_dir).glob(f"{name}.*") if path.suffix in (".so", ".pyd")]
    if not built:
        raise RuntimeError(f"{output_dir}: numba.pycc wrote no {name} module")
    for path in Path(output_dir).glob(f"{MODULE_PREFIX}*"):
        if not path.name.startswith(name + "."):
            path.unlink(missing_ok=True)
    return built[0]


def main() -> int:
    """Build the module and print where it went."""
    path = build()
    print(f"compiled the DTW kernels ahead of time into {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
