"""The command line refuses what it cannot do in one line naming the
argument: a demonstration file given where a session directory is expected
(``klfd learn DIR/demos/000.mcap`` once printed a raw ``[Errno 20] Not a
directory: .../learn.rrd.part``), and an abbreviated option (``--smal`` was
taken as ``--small``): every parser of the project has ``allow_abbrev=False``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from workstation.cli.main import main

REPO = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("command", ["learn", "evaluate"])
def test_a_file_given_as_the_session_directory_is_named_in_one_line(tmp_path, capsys, command):
    demo = tmp_path / "demos" / "000.mcap"
    demo.parent.mkdir()
    demo.write_bytes(b"\x89MCAP0\r\n")
    assert main([command, str(demo)]) == 2  # learn starts its recording process first, then refuses
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"klfd {command}: {demo}: not a directory (a file); expected a session directory "
                   + ("(with demos/ and manifest.json)" if command == "learn" else "(manifest.json, demos/, model/)")]
    assert sorted(p.name for p in demo.parent.iterdir()) == ["000.mcap"]  # nothing written beside it


@pytest.mark.parametrize("argv", [
    ["teach", "sessions/scoop.toml", "--out", "x", "--smal"],
    ["learn", "x", "--no-rec"],
    ["evaluate", "x", "--tri", "3"],
])
def test_abbreviated_options_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert f"unrecognized arguments: {argv[-1] if argv[-1] != '3' else argv[-2]}" in err, err


def _parser_calls(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            if name in ("ArgumentParser", "add_parser"):
                yield node


def test_every_parser_refuses_abbreviations():
    files = [p for folder in ("workstation", "recorder", "evaluation", "viewer_blueprints", "klfd", "benchmarks")
             for p in (REPO / folder).rglob("*.py")]
    found = []
    for path in files:
        for call in _parser_calls(ast.parse(path.read_text(encoding="utf-8"))):
            allow = [k for k in call.keywords if k.arg == "allow_abbrev"]
            found.append((path.relative_to(REPO), call.lineno,
                          bool(allow) and isinstance(allow[0].value, ast.Constant) and allow[0].value.value is False))
    assert len(found) > 20
    assert [f"{path}:{line}" for path, line, ok in found if not ok] == []
