"""The daemon's listening socket: loopback TCP or a Unix socket, one thread
per client, newline-delimited JSON (``recorder.daemon.protocol``).

The server never listens on a non-loopback address: :func:`loopback_host`
accepts only ``127.0.0.1``, ``::1`` (or another loopback literal) and
``localhost``, and refuses everything else, including ``0.0.0.0``.

Each connection may send any number of requests, one per line; replies come
back in order. A request line longer than ``MAX_REQUEST_BYTES`` gets an error
reply and the connection is closed (the rest of the line cannot be trusted).
Commands from different connections are serialised by the handler
(``TeachingDaemon.handle`` takes the world lock per step).

Only complete lines are requests: bytes after the last newline when the
client closes are answered with an error (if the client still reads) and
never executed, ``shutdown`` included.

Availability (decisions): at most ``MAX_CLIENTS`` connections are served
at once, plus ``CONTROL_SLOTS`` kept for control (``klfd demo end`` while
the others are taken): a connection accepted into a control slot must send
within ``CONTROL_IDLE_SECONDS``. Any connection that sends nothing (or an
unfinished line) for ``idle_timeout`` seconds while no request of its own
is running is told so and closed, so clients that connect and fall silent
cannot lock everyone out for longer than that.
"""

from __future__ import annotations

import ipaddress
import math
import os
import socket
import socketserver
import threading
from pathlib import Path

from klfd.errors import ParameterError
from recorder.daemon.loopback import loopback_address
from recorder.daemon.protocol import MAX_REQUEST_BYTES, ProtocolError, encode_message, error_reply, parse_request

MAX_CLIENTS = 16
CONTROL_SLOTS = 2
"""Connections accepted beyond ``MAX_CLIENTS``, each with the short idle
timeout below (a control command answers in milliseconds)."""
IDLE_TIMEOUT_SECONDS = 120.0
"""Default: a connection silent this long between its requests is closed."""
CONTROL_IDLE_SECONDS = 5.0


def loopback_host(host: str) -> str:
    """Return the numeric loopback address for ``host`` or raise
    :class:`ParameterError` naming ``host`` (``recorder.daemon.loopback``)."""
    numeric = loopback_address(host)
    if numeric is not None:
        return numeric
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise ParameterError("host",
                             f"{host!r}: the daemon listens on loopback only (127.0.0.1, ::1 or localhost)") from None
    raise ParameterError("host", f"{host} is not a loopback address; the daemon listens on 127.0.0.1 or ::1 only")


class _Handler(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        server = self.server
        idle = server.idle_seconds_of(self.request)
        self.connection.settimeout(idle)
        while not server.stopping.is_set():
            try:
                line = self.rfile.readline(MAX_REQUEST_BYTES + 1)
            except TimeoutError:
                self._send(error_reply(None, f"no complete request for {idle:g} s; connection closed"))
                return
            except (ConnectionError, OSError):
                return
            if not line:
                return
            if len(line) > MAX_REQUEST_BYTES:
                self._send(error_reply(None,
                                       f"request exceeds the limit of {MAX_REQUEST_BYTES} bytes; connection closed"))
                return
            if not line.endswith(b"\n"):  # the client closed its side in the middle of a line
                self._send(error_reply(None, "request without its newline at the end of the connection; not executed"))
                return
            if not line.strip():
                continue
            try:
                request = parse_request(line)
            except ProtocolError as error:
                self._send(error_reply(None, str(error)))
                continue
            reply = server.handler(request)
            if not self._send(reply):
                return
            if request.cmd == "shutdown" and reply.get("ok"):
                server.replied_shutdown.set()
                return

    def _send(self, reply: dict) -> bool:
        try:
            self.wfile.write(encode_message(reply))
            self.wfile.flush()
            return True
        except (ConnectionError, OSError):
            return False


class _ServerMixin:
    daemon_threads = True
    allow_reuse_address = True
    block_on_close = False

    def setup_control(self, handler, idle_timeout: float) -> None:
        self.handler = handler
        self.idle_timeout = idle_timeout
        self.stopping = threading.Event()
        self.replied_shutdown = threading.Event()
        self._active: set[int] = set()
        self._control: set[int] = set()
        self._active_lock = threading.Lock()

    def verify_request(self, request, client_address) -> bool:
        with self._active_lock:
            if len(self._active) < MAX_CLIENTS:
                self._active.add(id(request))
                return True
            if len(self._control) < CONTROL_SLOTS:
                self._control.add(id(request))
                return True
        try:
            request.sendall(encode_message(error_reply(
                None, f"too many clients (at most {MAX_CLIENTS} and {CONTROL_SLOTS} for control)")))
        except OSError:
            pass
        return False

    def idle_seconds_of(self, request) -> float:
        """The idle timeout of a connection: short in a control slot."""
        with self._active_lock:
            control = id(request) in self._control
        return min(self.idle_timeout, CONTROL_IDLE_SECONDS) if control else self.idle_timeout

    def shutdown_request(self, request) -> None:
        with self._active_lock:
            self._active.discard(id(request))
            self._control.discard(id(request))
        super().shutdown_request(request)


class _TCPServer(_ServerMixin, socketserver.ThreadingTCPServer):
    pass


class _TCPServer6(_TCPServer):
    address_family = socket.AF_INET6


class _UnixServer(_ServerMixin, socketserver.ThreadingUnixStreamServer):
    pass


class ControlServer:
    """Serves ``handler(Request) -> reply dict`` on a loopback port or a Unix socket.

    ``port=0`` picks a free port; :attr:`address` gives the one bound.
    ``idle_timeout``: seconds a connection may stay silent between requests.
    """

    def __init__(self, handler, *, host: str = "127.0.0.1", port: int | None = None, socket_path=None,
                 idle_timeout: float = IDLE_TIMEOUT_SECONDS) -> None:
        if (port is None) == (socket_path is None):
            raise ValueError("ControlServer: give exactly one of port or socket_path")
        if not (math.isfinite(idle_timeout) and idle_timeout > 0):
            raise ParameterError("idle_timeout", f"expected seconds > 0, got {idle_timeout}")
        if socket_path is not None:
            path = Path(socket_path)
            if path.exists():
                if not path.is_socket():
                    raise ParameterError("socket_path", f"{path} exists and is not a socket")
                if _socket_alive(path):
                    raise ParameterError("socket_path", f"{path}: another daemon is listening there")
                path.unlink()
            self._server = _UnixServer(str(path), _Handler)
            os.chmod(path, 0o600)
            self.address = str(path)
        else:
            numeric = loopback_host(host)
            cls = _TCPServer6 if ":" in numeric else _TCPServer
            self._server = cls((numeric, int(port)), _Handler)
            bound = self._server.server_address
            if loopback_address(bound[0]) is None:  # belt and braces
                self._server.server_close()
                raise RuntimeError(f"bound to non-loopback address {bound[0]}")
            self.address = (bound[0], bound[1])
        self._server.setup_control(handler, float(idle_timeout))
        self.replied_shutdown = self._server.replied_shutdown
        self.socket_path = None if socket_path is None else Path(socket_path)
        self._thread: threading.Thread | None = None

    def serve_forever(self) -> None:
        self._server.serve_forever(poll_interval=0.1)

    def start_thread(self) -> threading.Thread:
        self._thread = threading.Thread(target=self.serve_forever, name="klfd-control", daemon=True)
        self._thread.start()
        return self._thread

    def stop(self) -> None:
        """Stop accepting; safe to call from a handler thread."""
        self._server.stopping.set()
        threading.Thread(target=self._server.shutdown, daemon=True).start()

    def close(self) -> None:
        self._server.stopping.set()
        if self._thread is not None and self._thread.is_alive():
            self._server.shutdown()
            self._thread.join(timeout=5)
        self._server.server_close()
        if self.socket_path is not None and self.socket_path.exists():
            try:
                self.socket_path.unlink()
            except OSError:
                pass


def _socket_alive(path: Path) -> bool:
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(0.5)
    try:
        probe.connect(str(path))
        return True
    except OSError:
        return False
    finally:
        probe.close()
