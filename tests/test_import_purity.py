"""The learning core stays pure: importing klfd (and every public name of it)
loads none of pybullet, rerun, mcap."""

import subprocess
import sys

FORBIDDEN = ("pybullet", "rerun", "mcap", "mcap_ros2", "foxglove")


def _modules_after(code: str) -> set[str]:
    script = code + "\nimport sys\nprint('\\n'.join(sorted(sys.modules)))"
    output = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    return set(output.split())


def _forbidden_in(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in FORBIDDEN)


def test_import_klfd_loads_no_simulation_viewer_or_file_format_package():
    assert _forbidden_in(_modules_after("import klfd")) == []


def test_every_public_name_loads_without_simulation_viewer_or_file_format_package():
    modules = _modules_after("import klfd\nfor name in klfd.__all__: getattr(klfd, name)")
    assert _forbidden_in(modules) == []


def test_command_line_entry_point_is_lazy():
    assert _forbidden_in(_modules_after("import klfd.cli.main")) == []
