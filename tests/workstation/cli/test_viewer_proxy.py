"""The Rerun web viewer only through the checked proxy (workstation/viewer_proxy.py,
``klfd view --web``, ``klfd station``): real HTTP requests with a foreign Host
or Origin (or two of either) are refused and the own ones served; Rerun's own
page and data servers listen only on ports browsers refuse; and a real
Chromium gets the viewer and its data through the proxy, cannot open Rerun's
servers directly, and a page whose DNS name rebinds to 127.0.0.1 is refused."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest

from tests.workstation.cli.test_view_command import _all_descendants, _group_pids, _listening_addresses
from viewer_blueprints import viewer_process as vp

#: A gRPC-web call of the viewer's data source (``rerun+http://HOST:PORT/proxy``).
READ_MESSAGES = "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages"


@pytest.fixture
def recording(tmp_path):
    import numpy as np
    import rerun as rr

    from viewer_blueprints.recording_files import new_recording

    path = tmp_path / "teach.rrd"
    rec = new_recording("teach")
    rec.save(str(path))
    rec.log("/world/points", rr.Points3D(np.random.default_rng(0).uniform(-1, 1, (2000, 3))), static=True)
    rec.flush()
    rec.disconnect()
    return path


def _request(url, headers=None, method="GET", data=None):
    request = urllib.request.Request(url, headers=headers or {}, method=method, data=data)
    try:
        with urllib.request.urlopen(request, timeout=10) as reply:
            return reply.status, reply.read(4096)
    except urllib.error.HTTPError as error:
        return error.code, error.read()


def _raw(port: int, head: str) -> bytes:
    """The reply to ``head`` sent as is, read until the server closes the connection."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall(head.encode())
        reply = b""
        while chunk := connection.recv(4096):
            reply += chunk
        return reply


def _check_refusals(port: int) -> None:
    """A foreign Host or Origin, or two of either, gets 403 naming the header, on pages and data alike."""
    own = f"127.0.0.1:{port}"
    status, body = _request(f"http://{own}/")
    assert status == 200 and b"<html" in body.lower()
    for path in ("/", "/re_viewer.js", READ_MESSAGES):
        status, body = _request(f"http://{own}{path}", {"Host": f"evil.example:{port}"})
        assert status == 403 and b"Host" in body, (path, status, body)
        status, body = _request(f"http://{own}{path}", {"Origin": "http://evil.example"},
                                "POST" if path == READ_MESSAGES else "GET", b"" if path == READ_MESSAGES else None)
        assert status == 403 and b"Origin" in body, (path, status, body)
    for head in (f"GET / HTTP/1.1\r\nHost: {own}\r\nHost: evil.example\r\n\r\n",
                 f"GET / HTTP/1.1\r\nHost: {own}\r\nOrigin: http://{own}\r\nOrigin: http://evil.example\r\n\r\n"):
        reply = _raw(port, head)
        assert reply.startswith(b"HTTP/1.1 403") and b"headers; expected one" in reply, reply


@pytest.mark.slow
def test_view_web_serves_only_through_the_checked_port(recording):
    port = vp.free_port()
    process = subprocess.Popen([sys.executable, "-m", "workstation.cli.main", "view", str(recording), "--web",
                                "--port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"))
    try:
        process.stdout.readline()
        address = urlparse(process.stdout.readline().strip())
        source = urlparse(parse_qs(address.query)["url"][0])
        assert (address.hostname, address.port) == ("127.0.0.1", port)
        assert (source.scheme, source.hostname, source.port, source.path) == ("rerun+http", "127.0.0.1", port, "/proxy")
        _check_refusals(port)
        viewer_groups = {os.getpgid(pid) for pid in _all_descendants(process.pid)}
        rerun_listening = [a for g in viewer_groups for a in _listening_addresses(_group_pids(g))]
        assert len({p for _, p in rerun_listening}) == 2  # the page server and the data server
        assert all(host == "127.0.0.1" and p in vp.BROWSER_BLOCKED_PORTS
                   for host, p in rerun_listening), rerun_listening
        assert _listening_addresses({process.pid}) == [("127.0.0.1", port)]
        os.kill(process.pid, signal.SIGINT)
        assert process.wait(timeout=20) == 0
        assert "refused: Host 'evil.example" in process.stderr.read()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


@pytest.fixture
def proxied_viewer(recording):
    """``rerun_cli --serve-web`` on the recording, on ports browsers refuse, behind a ViewerProxy in this process."""
    from workstation.viewer_proxy import ViewerProxy

    web_port, grpc_port = vp.blocked_free_ports(2)
    viewer = vp.start_viewer(vp.viewer_command(recording, None, True, web_port, grpc_port), quiet=True,
                             stream=vp.streamed_files(recording, None))
    refused = []
    try:
        assert vp.wait_for_port(web_port, viewer) and vp.wait_for_port(grpc_port, viewer)
        proxy = ViewerProxy(web_port, grpc_port, log=refused.append)
        yield proxy, refused
        proxy.close()
    finally:
        vp.stop_group(viewer)


@pytest.mark.slow
def test_chromium_gets_the_viewer_and_its_data_only_through_the_proxy(proxied_viewer):
    playwright = pytest.importorskip("playwright.sync_api")
    from tests.conftest import CHROMIUM, CHROMIUM_ARGS

    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    proxy, refused = proxied_viewer
    _check_refusals(proxy.port)
    refused.clear()
    # evil.example resolves to 127.0.0.1, as a page that rebinds its DNS name does
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM,
                                    args=[*CHROMIUM_ARGS, "--host-resolver-rules=MAP evil.example 127.0.0.1"])
        try:
            page = browser.new_page(viewport={"width": 640, "height": 360})
            page.goto(proxy.viewer_url(), timeout=120000)
            page.locator("canvas").first.wait_for(timeout=120000)
            deadline = time.monotonic() + 120
            while proxy.relayed["data"] < 20000 and time.monotonic() < deadline:
                page.wait_for_timeout(250)
            # the viewer read the recording (2000 points, 24 kB of positions) from the data server, through the proxy
            assert proxy.relayed["data"] >= 20000, proxy.relayed
            assert proxy.relayed["page"] > 10_000_000  # the viewer itself (its wasm) came through the proxy too
            assert refused == []

            # Rerun's own servers, and every port they may get: the browser refuses to connect at all
            assert {proxy.web_port, proxy.grpc_port} <= set(vp.BROWSER_BLOCKED_PORTS)
            for blocked in vp.BROWSER_BLOCKED_PORTS:
                with pytest.raises(playwright.Error, match="ERR_UNSAFE_PORT"):
                    page.goto(f"http://127.0.0.1:{blocked}/", timeout=20000)
            page = browser.new_page()
            page.goto(proxy.origin + "/favicon.ico")
            for rerun_port in (proxy.web_port, proxy.grpc_port):
                error = page.evaluate("""async (url) => { try { await fetch(url); return 'reached'; }
                                                          catch (e) { return String(e); } }""",
                                      f"http://127.0.0.1:{rerun_port}/")
                assert error.startswith("TypeError"), error
            # a rebinding page reaches the proxy under its own name and is refused, pages and data alike
            rebound = page.goto(f"http://evil.example:{proxy.port}/", timeout=20000)
            assert rebound.status == 403 and "Host 'evil.example" in page.inner_text("body")
            status = page.evaluate("async (path) => (await fetch(path, {method: 'POST',\n                "
                                   "headers: {'content-type': 'application/grpc-web+proto', 'x-grpc-web': '1'}, "
                                   "body: new Uint8Array(5)})).status",
                                   READ_MESSAGES)
            assert status == 403
            assert sum("evil.example" in line for line in refused) >= 2
        finally:
            browser.close()
