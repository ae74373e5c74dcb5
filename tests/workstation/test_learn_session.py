"""``klfd learn DIR`` (workstation/learn_session.py, workstation/cli/learn.py)
on sessions recorded by the real teaching daemon: models and learn.rrd are
written and read back, a corrupt demonstration file is skipped with its name
printed, too few usable demonstrations is a one-line error, a keyframe-only
session says why it has no GMM+GMR, and a headless screenshot of learn.rrd
with its blueprint is not blank."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import klfd
from recorder.teacher.session_config import load_session
from recorder.teacher.teach_session import teach_session
from tests.viewer_blueprints.view_screenshots import has_mesa, screenshot
from viewer_blueprints.rrd_contents import column_values, entity_rows, timeline_names
from workstation.cli.main import main

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
pytestmark = pytest.mark.slow


def _record(session_file: str, out: Path, **changes) -> Path:
    config = dataclasses.replace(load_session(SESSIONS / session_file, small=True), **changes)
    teach_session(config, out, small=True, progress=False)
    return out


@pytest.fixture(scope="module")
def scoop_session(tmp_path_factory):
    """Four short scooping demonstrations (two per location, few beans)."""
    return _record("scoop.toml", tmp_path_factory.mktemp("scoop") / "session", demos_per_location=2, n_beans=20)


@pytest.fixture(scope="module")
def learned(scoop_session, tmp_path_factory):
    """The session with demos/003.mcap cut short (as a crash mid-write
    would), learned with ``klfd learn``."""
    directory = tmp_path_factory.mktemp("learned") / "session"
    shutil.copytree(scoop_session, directory)
    target = directory / "demos" / "003.mcap"
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 3])
    return directory


def _learn(capsys, directory, *extra):
    code = main(["learn", str(directory), *extra])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def learn_output(learned):
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["learn", str(learned)])
    return code, out.getvalue(), err.getvalue()


def test_corrupt_file_is_skipped_with_its_name_and_the_rest_is_learned(learned, learn_output):
    code, out, err = learn_output
    assert code == 0, err
    assert "003.mcap" in err and "warning" in err
    assert "demonstrations used: 3 (000.mcap TD, 001.mcap TD, 002.mcap TD)" in out
    assert "keyframes per demonstration: " in out and "clusters" in out and "time: " in out


def test_models_are_written_and_load(learned, learn_output):
    spd = klfd.SPD.load(learned / "model" / "klfd.spd.json")
    gmm = klfd.GMMGMR.load(learned / "model" / "gmm_gmr.json")
    assert spd.means.shape[1] == 7 and spd.quaternion_start == 3
    assert gmm.aligned_states.shape[0] == 3 and gmm.means.shape[1] == 8
    assert f"SPD (aligned): {spd.means.shape[0]} clusters" in learn_output[1]
    paper = klfd.SPD.load(learned / "model" / "klfd_paper.spd.json")
    assert spd.metadata["learner"] == "aligned" and paper.metadata["learner"] == "paper"
    assert f"SPD (paper): {paper.means.shape[0]} clusters" in learn_output[1]
    # the aligned learner: one keyframe of every demonstration in every cluster
    assert np.all(spd.member_counts == 3)
    reproduction = spd.reproduce()
    np.testing.assert_allclose(np.linalg.norm(reproduction.x[:, 3:], axis=1), 1.0, atol=1e-6)


def test_learn_rrd_holds_every_stage_of_the_demonstrations_used(learned, learn_output):
    path = learned / "learn.rrd"
    assert path.is_file() and not (learned / "learn.rrd.part").exists()
    assert {"time", "iteration", "alignment_step"} <= timeline_names(path)
    rows = entity_rows(path)
    for i in range(3):
        assert f"/learn/demos/path/demo_{i}" in rows and f"/learn/conversion/error/demo_{i}" in rows
    assert "/learn/demos/path/demo_3" not in rows
    for entity in ("/learn/alignment/average", "/learn/clusters/covariance", "/learn/reproduction/klfd/path",
                   "/learn/reproduction/gmm_gmr/components", "/learn/log", "/robot_joints/transforms"):
        assert entity in rows, entity
    assert any(entity.endswith("/visual_geometries") or "/visual_geometries/" in entity for entity in rows)
    _, lines = column_values(path, "/learn/log", "TextLog:text", "time")
    text = "\n".join(line[0] for line in lines)
    assert "003.mcap" in text and "KLfD learner: aligned" in text and "threshold=0.00125" in text
    # the paper's chain beside it: its clusters (members coloured by cluster, means in order) and its log
    for entity in ("/learn_paper/clusters/members", "/learn_paper/clusters/means", "/learn_paper/clusters/order",
                   "/learn_paper/log"):
        assert entity in rows, entity
    _, lines = column_values(path, "/learn_paper/log", "TextLog:text", "time")
    text = "\n".join(line[0] for line in lines)
    assert "KLfD learner: paper" in text and "threshold=0.0025" in text
    names = sorted(p.name for p in learned.glob("learn*.rbl"))
    assert names == sorted(["learn.rbl"] + [f"learn.{v}.rbl" for v in
                                            ("overview", "conversion", "alignment", "clusters", "reproduction")])
    result = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(path)], capture_output=True,
                            text=True, env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"), timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]


def test_demonstrations_in_the_recording_are_the_readers(learned, learn_output):
    import warnings

    from recorder.files.session_reader import read_session

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        recorded = read_session(learned)
    first = recorded[0].demonstration
    _, strips = column_values(learned / "learn.rrd", "/learn/demos/path/demo_0", "LineStrips3D:strips")
    points = np.asarray(strips[0][0])
    assert len(points) == first.n_samples
    # smoothed at 2 Hz, so close to the raw object-frame path but not equal
    assert np.max(np.abs(points - first.x[:, :3])) < 0.02


def test_a_relative_session_directory_is_the_one_written(learned, tmp_path, monkeypatch, capsys):
    shutil.copytree(learned, tmp_path / "relative", ignore=shutil.ignore_patterns("model", "learn*", "earlier"))
    monkeypatch.chdir(tmp_path)
    code, out, err = _learn(capsys, "relative")
    assert code == 0, err
    assert (tmp_path / "relative" / "learn.rrd").is_file() and (tmp_path / "relative" / "learn.rbl").is_file()
    assert "wrote relative/model/klfd.spd.json" in out and "relative/learn.rrd" in out


def test_fewer_than_two_usable_demonstrations_is_a_one_line_error(learned, tmp_path, capsys):
    directory = tmp_path / "broken"
    shutil.copytree(learned, directory)
    for name in ("001.mcap", "002.mcap"):
        (directory / "demos" / name).write_bytes(b"not an mcap file")
    code, out, err = _learn(capsys, directory)
    assert code == 2
    lines = [line for line in err.strip().splitlines() if not line.startswith("klfd learn: warning")]
    assert len(lines) == 1 and "1 usable demonstration(s), at least two are needed" in lines[0]
    assert "001.mcap" in lines[0] and "002.mcap" in lines[0]


def test_not_a_session_directory_is_a_one_line_error(tmp_path, capsys):
    code, _, err = _learn(capsys, tmp_path / "nowhere")
    assert code == 2 and "not a directory" in err and len(err.strip().splitlines()) == 1
    (tmp_path / "empty").mkdir()
    code, _, err = _learn(capsys, tmp_path / "empty")
    assert code == 2 and "not a recorded session" in err


def test_keyframe_only_session_skips_the_baseline_and_says_why(tmp_path, capsys):
    directory = _record("place.toml", tmp_path / "place")
    code, out, err = _learn(capsys, directory)
    assert code == 0, err
    assert "GMM+GMR: skipped (" in out and "keyframe-only session" in out
    assert not (directory / "model" / "gmm_gmr.json").exists()
    assert (directory / "model" / "klfd.spd.json").is_file()
    rows = entity_rows(directory / "learn.rrd", "iteration")
    assert rows["/learn/conversion/error/demo_0"] == 1  # marked keyframes: nothing to convert


def _colourful_pixels(png: Path) -> int:
    """Strongly coloured pixels in the left (3D) part of a screenshot, below
    the top bar and above the time panel."""
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = image.shape
    region = image[int(0.08 * h): int(0.65 * h), : int(0.55 * w)]
    saturation = region.max(axis=2) - region.min(axis=2)
    return int(np.count_nonzero(saturation > 80))


@pytest.mark.skipif(not has_mesa(), reason="Debian's mesa-vulkan-drivers is not installed: no software Vulkan "
                                            "renderer for a headless viewer")
def test_headless_screenshot_of_learn_rrd_with_its_blueprint_is_not_blank(learned, learn_output, tmp_path):
    from viewer_blueprints.learning_views import learning_blueprints
    from viewer_blueprints.recording_files import application_id, new_recording

    shot = tmp_path / "learn.png"
    screenshot(learned / "learn.rrd", learned / "learn.reproduction.rbl", shot)
    # the same blueprint over an empty recording of the same application: no data drawn
    empty = tmp_path / "empty.rrd"
    rec = new_recording("learn")
    rec.save(str(empty))
    rec.flush()
    rec.disconnect()
    default, views = learning_blueprints("learn", ["px"], None)
    blank = tmp_path / "blank.png"
    views["reproduction"].save(application_id("learn"), str(tmp_path / "empty.rbl"))
    screenshot(empty, tmp_path / "empty.rbl", blank)
    drawn, baseline = _colourful_pixels(shot), _colourful_pixels(blank)
    assert drawn > 2000 and drawn > 10 * max(baseline, 1), (drawn, baseline)


@pytest.mark.parametrize(("option", "value"), [("--threshold", "-1"), ("--cutoff-hz", "0"), ("--keyframe-speed", "nan"),
                                               ("--quaternion-weight", "-0.5"), ("--gmm-components", "0")])
def test_bad_parameters_are_named_before_anything_is_read(tmp_path, capsys, option, value):
    code, _, err = _learn(capsys, tmp_path / "not-even-a-session", option, value)
    assert code == 2 and err.startswith(f"klfd learn: {option}: ") and "expected" in err
    assert len(err.strip().splitlines()) == 1


def test_the_summary_names_each_spd_once_when_keyframe_input_falls_back_to_the_papers_chain(tmp_path):
    from types import SimpleNamespace

    from workstation.learn_session import LearnResult

    def stages(preset_learner):
        spd = SimpleNamespace(means=np.zeros((3, 7)), durations=np.ones(2))
        return SimpleNamespace(keyframe_sequences=[], spd=spd, learner="paper",
                               config=SimpleNamespace(learner=preset_learner))

    result = LearnResult(tmp_path, stages=stages("aligned"), paper_stages=stages("paper"),
                         gmm_skipped="no trajectories")
    lines = result.summary_lines()
    assert sum(line.startswith("SPD (paper)") for line in lines) == 1
    assert any(line.startswith("SPD (aligned preset, the paper's chain on keyframe-only input)") for line in lines)
