"""The Rerun web viewer through a checked loopback server (``klfd station``,
``klfd view --web``).

Rerun's own servers (the viewer's page server and its gRPC data server)
answer any ``Host`` and ``Origin``: a page that rebinds its DNS name to
127.0.0.1 could load them and read the live stream. So they listen on
ports that browsers refuse to connect to (the Fetch standard's "bad
ports", ``viewer_blueprints.viewer_process.BROWSER_BLOCKED_PORTS``), and
the browser reaches them only through :class:`ViewerProxy`, which checks
every request as the station's page does (``workstation.page_security``)
and then relays it:

- ``/rerun.*`` (the gRPC-web calls of the viewer's
  ``rerun+http://HOST:PORT/proxy`` data source) to the data server,
- everything else (``/``, ``/re_viewer.js``, ``/re_viewer_bg.wasm``, ...)
  to the page server.

Responses are streamed as they arrive (a live stream never ends), request
bodies are bounded by :data:`MAX_BODY_BYTES`. One thread per browser
connection.

The proxy answers under both loopback names (``127.0.0.1`` and ``localhost``,
the Host and Origin checks accept either): the station's page, on one, frames
the viewer from the other, so the viewer is another *site* and Chromium runs
it in its own renderer process, whose frame work cannot hold back the page's
input (``docs/station-live-view.md``).

``report_view_time``: the viewer's page gets :data:`VIEW_TIME_SCRIPT`
(``view_time.js``) added, which posts the time the viewer shows on
:data:`VIEW_TIMELINE` to the framing page twice a second (the station shows
how far the 3D view is behind the simulation).
"""

from __future__ import annotations

import http.client
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from recorder.daemon.loopback import LOOPBACK
from workstation.page_security import LOOPBACK_NAMES, header_refusal

#: Largest request body relayed (the viewer's gRPC-web requests are a few bytes).
MAX_BODY_BYTES = 1 << 20
#: Bytes relayed per read: a read returns as soon as some data arrived.
RELAY_CHUNK = 1 << 16
#: Headers that belong to one connection (RFC 9110 §7.6.1), never relayed.
HOP_BY_HOP = {"connection", "keep-alive", "proxy-connection", "transfer-encoding", "te", "trailer", "upgrade",
              "proxy-authenticate", "proxy-authorization", "host", "origin", "content-length"}
#: Path prefix of the viewer's gRPC-web calls (``/rerun.sdk_comms.v1alpha1.MessageProxyService/...``).
GRPC_PREFIX = "/rerun."
#: Paths of the viewer's own page, the one :data:`VIEW_TIME_SCRIPT` is added to.
VIEWER_PAGE_PATHS = ("/", "/index.html")
#: The script that reports the viewer's time to the framing page (package data next to this module).
VIEW_TIME_SCRIPT = "view_time.js"
#: The timeline whose time the script reports (the live teaching recording's session clock).
VIEW_TIMELINE = "sim_time"
#: The largest viewer page the proxy reads whole to add the script to.
MAX_VIEWER_PAGE_BYTES = 1 << 20


def view_time_script(framers: tuple[str, ...], timeline: str = VIEW_TIMELINE) -> bytes:
    """``<script>`` element of :data:`VIEW_TIME_SCRIPT`, posting to ``framers`` (origins) only."""
    import json
    from importlib import resources

    source = resources.files("workstation").joinpath(VIEW_TIME_SCRIPT).read_text()
    settings = json.dumps({"framers": list(framers), "timeline": timeline}).replace("</", "<\\/")
    return f"<script>const KLFD_VIEW_TIME = {settings};\n{source}</script>\n".encode()


class ViewerProxy:
    """Serve the web viewer of Rerun's page server on 127.0.0.1:``web_port``
    and data server on 127.0.0.1:``grpc_port`` at 127.0.0.1:``port`` (0 = a
    free port), in background threads.

    ``framers``: origins allowed to show the viewer in a frame (the
    station's page); the viewer's own origin always may. ``log``: called
    with one line per refused request. ``report_view_time``: add the
    view-time script to the viewer's page (module docstring).
    """

    def __init__(self, web_port: int, grpc_port: int, port: int = 0, framers: tuple[str, ...] = (),
                 log=None, report_view_time: bool = False) -> None:
        self.web_port, self.grpc_port = web_port, grpc_port
        self.framers = tuple(framers)
        self.report_view_time = report_view_time
        self.log = log or (lambda line: None)
        #: bytes relayed from the page server and from the data server
        self.relayed = {"page": 0, "data": 0}
        self._server = ThreadingHTTPServer((LOOPBACK, port), _RelayHandler)
        self._server.daemon_threads = True
        self._server.proxy = self
        self.port = int(self._server.server_address[1])
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.2},
                                        name="klfd-viewer-proxy", daemon=True)
        self._thread.start()

    @property
    def origin(self) -> str:
        return self.origin_at(LOOPBACK)

    def origin_at(self, host: str) -> str:
        """The proxy's origin under the loopback name ``host`` (one of ``LOOPBACK_NAMES``)."""
        if host not in LOOPBACK_NAMES:
            raise ValueError(f"host: expected one of {', '.join(LOOPBACK_NAMES)}, got {host!r}")
        return f"http://{host}:{self.port}"

    @property
    def origins(self) -> tuple[str, ...]:
        """The proxy's origins under every loopback name."""
        return tuple(self.origin_at(host) for host in LOOPBACK_NAMES)

    def viewer_url(self, host: str = LOOPBACK) -> str:
        """The page to open under the loopback name ``host``: the viewer, its
        data source this proxy too (under the same name, so the viewer's data
        requests are its own origin's)."""
        from viewer_blueprints.viewer_process import web_address

        self.origin_at(host)  # checks the name
        return web_address(self.port, self.port, host=host)

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)


class _RelayHandler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "klfd-viewer"
    sys_version = ""

    def version_string(self) -> str:
        return self.server_version

    def log_message(self, format, *args) -> None:  # noqa: A002 - the base class's name
        pass

    def log_error(self, format, *args) -> None:  # noqa: A002 - malformed requests get a 400, one line is enough
        pass

    @property
    def proxy(self) -> ViewerProxy:
        return self.server.proxy

    def handle_one_request(self) -> None:
        try:
            super().handle_one_request()
        except Exception as error:  # noqa: BLE001 - one line in the log, never a traceback; the connection ends
            self.close_connection = True
            self.proxy.log(f"klfd viewer: {self.command} {str(self.path)[:80]}: {type(error).__name__}: {error}"[:300])

    def do_GET(self) -> None:  # noqa: N802 - http.server's names
        self._relay()

    def do_HEAD(self) -> None:  # noqa: N802
        self._relay()

    def do_POST(self) -> None:  # noqa: N802
        self._relay()

    def do_OPTIONS(self) -> None:  # noqa: N802
        self._relay()

    # ---------------------------------------------------------------- relaying
    def _plain(self, status: HTTPStatus, text: str) -> None:
        body = (text + "\n").encode()
        self.send_response(status.value)
        self.send_header("Content-Type", "text/plain; charset=utf-8")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _relay(self) -> None:
        proxy = self.proxy
        reason = header_refusal(self.headers.get_all, proxy.port, websocket=False)
        if reason is not None:
            proxy.log(f"klfd viewer: {reason}")
            self.close_connection = True
            self._plain(HTTPStatus.FORBIDDEN, reason)
            return
        body = self._request_body()
        if body is None:
            return
        grpc = self.path.startswith(GRPC_PREFIX)
        if not grpc and self.command not in ("GET", "HEAD"):
            self.close_connection = True
            self._plain(HTTPStatus.METHOD_NOT_ALLOWED,
                        f"{self.command} {self.path[:80]}: the viewer's pages are read-only")
            return
        viewer_page = (proxy.report_view_time and self.command == "GET"
                       and self.path.split("?", 1)[0] in VIEWER_PAGE_PATHS)
        upstream = http.client.HTTPConnection(LOOPBACK, proxy.grpc_port if grpc else proxy.web_port, timeout=30)
        try:
            headers = {name: value for name, value in self.headers.items() if name.lower() not in HOP_BY_HOP}
            headers["Host"] = f"{LOOPBACK}:{upstream.port}"
            if viewer_page:
                headers = {name: value for name, value in headers.items() if name.lower() != "accept-encoding"}
                headers["Accept-Encoding"] = "identity"  # the page is read whole and the script added
            headers["Connection"] = "close"
            if body or self.command == "POST":
                headers["Content-Length"] = str(len(body))
            upstream.request(self.command, self.path, body=body or None, headers=headers)
            if grpc:
                upstream.sock.settimeout(None)  # a live stream may be quiet for a long time
            reply = upstream.getresponse()
        except OSError as error:
            upstream.close()
            self._plain(HTTPStatus.BAD_GATEWAY,
                        f"the viewer's {'data' if grpc else 'page'} server did not answer ({error})")
            return
        try:
            if viewer_page and reply.status == 200 and not reply.getheader("Content-Encoding"):
                self._viewer_page_reply(reply)
            else:
                self._stream_reply(reply, "data" if grpc else "page")
        except OSError:  # the browser went away
            self.close_connection = True
        finally:
            upstream.close()

    def _request_body(self) -> bytes | None:
        """The request's body (b"" when none); None after refusing it."""
        if "chunked" in self.headers.get("Transfer-Encoding", "").lower():
            self.close_connection = True
            self._plain(HTTPStatus.LENGTH_REQUIRED,
                        "Transfer-Encoding: chunked requests are not relayed; send Content-Length")
            return None
        lengths = self.headers.get_all("Content-Length") or []
        try:
            length = int(lengths[0]) if len(lengths) == 1 else (0 if not lengths else -1)
        except ValueError:
            length = -1
        if not 0 <= length <= MAX_BODY_BYTES:
            self.close_connection = True
            self._plain(HTTPStatus.BAD_REQUEST, f"Content-Length: expected one length of 0 to {MAX_BODY_BYTES} bytes")
            return None
        return self.rfile.read(length) if length else b""

    def _reply_headers(self, reply: http.client.HTTPResponse) -> None:
        """The status line and the upstream's headers that are relayed, with the frame rules."""
        self.send_response(reply.status, reply.reason)
        for name, value in reply.getheaders():
            if name.lower() not in HOP_BY_HOP and not name.lower().startswith("access-control-"):
                self.send_header(name, value)
        ancestors = " ".join(("'self'", *self.proxy.framers))
        self.send_header("Content-Security-Policy", f"frame-ancestors {ancestors}")
        self.send_header("X-Content-Type-Options", "nosniff")

    def _viewer_page_reply(self, reply: http.client.HTTPResponse) -> None:
        """The viewer's page with the view-time script before its ``</body>``."""
        page = reply.read(MAX_VIEWER_PAGE_BYTES + 1)
        if len(page) > MAX_VIEWER_PAGE_BYTES:
            self.close_connection = True
            self._plain(HTTPStatus.BAD_GATEWAY, f"the viewer's page is larger than {MAX_VIEWER_PAGE_BYTES} bytes")
            return
        script = view_time_script(self.proxy.framers)
        end = page.lower().rfind(b"</body>")
        page = page + script if end < 0 else page[:end] + script + page[end:]
        self._reply_headers(reply)
        self.send_header("Content-Length", str(len(page)))
        self.end_headers()
        self.wfile.write(page)
        self.wfile.flush()
        self.proxy.relayed["page"] += len(page)

    def _stream_reply(self, reply: http.client.HTTPResponse, route: str) -> None:
        length = reply.getheader("Content-Length")
        self._reply_headers(reply)
        if self.command == "HEAD" or reply.status in (204, 304):
            if length is not None:
                self.send_header("Content-Length", length)
            self.end_headers()
            return
        chunked = length is None  # a stream: relayed in chunks as they come
        if chunked:
            self.send_header("Transfer-Encoding", "chunked")
        else:
            self.send_header("Content-Length", length)
        self.end_headers()
        while True:
            data = reply.read1(RELAY_CHUNK)
            if not data:
                break
            self.wfile.write(b"%x\r\n%s\r\n" % (len(data), data) if chunked else data)
            self.wfile.flush()
            self.proxy.relayed[route] += len(data)
        if chunked:
            self.wfile.write(b"0\r\n\r\n")
            self.wfile.flush()
        else:
            self.close_connection = self.close_connection or reply.length not in (0, None)
