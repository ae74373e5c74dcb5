"""Software versions: stored with every recording (session facts, §5.2.2
data), as columns of the metrics table (``evaluation.metrics_table``) and in the run
report (``workstation.run_report``). The one place versions are looked up."""

from __future__ import annotations

import platform
from importlib import metadata

PACKAGES = ("klfd-workstation", "numpy", "pybullet", "mcap", "mcap-ros2-support", "rerun-sdk")
"""Distributions whose versions a recording stores."""


def package_version(name: str) -> str:
    """Installed version of distribution ``name``; ``"python"`` gives the
    interpreter's; "unknown" where the metadata is missing (for
    ``klfd-workstation`` run from a source tree: ``klfd.__version__``)."""
    if name == "python":
        return platform.python_version()
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        if name == "klfd-workstation":
            import klfd

            return klfd.__version__
        return "unknown"


def software_versions(packages=PACKAGES) -> dict[str, str]:
    """``{"python": "3.11.7", "klfd-workstation": "0.1.0", "numpy": "2.4.0", ...}``
    for the interpreter and each of ``packages``."""
    return {"python": package_version("python"), **{name: package_version(name) for name in packages}}
