"""The layers of the repository, read from the import graph.

Bottom to top: ``klfd`` (the pure library) < ``recorder`` < ``evaluation`` <
``viewer_blueprints`` < ``workstation`` (the application). Every import of
every module counts, also those inside functions and
``importlib.import_module("...")`` with a literal name: a module imports only
its own layer and layers below it, ``klfd`` imports none of pybullet, rerun,
mcap* or foxglove, and no two modules import each other, directly or round a
longer loop. Importing ``klfd`` (and each of its public names) and the command
line's entry point also loads none of those packages at run time.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
LAYERS = ("klfd", "recorder", "evaluation", "viewer_blueprints", "workstation")
FORBIDDEN_IN_KLFD = ("pybullet", "rerun", "mcap", "foxglove")
"""Top-level names ``klfd`` never imports (``mcap`` covers every ``mcap*``)."""


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPOSITORY).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _source_files() -> dict[str, Path]:
    files = {}
    for layer in LAYERS:
        for path in sorted((REPOSITORY / layer).rglob("*.py")):
            files[_module_name(path)] = path
    return files


def _literal_import_module(node: ast.Call) -> str | None:
    function = node.func
    name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None)
    if name != "import_module" or not node.args:
        return None
    argument = node.args[0]
    if isinstance(argument, ast.Constant) and isinstance(argument.value, str):
        return argument.value
    if isinstance(argument, ast.JoinedStr) and argument.values and isinstance(argument.values[0], ast.Constant):
        return str(argument.values[0].value).rstrip(".") or None
    return None


def _imported_names(module: str, path: Path) -> list[tuple[str, int]]:
    """Every (dotted name, line) the module imports; ``from a import b`` gives ``a.b``."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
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
            literal = _literal_import_module(node)
            if literal:
                names.append((literal, node.lineno))
    return names


def _import_graph():
    files = _source_files()
    edges: dict[str, set[str]] = {module: set() for module in files}
    external: dict[str, set[tuple[str, int]]] = {module: set() for module in files}
    lines: dict[tuple[str, str], int] = {}
    for module, path in files.items():
        for name, line in _imported_names(module, path):
            if name.split(".")[0] in LAYERS:
                if name in files and name != module:
                    edges[module].add(name)
                    lines.setdefault((module, name), line)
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
    assert "workstation.cli" in edges["workstation.cli.main"]  # ``importlib.import_module(f"workstation.cli.{name}")``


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
        if _layer(module) == 0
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
