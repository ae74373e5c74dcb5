"""Every blueprint ``klfd view`` offers for learn.rrd, evaluate.rrd, letters.rrd and teach.rrd draws
its data in a headless Rerun viewer when sent as ``klfd view`` sends it
(tests/viewer_blueprints/view_screenshots.py): each screenshot differs
clearly from the same blueprint over an empty recording. Opened by name,
Rerun 0.41 showed "Failed to load File: learn.alignment.rbl: Data source
finished without loading a recording" instead."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from tests.viewer_blueprints.view_screenshots import (
    drawn_fraction,
    drawn_over_blank,
    empty_recording,
    has_mesa,
    web_screenshots,
)
from viewer_blueprints.learning_views import VIEW_TIMELINES
from viewer_blueprints.recording_files import blueprint_path

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
#: Least fraction of the views' area a blueprint with data must change
#: (the thin lines of the clusters view change about 2.5 %; an error page 0).
DRAWN = 0.01

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not has_mesa(),
                                 reason="Debian's mesa-vulkan-drivers is not installed: no headless viewer")]


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A small scoop session (four demonstrations), learned with ``klfd learn``."""
    from recorder.teacher.session_config import load_session
    from recorder.teacher.teach_session import teach_session
    from workstation.cli.main import main

    directory = tmp_path_factory.mktemp("view") / "session"
    config = dataclasses.replace(load_session(SESSIONS / "scoop.toml", small=True), demos_per_location=2, n_beans=20)
    teach_session(config, directory, small=True, progress=False)
    assert main(["learn", str(directory)]) == 0
    return directory


@pytest.mark.parametrize("view", [None, *VIEW_TIMELINES])
def test_each_learning_blueprint_draws_its_data(learned, tmp_path, view):
    rrd = learned / "learn.rrd"
    rbl = blueprint_path(rrd, view)
    drawn, _ = drawn_over_blank(rrd, rbl, tmp_path)
    assert drawn > DRAWN, f"{rbl.name}: {drawn:.4f} of the views' area drawn"


@pytest.mark.parametrize("view", [None, "alignment"])
def test_the_web_viewer_draws_the_blueprint_and_its_data(learned, tmp_path, view):
    """``klfd view --web``: Chromium (software GL) through the checked proxy; the data
    drawn against the same blueprint over an empty recording, by more than the
    blank page changes between two of its own screenshots."""
    import shutil

    from tests.conftest import CHROMIUM

    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    rrd = learned / "learn.rrd"
    empty = empty_recording(tmp_path / "empty.rrd", blueprint_path(rrd, view))
    shutil.copy(blueprint_path(rrd, view), blueprint_path(empty, view))
    shots = web_screenshots(rrd, view, tmp_path / "shot", shots=5)  # 5 to 17 s after the canvas appears
    blanks = web_screenshots(empty, view, tmp_path / "blank")
    noise = drawn_fraction(blanks[1], blanks[0])
    drawn = [drawn_fraction(shot, blanks[1]) for shot in shots]
    assert min(drawn[-2:]) > max(DRAWN, 2 * noise), (blueprint_path(rrd, view).name, drawn, noise)


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    """A small place session taught, learned and evaluated with its goal map (``evaluate.rrd``)."""
    from recorder.teacher.session_config import load_session
    from recorder.teacher.teach_session import teach_session
    from workstation.cli.main import main

    directory = tmp_path_factory.mktemp("evaluated") / "session"
    teach_session(load_session(SESSIONS / "place.toml", small=True), directory, small=True, progress=False)
    assert main(["learn", str(directory)]) == 0
    assert main(["evaluate", str(directory), "--trials", "1", "--replays", "1", "--workers", "1", "--quiet",
                 "--map", "--map-spacing", "0.1"]) == 0
    return directory


@pytest.mark.parametrize("view", [None, "goal_map"])
def test_each_evaluation_blueprint_draws_its_data(evaluated, tmp_path, view):
    rrd = evaluated / "evaluate.rrd"
    rbl = blueprint_path(rrd, view)
    drawn, _ = drawn_over_blank(rrd, rbl, tmp_path)
    assert drawn > DRAWN, f"{rbl.name}: {drawn:.4f} of the views' area drawn"


def test_the_letters_blueprint_draws_in_seconds(tmp_path):
    from klfd.letters.skeleton import ground_truth
    from viewer_blueprints.letters_log import write_letters_recording
    from workstation.letters.experiment import ExperimentConfig, run_experiment

    result = run_experiment("synthetic", ExperimentConfig(letters=("G", "P"), n_demos=2, seed=4))
    rrd, rbl = write_letters_recording(tmp_path / "letters.rrd", result, {k: ground_truth(k).path for k in "GP"})
    drawn, seconds = drawn_over_blank(rrd, rbl, tmp_path)
    assert drawn > DRAWN, f"letters.rbl: {drawn:.4f} of the views' area drawn"
    assert seconds < 60, f"letters.rrd with letters.rbl took {seconds:.0f} s to draw"


def test_the_teaching_blueprint_draws_the_arm(tmp_path):
    from recorder.daemon.daemon import TeachingDaemon
    from recorder.daemon.protocol import Request
    from recorder.world.world import WorldConfig
    from viewer_blueprints.teaching_recording import attach_teaching_recording

    daemon = TeachingDaemon(tmp_path / "session", WorldConfig(skill="scoop", goal_xy=(0.74, -0.08), n_beans=12,
                                                              settle_time=0.2), pace="fast")
    recording = attach_teaching_recording(daemon)
    try:
        assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
        pose = daemon.world.state().tool_pose_base.tolist()
        assert daemon.handle(Request("hand", {"waypoints": [[0.3, pose[0], pose[1], pose[2] + 0.03, *pose[3:]]]}))["ok"]
        assert daemon.handle(Request("end"))["ok"]
    finally:
        daemon.close()
    rrd, rbl = recording.path, blueprint_path(recording.path)
    drawn, _ = drawn_over_blank(rrd, rbl, tmp_path)
    assert drawn > DRAWN, f"teach.rbl: {drawn:.4f} of the views' area drawn"


def test_the_frame_weights_blueprint_draws_the_bars(tmp_path):
    """evaluate.rrd's ``frame_weights`` view (a skill of several objects,
    ``klfd_task``): the weight per cluster of each frame, as bar charts; a
    task-parameterised SPD learned on the two-object set, reproduced for a
    new pair, written as ``klfd evaluate`` writes it (no trial run)."""
    import numpy as np

    from evaluation.session_plan import FrameWeights
    from klfd.task_learning import learn_task_stages
    from klfd.two_object_demonstrations import TEACHING_BOWLS, TEACHING_CUPS, two_object_set
    from viewer_blueprints.evaluate_log import write_evaluation_recording
    from workstation.presets import ROBOT

    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS)
    model = learn_task_stages(demos, frames, ROBOT).model
    identity = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    poses = {"base": identity, "bowl": (np.array([0.75, -0.14, 0.0]), np.array([0.0, 0.0, -0.035, 0.999])),
             "cup": (np.array([0.69, 0.12, 0.0]), np.array([0.0, 0.0, 0.07, 0.9975]))}
    record = FrameWeights("klfd_task", "held-out", model.reproduce(poses))
    row = {"skill": "scoop_pour", "method": "klfd_task", "location": "held-out", "trial": 0, "seed": 0,
           "grams": float("nan"), "placement_error_m": float("nan"), "tracking_error_m": float("nan"),
           "completed": False, "reason": "not run"}
    (tmp_path / "session").mkdir()
    rrd = write_evaluation_recording(tmp_path / "session" / "evaluate.rrd", [row], [{}], frame_weights=[record])
    rbl = blueprint_path(rrd, "frame_weights")
    drawn, _ = drawn_over_blank(rrd, rbl, tmp_path)
    assert drawn > DRAWN, f"{rbl.name}: {drawn:.4f} of the views' area drawn"
