"""Bad files and directories (issue 14): a damaged or edited manifest, a
path out of the session, symbolic links out of it, empty or random .mcap
files, an unreachable session goal, teaching into a directory that already
holds a session. Each is one line naming the file, field or link, with a
non-zero exit code, and nothing recorded is changed."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from klfd.errors import UserError
from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files.manifest import SessionManifest
from recorder.world.world import WorldConfig
from workstation.cli.main import main

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
SESSIONS = Path(__file__).resolve().parents[3] / "sessions"


def _one_demo(directory: Path, count: int = 1) -> Path:
    daemon = TeachingDaemon(directory, PLACE, session={"skill": "place", "evaluation_goal": [0.6, 0.0]}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    try:
        with DaemonClient(port=server.address[1]) as client:
            for _ in range(count):
                client.call("start", type="trajectory")
                pose = client.call("status")["tool_pose_base"]
                client.call("hand", waypoints=[[0.2, pose[0], pose[1], pose[2] + 0.02, *pose[3:]]], pace="fast")
                client.call("end")
    finally:
        server.close()
        daemon.close("test finished")
    return directory


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return _one_demo(tmp_path_factory.mktemp("recorded") / "session")


@pytest.fixture
def session(recorded, tmp_path):
    target = tmp_path / "session"
    shutil.copytree(recorded, target)
    return target


def _edit(directory: Path, change) -> None:
    path = directory / "manifest.json"
    document = json.loads(path.read_text())
    change(document)
    path.write_text(json.dumps(document))


def _inspect(capsys, path) -> tuple[int, str, str]:
    code = main(["inspect", str(path)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _entry(**fields):
    return lambda d: d["demos"][0].update(fields)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_entry(file="../../../etc/passwd"), "demos[0] field 'file': expected a relative path to a .mcap file"),
        (_entry(file="../../../../tmp/x.mcap"), "demos[0] field 'file'"),
        (_entry(file="/etc/passwd.mcap"), "demos[0] field 'file'"),
        (_entry(status="great"), "demos[0] field 'status': expected one of recording, complete"),
        (_entry(goal_xy="x"), "demos[0] field 'goal_xy': expected [x, y] in metres, each within 2 m, got 'x'"),
        (_entry(usable="yes"), "demos[0] field 'usable': expected true or false"),
        (_entry(samples=-4), "demos[0] field 'samples'"),
        (_entry(index="0"), "demos[0] field 'index'"),
        (_entry(colour="red"), "demos[0]: unknown field 'colour'"),
        (lambda d: d["demos"].append(dict(d["demos"][0])), "demos[1] field 'index': 0 appears twice"),
        (lambda d: d["demos"].append(7), "demos[1]: expected an object with an 'index'"),
        (lambda d: d.update(demos={}), "'demos' must be a list"),
        (lambda d: d["session"].update(evaluation_goal="x"), "session key 'evaluation_goal': expected [x, y]"),
        (lambda d: d["session"].update(n_beans="many"), "session key 'n_beans'"),
        (lambda d: d["session"].update(teacher={"tempo": 0}), "session key 'teacher.tempo'"),
        (lambda d: d.update(session=[1]), "'session' must be an object"),
        (lambda d: d.update(extra=1), "unknown key 'extra'"),
        (lambda d: d.update(version=7), "unknown manifest version 7"),
    ],
)
def test_bad_manifest_fields_are_named_in_one_line(session, capsys, change, message):
    _edit(session, change)
    with pytest.raises(UserError) as error:
        SessionManifest.load(session)
    assert message in str(error.value) and str(session / "manifest.json") in str(error.value)
    code, _, err = _inspect(capsys, session)
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err
    assert main(["learn", str(session)]) == 2 and message in capsys.readouterr().err


def test_a_manifest_that_is_not_json_is_named(session, capsys):
    (session / "manifest.json").write_text('{"format": ')
    code, _, err = _inspect(capsys, session)
    assert code == 2 and "manifest.json: not a readable JSON manifest" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("content", [b"", os.urandom(3000), b"\x89MCAP0\r\n" + os.urandom(500)])
def test_inspect_of_an_empty_or_random_mcap_is_one_line(tmp_path, capsys, content):
    path = tmp_path / "000.mcap"
    path.write_bytes(content)
    code, out, err = _inspect(capsys, path)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert str(path) in err and ("empty file" in err or "not a readable MCAP file" in err)
    assert "Traceback" not in err


def test_inspect_of_a_session_checks_each_file_rather_than_the_manifest(session, capsys):
    code, out, err = _inspect(capsys, session)
    assert code == 0 and "demos/000.mcap (ok)" in out and err == ""
    target = session / "demos" / "000.mcap"
    target.write_bytes(target.read_bytes()[: target.stat().st_size // 2])
    (session / "demos" / "007.mcap.part").write_bytes(b"torn")
    code, out, err = _inspect(capsys, session)
    assert code == 1
    assert "complete" in out and "demos/000.mcap (not a readable MCAP file" in out
    problems = err.strip().splitlines()
    assert len(problems) == 2
    assert problems[0].startswith(f"klfd inspect: {target}: not a readable MCAP file")
    assert "007.mcap.part: not listed in the manifest (a partial file" in problems[1]


def test_a_demos_link_out_of_the_session_is_refused(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    directory = tmp_path / "session"
    directory.mkdir()
    (directory / "demos").symlink_to(outside)
    with pytest.raises(ValueError, match=r"session/demos: a symbolic link out of the session directory"):
        TeachingDaemon(directory, PLACE, pace="fast")
    assert list(outside.iterdir()) == []
    assert not (directory / ".daemon.lock").exists()


def test_a_model_link_out_of_the_session_is_refused(tmp_path, capsys):
    session = _one_demo(tmp_path / "session", count=2)  # two usable files to learn from
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (session / "model").symlink_to(outside)
    assert main(["learn", str(session), "--no-recording"]) == 2
    err = capsys.readouterr().err
    assert f"{session / 'model'}: a symbolic link out of the session directory" in err
    assert list(outside.iterdir()) == []


def _session_file(tmp_path: Path, **changes) -> Path:
    """A one-demonstration placement session (no beans)."""
    text = (SESSIONS / "place.toml").read_text()
    lines = {"demos_per_location": "1", "teaching_goals": "[[0.62, -0.12]]", "settle_time": "0.0"}
    lines.update(changes)
    out = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if line.startswith("[small]"):
            break
        out.append(f"{key} = {lines.pop(key)}" if key in lines else line)
    path = tmp_path / "one.toml"
    path.write_text("\n".join(out) + "\n")
    return path


def test_an_unreachable_session_goal_names_the_key_and_leaves_nothing(tmp_path, capsys):
    session_file = _session_file(tmp_path, teaching_goals="[[1.9, 0.0]]")
    out = tmp_path / "out"
    assert main(["teach", str(session_file), "--out", str(out), "--quiet", "--no-rrd"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{session_file}: key 'teaching_goals[0]' [1.9, 0.0]:" in err[0] and "reach" in err[0]
    assert not out.exists()


def test_teaching_into_a_recorded_session_is_refused_and_append_needs_the_same_facts(tmp_path, capsys):
    session_file = _session_file(tmp_path)
    out = tmp_path / "out"
    teach = ["teach", str(session_file), "--out", str(out), "--quiet", "--no-rrd"]
    assert main(teach) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in (out / "demos").iterdir()}
    manifest = (out / "manifest.json").read_text()
    assert main(teach) == 2
    err = capsys.readouterr().err
    assert f"{out}: already holds a session (1 files in demos/)" in err and "--append" in err
    (tmp_path / "other").mkdir()
    other = _session_file(tmp_path / "other", seed="3001")  # same name, another seed
    assert main(["teach", str(other), "--out", str(out), "--quiet", "--no-rrd", "--append"]) == 2
    err = capsys.readouterr().err
    assert "recorded under other session facts ('seed' is 3000 in manifest.json, 3001 now)" in err
    assert {p.name: p.read_bytes() for p in (out / "demos").iterdir()} == before
    assert (out / "manifest.json").read_text() == manifest
    assert main(teach + ["--append"]) == 0
    demos = SessionManifest.load(out).demos
    assert [d["index"] for d in demos] == [0, 1] and all(d["status"] == "complete" for d in demos)
    assert (out / "demos" / "000.mcap").read_bytes() == before["000.mcap"]
