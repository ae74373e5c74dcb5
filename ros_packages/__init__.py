"""The ROS 2 packages the demonstration files refer to, shipped with the
project (a folder of ROS packages: put it on ``ROS_PACKAGE_PATH``):

- ``klfd_description``: the arm's visual meshes (from ``pybullet_data``'s
  KUKA iiwa, unchanged) and the URDF of the arm with each tool, exactly as
  recorded on ``/robot_description``; meshes are named by
  ``package://klfd_description/meshes/...`` URIs, so a viewer on any
  machine finds them through ``ROS_PACKAGE_PATH``.
- ``klfd_msgs``: the message files of the project's own types
  (``klfd_msgs/msg/DemoEvent``, ``klfd_msgs/msg/BeanCounts``); the
  recorder writes these files' text as the MCAP schemas.

How Rerun and Foxglove resolve ``package://`` URIs: ``docs/ros-interop.md``.
This module uses the standard library only (every layer may import it).
"""

from __future__ import annotations

import re
from pathlib import Path

#: The folder holding the packages: the entry for ``ROS_PACKAGE_PATH``.
ROS_PACKAGE_PATH = Path(__file__).resolve().parent
DESCRIPTION_PACKAGE = "klfd_description"
MESSAGE_PACKAGE = "klfd_msgs"

_PACKAGE_URI = re.compile(r"package://([A-Za-z0-9_]+)/([^\"'<>\s]+)")


def package_dir(name: str) -> Path:
    """The folder of the shipped package ``name`` (``klfd_description`` or ``klfd_msgs``)."""
    path = ROS_PACKAGE_PATH / name
    if not (path / "package.xml").is_file():
        raise FileNotFoundError(f"{path}: no ROS package {name!r} shipped here (package.xml missing)")
    return path


def package_uri(package: str, relative: str) -> str:
    """``package://PACKAGE/RELATIVE`` (``relative`` a path inside the package, with ``/``)."""
    return f"package://{package}/{relative}"


def resolve_package_uris(text: str) -> str:
    """``text`` (e.g. a URDF) with every ``package://`` URI of a shipped
    package replaced by the absolute path of its file; URIs of other
    packages are left as they are."""

    def absolute(match: re.Match) -> str:
        package, relative = match.group(1), match.group(2)
        path = ROS_PACKAGE_PATH / package / relative
        return path.as_posix() if (ROS_PACKAGE_PATH / package / "package.xml").is_file() else match.group(0)

    return _PACKAGE_URI.sub(absolute, text)


def message_definition(type_name: str) -> str:
    """The ``.msg`` text of a shipped type, e.g. ``"klfd_msgs/msg/DemoEvent"``."""
    package, kind, name = type_name.split("/")
    if kind != "msg":
        raise ValueError(f"{type_name}: expected PACKAGE/msg/NAME")
    return (package_dir(package) / "msg" / f"{name}.msg").read_text()
