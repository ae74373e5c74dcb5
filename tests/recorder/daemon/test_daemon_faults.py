"""The daemon under hostile input (issue 14): a target that breaks the
physics ends the demonstration as failed and never records NaN; silent
clients cannot lock out control; absurdly nested or unfinished requests are
answered with one line and never executed."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.protocol import ProtocolError, Request, parse_request
from recorder.daemon.socket_server import CONTROL_SLOTS, MAX_CLIENTS, ControlServer
from recorder.files.manifest import SessionManifest
from recorder.files.session_reader import read_demo_file
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)


@pytest.fixture
def served(tmp_path):
    daemon = TeachingDaemon(tmp_path / "session", PLACE, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0, idle_timeout=1.0)
    server.start_thread()
    yield daemon, server
    server.close()
    daemon.close("test finished")


def _raw(server) -> socket.socket:
    return socket.create_connection(server.address, timeout=10)


def _read_line(sock: socket.socket) -> dict:
    data = b""
    while not data.endswith(b"\n"):
        chunk = sock.recv(65536)
        if not chunk:
            break
        data += chunk
    return json.loads(data)


def _move(client, seconds=0.3, dz=0.02):
    pose = client.call("status")["tool_pose_base"]
    up = [pose[0], pose[1], pose[2] + dz, *pose[3:]]
    return client.call("hand", waypoints=[[seconds / 2, *up], [seconds, *pose]], pace="fast")


@pytest.mark.parametrize("value", [1e308, -1e308, 1e6, 2.5, 10**400])
def test_hand_positions_outside_the_workspace_are_refused(value):
    line = json.dumps({"cmd": "hand", "waypoints": [[0.5, 0.6, value, 0.3, 0, 0, 0, 1]]})
    with pytest.raises(ProtocolError,
                       match=r"hand.waypoints\[0\] position: expected (-2 to 2 m|a finite number)") as error:
        parse_request(line)
    assert "\n" not in str(error.value)


def test_a_target_that_breaks_the_physics_fails_the_demonstration_and_the_world_is_rebuilt(served):
    """The original fault: a 1e308 target (here handed to the daemon past the
    protocol's bounds) turned the joint states NaN and later demonstrations
    were recorded NaN and usable."""
    daemon, server = served
    with DaemonClient(port=server.address[1]) as client:
        client.call("start", type="trajectory")
        _move(client)
        pose = client.call("status")["tool_pose_base"]
        reply = daemon.handle(Request("hand", {"waypoints": [[0.2, 1e308, pose[1], pose[2], *pose[3:]]],
                                               "frame": "base", "interpolation": "linear", "duration": 0.2}))
        assert reply["ok"] is False
        assert "non-finite" in reply["error"] and "demonstration 0 ended as failed" in reply["error"]
        assert "world was rebuilt" in reply["error"] and "\n" not in reply["error"]
        status = client.call("status")
        assert status["state"] == "idle" and np.isfinite(status["tool_pose_base"]).all()
        client.call("start", type="trajectory")
        _move(client)
        client.call("end")
    entries = {e["index"]: e for e in SessionManifest.load(daemon.out_dir).demos}
    assert entries[0]["status"] == "failed" and entries[0]["usable"] is False
    assert entries[1]["status"] == "complete" and entries[1]["usable"] is True
    for index in (0, 1):
        demo = read_demo_file(daemon.out_dir / entries[index]["file"])
        assert len(demo.joint_positions) > 10
        assert np.isfinite(demo.joint_positions).all() and np.isfinite(demo.tool_pose_base).all()
    assert read_demo_file(daemon.out_dir / entries[0]["file"]).status == "failed"


def test_silent_clients_leave_a_slot_for_control_and_are_closed_when_idle(served):
    _, server = served
    silent = [_raw(server) for _ in range(MAX_CLIENTS)]
    try:
        time.sleep(0.2)
        started = time.monotonic()
        with DaemonClient(port=server.address[1], connect_timeout=2.0) as control:
            assert control.call("status")["state"] == "idle"
        assert time.monotonic() - started < 0.9  # served in the control slot, not after the idle timeout
        for sock in silent:
            reply = _read_line(sock)
            assert reply["ok"] is False and "no complete request for 1 s; connection closed" in reply["error"]
            assert sock.recv(1) == b""
    finally:
        for sock in silent:
            sock.close()
    with DaemonClient(port=server.address[1]) as again:
        assert again.call("status")["ok"]
    assert CONTROL_SLOTS >= 1


def test_deeply_nested_request_gets_a_one_line_error_and_the_connection_stays(served):
    _, server = served
    with _raw(server) as sock:
        sock.sendall(b"[" * 100_000 + b"\n")
        reply = _read_line(sock)
        assert reply["ok"] is False and "nested too deeply" in reply["error"]
        sock.sendall(b'{"cmd": "status"}\n')
        assert _read_line(sock)["ok"] is True


@pytest.mark.parametrize("request_bytes", [b'{"cmd": "shutdown"}', b'{"cmd": "start", "type": "trajectory"}'])
def test_a_request_without_its_newline_is_never_executed(served, request_bytes):
    daemon, server = served
    with _raw(server) as sock:
        sock.sendall(request_bytes)
        sock.shutdown(socket.SHUT_WR)
        reply = _read_line(sock)
    assert reply["ok"] is False and "without its newline" in reply["error"] and "not executed" in reply["error"]
    assert not daemon.stop_requested.is_set()
    with DaemonClient(port=server.address[1]) as client:
        assert client.call("status")["state"] == "idle"
    assert SessionManifest.load(daemon.out_dir).demos == []


def test_a_nan_recording_of_an_unchecked_daemon_is_never_used(tmp_path, monkeypatch):
    """The recording the fault used to produce (the check switched off, as
    before the fix): complete in the manifest, NaN inside. The reader skips
    it naming the file, and the session audit reports it."""
    import recorder.daemon.daemon as daemon_module
    from recorder.files.session_audit import audit_session
    from recorder.files.session_reader import read_session

    monkeypatch.setattr(daemon_module, "_finite_state", lambda state: True)
    daemon = TeachingDaemon(tmp_path / "session", PLACE, session={"skill": "place"}, pace="fast")
    try:
        daemon.handle(Request("start", {"type": "trajectory", "facts": {}}))
        pose = daemon.handle(Request("status"))["tool_pose_base"]
        reply = daemon.handle(Request("hand", {"waypoints": [[0.2, 1e308, *pose[1:]]], "frame": "base",
                                               "interpolation": "linear", "duration": 0.2}))
        assert reply["ok"]
        assert daemon.handle(Request("end"))["status"] == "complete"
    finally:
        daemon.close("test finished")
    with pytest.warns(UserWarning, match=r"000.mcap: non-finite joint states from sample \d+ on"):
        assert read_session(daemon.out_dir) == []
    problems = audit_session(daemon.out_dir).problems
    assert len(problems) == 1 and "000.mcap: non-finite joint states from sample" in problems[0]
