"""`klfd evaluate` on a small recorded session: writes metrics.csv/parquet and
evaluate.rrd (+ .rbl) that read back, prints the Table 1-like summary, and
names what failed on bad input (unknown method, missing or malformed model
file, missing session, a goal the arm cannot reach)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from evaluation.report import COLUMNS, VERSION_COLUMNS
from workstation.cli.main import main

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def session(learned_small_scoop):
    """A small scooping session with both models learned from it (tests/conftest.py)."""
    directory = learned_small_scoop
    assert (directory / "model/klfd.spd.json").is_file() and (directory / "model/gmm_gmr.json").is_file()
    return directory


def _copy(session, tmp_path) -> Path:
    target = tmp_path / "session"
    shutil.copytree(session, target)
    return target


@pytest.mark.slow
def test_evaluate_writes_metrics_and_recording_that_read_back(session, tmp_path, capsys):
    directory = _copy(session, tmp_path)
    code = main(["evaluate", str(directory), "--trials", "2", "--replays", "1", "--workers", "2", "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    frame = pd.read_parquet(directory / "metrics.parquet")
    assert list(frame.columns) == COLUMNS + VERSION_COLUMNS
    assert list(frame["method"]) == ["demos", "demos", "klfd", "klfd", "klfd_paper", "klfd_paper", "gmm_gmr", "gmm_gmr"]
    assert frame["completed"].all(), list(frame["reason"])
    facts = json.loads((directory / "manifest.json").read_text())["session"]
    held_out = "held-out ({:.3f}, {:.3f})".format(*facts["evaluation_goal"])
    taught = {"teach ({:.3f}, {:.3f})".format(*goal) for goal in facts["teaching_goals"]}
    assert set(frame.loc[frame["method"] != "demos", "location"]) == {held_out}
    assert set(frame.loc[frame["method"] == "demos", "location"]) == taught
    assert list(frame.loc[frame["method"] == "demos", "source"]) == ["demos/000.mcap", "demos/001.mcap"]
    # the demonstrations replayed where they were taught follow their path closely; learned skills at the
    # held-out goal may touch the bowl on the way (contact shows in their tracking error)
    assert (frame.loc[frame["method"] == "demos", "tracking_error_m"] < 0.005).all()
    assert frame["tracking_error_m"].notna().all()
    csv = pd.read_csv(directory / "metrics.csv")
    assert len(csv) == 8 and list(csv.columns) == list(frame.columns)
    assert "Demonstrations" in captured.out and "Learned skills (KLfD)" in captured.out
    assert "Learned skills (KLfD, paper)" in captured.out
    assert "scoop (g)" in captured.out

    from viewer_blueprints.robot_model import JOINT_TRANSFORMS
    from viewer_blueprints.rrd_contents import blueprint_views, entity_rows, timeline_names

    rrd = directory / "evaluate.rrd"
    assert {"trial", "sim_time"} <= timeline_names(rrd)
    rows = entity_rows(rrd)
    per_trial = entity_rows(rrd, "trial")
    assert per_trial["/trials"] == 8 and per_trial["/world/planned_path"] == 8
    assert rows["/world/beans"] > 8 * 2  # frames during every trial and one at its end
    over_time = entity_rows(rrd, "sim_time")
    assert over_time["/beans/grams_in_spoon"] > 8 * 10
    assert over_time["/world/tool"] == over_time["/beans/grams_in_spoon"]
    assert any(path == JOINT_TRANSFORMS or path.startswith(JOINT_TRANSFORMS + "/") for path in rows)
    kinds = {view["kind"] for view in blueprint_views(directory / "evaluate.rbl")}
    assert {"3D", "TimeSeries", "TextLog"} <= kinds
    verify = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(rrd)], capture_output=True)
    assert verify.returncode == 0, verify.stderr


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_unknown_method_is_named(session, capsys):
    assert main(["evaluate", str(session), "--methods", "klfd,dmp"]) == 2
    err = capsys.readouterr().err
    assert "--methods" in err and "'dmp'" in err and "gmm_gmr" in err


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_missing_model_file_names_it(session, tmp_path, capsys):
    directory = _copy(session, tmp_path)
    (directory / "model/gmm_gmr.json").unlink()
    assert main(["evaluate", str(directory), "--methods", "gmm_gmr"]) == 2
    err = capsys.readouterr().err
    assert "gmm_gmr.json" in err and "klfd learn" in err


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_malformed_model_file_names_it(session, tmp_path, capsys):
    directory = _copy(session, tmp_path)
    document = json.loads((directory / "model/klfd.spd.json").read_text())
    document["version"] = 99
    (directory / "model/klfd.spd.json").write_text(json.dumps(document))
    assert main(["evaluate", str(directory), "--methods", "klfd"]) == 2
    err = capsys.readouterr().err
    assert "klfd.spd.json" in err and "version" in err
    (directory / "model/klfd.spd.json").write_text("{not json")
    assert main(["evaluate", str(directory), "--methods", "klfd"]) == 2
    assert "klfd.spd.json" in capsys.readouterr().err


@pytest.mark.slow  # uses the recorded session (teach --small + learn, ~8 s once)
def test_missing_session_and_bad_goal_are_named(tmp_path, session, capsys):
    assert main(["evaluate", str(tmp_path / "nowhere")]) == 2
    assert "nowhere" in capsys.readouterr().err
    assert main(["evaluate", str(session), "--goal", "far"]) == 2
    assert "--goal" in capsys.readouterr().err


@pytest.mark.slow
def test_unreachable_goal_is_recorded_as_not_completed_with_its_reason(session, tmp_path, capsys):
    directory = _copy(session, tmp_path)
    code = main(["evaluate", str(directory), "--methods", "klfd", "--trials", "1", "--goal", "1.0,0",
                 "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 1  # nothing completed
    frame = pd.read_csv(directory / "metrics.csv")
    assert not frame["completed"].any()
    assert "reach" in frame["reason"][0]
    assert "not completed: klfd at held-out (1.000, 0.000)" in err and "reach" in err
    assert (directory / "evaluate.rrd").is_file()  # the recording still lists the failed trial
