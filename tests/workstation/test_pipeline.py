"""``klfd run``: the whole chain with the smallest settings (profile ``tiny``),
interrupted with Ctrl-C after its first stage and resumed; then every artefact
exists and reads back."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from recorder.world.skills import RUN_SKILLS as SKILLS

pytestmark = pytest.mark.slow


def _klfd(log: Path, *args: str, **kwargs) -> subprocess.Popen:
    """``klfd ARGS`` with its output in ``log`` (a file, not a pipe: a pipe
    nobody reads fills up and stalls the run)."""
    with open(log, "w") as stream:
        return subprocess.Popen([sys.executable, "-m", "workstation.cli.main", *args], stdout=stream,
                                stderr=subprocess.STDOUT, text=True, **kwargs)


def _wait_for_stage(ledger: Path, stage: str, process: subprocess.Popen, log: Path, timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"klfd run ended early:\n{log.read_text()}")
        if ledger.exists():
            stages = json.loads(ledger.read_text())["stages"]
            if stages.get(stage, {}).get("status") == "done":
                return
        time.sleep(0.2)
    raise AssertionError(f"stage {stage} not done within {timeout} s")


@pytest.fixture(scope="module")
def resumed_run(tmp_path_factory):
    """A tiny run interrupted after teach-scoop, then run again to the end.

    The first run starts with SIGINT ignored, as a background job of a
    non-interactive shell (or a CI runner) inherits it: Ctrl-C must stop the
    chain whatever the disposition it started with (workstation/interrupts.py)."""
    base = tmp_path_factory.mktemp("run")
    run_dir = base / "tiny"
    first_log, second_log = base / "first.log", base / "second.log"
    first = _klfd(first_log, "run", "--profile", "tiny", "--out", str(run_dir), start_new_session=True,
                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    _wait_for_stage(run_dir / "run.json", "teach-scoop", first, first_log)
    scoop_files = {p: p.stat().st_mtime_ns for p in (run_dir / "scoop" / "demos").glob("*.mcap")}
    os.killpg(first.pid, signal.SIGINT)
    first.wait(timeout=120)
    first_stages = json.loads((run_dir / "run.json").read_text())["stages"]
    second = _klfd(second_log, "run", "--profile", "tiny", "--out", str(run_dir))
    second.wait(timeout=900)
    return (run_dir, first.returncode, first_log.read_text(), second.returncode, second_log.read_text(), scoop_files,
            first_stages)


def test_interrupted_run_stops_and_resumes_without_redoing_completed_stages(resumed_run):
    run_dir, first_code, first_output, second_code, second_output, scoop_files, first_stages = resumed_run
    assert first_code == 130, first_output
    assert "klfd run: interrupted" in first_output
    assert first_stages["teach-scoop"]["status"] == "done"
    assert all(record["status"] != "done" for name, record in first_stages.items() if name != "teach-scoop")
    assert second_code == 0, second_output
    assert "teach-scoop: done earlier, kept" in second_output
    assert scoop_files, "teach-scoop recorded no demonstration before the interruption"
    assert {p: p.stat().st_mtime_ns for p in scoop_files} == scoop_files
    stages = json.loads((run_dir / "run.json").read_text())["stages"]
    assert all(record["status"] == "done" for record in stages.values()), stages
    assert ({f"{kind}-{skill}" for kind in ("teach", "learn", "evaluate") for skill in SKILLS} | {"letters"}
            <= set(stages))


def test_every_recording_and_model_reads_back(resumed_run):
    from rerun.chunk import RrdReader

    from klfd.spd.model import SPD
    from recorder.files.session_reader import read_session

    run_dir = resumed_run[0]
    for skill in SKILLS:
        session = run_dir / skill
        assert len(read_session(session)) >= 2
        spd = SPD.load(session / "model" / "klfd.spd.json")
        assert spd.means.shape[1] == 7 and len(spd.means) >= 2
        for name in ("teach.rrd", "learn.rrd", "evaluate.rrd"):
            assert (session / name).stat().st_size > 0
            assert RrdReader(str(session / name)).recordings(), f"{session / name} holds no recording"
            assert (session / name).with_suffix(".rbl").exists()
    from klfd.gmm_gmr.gmm_gmr import GMMGMR

    assert GMMGMR.load(run_dir / "scoop" / "model" / "gmm_gmr.json").means.shape[1] == 8


def test_metrics_and_letters_tables_read_back(resumed_run):
    import pandas as pd

    run_dir = resumed_run[0]
    for skill in SKILLS:
        csv = pd.read_csv(run_dir / skill / "metrics.csv")
        parquet = pd.read_parquet(run_dir / skill / "metrics.parquet")
        assert len(csv) == len(parquet) > 0
        assert set(csv["skill"]) == {skill}
        assert {"demos", "klfd"} <= set(csv["method"])
    letters = pd.read_csv(run_dir / "letters" / "letters.csv")
    assert set(letters["letter"]) == {"P", "M"}
    assert {"demos", "klfd", "gmm_gmr"} <= set(letters["method"])


def test_report_shows_tables_figures_and_how_to_open_each_recording(resumed_run):
    run_dir = resumed_run[0]
    report = (run_dir / "report.md").read_text()
    page = (run_dir / "report.html").read_text()
    assert "Learned skills (KLfD)" in report and "paper 38.4 (7.3)" in report
    assert "(a) Trajectory input" in report and "(b) KLfD by input type" in report
    recordings = [r for r in sorted(run_dir.rglob("*.rrd")) if ".incomplete-" not in str(r.relative_to(run_dir))]
    assert len(recordings) == 3 * len(SKILLS) + 1  # teach, learn, evaluate per skill; letters
    for recording in recordings:
        assert f"klfd view {recording}" in report
    for image in (run_dir / "letters" / "fig14a.png", run_dir / "fig15_scoop.png"):
        assert image.exists() and os.path.relpath(image, run_dir) in report
    assert page.startswith("<!doctype html>") and "<table>" in page and "Learned skills (KLfD)" in page
    # the skill of two objects: its table of grams in the cup and scooped per method
    assert "scoop_pour" in SKILLS and "| method | grams in the cup | grams scooped | completed |" in report
    assert "| Learned skills (TP-KLfD) |" in report
