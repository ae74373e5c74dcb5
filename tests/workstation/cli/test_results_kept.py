"""``klfd learn`` and ``klfd evaluate`` never overwrite earlier results
silently (recorder/files/earlier_results.py): run twice, the first run's files
are moved whole into DIR/earlier/1/ and the command says so."""

from __future__ import annotations

import pytest

from workstation.cli.main import main

pytestmark = pytest.mark.slow  # uses the recorded small scooping session (tests/conftest.py)


def test_learning_again_keeps_the_earlier_models(learned_small_scoop, capsys):
    directory = learned_small_scoop
    first = {name: (directory / "model" / name).read_bytes() for name in ("klfd.spd.json", "klfd_paper.spd.json", "gmm_gmr.json")}
    assert main(["learn", str(directory), "--no-recording", "--threshold", "0.01"]) == 0
    out = capsys.readouterr().out
    kept = directory / "earlier" / "1"
    assert f"kept the earlier model/gmm_gmr.json, model/klfd.spd.json, model/klfd_paper.spd.json in {kept}/" in out
    assert {name: (kept / "model" / name).read_bytes() for name in first} == first
    assert (directory / "model" / "klfd.spd.json").read_bytes() != first["klfd.spd.json"]  # another threshold


def test_evaluating_again_keeps_the_earlier_metrics(learned_small_scoop, capsys):
    directory = learned_small_scoop
    command = ["evaluate", str(directory), "--methods", "klfd", "--trials", "1", "--goal", "1.0,0", "--workers", "1",
               "--quiet", "--no-recording"]
    assert main(command) == 1  # unreachable along the path (the start pose is reachable): nothing completes, quickly
    first = (directory / "metrics.csv").read_bytes()
    assert "kept the earlier" not in capsys.readouterr().err
    assert main(command + ["--seed", "5"]) == 1
    err = capsys.readouterr().err
    numbers = sorted(int(p.name) for p in (directory / "earlier").iterdir())
    kept = directory / "earlier" / str(numbers[-1])
    assert f"kept the earlier metrics.csv, metrics.parquet in {kept}/" in err
    assert (kept / "metrics.csv").read_bytes() == first
    assert (directory / "metrics.csv").is_file() and (directory / "metrics.parquet").is_file()
