"""workstation/viewer_proxy.py against two small local servers standing in
for Rerun's page and data servers: requests are checked before anything is
relayed (a foreign or doubled Host or Origin, a chunked or oversized body,
a write to a page), the data route streams (the first chunk arrives while
the server is still sending), the page route keeps its length, the second
loopback name is served, and the viewer's page gets the view-time script
when the station asks for it."""

from __future__ import annotations

import http.client
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from workstation.viewer_proxy import MAX_BODY_BYTES, ViewerProxy, view_time_script

PAGE = b"<html>the viewer</html>" * 1000


class _Upstream(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def log_message(self, format, *args) -> None:  # noqa: A002
        pass

    def do_GET(self) -> None:  # noqa: N802
        self.server.seen.append(("GET", self.path, self.headers.get("Host"), self.headers.get("Origin")))
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(PAGE)))
        self.send_header("Access-Control-Allow-Origin", "*")
        self.end_headers()
        self.wfile.write(PAGE)

    def do_POST(self) -> None:  # noqa: N802 - a stream: three chunks, 0.5 s apart
        body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
        self.server.seen.append(("POST", self.path, self.headers.get("Host"), body))
        self.send_response(200)
        self.send_header("Content-Type", "application/grpc-web+proto")
        self.send_header("Transfer-Encoding", "chunked")
        self.end_headers()
        for index in range(3):
            data = b"chunk%d" % index
            self.wfile.write(b"%x\r\n%s\r\n" % (len(data), data))
            self.wfile.flush()
            time.sleep(0.5)
        self.wfile.write(b"0\r\n\r\n")


@pytest.fixture
def proxy():
    upstreams = []
    for _ in range(2):
        server = ThreadingHTTPServer(("127.0.0.1", 0), _Upstream)
        server.seen = []
        threading.Thread(target=server.serve_forever, daemon=True).start()
        upstreams.append(server)
    refused = []
    running = ViewerProxy(upstreams[0].server_address[1], upstreams[1].server_address[1], log=refused.append,
                          framers=("http://127.0.0.1:8770",))
    running.upstreams, running.refused = upstreams, refused
    yield running
    running.close()
    for server in upstreams:
        server.shutdown()
        server.server_close()


def _raw(port: int, data: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall(data)
        reply = b""
        while chunk := connection.recv(65536):
            reply += chunk
        return reply


def _get(proxy, path="/", headers=None, method="GET", body=None):
    connection = http.client.HTTPConnection("127.0.0.1", proxy.port, timeout=10)
    connection.request(method, path, body=body, headers=headers or {})
    reply = connection.getresponse()
    return reply, reply.read(), connection


def test_the_page_is_relayed_with_its_length_and_the_frame_rules(proxy):
    reply, body, connection = _get(proxy, "/index.html")
    assert reply.status == 200 and body == PAGE and reply.getheader("Content-Length") == str(len(PAGE))
    assert reply.getheader("Content-Security-Policy") == "frame-ancestors 'self' http://127.0.0.1:8770"
    assert reply.getheader("Access-Control-Allow-Origin") is None  # the upstream's CORS grants are not relayed
    again, body, _ = connection.request("GET", "/re_viewer.js") or (None, None, None)
    again = connection.getresponse()
    assert again.status == 200 and again.read() == PAGE  # the connection is kept and each request checked
    method, path, host, origin = proxy.upstreams[0].seen[-1]
    assert (path, host, origin) == ("/re_viewer.js", f"127.0.0.1:{proxy.upstreams[0].server_address[1]}", None)
    assert proxy.relayed["page"] == 2 * len(PAGE)


def test_the_data_route_streams(proxy):
    connection = http.client.HTTPConnection("127.0.0.1", proxy.port, timeout=10)
    start = time.monotonic()
    connection.request("POST", "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages", body=b"\0\0\0\0\0",
                       headers={"Origin": f"http://localhost:{proxy.port}", "Content-Type": "application/grpc-web"})
    reply = connection.getresponse()
    first = reply.read1(100)
    first_at = time.monotonic() - start
    rest = reply.read()
    assert first == b"chunk0" and first_at < 0.4, first_at  # before the upstream sent the next chunk
    assert rest == b"chunk1chunk2" and time.monotonic() - start >= 1.0
    assert proxy.upstreams[1].seen == [("POST", "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages",
                                        f"127.0.0.1:{proxy.upstreams[1].server_address[1]}", b"\0\0\0\0\0")]


@pytest.mark.parametrize(("head", "status", "words"), [
    ("GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n", 403, "Host 'evil.example"),
    ("GET / HTTP/1.1\r\n\r\n", 403, "Host None"),
    ("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://evil.example\r\n\r\n", 403, "Origin"),
    ("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nHost: evil.example\r\n\r\n", 403, "2 Host headers"),
    ("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nOrigin: null\r\n\r\n", 403,
     "2 Origin headers"),
    ("POST /rerun.x/Y HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n", 411,
     "chunked"),
    ("POST /rerun.x/Y HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: %d\r\n\r\n" % (MAX_BODY_BYTES + 1), 400,
     "Content-Length"),
    ("POST /rerun.x/Y HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\nab", 400,
     "Content-Length"),
    ("POST / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: 0\r\n\r\n", 405, "read-only"),
    ("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX: " + "a" * 70000 + "\r\n\r\n", 431, ""),
    ("BREW / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n", 501, ""),
])
def test_bad_requests_are_refused_before_anything_is_relayed(proxy, head, status, words):
    reply = _raw(proxy.port, head.replace("{port}", str(proxy.port)).encode())
    assert reply.startswith(b"HTTP/1.1 %d" % status) or reply.startswith(b"HTTP/1.0 %d" % status), reply[:200]
    assert words.encode() in reply
    assert proxy.upstreams[0].seen == [] and proxy.upstreams[1].seen == []


def test_an_upstream_that_is_gone_is_a_one_line_502(proxy):
    proxy.upstreams[0].shutdown()
    proxy.upstreams[0].server_close()
    reply, body, _ = _get(proxy)
    assert reply.status == 502 and body.count(b"\n") == 1 and b"page server did not answer" in body


def test_the_second_loopback_name_is_served_and_a_foreign_one_still_refused(proxy):
    """The station frames the viewer from ``localhost`` (another site than its page's 127.0.0.1, so the
    viewer runs in its own renderer process): the proxy answers that Host and Origin, and only those."""
    own = f"localhost:{proxy.port}"
    assert proxy.viewer_url("localhost").startswith(f"http://{own}/?url=rerun%2Bhttp%3A%2F%2F{own.replace(':', '%3A')}")
    assert set(proxy.origins) == {f"http://127.0.0.1:{proxy.port}", f"http://{own}"}
    reply, body, _ = _get(proxy, "/re_viewer.js", {"Host": own, "Origin": f"http://{own}"})
    assert reply.status == 200 and body == PAGE
    for headers in ({"Host": f"localhost:{proxy.port + 1}"},
                    {"Host": own, "Origin": f"http://localhost:{proxy.port + 1}"},
                    {"Host": own, "Origin": "http://localhost.evil.example"}):
        reply, body, _ = _get(proxy, "/", headers)
        assert reply.status == 403 and b"refused" in body, headers
    with pytest.raises(ValueError, match="host: expected one of 127.0.0.1, localhost"):
        proxy.viewer_url("evil.example")
    from workstation.page_security import other_loopback_name

    assert [other_loopback_name(host) for host in ("127.0.0.1:8770", "localhost:8770", None)] == [
        "localhost", "127.0.0.1", "localhost"]


def test_the_viewer_page_gets_the_view_time_script_when_asked(proxy):
    reply, body, _ = _get(proxy, "/")
    assert body == PAGE  # not asked: relayed as it is
    proxy.report_view_time = True
    reply, body, _ = _get(proxy, "/?url=x", {"Accept-Encoding": "gzip, br"})
    script = view_time_script(proxy.framers)
    assert reply.status == 200 and body == PAGE + script and reply.getheader("Content-Length") == str(len(body))
    assert b'"framers": ["http://127.0.0.1:8770"]' in script and b'"timeline": "sim_time"' in script
    assert proxy.upstreams[0].seen[-1][:2] == ("GET", "/?url=x")
    reply, body, _ = _get(proxy, "/re_viewer.js")
    assert body == PAGE  # only the page itself
