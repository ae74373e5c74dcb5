"""The teaching station in a real browser against a real daemon (place
session, no beans): a keyframe demonstration of placing made by dragging the
tool and pressing space, a trajectory demonstration made by dragging, the
files, the manifest and the live model they give, a command refused in the
wrong state, a foreign Origin or Host refused (by the page's server and by the
3D view's proxy), a second tab read-only, and a screenshot with the Rerun web
viewer painted, its data through the proxy, from the other loopback name (its
own site, so Chromium runs it in a renderer process of its own), and the
view's lag behind the simulation measured and shown (a generous bound here;
``benchmarks/bench_station_speed.py --page`` has the targets)."""

import json
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

REPOSITORY = Path(__file__).resolve().parents[3]

pytestmark = pytest.mark.slow
#: Generous, for a shared machine: the view must come within this of the simulation (s) within VIEW_WAIT_S of
#: showing its canvas (it first reads the data server's backlog). The targets (2 s place, 5 s scoop) are the
#: benchmark's.
VIEW_LAG_BOUND_S = 30.0
VIEW_WAIT_S = 180.0


def _open(browser, station, viewer=False):
    size = {"width": 720, "height": 405} if viewer else {"width": 1280, "height": 720}
    page = browser.new_page(viewport=size)
    page.goto(station.url + ("" if viewer else "?noviewer"))
    page.wait_for_function("document.getElementById('state').textContent === 'idle'")
    return page


def _drag(page, start, steps, modifier=None):
    """Press on the scene at ``start`` (x, y), move by each (dx, dy) of ``steps``, let go."""
    box = page.locator("#pad").bounding_box()
    x, y = box["x"] + start[0], box["y"] + start[1]
    page.mouse.move(x, y)
    if modifier:
        page.keyboard.down(modifier)
    page.mouse.down()
    for dx, dy in steps:
        x, y = x + dx, y + dy
        page.mouse.move(x, y)
        page.wait_for_timeout(40)
    page.mouse.up()
    if modifier:
        page.keyboard.up(modifier)


def _wait_text(page, selector, predicate, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = page.inner_text(selector)
        if predicate(text):
            return text
        page.wait_for_timeout(100)
    raise AssertionError(f"{selector}: {page.inner_text(selector)!r} after {timeout_s} s")


def _tool_position(station):
    return np.asarray(station.daemon.world.state(count_beans=False).tool_pose_base[:3])


def _painted(png) -> bool:
    """The 3D part of a screenshot of the scene shows the arm and objects:
    many distinct colours, some strongly saturated (the robot's orange
    links, the target), not the viewer's grey background alone."""
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = image.shape
    scene = image[int(0.1 * h): int(0.9 * h), int(0.2 * w): int(0.6 * w)].reshape(-1, 3)
    saturated = np.count_nonzero(scene.max(axis=1) - scene.min(axis=1) > 80)
    return saturated > 500 and len(np.unique(scene, axis=0)) > 200


def test_a_second_tab_is_read_only_and_the_viewer_paints(browser, station, tmp_path):
    first = _open(browser, station, viewer=True)
    second = _open(browser, station)
    assert first.inner_text("#role").startswith("this tab controls")
    assert "read-only" in second.inner_text("#role") and "another tab controls the arm" in second.inner_text("#role")
    assert second.locator("#start-keyframe").is_disabled()
    second.keyboard.press("k")  # ignored in a read-only tab
    second.wait_for_timeout(500)
    assert station.daemon.machine.state == "idle"

    # the viewer in the first tab paints the live scene
    first.frame_locator("#viewer").locator("canvas").first.wait_for(timeout=60000)
    box = first.locator("#scene").bounding_box()
    shot = tmp_path / "station.png"
    deadline = time.monotonic() + 60
    while True:
        first.screenshot(path=str(shot), clip=box, timeout=60000)
        if _painted(shot) or time.monotonic() > deadline:
            break
        first.wait_for_timeout(1000)
    assert _painted(shot)
    assert station.viewer_proxy.relayed["data"] > 100_000  # the live stream reached the frame through the proxy

    # the viewer is framed from the other loopback name, so it is another site, in its own renderer process
    assert first.get_attribute("#viewer", "src").startswith(station.viewer_proxy.origin_at("localhost") + "/?url=")
    targets = browser.new_browser_cdp_session().send("Target.getTargets")["targetInfos"]
    assert any(t["type"] == "iframe" and t["url"].startswith(station.viewer_proxy.origin_at("localhost"))
               for t in targets), targets

    # how far the view is behind the simulation: measured from the viewer's time cursor, shown on the page
    deadline = time.monotonic() + VIEW_WAIT_S
    while not (station.view_lag.count and station.view_lag.last(1)[0] < VIEW_LAG_BOUND_S):
        assert time.monotonic() < deadline, f"the view's lag: {station.view_lag.last(5)} s after {VIEW_WAIT_S} s"
        first.wait_for_timeout(500)
    shown = _wait_text(first, "#view-lag", lambda t: t.endswith(" s"))
    assert float(shown.split(" / ")[0]) >= 0.0

    # the controlling tab closes: the second takes over
    first.close()
    _wait_text(second, "#role", lambda t: "now controls" in t)
    assert not second.locator("#start-keyframe").is_disabled()
    second.close()


def test_teaching_two_demonstrations_by_hand_in_the_browser(browser, station):
    from recorder.files.session_reader import read_demo_file

    page = _open(browser, station)
    assert page.inner_text("#role").startswith("this tab controls")
    model = station.out_dir / "model" / "klfd.spd.json"

    # a keyframe demonstration of placing: three keyframes, each after a drag
    page.keyboard.press("k")
    _wait_text(page, "#state", lambda t: t == "recording")
    start = _tool_position(station)
    for drag in ([(6, 0)] * 10, [(0, 6)] * 10, [(0, -4)] * 10):
        _drag(page, (600, 400), drag)
        page.wait_for_timeout(400)
        page.keyboard.press(" ")
        page.wait_for_timeout(150)
    _drag(page, (600, 400), [(0, 6)] * 8, modifier="Shift")  # height: down towards the target
    page.wait_for_timeout(300)
    assert np.linalg.norm(_tool_position(station) - start) > 0.03  # the hand moved the arm
    _wait_text(page, "#marks", lambda t: t.startswith("3 keyframe(s)"))
    page.keyboard.press("Enter")
    _wait_text(page, "#recorded", lambda t: t == "1")
    _wait_text(page, "#learned-demos", lambda t: t == "1")
    first_model = model.read_text()
    assert json.loads(first_model)["metadata"]["n_demonstrations"] == 1

    # a trajectory demonstration: drag, then an arrow key held, while recording; a segment is refused (not hybrid)
    page.keyboard.press("t")
    _wait_text(page, "#state", lambda t: t == "recording")
    _drag(page, (600, 400), [(-5, 3)] * 25)
    before = station.target.pose()[:3]
    page.keyboard.down("ArrowUp")  # away from the camera, in the table plane, 0.1 m/s
    page.wait_for_timeout(600)
    page.keyboard.up("ArrowUp")
    page.wait_for_timeout(200)
    moved = station.target.pose()[:3] - before
    # taking hold puts the target at the tool (sub-millimetre off the last target), then the key moves it
    # away from the default camera, which looks along -x +y
    assert 0.02 < np.linalg.norm(moved) < 0.2 and abs(moved[2]) < 0.002 and moved[0] < 0 < moved[1]
    page.keyboard.press("g")
    error = _wait_text(page, "#error", lambda t: t != "")
    assert "only hybrid demonstrations have segments" in error
    page.keyboard.press("Enter")
    _wait_text(page, "#recorded", lambda t: t == "2")
    _wait_text(page, "#learned-demos", lambda t: t == "2")
    assert page.inner_text("#error") == ""
    assert page.inner_text("#learned-keyframes").count(",") == 1
    assert int(page.inner_text("#learned-clusters")) >= 2
    second_model = json.loads(model.read_text())
    assert second_model["metadata"]["n_demonstrations"] == 2
    assert second_model["metadata"]["demonstration_kinds"] == ["KD", "TD"]

    # a command in the wrong state: keyframe while idle
    page.click("#keyframe")
    assert "no demonstration is being recorded" in _wait_text(page, "#error", lambda t: t != "")
    assert "keyframe: no demonstration" in page.inner_text("#log")

    # replay the learned skill on the arm (the evaluation's controller): the block is placed, the page says where
    page.keyboard.press("p")
    result = _wait_text(page, "#replay-result", lambda t: "block placed" in t or "replay:" in t, timeout_s=60)
    assert result.endswith("mm block placed from the goal"), result
    assert station.daemon.world.state(count_beans=False).block_held is False
    page.close()

    manifest = json.loads((station.out_dir / "manifest.json").read_text())
    entries = {entry["index"]: entry for entry in manifest["demos"]}
    assert [entries[i]["demo_type"] for i in (0, 1)] == ["keyframe", "trajectory"]
    assert all(entries[i]["status"] == "complete" for i in (0, 1))
    kd = read_demo_file(station.out_dir / entries[0]["file"])
    td = read_demo_file(station.out_dir / entries[1]["file"])
    assert [e["event"] for e in kd.events] == ["start", "keyframe", "keyframe", "keyframe", "end"]
    assert [e["event"] for e in td.events] == ["start", "end"]
    assert kd.demonstration.n_samples == 3 and td.demonstration.kind == "TD"
    # the in-memory demonstration the station learned from is the file's
    live = station.demos.finished[1].demonstration
    np.testing.assert_allclose(live.x, td.demonstration.x, atol=1e-6)
    np.testing.assert_allclose(live.t, td.demonstration.t, atol=1e-6)


def _request(url, headers):
    request = urllib.request.Request(url, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as error:
        return error.code, error.read()


def test_foreign_origin_or_host_is_refused_and_every_port_is_loopback(station):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    port = station.server.port
    assert _request(station.url, {})[0] == 200
    status, body = _request(station.url, {"Origin": "http://evil.example"})
    assert status == 403 and b"Origin" in body
    status, body = _request(station.url, {"Host": f"evil.example:{port}"})
    assert status == 403 and b"Host" in body
    for origin in ("http://evil.example", f"http://127.0.0.1:{port + 1}", None):
        with pytest.raises(InvalidStatus) as refused:
            connect(f"ws://127.0.0.1:{port}/ws", origin=origin, open_timeout=5)
        assert refused.value.response.status_code == 403
    with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=5) as socket:
        assert json.loads(socket.recv())["type"] == "hello"
    proxy = station.viewer_proxy
    listening = _listening_addresses({port, proxy.port, *station._viewer_ports})
    assert {p for _, p in listening} == {port, proxy.port, *station._viewer_ports}
    assert {address for address, _ in listening} == {"127.0.0.1"}
    # the 3D view: Rerun's own servers on ports browsers refuse, the page's frame served through the checked proxy
    from viewer_blueprints.viewer_process import BROWSER_BLOCKED_PORTS

    assert set(station._viewer_ports) <= set(BROWSER_BLOCKED_PORTS)
    # framed from the loopback name the page was not opened at (another site): both names are the proxy's own
    assert station.viewer_url(f"127.0.0.1:{port}").startswith(
        proxy.origin_at("localhost") + "/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A" + str(proxy.port))
    assert station.viewer_url(f"localhost:{port}").startswith(
        proxy.origin + "/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" + str(proxy.port))
    with urllib.request.urlopen(station.url, timeout=10) as page:
        policy = page.headers["Content-Security-Policy"]
    assert policy == f"frame-ancestors 'none'; frame-src {proxy.origin} {proxy.origin_at('localhost')}"
    assert _request(proxy.origin_at("localhost") + "/", {})[0] == 200
    assert _request(proxy.origin + "/", {})[0] == 200
    for headers in ({"Host": f"evil.example:{proxy.port}"}, {"Origin": "http://evil.example"}):
        status, body = _request(proxy.origin + "/", headers)
        assert status == 403 and next(iter(headers)).encode() in body
    status, body = _request(proxy.origin + "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages",
                            {"Origin": "http://evil.example", "Content-Type": "application/grpc-web"})
    assert status == 403


def _listening_addresses(ports):
    """(address, port) of every listening TCP socket on one of ``ports``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, port = local.split(":")
            if state == "0A" and int(port, 16) in ports:
                raw = bytes.fromhex(address)
                if len(raw) == 4:
                    found.add((".".join(str(b) for b in raw[::-1]), int(port, 16)))
                else:
                    found.add((raw.hex(), int(port, 16)))
    return found


