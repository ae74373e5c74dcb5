"""Crash safety of a real `klfd daemon` process: SIGKILL during a
demonstration leaves earlier files untouched and the partial one recovered on
restart (marked incomplete); SIGTERM closes the open file cleanly."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from recorder.daemon.client import DaemonClient
from recorder.files.manifest import SessionManifest
from recorder.files.session_reader import read_session

pytestmark = pytest.mark.slow

SESSION = """
skill = "place"
demo_types = ["keyframe"]
demos_per_location = 1
seed = 5
n_beans = 0
settle_time = 0.0
teaching_goals = [[0.62, -0.05]]
evaluation_goal = [0.60, 0.0]
"""


def _start_daemon(directory: Path, session: Path) -> tuple[subprocess.Popen, int]:
    address = directory / "daemon.json"
    if address.exists():
        address.unlink()
    process = subprocess.Popen(
        [sys.executable, "-m", "workstation.cli.main", "daemon", "--out", str(directory), "--session", str(session),
         "--port", "0", "--pace", "fast"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not address.exists():
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline, "daemon did not start"
        time.sleep(0.05)
    return process, json.loads(address.read_text())["port"]


def _move(client, seconds, pace="fast", dz=0.03):
    pose = client.call("status")["tool_pose_base"]
    low = [pose[0], pose[1], pose[2] - dz, *pose[3:]]
    return client.call("hand", waypoints=[[seconds / 2, *low], [seconds, *pose]], pace=pace)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stream_in_background(port: int, seconds: float) -> threading.Thread:
    def stream():
        try:
            with DaemonClient(port=port) as c:
                _move(c, seconds, pace="realtime")
        except (ConnectionError, OSError):
            pass  # the daemon is killed under it

    thread = threading.Thread(target=stream, daemon=True)
    thread.start()
    return thread


@pytest.fixture
def session_file(tmp_path):
    path = tmp_path / "place.toml"
    path.write_text(SESSION)
    return path


def test_sigkill_leaves_earlier_files_intact_and_the_partial_one_recovered(tmp_path, session_file):
    directory = tmp_path / "run"
    process, port = _start_daemon(directory, session_file)
    try:
        with DaemonClient(port=port) as c:
            c.call("start", type="keyframe")
            for _ in range(2):
                _move(c, 0.3)
                c.call("keyframe")
            c.call("end")
            complete = directory / "demos" / "000.mcap"
            digest, mtime = _digest(complete), complete.stat().st_mtime_ns
            c.call("start", type="trajectory")
            _move(c, 1.2)
        _stream_in_background(port, 5.0)
        time.sleep(1.0)
        assert (directory / "demos" / "001.mcap.part").exists()
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    assert SessionManifest.load(directory).entry(1)["status"] == "recording"

    process, port = _start_daemon(directory, session_file)
    try:
        assert _digest(complete) == digest and complete.stat().st_mtime_ns == mtime
        assert not (directory / "demos" / "001.mcap.part").exists()
        recovered = directory / "demos" / "001.mcap"
        with open(recovered, "rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert counts["/joint_states"] >= 1 + 288  # everything up to the last flush before the kill
        assert "klfd.recovery" in metadata and metadata["klfd.demo"]["demo_index"] == "1"
        entry = SessionManifest.load(directory).entry(1)
        assert entry["status"] == "recovered" and entry["usable"] is False and entry["events"] == ["start"]
        assert [d.index for d in read_session(directory)] == [0]
        both = read_session(directory, include_unusable=True)
        assert [(d.index, d.status) for d in both] == [(0, "complete"), (1, "recovered")]
        assert both[1].demonstration.kind == "TD" and both[1].demonstration.n_samples == counts["/joint_states"]
        with DaemonClient(port=port) as c:
            assert c.call("start", type="keyframe")["demo_index"] == 2
            c.call("shutdown")
        process.wait(timeout=30)
        assert process.returncode == 0
    finally:
        if process.poll() is None:
            process.kill()


def test_sigterm_closes_the_open_demonstration_cleanly(tmp_path, session_file):
    directory = tmp_path / "run"
    process, port = _start_daemon(directory, session_file)
    try:
        with DaemonClient(port=port) as c:
            c.call("start", type="trajectory")
            _move(c, 0.4)
        _stream_in_background(port, 5.0)
        time.sleep(0.6)
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0
    path = directory / "demos" / "000.mcap"
    assert path.exists() and not (directory / "demos" / "000.mcap.part").exists()
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        end = {m.name: dict(m.metadata) for m in reader.iter_metadata()}["klfd.demo_end"]
    assert summary is not None and end["status"] == "interrupted"
    entry = SessionManifest.load(directory).entry(0)
    assert entry["status"] == "interrupted" and entry["usable"] is False and entry["samples"] > 96
    assert not (directory / "daemon.json").exists()
    assert os.path.exists(directory / "manifest.json")
