"""Session files (recorder/teacher/session_config.py, sessions/*.toml): the shipped
sessions load; a bad file gets one line naming the file and the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from klfd.errors import UserError
from recorder.teacher.session_config import load_session

SESSIONS = Path(__file__).resolve().parents[3] / "sessions"
GOOD = """
skill = "scoop"
demo_types = ["trajectory", "hybrid"]
demos_per_location = 2
seed = 10
teaching_goals = [[0.74, -0.08], [0.78, 0.0], [0.74, 0.08]]
evaluation_goal = [0.76, 0.04]
[teacher]
tempo = 1.5
[small]
n_beans = 10
demos_per_location = 1
[small.teacher]
tempo = 3.0
"""


@pytest.mark.parametrize("name", ["scoop", "pour", "place"])
def test_shipped_sessions_follow_the_paper_layout(name):
    config = load_session(SESSIONS / f"{name}.toml")
    assert config.skill == name
    assert len(config.teaching_goals) == 3 and config.demos_per_location == 2 and config.n_demos == 6
    assert config.evaluation_goal not in config.teaching_goals
    assert config.demo_types == (("keyframe",) if name == "place" else ("trajectory",))
    small = load_session(SESSIONS / f"{name}.toml", small=True)
    assert small.n_demos < config.n_demos and small.teacher.tempo > config.teacher.tempo
    assert small.name == f"{name}-small"


def test_plan_cycles_demo_types_and_derives_seeds(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    plan = load_session(path).demo_plan()
    assert [p["demo_type"] for p in plan] == ["trajectory", "hybrid"] * 3
    assert [p["world_seed"] for p in plan] == [10, 11, 110, 111, 210, 211]
    assert len({p["teacher_seed"] for p in plan} | {p["world_seed"] for p in plan}) == 12
    small = load_session(path, small=True)
    assert small.n_beans == 10 and small.demos_per_location == 1 and small.teacher.tempo == 3.0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('skill = "scoop"', 'skill = "juggle"'),
         "key 'skill': expected one of scoop, pour, place, scoop_pour, got 'juggle'"),
        (('seed = 10\n', ''), "missing key 'seed'"),
        (('demos_per_location = 2', 'demos_per_location = "two"'), "key 'demos_per_location': expected an integer"),
        (('seed = 10', 'seed = 10\nbeans = 5'), "unknown key 'beans'"),
        (('tempo = 1.5', 'tempo = 1.5\nspeed = 2'), "unknown key 'teacher.speed'"),
        (('tempo = 3.0', 'tempo = "fast"'), "key 'small.teacher.tempo': expected a factor"),
        (('n_beans = 10', 'n_beans = -1'), "key 'small.n_beans'"),
        (('evaluation_goal = [0.76, 0.04]', 'evaluation_goal = [0.76]'), "key 'evaluation_goal': expected [x, y]"),
        (('demo_types = ["trajectory", "hybrid"]', 'demo_types = ["TD"]'), "key 'demo_types'"),
        (('seed = 10', 'seed = 10\n[[x'), "not valid TOML"),
    ],
)
def test_bad_session_files_get_one_line_naming_the_key(tmp_path, edit, message):
    path = tmp_path / "bad.toml"
    old, new = edit
    assert old in GOOD
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(UserError) as error:
        load_session(path, small=True)
    text = str(error.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text


def test_the_command_line_prints_the_error_as_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace('skill = "scoop"', 'skill = 3'))
    result = subprocess.run([sys.executable, "-m", "workstation.cli.main", "teach", str(path),
                             "--out", str(tmp_path / "o")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines[-1] == f"klfd teach: {path}: key 'skill': expected one of scoop, pour, place, scoop_pour, got 3"
    assert "Traceback" not in result.stderr
    missing = subprocess.run([sys.executable, "-m", "workstation.cli.main", "teach", str(tmp_path / "none.toml"),
                              "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "session file not found" in missing.stderr


@pytest.mark.parametrize("name", ["scoop", "pour", "place"])
def test_shipped_goal_locations_are_the_worlds_reachable_ones(name):
    from recorder.teacher.goals import EVALUATION_GOAL, TEACHING_GOALS

    config = load_session(SESSIONS / f"{name}.toml")
    assert config.teaching_goals == tuple(TEACHING_GOALS[name])
    assert config.evaluation_goal == tuple(EVALUATION_GOAL[name])
    small = load_session(SESSIONS / f"{name}.toml", small=True)
    assert set(small.teaching_goals) <= set(config.teaching_goals)
