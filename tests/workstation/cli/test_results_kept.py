"""``klfd learn`` and ``klfd evaluate`` never overwrite earlier results
silently (recorder/files/earlier_results.py): run twice, the first run's files
are moved whole into DIR/earlier/1/ and the command says so."""

from __future__ import annotations

import pytest

from workstation.cli.main import main

pytestmark = pytest.mark.slow  # uses the recorded small scooping session (tests/conftest.py)


def test_learning_again_keeps_the_earlier_models(learned_small_scoop, capsys):
    directory = learned_small_scoop
    first = {name: (directory / "model" / name).read_bytes()
             for name in ("klfd.spd.json", "klfd_paper.spd.json", "gmm_gmr.json")}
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


# -- nothing lost when a run fails or another one runs (recorder/files/earlier_results.py, results_lock.py)

import errno  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402
from pathlib import Path  # noqa: E402

import klfd  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
MODELS = ("klfd.spd.json", "klfd_paper.spd.json", "gmm_gmr.json")


def _models(directory):
    return {name: (directory / "model" / name).read_bytes() for name in MODELS}


def _earlier_sets(directory):
    folder = directory / "earlier"
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def _environment():
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _klfd(*arguments):
    return subprocess.Popen([sys.executable, "-m", "workstation.cli.main", *arguments], env=_environment(),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_full_disk_while_learning_keeps_the_current_models(learned_small_scoop, capsys, monkeypatch):
    directory = learned_small_scoop
    before, earlier = _models(directory), _earlier_sets(directory)

    def full_disk(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr("klfd.gmm_gmr.gmm_gmr.write_text", full_disk)  # the last model written
    assert main(["learn", str(directory), "--no-recording", "--threshold", "0.02"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0], err
    assert _models(directory) == before and _earlier_sets(directory) == earlier
    assert not list(directory.glob(".staging-*")) and not (directory / ".results.lock").exists()


HOLDER = textwrap.dedent("""
    import sys, time
    from recorder.files.results_lock import results_lock
    with results_lock(sys.argv[1], "klfd learn"):
        print("held", flush=True)
        time.sleep(120)
""")


def test_learn_and_evaluate_are_refused_while_another_run_holds_the_directory(learned_small_scoop, capsys):
    directory = learned_small_scoop
    before, earlier = _models(directory), _earlier_sets(directory)
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(directory)], env=_environment(),
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        for command in (["learn", str(directory), "--no-recording"],
                        ["evaluate", str(directory), "--methods", "klfd", "--trials", "1", "--quiet"]):
            assert main(command) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert err == [f"klfd {command[0]}: {directory}: klfd learn (pid {holder.pid}) is writing results here; "
                           f"one klfd learn or evaluate per session directory at a time "
                           f"(lock {directory / '.results.lock'})"], err
    finally:
        holder.kill()
        holder.wait()
    assert _models(directory) == before and _earlier_sets(directory) == earlier


def test_two_learns_at_once_leave_a_whole_current_set_and_whole_earlier_sets(learned_small_scoop):
    directory = learned_small_scoop
    runs = [_klfd("learn", str(directory), "--no-recording", "--threshold", threshold)
            for threshold in ("0.01", "0.02")]
    outcomes = [(run.wait(timeout=600), run.stderr.read()) for run in runs]
    for code, err in outcomes:
        assert code == 0 or (code == 2 and "is writing results here" in err and len(err.strip().splitlines()) == 1), err
        assert "Traceback" not in err and "FileNotFoundError" not in err
    assert any(code == 0 for code, _ in outcomes)
    klfd.SPD.load(directory / "model" / "klfd.spd.json")
    klfd.SPD.load(directory / "model" / "klfd_paper.spd.json")
    klfd.GMMGMR.load(directory / "model" / "gmm_gmr.json")
    for name in _earlier_sets(directory):
        models = directory / "earlier" / name / "model"
        if models.is_dir():  # an earlier set of models (the others are evaluations')
            assert {p.name for p in models.iterdir()} == set(MODELS), name  # whole
    assert not list(directory.glob(".staging-*"))


def test_two_evaluations_at_once_never_collide_on_an_earlier_folder(learned_small_scoop):
    directory = learned_small_scoop
    command = ["evaluate", str(directory), "--methods", "klfd", "--trials", "1", "--goal", "1.0,0", "--workers", "1",
               "--quiet", "--no-recording"]
    runs = [_klfd(*command, "--seed", seed) for seed in ("1", "2")]
    outcomes = [(run.wait(timeout=600), run.stderr.read()) for run in runs]
    for code, err in outcomes:
        assert "File exists" not in err and "Traceback" not in err, err
        assert code == 1 or (code == 2 and "is writing results here" in err), err  # 1: the goal is not reached
    assert (directory / "metrics.csv").is_file() and (directory / "metrics.parquet").is_file()


def test_an_unreachable_goal_is_refused_before_anything_is_moved(learned_small_scoop, capsys):
    directory = learned_small_scoop
    (directory / "metrics.csv").write_text("the current evaluation\n")
    (directory / "goal_map").mkdir(exist_ok=True)
    (directory / "goal_map" / "summary.txt").write_text("the current goal map\n")
    earlier = _earlier_sets(directory)
    assert main(["evaluate", str(directory), "--goal", "5,5", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("klfd evaluate: --goal 5,5: the scoop's start pose at goal "
                                               "(5.000, 5.000)") and "out of the arm's reach" in err[0], err
    assert (directory / "metrics.csv").read_text() == "the current evaluation\n"
    assert (directory / "goal_map" / "summary.txt").read_text() == "the current goal map\n"
    assert _earlier_sets(directory) == earlier


def test_a_learn_killed_after_writing_its_models_leaves_the_current_ones(learned_small_scoop, capsys):
    import signal
    import time

    directory = learned_small_scoop
    before, earlier = _models(directory), _earlier_sets(directory)
    run = _klfd("learn", str(directory), "--threshold", "0.015")  # with learn.rrd: the models wait for it
    deadline = time.monotonic() + 300
    while not list(directory.glob(".staging-learn-*/model/klfd_paper.spd.json")):
        assert run.poll() is None and time.monotonic() < deadline, run.stderr.read()
        time.sleep(0.02)
    os.kill(run.pid, signal.SIGKILL)
    run.wait()
    assert _models(directory) == before and _earlier_sets(directory) == earlier
    assert main(["learn", str(directory), "--no-recording"]) == 0  # the dead run's lock and staging taken over
    assert not list(directory.glob(".staging-*"))
    assert ("kept the earlier model/gmm_gmr.json, model/klfd.spd.json, model/klfd_paper.spd.json"
            in capsys.readouterr().out)
