"""The teaching daemon's API (recorder/daemon/daemon.py, recorder/daemon/socket_server.py) on the
real simulated world: every misuse gets an error reply and changes nothing;
malformed and oversized requests are rejected; two clients at once; loopback
only; demonstrations land in DIR/demos with the manifest."""

from __future__ import annotations

import json
import socket
import tempfile
import threading
from pathlib import Path

import pytest

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.protocol import MAX_REQUEST_BYTES
from recorder.daemon.socket_server import ControlServer
from recorder.files.manifest import SessionManifest
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)


@pytest.fixture
def daemon(tmp_path):
    daemon = TeachingDaemon(tmp_path / "session", PLACE, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    yield daemon, server
    server.close()
    daemon.close("test finished")


@pytest.fixture
def client(daemon):
    with DaemonClient(port=daemon[1].address[1]) as c:
        yield c


def move(client, seconds=0.5, dz=0.02, pace="fast"):
    """Pull the tool ``dz`` metres up and back down over ``seconds``."""
    pose = client.call("status")["tool_pose_base"]
    up = [pose[0], pose[1], pose[2] + dz, *pose[3:]]
    return client.call("hand", waypoints=[[seconds / 2, *up], [seconds, *pose]], pace=pace)


def _observable(client, directory: Path):
    status = client.call("status")
    files = sorted(p.name for p in (directory / "demos").iterdir())
    return status["state"], status["demo"], status["time"], files, SessionManifest.load(directory).demos


@pytest.mark.parametrize(
    ("setup", "command", "match"),
    [
        ([], ("keyframe", {}), "no demonstration is being recorded"),
        ([], ("end", {}), "no demonstration is being recorded"),
        ([], ("segment", {"state": "on"}), "no demonstration is being recorded"),
        ([], ("discard", {}), "no demonstration is being recorded"),
        ([("start", {"type": "keyframe"})], ("start", {"type": "trajectory"}), "is being recorded"),
        ([("start", {"type": "trajectory"})], ("keyframe", {}), "trajectory demonstration has no keyframes"),
        ([("start", {"type": "keyframe"})], ("segment", {"state": "on"}), "only hybrid"),
        ([("start", {"type": "keyframe"})], ("keyframe", {}), None),  # first keyframe is fine ...
        ([("start", {"type": "keyframe"}), ("keyframe", {})], ("keyframe", {}), "no new sample"),
        ([("start", {"type": "keyframe"})], ("end", {}), "at least 2 keyframes"),
        ([("start", {"type": "hybrid"})], ("segment", {"state": "off"}), "no segment is open"),
        ([("start", {"type": "keyframe"})], ("reset", {"goal_xy": [0.6, 0.0]}), "send 'end' or 'discard' first"),
        ([("release", {})], ("release", {}), "already released"),
    ],
)
def test_misuse_gets_an_error_and_changes_nothing(daemon, client, setup, command, match):
    for cmd, fields in setup:
        client.call(cmd, **fields)
    before = _observable(client, daemon[0].out_dir)
    reply = client.request(command[0], **command[1])
    if match is None:
        assert reply["ok"]
        return
    assert reply["ok"] is False and match in reply["error"] and "\n" not in reply["error"]
    assert reply["cmd"] == command[0]
    assert _observable(client, daemon[0].out_dir) == before


def test_end_twice_is_an_error(daemon, client):
    client.call("start", type="trajectory")
    move(client, 0.2)
    first = client.request("end")
    second = client.request("end")
    assert first["ok"] and first["status"] == "complete"
    assert second["ok"] is False and "no demonstration" in second["error"]
    assert [d["status"] for d in SessionManifest.load(daemon[0].out_dir).demos] == ["complete"]


def test_release_in_a_spoon_world_is_an_error(tmp_path):
    spoon = WorldConfig(skill="scoop", n_beans=0, settle_time=0.0)
    with_spoon = TeachingDaemon(tmp_path / "s", spoon, pace="fast")
    try:
        from recorder.daemon.protocol import Request

        reply = with_spoon.handle(Request("release"))
        assert reply["ok"] is False and "only the place skill" in reply["error"]
    finally:
        with_spoon.close()


def test_malformed_requests_get_errors_and_the_connection_stays_usable(client):
    for raw, match in [(b"{oops\n", "not JSON"), (b'{"cmd": "fly"}\n', "unknown command"),
                       (b'{"cmd": "start", "type": "keyframe", "extra": 1}\n', "unknown field 'extra'"),
                       (b'"status"\n', "JSON object")]:
        reply = client.send_raw(raw)
        assert reply["ok"] is False and match in reply["error"]
    assert client.call("status")["state"] == "idle"


def test_oversized_request_is_rejected_and_other_clients_are_served(daemon, client):
    with DaemonClient(port=daemon[1].address[1]) as big:
        reply = big.send_raw(b'{"cmd": "status", "id": "' + b"x" * (MAX_REQUEST_BYTES + 10) + b'"}\n')
        assert reply["ok"] is False and "exceeds the limit" in reply["error"]
        with pytest.raises((ConnectionError, OSError)):
            big.request("status")
    assert client.call("status")["ok"]


def test_two_clients_at_once(daemon, client):
    """A second client's commands act between the steps of a running hand
    stream; a second hand stream is refused while one runs."""
    port = daemon[1].address[1]
    client.call("start", type="keyframe")
    results = {}

    def stream():
        with DaemonClient(port=port) as streamer:
            results["hand"] = move(streamer, seconds=1.0, pace="realtime")

    thread = threading.Thread(target=stream)
    thread.start()
    with DaemonClient(port=port) as other:
        for _ in range(200):
            status = other.call("status")
            if status["hand_streaming"] and status["demo"]["samples"] > 5:
                break
            threading.Event().wait(0.01)
        assert status["hand_streaming"]
        refused = other.request("hand", waypoints=[[0.1, *status["tool_pose_base"]]])
        assert refused["ok"] is False and "another client is streaming" in refused["error"]
        mark = other.call("keyframe")
    thread.join()
    assert results["hand"]["steps"] == 240
    assert results["hand"]["wall_seconds"] >= 0.999  # real-time pace: simulated time never runs ahead
    assert 0 < mark["sample_index"] < client.call("status")["demo"]["samples"] - 1
    assert 0.0 < mark["time"] < 1.0


def test_the_server_listens_on_loopback_only(daemon):
    host, port = daemon[1].address
    assert host == "127.0.0.1" and port > 0
    with pytest.raises(ValueError, match="loopback"):
        ControlServer(daemon[0].handle, host="0.0.0.0", port=0)
    with pytest.raises(ValueError, match="loopback"):
        ControlServer(daemon[0].handle, host="192.168.0.2", port=0)


def test_unix_socket_transport(tmp_path):
    directory = Path(tempfile.mkdtemp(prefix="klfd-"))
    path = directory / "d.sock"
    daemon = TeachingDaemon(tmp_path / "s", PLACE, pace="fast")
    server = ControlServer(daemon.handle, socket_path=path)
    server.start_thread()
    try:
        assert path.is_socket() and (path.stat().st_mode & 0o777) == 0o600
        with DaemonClient(socket_path=path) as c:
            assert c.call("status")["skill"] == "place"
        with pytest.raises(ValueError, match="another daemon"):
            ControlServer(daemon.handle, socket_path=path)
    finally:
        server.close()
        daemon.close()
    assert not path.exists()


def test_a_keyframe_demonstration_is_recorded_and_listed(daemon, client):
    directory = daemon[0].out_dir
    start = client.call("start", type="keyframe", facts={"teacher": "test"})
    assert start["demo_index"] == 0 and Path(start["file"]).name == "000.mcap"
    assert (directory / "demos" / "000.mcap.part").exists()
    for _ in range(3):
        move(client, 0.3)
        client.call("keyframe")
    end = client.call("end")
    assert end["keyframes"] == 3 and end["samples"] == 1 + 3 * 72
    assert not (directory / "demos" / "000.mcap.part").exists() and (directory / "demos" / "000.mcap").exists()
    entry = SessionManifest.load(directory).entry(0)
    assert entry["status"] == "complete" and entry["usable"] and entry["demo_type"] == "keyframe"
    assert entry["goal_xy"] == [0.62, -0.05] and entry["keyframe_samples"] == [72, 144, 216]
    assert client.call("start", type="trajectory")["demo_index"] == 1


def test_discard_keeps_the_file_marked_discarded(daemon, client):
    client.call("start", type="trajectory")
    move(client, 0.2)
    reply = client.call("discard", reason="bumped the table")
    assert reply["status"] == "discarded" and Path(reply["file"]).exists()
    entry = SessionManifest.load(daemon[0].out_dir).entry(0)
    assert entry["status"] == "discarded" and entry["usable"] is False and entry["reason"] == "bumped the table"


def test_hand_targets_in_the_object_frame_move_the_tool(daemon, client):
    status = client.call("status")
    target = list(status["tool_pose_object"])
    target[2] += 0.03
    client.call("hand", waypoints=[[1.0, *target], [1.5, *target]], frame="object")
    reached = client.call("status")["tool_pose_object"]
    assert abs(reached[2] - target[2]) < 0.005 and abs(reached[0] - target[0]) < 0.005


def test_a_second_daemon_on_the_same_directory_is_refused(daemon):
    with pytest.raises(ValueError, match="another daemon"):
        TeachingDaemon(daemon[0].out_dir, PLACE)


def test_shutdown_closes_an_open_demonstration_as_interrupted(daemon, client):
    client.call("start", type="trajectory")
    move(client, 0.2)
    reply = client.call("shutdown")
    assert reply["interrupted_demo"] == 0
    entry = SessionManifest.load(daemon[0].out_dir).entry(0)
    assert entry["status"] == "interrupted" and entry["usable"] is False
    assert (daemon[0].out_dir / "demos" / "000.mcap").exists()
    assert daemon[0].stop_requested.is_set()


def test_observers_see_every_step_and_event(tmp_path):
    seen = []
    daemon = TeachingDaemon(tmp_path / "s", PLACE, pace="fast", observers=[lambda s, e: seen.append((s.t, e))])
    try:
        from recorder.daemon.protocol import Request

        daemon.handle(Request("start", {"type": "keyframe"}))
        pose = daemon.world.state().tool_pose_base.tolist()
        daemon.handle(Request("hand", {"waypoints": [[0.1, *pose]], "duration": 0.1, "interpolation": "linear"}))
        daemon.handle(Request("keyframe"))
    finally:
        daemon.close()
    events = [e["event"] for _, e in seen if e is not None]
    assert events == ["start", "keyframe", "interrupted"]
    assert sum(1 for _, e in seen if e is None) == 24


def test_raw_socket_gets_one_json_line_per_request(daemon):
    with socket.create_connection(daemon[1].address) as raw:
        raw.sendall(b'{"cmd": "status", "id": 1}\n{"cmd": "status", "id": 2}\n')
        data = b""
        while data.count(b"\n") < 2:
            data += raw.recv(65536)
    replies = [json.loads(line) for line in data.splitlines()]
    assert [r["id"] for r in replies] == [1, 2] and all(r["ok"] for r in replies)


def test_klfd_demo_prints_the_reply_and_fails_on_an_error_reply(daemon):
    import subprocess
    import sys

    port = str(daemon[1].address[1])
    base = [sys.executable, "-m", "workstation.cli.main", "demo", "--port", port]
    status = subprocess.run(base + ["status"], capture_output=True, text=True, timeout=60)
    assert status.returncode == 0 and json.loads(status.stdout)["state"] == "idle"
    wrong = subprocess.run(base + ["keyframe"], capture_output=True, text=True, timeout=60)
    assert wrong.returncode == 1 and json.loads(wrong.stdout)["ok"] is False
    assert wrong.stderr.strip() == ("klfd demo keyframe: keyframe: no demonstration is being recorded; "
                                    "send 'start' first")
    nobody = subprocess.run([sys.executable, "-m", "workstation.cli.main", "demo", "--port", "1", "status"],
                            capture_output=True, text=True, timeout=60)
    assert nobody.returncode == 2 and "no daemon" in nobody.stderr


def test_klfd_daemon_refuses_a_non_loopback_host(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "never"
    result = subprocess.run([sys.executable, "-m", "workstation.cli.main", "daemon", "--out", str(out), "--host",
                             "0.0.0.0", "--port", "0"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "not a loopback address" in result.stderr
    assert not out.exists()
