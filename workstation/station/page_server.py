"""The station's page and WebSocket on one loopback port (the ``websockets``
package: its HTTP hook serves the page, the same port upgrades ``/ws``).

Routes::

    GET /      the page (page.html, package data)
    GET /ws    WebSocket: JSON messages both ways

Every request passes :mod:`workstation.page_security` first (one Host and at
most one Origin, both the station's own), else 403 with the reason. Every
page message is checked (:func:`parse_page_message`: a JSON object at most
:data:`MAX_MESSAGE_DEPTH` deep, ``op`` a string, ``id`` a string or
number); a bad one, or one whose command fails, gets a one-line error reply
and the tab keeps its role. The 3D view is served on its own checked port
(``workstation.viewer_proxy``).

One controlling client at a time: the first WebSocket controls the arm;
later ones are read-only (they see everything, their commands get an error
saying another tab has control). When the controlling tab closes, the
longest-connected read-only tab takes over and is told so.

Messages from the page (``op``): ``command`` with ``request`` (a daemon
request object as ``recorder.daemon.protocol`` defines it, ``cmd`` one of
:data:`PAGE_COMMANDS`; ``reset`` keeps the goal when none is given),
``grab``, ``move`` (``translation`` (3,) m, ``rotation`` (3,) rad, base
frame), ``let_go``, ``replay``, ``view_time`` (``time_s``: the session time
the embedded 3D view shows, s). Each with an ``id`` gets a ``reply``
message. The server sends ``hello`` (role, the viewer's address under the
loopback name the page was not opened at, so that it is another site, and
under each name), ``status``
(``Station.status()``, five times a second) and ``role`` changes.
"""

from __future__ import annotations

import asyncio
import http
import json
import threading
from importlib import resources

from websockets.asyncio.server import serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Response

from recorder.daemon.protocol import MAX_REQUEST_BYTES, encode_message
from recorder.daemon.socket_server import loopback_host
from workstation.page_security import header_refusal

#: Daemon commands the page may send (hand and settle are the hand driver's; shutdown is the terminal's).
PAGE_COMMANDS = ("start", "keyframe", "segment", "end", "discard", "reset", "release", "status")
STATUS_PERIOD_S = 0.2
#: Deepest nesting of arrays and objects a page message may have (the page's own are 3 deep).
MAX_MESSAGE_DEPTH = 16
READ_ONLY_MESSAGE = "read-only: another tab controls the arm; close it to take over"


def page_html() -> bytes:
    return resources.files("workstation.station").joinpath("page.html").read_bytes()


class StationServer:
    """Serves ``station`` (a :class:`~.station.Station`) on ``host``:``port``
    (0 = a free port) in a background thread; :attr:`url` is the page."""

    def __init__(self, station, host: str = "127.0.0.1", port: int = 0) -> None:
        self.station = station
        self.host = loopback_host(host)
        self._clients: list = []  # in order of connection; [0] controls
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Future | None = None
        self.port = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(port,), name="klfd-station-web", daemon=True)
        self._thread.start()
        self._ready.wait(10)
        if self._error is not None:
            raise self._error
        if self.port is None:
            raise RuntimeError("the station's web server did not start")

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    # ------------------------------------------------------------- serving
    def _run(self, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(port))
        except BaseException as error:  # noqa: BLE001 - reported to the constructor
            self._error = error
            self._ready.set()

    async def _serve(self, port: int) -> None:
        self._stop = self._loop.create_future()
        async with serve(self._session, self.host, port, process_request=self._process_request,
                         max_size=MAX_REQUEST_BYTES, ping_interval=20) as server:
            self.port = next(iter(server.sockets)).getsockname()[1]
            self._ready.set()
            broadcaster = asyncio.ensure_future(self._broadcast())
            await self._stop
            broadcaster.cancel()

    def close(self) -> None:
        if self._stop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(lambda: self._stop.done() or self._stop.set_result(None))
        self._thread.join(timeout=5)

    def _process_request(self, connection, request):
        path = request.path.split("?", 1)[0]
        reason = header_refusal(request.headers.get_all, self.port, path == "/ws")
        if reason is not None:
            return _response(http.HTTPStatus.FORBIDDEN, reason.encode(), "text/plain; charset=utf-8")
        if path == "/ws":
            return None  # go on with the WebSocket handshake
        if path in ("/", "/index.html"):
            headers = {"Content-Security-Policy": f"frame-ancestors 'none'; frame-src {self.station.viewer_origin()}",
                       "X-Frame-Options": "DENY"}
            return _response(http.HTTPStatus.OK, page_html(), "text/html; charset=utf-8", headers)
        return _response(http.HTTPStatus.NOT_FOUND, f"no such page {path}".encode(), "text/plain; charset=utf-8")

    # ------------------------------------------------------------- clients
    def _role(self, connection) -> str:
        return "control" if self._clients and self._clients[0] is connection else "read-only"

    async def _session(self, connection) -> None:
        self._clients.append(connection)
        try:
            await self._send(connection, {"type": "hello", "role": self._role(connection),
                                          "message": "" if self._role(connection) == "control" else READ_ONLY_MESSAGE,
                                          "viewer_url": self.station.viewer_url(_host(connection)),
                                          "viewer_urls": self.station.viewer_urls(),
                                          "status": self.station.status()})
            async for text in connection:
                await self._message(connection, text)
        except ConnectionClosed:
            pass
        finally:
            was_control = self._clients and self._clients[0] is connection
            self._clients.remove(connection)
            if was_control:
                await self.station.run(self.station.let_go)
                if self._clients:
                    await self._send(self._clients[0], {"type": "role", "role": "control", "message":
                                                        "this tab now controls the arm"})

    async def _message(self, connection, text) -> None:
        message, problem = parse_page_message(text)
        request_id = message.get("id") if message else None
        if problem is not None:
            await self._send(connection, {"type": "reply", "id": request_id, "ok": False, "error": problem})
            return
        op = message.get("op")
        if self._role(connection) != "control":
            if request_id is not None:
                await self._send(connection, {"type": "reply", "id": request_id, "op": op, "ok": False,
                                              "error": READ_ONLY_MESSAGE})
            return
        try:
            reply = await self.station.run(self.station.page_message, message)
        except Exception as error:  # noqa: BLE001 - one bad message never costs the tab its control
            reply = {"ok": False,
                     "error": f"{op}: internal error {type(error).__name__}: {str(error)[:200]}".splitlines()[0]}
            self.station.log(f"klfd station: {reply['error']}")
        if request_id is not None:
            await self._send(connection, {"type": "reply", "id": request_id, "op": op, **reply})

    async def _send(self, connection, message: dict) -> None:
        try:
            await connection.send(encode_message(message).decode().strip())
        except ConnectionClosed:
            pass

    async def _broadcast(self) -> None:
        while True:
            await asyncio.sleep(STATUS_PERIOD_S)
            if not self._clients:
                continue
            status = await self.station.run(self.station.status)
            for connection in list(self._clients):
                await self._send(connection, {"type": "status", "role": self._role(connection), "status": status})


def _host(connection) -> str | None:
    """The ``Host`` the WebSocket's handshake carried (checked: one of the station's own)."""
    request = getattr(connection, "request", None)
    return None if request is None else request.headers.get("Host")


def parse_page_message(text) -> tuple[dict | None, str | None]:
    """A page message (a JSON object, text or UTF-8 bytes) and None, or what
    is wrong with it (one line naming the field); the message is returned
    with the problem when its ``id`` can be echoed."""
    try:
        message = json.loads(text)
    except RecursionError:
        return None, f"malformed message: nested more than {MAX_MESSAGE_DEPTH} levels deep"
    except ValueError as error:  # also UnicodeDecodeError and integers of too many digits
        return None, f"malformed message: {str(error)[:160]}".splitlines()[0]
    if not isinstance(message, dict):
        return None, "malformed message: expected a JSON object with an 'op' field"
    if _depth(message) > MAX_MESSAGE_DEPTH:
        return None, f"malformed message: nested more than {MAX_MESSAGE_DEPTH} levels deep"
    request_id = message.get("id")
    if request_id is not None and (isinstance(request_id, bool) or not isinstance(request_id, (str, int, float))):
        return None, "field 'id': expected a string or a number"
    op = message.get("op")
    if not isinstance(op, str):
        return message, "field 'op': expected one of command, grab, move, let_go, replay, view_time"
    return message, None


def _depth(value) -> int:
    """How deeply arrays and objects nest in ``value`` (0 for a number), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, level)
            if level <= MAX_MESSAGE_DEPTH:
                stack.extend((child, level + 1) for child in (item.values() if isinstance(item, dict) else item))
    return deepest


def _response(status: http.HTTPStatus, body: bytes, content_type: str, extra: dict | None = None) -> Response:
    headers = Headers({"Content-Type": content_type, "Content-Length": str(len(body)), "Cache-Control": "no-store",
                       "X-Content-Type-Options": "nosniff", **(extra or {})})
    return Response(status.value, status.phrase, headers, body)
