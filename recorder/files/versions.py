"""Software versions stored with every recording (session facts, §5.2.2 data)."""

from __future__ import annotations

import platform
from importlib import metadata

PACKAGES = ("klfd-workstation", "numpy", "pybullet", "mcap", "mcap-ros2-support", "rerun-sdk")


def software_versions() -> dict[str, str]:
    """``{"python": "3.11.7", "numpy": "2.4.0", ...}``; "unknown" where a
    package's metadata is missing."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "unknown"
    if versions["klfd-workstation"] == "unknown":
        import klfd  # noqa: PLC0415

        versions["klfd-workstation"] = klfd.__version__
    return versions
