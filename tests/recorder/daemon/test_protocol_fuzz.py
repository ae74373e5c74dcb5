"""Fuzzing the control protocol against a real daemon (issue 14, bounded):
random bytes, random JSON, and requests that look valid but carry extreme
numbers (NaN, infinities, 1e308, integers beyond the float range, values
just outside the workspace). Every line gets exactly one JSON reply, a
rejection is one line, the connection stays usable, the world stays finite
and whatever was recorded reads back finite."""

from __future__ import annotations

import json
import math
import socket

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files.session_audit import audit_session
from recorder.files.session_reader import read_demo_file
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
FUZZ = settings(max_examples=50, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

EXTREME = st.sampled_from([0, -0.0, 5e-324, 1e-9, 0.05, -0.05, 0.3, 0.62, 1.0, 1.999, 2.0, 2.0000001, -2.5, 1e6,
                           1e308, -1e308, float("inf"), float("-inf"), float("nan"), 2**63, -(2**63), 10**400])
"""Numbers a request may carry: ordinary ones, the bounds and just beyond them, and absurd ones."""


class Connection:
    def __init__(self, address) -> None:
        self.address = address
        self.sock = socket.create_connection(address, timeout=60)
        self.buffer = b""

    def exchange(self, line: bytes) -> dict:
        self.sock.sendall(line + b"\n")
        while b"\n" not in self.buffer:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise AssertionError(f"connection closed after {line[:200]!r}")
            self.buffer += chunk
        reply, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(reply)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    daemon = TeachingDaemon(tmp_path_factory.mktemp("fuzz") / "session", PLACE, session={"skill": "place"},
                            pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    connection = Connection(server.address)
    yield daemon, connection
    connection.sock.close()
    server.close()
    daemon.close("test finished")
    _check_recorded(daemon.out_dir)


def _check_reply(reply: dict, cmd=None) -> None:
    assert isinstance(reply, dict) and isinstance(reply.get("ok"), bool)
    if not reply["ok"]:
        assert isinstance(reply["error"], str) and reply["error"] and "\n" not in reply["error"]
        assert "Traceback" not in reply["error"] and "internal error" not in reply["error"], reply
    elif cmd is not None:
        assert reply["cmd"] == cmd


def _check_world(connection: Connection) -> None:
    status = connection.exchange(b'{"cmd": "status"}')
    assert status["ok"], status
    assert all(v is not None and math.isfinite(v) for v in status["tool_pose_base"]), status


def _check_recorded(directory) -> None:
    """Every file the fuzzing recorded reads back, finite, as the manifest says."""
    audit = audit_session(directory)
    assert audit.problems == []
    for entry in audit.manifest.demos:
        assert entry["status"] in ("complete", "discarded", "interrupted", "failed"), entry
        if entry["status"] == "complete":
            demo = read_demo_file(directory / entry["file"])
            assert np.isfinite(demo.tool_pose_base).all() and np.isfinite(demo.tool_pose_object).all()


@FUZZ
@given(st.binary(max_size=300))
def test_random_bytes(served, data):
    _, connection = served
    line = data.replace(b"\n", b" ")
    reply = connection.exchange(line if line.strip() else b"x" + line)  # blank lines get no reply (skipped)
    _check_reply(reply)
    assert reply["ok"] is False or reply["cmd"] == "status"


JSON = st.recursive(
    st.none() | st.booleans() | EXTREME | st.text(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=5),
    max_leaves=30,
)


@FUZZ
@given(JSON)
def test_random_json(served, value):
    _, connection = served
    if isinstance(value, dict) and value.get("cmd") == "shutdown":
        value["cmd"] = "status"
    reply = connection.exchange(json.dumps(value).encode())
    _check_reply(reply)
    _check_world(connection)


def _pose():
    return st.lists(EXTREME, min_size=3, max_size=3).map(lambda p: p) | st.just([0.55, 0.0, 0.35])


def _waypoint():
    quaternion = st.sampled_from([[0, 1, 0, 0], [0, 0, 0, 1], [0.7071, 0.7071, 0, 0]]) | st.lists(EXTREME, min_size=4,
                                                                                               max_size=4)
    return st.tuples(st.sampled_from([0.05, 0.1, 0.2]) | EXTREME, _pose(), quaternion).map(
        lambda w: [w[0], *w[1], *w[2]])


REQUESTS = st.one_of(
    st.builds(lambda t: {"cmd": "start", "type": t}, st.sampled_from(["trajectory", "keyframe", "hybrid", "KD"])),
    st.just({"cmd": "keyframe"}),
    st.builds(lambda s: {"cmd": "segment", "state": s}, st.sampled_from(["on", "off"])),
    st.just({"cmd": "end"}),
    st.builds(lambda r: {"cmd": "discard", "reason": r}, st.text(max_size=30)),
    st.builds(lambda w, frame, d: {"cmd": "hand", "waypoints": w, "frame": frame, "pace": "fast",
                                   **({} if d is None else {"duration": d})},
              st.lists(_waypoint(), min_size=1, max_size=3), st.sampled_from(["base", "object"]),
              st.none() | EXTREME),
    st.builds(lambda s: {"cmd": "settle", "seconds": s, "pace": "fast"}, EXTREME),
    st.just({"cmd": "release"}),
    st.builds(lambda x, y, seed: {"cmd": "reset", "goal_xy": [x, y], "seed": seed},
              st.sampled_from([0.62, 0.6]) | EXTREME, st.sampled_from([-0.05, 0.0]) | EXTREME,
              st.sampled_from([0, 1, -1, 2**70])),
)


@FUZZ
@given(st.lists(REQUESTS, min_size=1, max_size=4))
def test_valid_looking_requests_with_extreme_numbers(served, requests):
    _, connection = served
    for request in requests:
        try:
            line = json.dumps(request).encode()  # NaN, Infinity and huge integers as Python writes them
        except ValueError:
            continue
        reply = connection.exchange(line)
        _check_reply(reply, request["cmd"])
        _check_world(connection)
