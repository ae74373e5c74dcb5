"""A client of the teaching daemon's control API (``recorder.daemon.protocol``).

::

    with DaemonClient(port=45710) as daemon:        # or socket_path=..., or address=...
        daemon.request("start", type="keyframe")
        daemon.request("hand", waypoints=[[0.5, 0.6, 0.0, 0.3, 0, 1, 0, 0]])
        daemon.request("keyframe")

``request`` returns the reply dict (``reply["ok"]`` False on an error reply);
``call`` raises :class:`DaemonError` on an error reply instead.
"""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

from recorder.daemon.protocol import encode_message
from recorder.daemon.socket_server import loopback_host

DEFAULT_PORT = 45710
ADDRESS_FILE = "daemon.json"
"""Written into the session directory by ``klfd daemon``: how to reach it."""


class DaemonError(RuntimeError):
    """The daemon replied with an error (message = the reply's one line)."""


def address_from_directory(directory) -> dict:
    """The ``{"port": N}`` or ``{"socket": path}`` a daemon serving ``directory`` wrote."""
    path = Path(directory) / ADDRESS_FILE
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        raise ValueError(f"{path}: no daemon address here (is 'klfd daemon --out {directory}' running?)") from None
    return data


class DaemonClient:
    """One connection to a daemon. Give ``port`` (loopback TCP) or ``socket_path``."""

    def __init__(self, port: int | None = None, socket_path=None, host: str = "127.0.0.1",
                 timeout: float | None = 600.0, connect_timeout: float = 10.0) -> None:
        if socket_path is not None:
            self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            target = str(socket_path)
        else:
            numeric = loopback_host(host)
            family = socket.AF_INET6 if ":" in numeric else socket.AF_INET
            self._socket = socket.socket(family, socket.SOCK_STREAM)
            target = (numeric, int(DEFAULT_PORT if port is None else port))
        deadline = time.monotonic() + connect_timeout
        while True:
            try:
                self._socket.settimeout(max(0.1, deadline - time.monotonic()))
                self._socket.connect(target)
                break
            except OSError as error:  # refused, aborted, no such socket file, timed out
                if time.monotonic() >= deadline:
                    self._socket.close()
                    raise ConnectionError(f"no daemon at {target} ({error.strerror or error})") from None
                self._socket.close()
                self._socket = socket.socket(self._socket.family, socket.SOCK_STREAM)
                time.sleep(0.05)
        self._socket.settimeout(timeout)
        self._reader = self._socket.makefile("rb")

    def request(self, cmd: str, **fields) -> dict:
        """Send one request, wait for its reply."""
        self._socket.sendall(encode_message({"cmd": cmd, **fields}))
        return self.read_reply()

    def send_raw(self, data: bytes) -> dict:
        """Send bytes as they are (tests of malformed requests); returns the reply."""
        self._socket.sendall(data)
        return self.read_reply()

    def read_reply(self) -> dict:
        line = self._reader.readline()
        if not line:
            raise ConnectionError("the daemon closed the connection")
        return json.loads(line)

    def call(self, cmd: str, **fields) -> dict:
        reply = self.request(cmd, **fields)
        if not reply.get("ok"):
            raise DaemonError(reply.get("error", "error"))
        return reply

    def close(self) -> None:
        try:
            self._reader.close()
        finally:
            self._socket.close()

    def __enter__(self) -> "DaemonClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
