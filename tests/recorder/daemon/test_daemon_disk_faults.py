"""The daemon when a ``start`` is refused or the disk is full (issue 23): a
refused or failed ``start`` leaves no file and no entry and the daemon is
idle; a full disk while recording ends the demonstration as failed, keeps
every earlier one, and the daemon goes on; a clean exit removes
``.daemon.lock``. The full disk is simulated by making the writer's
flushes raise ENOSPC, as a real one does at a flush."""

from __future__ import annotations

import errno
import json
import socket

import pytest

import recorder.daemon.daemon as daemon_module
from recorder.daemon.protocol import Request
from recorder.daemon.socket_server import ControlServer
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import DemoWriter
from recorder.files.session_audit import audit_session
from recorder.files.session_reader import read_session
from tests.recorder.files.fault_files import handle, open_daemon, record_demo
from workstation.cli.main import main


def _full_disk(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


class FullDiskAtStart(DemoWriter):
    """A writer whose first flush (the header, facts and URDF at ``start``) fails."""

    def flush(self, t=None):
        _full_disk()


def _files(directory):
    return {p.name: p.read_bytes() for p in sorted((directory / "demos").iterdir())}


@pytest.fixture
def daemon(tmp_path):
    daemon = open_daemon(tmp_path / "session")
    record_demo(daemon)
    record_demo(daemon, dz=0.03)
    yield daemon
    daemon.close("test finished")


def _assert_idle_and_intact(daemon, before, entries):
    assert handle(daemon, "status")["state"] == "idle"
    assert _files(daemon.out_dir) == before
    assert [d["index"] for d in SessionManifest.load(daemon.out_dir).demos] == entries


@pytest.mark.parametrize("facts", [{"who": "\ud800"}, {"\udfff": "x"}])
def test_a_start_refused_for_its_facts_leaves_nothing(daemon, facts):
    """Past the protocol (which refuses it too, below), the writer refuses a
    lone surrogate before any file exists; it used to leave ``NNN.mcap.part``
    and, after a restart, a manifest every tool refused."""
    before = _files(daemon.out_dir)
    reply = daemon.handle(Request("start", {"type": "keyframe", "facts": facts}))
    assert reply["ok"] is False and "\n" not in reply["error"]
    assert "not valid Unicode text" in reply["error"] and "nothing was recorded" in reply["error"]
    _assert_idle_and_intact(daemon, before, [0, 1])
    assert record_demo(daemon)["demo_index"] == 2


def test_the_lone_surrogate_request_on_the_socket_leaves_nothing_and_the_session_stays_readable(tmp_path):
    directory = tmp_path / "session"
    daemon = open_daemon(directory)
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    try:
        with socket.create_connection(server.address, timeout=30) as sock:
            sock.sendall(b'{"cmd":"start","type":"keyframe","facts":{"who":"\\ud800"}}\n')
            reply = json.loads(sock.makefile("rb").readline())
        assert reply["ok"] is False and "start.facts: 'who'" in reply["error"]
        assert list((directory / "demos").iterdir()) == []
        record_demo(daemon)
    finally:
        server.close()
        daemon.close("test finished")
    daemon = open_daemon(directory)  # a restart finds nothing to recover and a readable manifest
    daemon.close("test finished")
    assert [d.index for d in read_session(directory)] == [0]
    assert audit_session(directory).problems == []


def test_a_full_disk_at_start_returns_to_idle_and_keeps_every_earlier_demonstration(daemon, monkeypatch, capsys):
    before = _files(daemon.out_dir)
    monkeypatch.setattr(daemon_module, "DemoWriter", FullDiskAtStart)
    reply = daemon.handle(Request("start", {"type": "trajectory", "facts": {}}))
    assert reply["ok"] is False and "\n" not in reply["error"]
    assert reply["error"] == ("start: demonstration 2 could not be written ([Errno 28] No space left on device); "
                              "nothing was recorded, the daemon is idle")
    _assert_idle_and_intact(daemon, before, [0, 1])
    assert not handle(daemon, "end")["ok"]  # nothing is open
    monkeypatch.setattr(daemon_module, "DemoWriter", DemoWriter)  # space again
    assert record_demo(daemon)["demo_index"] == 2
    assert handle(daemon, "shutdown")["ok"]
    assert main(["inspect", str(daemon.out_dir)]) == 0
    assert [d.index for d in read_session(daemon.out_dir)] == [0, 1, 2]


def test_a_full_disk_when_the_manifest_is_saved_at_start_returns_to_idle(daemon, monkeypatch):
    before = _files(daemon.out_dir)
    monkeypatch.setattr(SessionManifest, "save", _full_disk)
    reply = daemon.handle(Request("start", {"type": "trajectory", "facts": {}}))
    assert reply["ok"] is False and "No space left on device" in reply["error"]
    monkeypatch.undo()
    _assert_idle_and_intact(daemon, before, [0, 1])
    assert daemon.manifest.entry(2) is None


def test_a_full_disk_while_recording_ends_the_demonstration_as_failed_and_the_daemon_goes_on(daemon, monkeypatch):
    before = _files(daemon.out_dir)
    assert handle(daemon, "start", type="trajectory", facts={})["ok"]
    monkeypatch.setattr(daemon._writer._file, "flush", _full_disk)
    pose = handle(daemon, "status")["tool_pose_base"]
    reply = handle(daemon, "hand", waypoints=[[1.0, pose[0], pose[1], pose[2] + 0.02, *pose[3:]]], frame="base",
                   interpolation="linear", duration=1.0)
    assert reply["ok"] is False
    assert "demonstration 2 writing failed ([Errno 28] No space left on device)" in reply["error"]
    assert "ended as failed (not usable)" in reply["error"] and "the daemon is idle" in reply["error"]
    assert handle(daemon, "status")["state"] == "idle"
    entry = daemon.manifest.entry(2)
    assert entry["status"] == "failed" and entry["usable"] is False
    assert {k: v for k, v in _files(daemon.out_dir).items() if k in before} == before
    monkeypatch.undo()
    assert record_demo(daemon)["demo_index"] == 3
    daemon.close("test finished")  # clean, no exception
    again = open_daemon(daemon.out_dir)  # recovers demonstration 2's .part
    again.close("test finished")
    assert SessionManifest.load(daemon.out_dir).entry(2)["status"] == "recovered"
    assert [d.index for d in read_session(daemon.out_dir)] == [0, 1, 3]
    assert audit_session(daemon.out_dir).problems == []


def test_a_full_disk_at_end_ends_the_demonstration_as_failed(daemon, monkeypatch):
    assert handle(daemon, "start", type="trajectory", facts={})["ok"]
    assert handle(daemon, "settle", seconds=0.05)["ok"]
    monkeypatch.setattr(daemon._writer._file, "flush", _full_disk)
    reply = handle(daemon, "end")
    assert reply["ok"] is False and "writing failed" in reply["error"] and "the daemon is idle" in reply["error"]
    assert handle(daemon, "status")["state"] == "idle"
    monkeypatch.undo()
    assert handle(daemon, "shutdown")["ok"]


def test_a_clean_exit_removes_the_lock_file_and_a_second_daemon_is_still_refused(tmp_path):
    directory = tmp_path / "session"
    first = open_daemon(directory)
    assert (directory / ".daemon.lock").is_file()
    with pytest.raises(ValueError, match="another daemon is recording into this directory"):
        open_daemon(directory)
    first.close("test finished")
    assert not (directory / ".daemon.lock").exists()
    second = open_daemon(directory)
    assert (directory / ".daemon.lock").read_text() == str(__import__("os").getpid())
    second.close("test finished")
    assert not (directory / ".daemon.lock").exists()


def test_klfd_daemon_leaves_no_lock_file_after_a_clean_exit(tmp_path):
    import os
    import subprocess
    import sys
    import time
    from pathlib import Path

    directory = tmp_path / "session"
    repository = Path(__file__).resolve().parents[3]
    process = subprocess.Popen([sys.executable, "-m", "workstation.cli.main", "daemon", "--out", str(directory),
                                "--skill", "place", "--beans", "0", "--port", "0", "--no-rrd", "--pace", "fast"],
                               env={**os.environ, "PYTHONPATH": str(repository)}, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not (directory / "daemon.json").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert (directory / ".daemon.lock").exists()
        port = json.loads((directory / "daemon.json").read_text())["port"]
        with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
            sock.sendall(b'{"cmd": "shutdown"}\n')
            assert json.loads(sock.makefile("rb").readline())["ok"]
        assert process.wait(timeout=60) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert not (directory / ".daemon.lock").exists()
