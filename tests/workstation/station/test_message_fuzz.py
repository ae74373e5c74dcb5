"""Seeded fuzzing of the messages the station and the daemon take: valid page
messages and daemon requests, mutated (fields replaced by odd values,
removed, added, renamed; the JSON text truncated, a character changed or
added, keys doubled, nested deep, bytes that are not UTF-8).

Every message ends in a reply (success, or a one-line error that is not an
internal error) within a bound, the controlling tab keeps control, nothing
is logged with a traceback, the world stays finite, and a demonstration
recorded before the fuzzing is unchanged after it (file and manifest entry).
The station's messages go through its real WebSocket; the daemon's through
its request handling in this process, a sample of them through a real
daemon socket.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import math
import random
import socket
import time

import pytest

from recorder.daemon.protocol import ProtocolError, encode_message, error_reply, parse_request
from recorder.files.session_audit import audit_session
from workstation.station.page_server import parse_page_message

SEED = 23
STATION_MESSAGES = 600
DAEMON_REQUESTS = 1200
DAEMON_OVER_SOCKET_EVERY = 5  # every 5th daemon request goes through the real socket

ODD = [None, True, False, 0, -1, 7, 0.5, -0.0, 5e-324, 1e-300, 1e308, -1e308, float("nan"), float("inf"),
       float("-inf"), 2**63, -(2**63), 10**400, "", "x" * 2000, "\ud800", "move", "start", "on", "KD", [], {},
       [0.01, 0.0, 0.0], [0.0, 0.0], [1, 2, 3, 4], [[0.1, 0.5, 0, 0.3, 0, 1, 0, 0]], {"a": {"b": [1]}},
       [[[[[]]]]], {"cmd": "status"}]
"""Values a field may be replaced by: the edges, the absurd, the wrong types."""

PAGE_MESSAGES = [
    {"op": "move", "translation": [0.01, 0.0, 0.0], "rotation": [0.0, 0.0, 0.02]},
    {"op": "move", "translation": [0.0, -0.005, 0.002]},
    {"op": "grab"}, {"op": "let_go"}, {"op": "replay"},
    {"op": "command", "request": {"cmd": "status"}},
    {"op": "command", "request": {"cmd": "start", "type": "keyframe", "facts": {"who": "fuzz", "seed": 3}}},
    {"op": "command", "request": {"cmd": "start", "type": "hybrid"}},
    {"op": "command", "request": {"cmd": "keyframe"}},
    {"op": "command", "request": {"cmd": "segment", "state": "on"}},
    {"op": "command", "request": {"cmd": "end"}},
    {"op": "command", "request": {"cmd": "discard", "reason": "fuzz"}},
    {"op": "command", "request": {"cmd": "release"}},
    {"op": "command", "request": {"cmd": "reset", "goal_xy": [0.62, -0.05], "seed": 3}},
]
"""Valid page messages (server.py's docstring), the seeds of the mutations."""

DAEMON_REQUESTS_VALID = [
    {"cmd": "status"},
    {"cmd": "start", "type": "trajectory", "facts": {"who": "fuzz"}},
    {"cmd": "start", "type": "KD"},
    {"cmd": "keyframe"}, {"cmd": "segment", "state": "off"}, {"cmd": "end"},
    {"cmd": "discard", "reason": "fuzz"}, {"cmd": "release"},
    {"cmd": "hand", "waypoints": [[0.05, 0.55, 0.0, 0.35, 0, 1, 0, 0], [0.1, 0.56, 0.01, 0.34, 0, 1, 0, 0]],
     "frame": "base", "interpolation": "linear", "pace": "fast"},
    {"cmd": "hand", "waypoints": [[0.02, 0.1, 0.0, 0.1, 0, 1, 0, 0]], "frame": "object", "duration": 0.05},
    {"cmd": "settle", "seconds": 0.05, "pace": "fast"},
    {"cmd": "reset", "goal_xy": [0.6, 0.05], "seed": 1},
]
"""Valid daemon requests (recorder/daemon/protocol.py), none longer than a fraction of a simulated second."""


def _slots(value, path=()):
    """Every (path) to a field or element inside ``value``."""
    found = []
    if isinstance(value, dict):
        for key, child in value.items():
            found.append((*path, key))
            found.extend(_slots(child, (*path, key)))
    elif isinstance(value, list):
        for index, child in enumerate(value):
            found.append((*path, index))
            found.extend(_slots(child, (*path, index)))
    return found


def _odd(rng: random.Random):
    return copy.deepcopy(rng.choice(ODD))


def _mutated_value(rng: random.Random, message: dict, protected: set[str]) -> dict:
    message = json.loads(json.dumps(message))
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        slots = [s for s in _slots(message) if s[0] not in protected]
        kind = rng.random()
        if not slots or kind < 0.1:
            message[rng.choice(["extra", "op", "cmd", "request", "type", "x" * 50])] = _odd(rng)
            continue
        path = rng.choice(slots)
        parent = message
        for key in path[:-1]:
            parent = parent[key]
        if kind < 0.7:
            parent[path[-1]] = _odd(rng)
        elif kind < 0.85:
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[path[-1] + "_renamed" if isinstance(path[-1], str) else "renamed"] = parent.pop(path[-1])
        else:
            parent.append(_odd(rng))
    return message


def _mutated_text(rng: random.Random, text: str) -> str | bytes:
    kind = rng.random()
    if kind < 0.2:
        return text[: rng.randrange(len(text))]
    if kind < 0.4:
        position = rng.randrange(len(text))
        return text[:position] + rng.choice('{}[]",:0e-\\ \x00\u00e9') + text[position + 1:]
    if kind < 0.55:
        position = rng.randrange(len(text) + 1)
        return text[:position] + rng.choice(['"', "{", "]", ",", "1e999", "NaN", "\\ud800"]) + text[position:]
    if kind < 0.7:
        return text.replace("{", '{"op": "grab", ', 1) if rng.random() < 0.5 else text[:-1] + ', "id": [1]}'
    if kind < 0.8:
        depth = rng.choice((17, 200, 5000, 60000))
        return "[" * depth + text + "]" * depth
    if kind < 0.9:
        return text.encode() + bytes([rng.randrange(128, 256)])
    return rng.choice(["", " ", "null", "[]", "42", '"op"', "{}", "\ufeff{}", "{" * 3])


def _messages(rng: random.Random, seeds: list[dict], count: int,
              protected: set[str]) -> list[tuple[str | bytes, object]]:
    """``count`` (text, id) pairs: a third valid, the rest mutated; id is what a reply must carry."""
    out = []
    for index in range(count):
        message = dict(rng.choice(seeds))
        if rng.random() > 1 / 3:
            message = _mutated_value(rng, message, protected)
        message = {"id": index, **message}
        text = json.dumps(message)
        if rng.random() < 0.35:
            text = _mutated_text(rng, text)
        out.append((text, index))
    return out


def _check_error(reply: dict) -> None:
    assert isinstance(reply.get("ok"), bool), reply
    if not reply["ok"]:
        error = reply.get("error")
        assert isinstance(error, str) and error and "\n" not in error, reply
        assert "Traceback" not in error and "internal error" not in error, reply


def _file_digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _kept(directory, entry: dict, digest: str) -> None:
    """The demonstration ``entry`` is still in the manifest, unchanged, its file unchanged; the session audits clean."""
    manifest = json.loads((directory / "manifest.json").read_text())
    assert entry in manifest["demos"]
    assert _file_digest(directory / entry["file"]) == digest
    assert audit_session(directory).problems == []


def test_random_station_messages(plain_station, page, caplog):
    caplog.set_level(logging.WARNING)
    station = plain_station
    # a demonstration before the fuzzing
    for request in ({"cmd": "start", "type": "keyframe"}, None, {"cmd": "keyframe"}, None, {"cmd": "keyframe"},
                    {"cmd": "end"}):
        text = (json.dumps({"op": "command", "id": "setup", "request": request}) if request else
                json.dumps({"op": "move", "id": "setup", "translation": [0.01, 0.01, 0]}))
        moved_at = station.daemon.world.time
        reply = page.reply(text)
        assert reply["ok"], (text, reply)
        if request is None:  # the next keyframe needs a recorded sample after the move: the simulation steps on its own
            deadline = time.monotonic() + 10
            while station.daemon.world.time < moved_at + 3 * station.daemon.world.config.time_step:
                assert time.monotonic() < deadline, "the station's simulation did not step"
                time.sleep(0.005)
    manifest = json.loads((station.out_dir / "manifest.json").read_text())
    earlier = manifest["demos"][-1]
    assert earlier["status"] == "complete"
    digest = _file_digest(station.out_dir / earlier["file"])

    rng = random.Random(SEED)
    counts = {"sent": 0, "ok": 0, "refused": 0, "no reply by design": 0}
    for text, index in _messages(rng, PAGE_MESSAGES, STATION_MESSAGES, protected=set()):
        message, problem = parse_page_message(text)
        counts["sent"] += 1
        if problem is None and message.get("id") is None:
            # an object without an id gets no reply: the next message's reply must be that one's
            counts["no reply by design"] += 1
            page.socket.send(text)
            reply = page.reply(json.dumps({"op": "command", "id": f"probe{index}", "request": {"cmd": "status"}}))
            assert reply["id"] == f"probe{index}" and reply["ok"], reply
            continue
        reply = page.reply(text)
        expected = index if problem is None or (message is not None and message.get("id") == index) else None
        assert reply["id"] == expected or (problem is not None and reply["id"] is None), (text, reply)
        _check_error(reply)
        counts["ok" if reply["ok"] else "refused"] += 1
        assert page.role == "control"
    print(f"station messages: {counts}")
    assert counts["sent"] == STATION_MESSAGES and counts["ok"] > 50 and counts["refused"] > 200

    # the tab still controls the arm, the world is finite, the earlier demonstration is kept
    status = page.reply(json.dumps({"op": "command", "id": "last", "request": {"cmd": "status"}}))
    assert status["ok"] and all(math.isfinite(v) for v in status["tool_pose_base"])
    if status["state"] == "recording":
        assert page.reply(json.dumps({"op": "command", "id": "d", "request": {"cmd": "discard"}}))["ok"]
    _kept(station.out_dir, earlier, digest)
    assert not [line for line in station.logged if "internal error" in line], station.logged
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info], caplog.text


class _DaemonConnection:
    def __init__(self, address) -> None:
        self.sock = socket.create_connection(address, timeout=60)
        self.buffer = b""

    def exchange(self, line: bytes) -> dict:
        self.sock.sendall(line + b"\n")
        while b"\n" not in self.buffer:
            chunk = self.sock.recv(65536)
            assert chunk, f"connection closed after {line[:200]!r}"
            self.buffer += chunk
        reply, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(reply)


@pytest.fixture
def fast_daemon(tmp_path):
    from recorder.daemon.daemon import TeachingDaemon
    from recorder.daemon.socket_server import ControlServer
    from recorder.world.world import WorldConfig

    config = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
    daemon = TeachingDaemon(tmp_path / "session", config, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    connection = _DaemonConnection(server.address)
    yield daemon, connection
    connection.sock.close()
    server.close()
    daemon.close("test finished")


def _in_process(daemon, line: bytes) -> dict:
    """What the daemon's socket handler does with one line (recorder/daemon/socket_server.py), without the socket."""
    try:
        request = parse_request(line)
    except ProtocolError as error:
        return json.loads(encode_message(error_reply(None, str(error))))
    return json.loads(encode_message(daemon.handle(request)))


def test_random_daemon_requests(fast_daemon, capfd):
    daemon, connection = fast_daemon
    for request in (*DAEMON_REQUESTS_VALID[1:2], DAEMON_REQUESTS_VALID[8], {"cmd": "end"}):
        assert connection.exchange(json.dumps(request).encode())["ok"], request
    earlier = json.loads((daemon.out_dir / "manifest.json").read_text())["demos"][-1]
    assert earlier["status"] == "complete"
    digest = _file_digest(daemon.out_dir / earlier["file"])

    rng = random.Random(SEED + 1)
    counts = {"in process": 0, "over the socket": 0, "ok": 0, "refused": 0}
    for index, (text, _) in enumerate(_messages(rng, DAEMON_REQUESTS_VALID, DAEMON_REQUESTS, protected=set())):
        line = (text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass")).replace(b"\n", b" ")
        if not line.strip():
            line = b"x" + line  # a blank line is no request (skipped by design)
        if b'"shutdown"' in line:
            line = line.replace(b'"shutdown"', b'"status"')
        if index % DAEMON_OVER_SOCKET_EVERY == 0:
            reply = connection.exchange(line)
            counts["over the socket"] += 1
        else:
            reply = _in_process(daemon, line)
            counts["in process"] += 1
        _check_error(reply)
        counts["ok" if reply["ok"] else "refused"] += 1
    assert counts["in process"] + counts["over the socket"] == DAEMON_REQUESTS
    assert counts["ok"] > 100 and counts["refused"] > 500

    status = connection.exchange(b'{"cmd": "status"}')
    assert status["ok"] and all(math.isfinite(v) for v in status["tool_pose_base"])
    if status["state"] == "recording":
        assert connection.exchange(b'{"cmd": "discard"}')["ok"]
    _kept(daemon.out_dir, earlier, digest)
    assert "Traceback" not in capfd.readouterr().err
    with capfd.disabled():
        print(f"daemon requests: {counts}")
