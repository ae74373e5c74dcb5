"""A real teaching station (place session, small, no 3D view) shared by the
fast station tests, and a WebSocket client for its page protocol."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[3]


def small_station(tmp_path_factory, session_file: str, *, viewer: bool):
    """A real ``Station`` on ``sessions/<session_file>``'s ``[small]`` part:
    ``.logged`` holds its log lines, ``.session_config`` its loaded session."""
    from recorder.teacher.session_config import load_session
    from workstation.station.teaching_station import Station

    config = load_session(REPOSITORY / "sessions" / session_file, small=True)
    logged: list[str] = []
    running = Station(tmp_path_factory.mktemp("station") / "session", config.world_config(),
                      session=config.to_dict(), port=0, viewer=viewer, log=logged.append)
    running.logged, running.session_config = logged, config
    return running


@pytest.fixture(scope="package")
def plain_station(tmp_path_factory):
    """``Station`` on the small place session without a viewer; ``.logged`` holds its log lines."""
    running = small_station(tmp_path_factory, "place.toml", viewer=False)
    yield running
    running.close()


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    """``Station`` on the small place session with its live viewer (the browser tests' station)."""
    running = small_station(tmp_path_factory, "place.toml", viewer=True)
    yield running
    running.close()


class PageClient:
    """The page's side of the station's WebSocket (``/ws``), with its own Origin."""

    def __init__(self, station) -> None:
        from websockets.sync.client import connect

        port = station.server.port
        self._connection = connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10,
                                   max_size=None)
        self.socket = self._connection.__enter__()
        self.hello = json.loads(self.socket.recv(timeout=10))
        self.role = self.hello["role"]

    def reply(self, text, timeout_s: float = 30.0) -> dict:
        """Send ``text`` (str or bytes) and return the next reply (status broadcasts are skipped, their role kept)."""
        self.socket.send(text)
        deadline = time.monotonic() + timeout_s
        while True:
            message = json.loads(self.socket.recv(timeout=max(0.01, deadline - time.monotonic())))
            if message["type"] in ("status", "role"):
                self.role = message["role"]
                continue
            assert message["type"] == "reply", message
            return message

    def close(self) -> None:
        self._connection.__exit__(None, None, None)


@pytest.fixture
def page(plain_station):
    client = PageClient(plain_station)
    assert client.role == "control"
    yield client
    client.close()
    deadline = time.monotonic() + 5
    while plain_station.server._clients and time.monotonic() < deadline:  # the next test's tab gets control
        time.sleep(0.02)
