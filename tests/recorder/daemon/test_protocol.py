"""The control protocol (recorder/daemon/protocol.py) and the loopback-only rule
(recorder/daemon/socket_server.py): malformed, unknown or oversized requests are rejected
with a one-line reason."""

from __future__ import annotations

import json

import pytest

from recorder.daemon.protocol import MAX_REQUEST_BYTES, ProtocolError, encode_message, parse_request
from recorder.daemon.socket_server import loopback_host

Q = [0.0, 0.0, 0.0, 1.0]


@pytest.mark.parametrize(
    ("line", "match"),
    [
        (b"{not json", "not JSON"),
        (b"[1, 2]", "expected a JSON object"),
        (b'{"type": "keyframe"}', "missing 'cmd'"),
        (b'{"cmd": "dance"}', "unknown command 'dance'"),
        (b'{"cmd": "keyframe", "now": true}', "unknown field 'now'"),
        (b'{"cmd": "start"}', "missing field 'type'"),
        (b'{"cmd": "start", "type": "sketch"}', "start.type"),
        (b'{"cmd": "segment", "state": "maybe"}', "segment.state"),
        (b'{"cmd": "settle", "seconds": -1}', "settle.seconds"),
        (b'{"cmd": "settle", "seconds": "2"}', "finite number"),
        (b'{"cmd": "reset", "goal_xy": [0.7]}', "reset.goal_xy"),
        (b'{"cmd": "reset", "goal_xy": [0.7, 0.0], "seed": -3}', "reset.seed"),
        (b'{"cmd": "hand", "waypoints": []}', "non-empty list"),
        (b'{"cmd": "hand", "waypoints": [[1, 2, 3]]}', r"waypoints\[0\]"),
        (b'{"cmd": "status", "id": {"a": 1}}', "'id' must be"),
        (b"\xff\xfe", "not JSON"),
    ],
)
def test_bad_requests_are_rejected_with_a_reason(line, match):
    with pytest.raises(ProtocolError, match=match) as error:
        parse_request(line)
    assert "\n" not in str(error.value)


def test_waypoint_times_must_increase_and_quaternions_be_unit():
    with pytest.raises(ProtocolError, match=r"waypoints\[1\]: time 0.5"):
        parse_request(json.dumps({"cmd": "hand", "waypoints": [[0.5, 0, 0, 0, *Q], [0.5, 0, 0, 0, *Q]]}))
    with pytest.raises(ProtocolError, match="quaternion norm"):
        parse_request(json.dumps({"cmd": "hand", "waypoints": [[0.5, 0, 0, 0, 0, 0, 0, 0.1]]}))
    with pytest.raises(ProtocolError, match="finite number"):
        parse_request('{"cmd": "hand", "waypoints": [[NaN, 0, 0, 0, 0, 0, 0, 1]]}')


def test_oversized_request_is_rejected():
    line = json.dumps({"cmd": "status", "id": "x" * MAX_REQUEST_BYTES}).encode()
    with pytest.raises(ProtocolError, match="exceeds the limit"):
        parse_request(line)


def test_valid_requests_are_normalised():
    request = parse_request('{"cmd": "start", "type": "KD", "id": 7}')
    assert (request.cmd, request.args["type"], request.id) == ("start", "keyframe", 7)
    hand = parse_request(json.dumps({"cmd": "hand", "waypoints": [[0.0, 0.5, 0, 0.3, *Q], [1.0, 0.5, 0, 0.3, *Q]]}))
    assert hand.args["frame"] == "base" and hand.args["interpolation"] == "linear" and hand.args["duration"] == 1.0


def test_replies_are_one_line_and_finite():
    line = encode_message({"ok": True, "value": float("nan"), "nested": [float("inf")]})
    assert line.endswith(b"\n") and line.count(b"\n") == 1
    assert json.loads(line) == {"ok": True, "value": None, "nested": [None]}


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.10", "10.0.0.1", "example.com", "::", ""])
def test_non_loopback_hosts_are_refused(host):
    with pytest.raises(ValueError, match="loopback"):
        loopback_host(host)


@pytest.mark.parametrize(("host", "numeric"), [("127.0.0.1", "127.0.0.1"), ("localhost", "127.0.0.1"),
                                                ("::1", "::1"), ("127.0.0.2", "127.0.0.2")])
def test_loopback_hosts_are_accepted(host, numeric):
    assert loopback_host(host) == numeric
