"""The layers of the repository, read from the import graph.

Bottom to top: ``ros_packages`` (the shipped ROS packages, standard library
only) < ``klfd`` (the pure library) < ``recorder`` < ``evaluation`` <
``viewer_blueprints`` < ``workstation`` (the application). Every import of
every module counts, also those inside functions and
``importlib.import_module("...")`` with a literal name: a module imports only
its own layer and layers below it, ``ros_packages`` and ``klfd`` import none
of pybullet, rerun, mcap* or foxglove, and no two modules import each other, directly or round a
longer loop. Importing ``klfd`` (and each of its public names) and the command
line's entry point also loads none of those packages at run time.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
LAYERS = ("ros_packages", "klfd", "recorder", "evaluation", "viewer_blueprints", "workstation")
PURE_LAYERS = ("ros_packages", "klfd")
FORBIDDEN_IN_KLFD = ("pybullet", "rerun", "mcap", "foxglove")
"""Top-level names the pure layers never import (``mcap`` covers every ``mcap*``)."""
BUILT_MODULE_LOADERS = {"klfd.dtw.compiled": "klfd.dtw.<MODULE_PREFIX><hash>, the ahead-of-time DTW kernels it builds"}
"""Modules that load, by a computed name, a module they build, never one of
the sources: their partly-known names (``f"klfd.{module_name()}"``) are not
edges."""


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPOSITORY).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _source_files() -> dict[str, Path]:
    files = {}
    for layer in LAYERS:
        for path in sorted((REPOSITORY / layer).rglob("*.py")):
            files[_module_name(path)] = path
    return files


def _string_constants(tree: ast.Module) -> dict[str, str]:
    """Module-level ``NAME = "text"`` assignments (a module named through a constant)."""
    constants = {}
    for node in tree.body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        value = getattr(node, "value", None)
        if isinstance(value, ast.Constant) and isinstance(value.value, str):
            constants.update({target.id: value.value for target in targets if isinstance(target, ast.Name)})
    return constants


def _known_text(node, constants: dict[str, str]) -> tuple[str, bool] | None:
    """(the text of a string expression, whether all of it is known): a
    literal, a module-level constant, or an f-string's known beginning."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value, True
    if isinstance(node, ast.Name) and node.id in constants:
        return constants[node.id], True
    if isinstance(node, ast.JoinedStr):
        text = ""
        for part in node.values:
            if isinstance(part, ast.Constant):
                text += str(part.value)
            elif isinstance(part, ast.FormattedValue) and part.format_spec is None and \
                    isinstance(part.value, ast.Name) and part.value.id in constants:
                text += constants[part.value.id]
            else:
                return (text, False) if text else None
        return text, True
    return None


def _named_module(node, constants: dict[str, str]) -> str | None:
    """The module a string expression names: its text, or ``prefix*`` where
    only its beginning is known (``f"workstation.cli.{name}"``: any module
    under ``workstation.cli``)."""
    known = _known_text(node, constants)
    if known is None:
        return None
    text, complete = known
    return text if complete else text + "*"


def _literal_import_module(node: ast.Call, constants: dict[str, str]) -> str | None:
    function = node.func
    name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None)
    if name != "import_module" or not node.args:
        return None
    return _named_module(node.args[0], constants)


def _run_as_module(node: ast.List | ast.Tuple, constants: dict[str, str]) -> list[str]:
    """Modules a command line in a list names after ``-m`` (``[python, "-m", "pkg.mod", ...]``)."""
    names = []
    for flag, argument in zip(node.elts, node.elts[1:]):
        if isinstance(flag, ast.Constant) and flag.value == "-m":
            named = _named_module(argument, constants)
            if named:
                names.append(named)
    return names


def _imported_names(module: str, path: Path) -> list[tuple[str, int]]:
    """Every (dotted name, line) the module imports; ``from a import b`` gives
    ``a.b``. A module loaded by name (``importlib.import_module``) or run as a
    module (``-m NAME`` in a list of command-line arguments) counts as
    imported; a name only partly known ends in ``*``."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    constants = _string_constants(tree)
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            names.append((source, node.lineno))
            names += [(f"{source}.{alias.name}", node.lineno) for alias in node.names if alias.name != "*"]
        elif isinstance(node, ast.Call):
            literal = _literal_import_module(node, constants)
            if literal:
                names.append((literal, node.lineno))
        elif isinstance(node, (ast.List, ast.Tuple)):
            names += [(name, node.lineno) for name in _run_as_module(node, constants)]
    return names


def _targets(name: str, files: dict[str, Path]) -> list[str]:
    """The modules of this repository an imported name stands for: the
    module itself (a package run with ``-m`` runs its ``__main__``), or
    every module a ``prefix*`` name could be."""
    if name.endswith("*"):
        prefix = name[:-1]
        return sorted(m for m in files if m.startswith(prefix) and m != prefix.rstrip("."))
    if f"{name}.__main__" in files:
        return [name, f"{name}.__main__"]
    return [name] if name in files else []


def _import_graph():
    files = _source_files()
    edges: dict[str, set[str]] = {module: set() for module in files}
    external: dict[str, set[tuple[str, int]]] = {module: set() for module in files}
    lines: dict[tuple[str, str], int] = {}
    for module, path in files.items():
        for name, line in _imported_names(module, path):
            if name.split(".")[0] in LAYERS:
                if name.endswith("*") and module in BUILT_MODULE_LOADERS:
                    continue
                for target in _targets(name, files):
                    if target != module:
                        edges[module].add(target)
                        lines.setdefault((module, target), line)
            else:
                external[module].add((name.split(".")[0], line))
    # ``from a import b`` where b is a name, not a module, leaves only ``a``:
    # already an edge above, so nothing more to resolve.
    return files, edges, external, lines


def _layer(module: str) -> int:
    return LAYERS.index(module.split(".")[0])


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(start: str) -> None:
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))

    for module in sorted(edges):
        if module not in index:
            visit(module)
    return components


def _loop_through(component: list[str], edges: dict[str, set[str]]) -> list[str]:
    """One import loop inside a cycle, as ``a -> b -> ... -> a``."""
    members = set(component)
    start = component[0]
    path, seen = [start], {start}
    while True:
        following = sorted(edges[path[-1]] & members)
        if start in following and len(path) > 1:
            return path + [start]
        step = next((m for m in following if m not in seen), None)
        if step is None:
            return path + [following[0]] if following else path
        path.append(step)
        seen.add(step)


def test_every_package_module_is_seen():
    files = _source_files()
    assert "klfd.learning" in files and "workstation.cli.main" in files and "recorder.world.world" in files
    _, edges, _, _ = _import_graph()
    assert "workstation.chain" in edges["workstation.cli.run"]  # an import inside a function
    assert "recorder.world.assets" in edges["recorder.world.world"]  # ``from recorder.world import assets``
    # ``importlib.import_module(f"workstation.cli.{name}")``
    assert "workstation.cli.run" in edges["workstation.cli.main"]
    assert "recorder.daemon.__main__" in edges["recorder.teacher.teach_session"]  # ``[python, "-m", DAEMON_PROCESS]``


def _names_in(tmp_path, source: str) -> set[str]:
    path = tmp_path / "probe.py"
    path.write_text(source)
    return {name for name, _ in _imported_names("recorder.probe", path)}


def test_a_module_named_in_a_string_counts_as_imported(tmp_path):
    """Run as a module in a subprocess's arguments, or loaded by name through
    a literal, a constant or an f-string: each is an import of that module."""
    source = """
import importlib, subprocess, sys
PACKAGE = "workstation.cli"
ENTRY = "workstation.cli.main"
subprocess.run([sys.executable, "-m", "workstation.cli.main", "daemon"])
subprocess.Popen((sys.executable, "-m", ENTRY))
importlib.import_module("viewer_blueprints.teaching_recording")
importlib.import_module(f"{PACKAGE}.{name}")
importlib.import_module(f"evaluation.{name}")
command = ["-m", f"{PACKAGE}.run"]
"""
    assert _names_in(tmp_path, source) >= {"workstation.cli.main", "viewer_blueprints.teaching_recording",
                                           "workstation.cli.*", "evaluation.*", "workstation.cli.run"}
    assert _names_in(tmp_path, 'print("-m", "x")\nhelp = "python -m workstation.cli.main"\n') == set()
    files = {"workstation.cli": Path(), "workstation.cli.main": Path(), "workstation.cli.run": Path(),
             "recorder.daemon": Path(), "recorder.daemon.__main__": Path()}
    assert _targets("workstation.cli.*", files) == ["workstation.cli.main", "workstation.cli.run"]
    assert _targets("recorder.daemon", files) == ["recorder.daemon", "recorder.daemon.__main__"]


def test_no_module_imports_a_layer_above_its_own():
    files, edges, _, lines = _import_graph()
    upward = [
        f"{files[module].relative_to(REPOSITORY)}:{lines[(module, target)]}: {module} imports {target}"
        for module in sorted(edges)
        for target in sorted(edges[module])
        if _layer(target) > _layer(module)
    ]
    assert upward == [], "imports that go up a layer (" + " < ".join(LAYERS) + "):\n" + "\n".join(upward)


def test_klfd_imports_no_simulation_viewer_or_file_format_package():
    files, _, external, _ = _import_graph()
    found = [
        f"{files[module].relative_to(REPOSITORY)}:{line}: {module} imports {name}"
        for module in sorted(external)
        if module.split(".")[0] in PURE_LAYERS
        for name, line in sorted(external[module])
        if name.startswith(FORBIDDEN_IN_KLFD)
    ]
    assert found == [], "\n".join(found)


def test_no_import_cycles_between_modules():
    _, edges, _, _ = _import_graph()
    cycles = _cycles(edges)
    assert cycles == [], "import cycles:\n" + "\n".join(" -> ".join(_loop_through(c, edges)) for c in cycles)


def test_the_cycle_finder_reports_a_loop():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(edges) == [["a", "b", "c"]]
    assert _loop_through(["a", "b", "c"], edges) == ["a", "b", "c", "a"]


RUNTIME_FORBIDDEN = ("pybullet", "rerun", "mcap", "mcap_ros2", "foxglove")


def _modules_after(code: str) -> set[str]:
    script = code + "\nimport sys\nprint('\\n'.join(sorted(sys.modules)))"
    output = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    return set(output.split())


def _forbidden_in(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in RUNTIME_FORBIDDEN)


def test_import_klfd_loads_no_simulation_viewer_or_file_format_package():
    assert _forbidden_in(_modules_after("import klfd")) == []


def test_every_public_name_loads_without_simulation_viewer_or_file_format_package():
    modules = _modules_after("import klfd\nfor name in klfd.__all__: getattr(klfd, name)")
    assert _forbidden_in(modules) == []


def test_command_line_entry_point_is_lazy():
    assert _forbidden_in(_modules_after("import workstation.cli.main")) == []
