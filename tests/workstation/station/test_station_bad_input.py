"""Bad input never costs the controlling tab its control (workstation/station/page_server.py):
a ``move`` with an integer beyond the float range, a message nested 50,000
deep, a field of the wrong type, and a handshake with two ``Host`` headers
each get a one-line error naming the field or header; the tab keeps control,
nothing is logged with a traceback."""

from __future__ import annotations

import json
import logging
import socket

import pytest


def _one_line_error(reply: dict, *words: str) -> str:
    assert reply["ok"] is False, reply
    error = reply["error"]
    assert isinstance(error, str) and "\n" not in error and "Traceback" not in error and "internal error" not in error
    assert all(word in error for word in words), error
    return error


def _still_in_control(page) -> None:
    reply = page.reply(json.dumps({"op": "move", "id": "after", "translation": [0.001, 0, 0], "rotation": [0, 0, 0]}))
    assert reply["id"] == "after" and reply["ok"] is True, reply
    status = page.reply(json.dumps({"op": "command", "id": "status", "request": {"cmd": "status"}}))
    assert status["ok"] is True and page.role == "control"


@pytest.mark.parametrize("field", ["translation", "rotation"])
def test_a_move_with_a_400_digit_integer_names_the_field(page, plain_station, caplog, field):
    caplog.set_level(logging.WARNING)
    huge = "9" * 400
    text = f'{{"op": "move", "id": 7, "{field}": [{huge}, 0, 0]}}'
    reply = page.reply(text)
    assert reply["id"] == 7
    _one_line_error(reply, f"field '{field}'", "float range")
    _still_in_control(page)
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]


@pytest.mark.parametrize("value", ['"up"', "[0.1, 0.1]", '[true, 0, 0]', '[0, 0, {"x": 1}]', "[NaN, 0, 0]",
                                   "[1e999, 0, 0]"])
def test_a_move_of_the_wrong_shape_or_type_names_the_field(page, value):
    reply = page.reply(f'{{"op": "move", "id": 1, "translation": {value}}}')
    _one_line_error(reply, "field 'translation'")
    _still_in_control(page)


def test_a_message_nested_50000_deep_is_refused_in_one_line(page, caplog):
    caplog.set_level(logging.WARNING)
    for text in ("[" * 50_000 + "]" * 50_000,
                 '{"op": "move", "id": 3, "translation": ' + "[" * 50_000 + "]" * 50_000 + "}",
                 '{"op": "command", "id": 4, "request": {"cmd": "start", "type": "keyframe", "facts": '
                 + '{"a": ' * 40 + "1" + "}" * 40 + "}}"):
        _one_line_error(page.reply(text), "nested")
    _still_in_control(page)
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]


@pytest.mark.parametrize(("text", "words"), [
    ('{"op": ["move"], "id": 5}', ("field 'op'",)),
    ('{"op": "move", "id": {"a": 1}}', ("field 'id'",)),
    ('{"op": "fly", "id": 6}', ("unknown op 'fly'",)),
    ('{"op": "command", "id": 8, "request": {"cmd": "hand"}}', ("command: expected a request with cmd",)),
    ('{"op": "command", "id": 9, "request": {"cmd": "reset", "seed": ' + "9" * 400 + "}}", ("reset.seed",)),
    ('{"op": "move", "id": 10, "translation": [' + "1" * 5000 + ", 0, 0]}", ("malformed message",)),
    ('{"op": "move", "id": 11', ("malformed message",)),
    ('{"op": "view_time", "id": 12, "time_s": "soon"}', ("view_time: field 'time_s'",)),
    ('{"op": "view_time", "id": 13}', ("view_time: field 'time_s'",)),
    (b'\xff\xfe{"op": "move"}', ("malformed message",)),
])
def test_other_bad_fields_name_the_field_and_keep_control(page, text, words):
    _one_line_error(page.reply(text), *words)
    _still_in_control(page)


def test_the_view_time_the_page_forwards_becomes_the_view_lag_in_the_status(page, plain_station):
    """How far the 3D view is behind: the simulation's session time now minus the time the view shows."""
    now = plain_station.recording.session_t
    reply = page.reply(json.dumps({"op": "view_time", "id": "lag", "time_s": now - 3.0}))
    assert reply["ok"] is True, reply
    lag = plain_station.view_lag.last(1)[0]
    assert 3.0 <= lag < 3.0 + (plain_station.recording.session_t - now) + 1e-9
    status = page.reply(json.dumps({"op": "command", "id": "status", "request": {"cmd": "status"}}))
    assert status["ok"] is True
    assert plain_station.status()["view_lag"]["max_s"] >= 3.0


def _handshake(port: int, headers: str) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall((f"GET /ws HTTP/1.1\r\n{headers}Upgrade: websocket\r\nConnection: Upgrade\r\n"
                            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                            "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        reply = b""
        while chunk := connection.recv(4096):
            reply += chunk
        return reply


@pytest.mark.parametrize("path", ["/ws", "/"])
def test_two_host_or_origin_headers_are_refused_without_a_traceback(plain_station, caplog, path):
    caplog.set_level(logging.INFO)
    port = plain_station.server.port
    own, origin = f"127.0.0.1:{port}", f"http://127.0.0.1:{port}"
    for headers in (f"Host: {own}\r\nHost: evil.example\r\nOrigin: {origin}\r\n",
                    f"Host: evil.example\r\nHost: {own}\r\nOrigin: {origin}\r\n",
                    f"Host: {own}\r\nOrigin: {origin}\r\nOrigin: http://evil.example\r\n"):
        reply = _handshake(port, headers) if path == "/ws" else _plain_get(port, headers)
        head, _, body = reply.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 403"), reply
        assert b"headers; expected one" in body and body.count(b"\n") <= 1, body
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info], caplog.text
    assert "Traceback" not in caplog.text


def _plain_get(port: int, headers: str) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall(f"GET / HTTP/1.1\r\n{headers}\r\n".encode())
        reply = b""
        while chunk := connection.recv(4096):
            reply += chunk
        return reply
