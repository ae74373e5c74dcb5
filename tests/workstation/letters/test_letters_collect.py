"""The demonstration page on 127.0.0.1: its HTTP API, and a letter drawn with real mouse events in headless Chromium."""

import json
import math
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from klfd.letters.demo_files import demonstration_document, read_demonstration_file, read_directory
from klfd.letters.mouse_teacher import demonstrate
from workstation.letters.collect import CollectionServer


@pytest.fixture()
def server(tmp_path):
    lines = []
    with CollectionServer(tmp_path / "demos", port=0, log=lines.append) as running:
        thread = threading.Thread(target=running.serve_forever, daemon=True)
        thread.start()
        running.lines = lines
        yield running
        running.shutdown()
        thread.join(5)


def _get(url):
    with urllib.request.urlopen(url, timeout=10) as response:
        return response.status, response.headers["Content-Type"], response.read()


def _post(url, document):
    request = urllib.request.Request(url, json.dumps(document).encode(), {"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_server_binds_to_loopback_only(server):
    assert server.server_address[0] == "127.0.0.1"
    assert server.url.startswith("http://127.0.0.1:")


def test_page_info_and_template_are_served(server):
    status, kind, body = _get(server.url)
    assert status == 200 and kind.startswith("text/html") and b'id="canvas"' in body
    status, _, body = _get(server.url + "api/info")
    info = json.loads(body)
    assert info["letters"] == ["B", "D", "G", "M", "O", "P"] and info["canvas"] == {"width": 320, "height": 320}
    status, kind, body = _get(server.url + "template/G.png")
    assert kind == "image/png" and body[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(urllib.error.HTTPError):
        _get(server.url + "template/Q.png")


def test_posted_demonstration_is_saved_and_a_bad_one_refused(server):
    document = demonstration_document("M", "KD", demonstrate("M", "KD", [0, 0]))
    status, answer = _post(server.url + "api/demonstrations", document)
    assert status == 200 and answer["saved"] == "M_KD_001.json"
    learned = answer["learned"]
    assert (learned["letter"], learned["type"], learned["demonstrations"]) == ("M", "KD", 1)
    assert learned["gmm_gmr"] is None and learned["klfd"]["cost"] > 0 and len(learned["klfd"]["path"]) > 10
    assert (server.out_dir / "M_KD_001.json").exists()
    document["events"] = document["events"][:1]
    status, answer = _post(server.url + "api/demonstrations", document)
    assert status == 400 and "at least two points" in answer["error"]
    assert sorted(p.name for p in server.out_dir.iterdir()) == ["M_KD_001.json"]
    assert any("rejected" in line for line in server.lines)


def test_a_request_from_another_site_is_refused_and_saves_nothing(server):
    document = demonstration_document("M", "KD", demonstrate("M", "KD", [0, 0]))
    for headers, named in (({"Origin": "http://evil.example"}, "Origin"),
                           ({"Host": f"evil.example:{server.server_address[1]}"}, "Host")):
        request = urllib.request.Request(server.url + "api/demonstrations", json.dumps(document).encode(),
                                         {"Content-Type": "application/json", **headers})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(request, timeout=10)
        assert refused.value.code == 403 and named in json.loads(refused.value.read())["error"]
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(urllib.request.Request(server.url + "api/info", headers={"Origin": "http://evil.example"}),
                               timeout=10)
    assert refused.value.code == 403
    assert not server.out_dir.exists() or not any(server.out_dir.iterdir())
    assert any("refused" in line for line in server.lines)


def _open(browser, server, letter, kind):
    page = browser.new_page()
    page.goto(server.url)
    page.wait_for_function("document.getElementById('letter').options.length == 6")
    page.select_option("#letter", letter)
    page.check(f"#type-{kind}")
    box = page.locator("#canvas").bounding_box()
    return page, (lambda x, y: (box["x"] + x, box["y"] + y))


def _drag(page, at, points):
    page.mouse.move(*at(*points[0]))
    page.mouse.down()
    for point in points[1:]:
        page.mouse.move(*at(*point))
        page.wait_for_timeout(8)
    page.mouse.up()
    page.wait_for_timeout(20)


def _click(page, at, x, y):
    page.mouse.click(*at(x, y))
    page.wait_for_timeout(20)


@pytest.mark.slow
def test_drawing_a_hybrid_p_with_the_mouse_saves_clicks_as_keyframes_and_the_drag_as_a_segment(browser, server):
    page, at = _open(browser, server, "P", "HD")
    _click(page, at, 100, 270)
    _click(page, at, 100, 50)
    bowl = [(165 + 55 * math.cos(a), 105 + 55 * math.sin(a)) for a in np.radians(np.linspace(-90, 90, 25))]
    _drag(page, at, bowl)
    _click(page, at, 100, 160)
    assert page.inner_text("#summary").startswith("3 click(s), 1 drag(s) for P as HD")
    page.click("#save")
    page.wait_for_selector("#status.ok")
    assert page.inner_text("#status") == "saved P_HD_001.json"
    page.close()

    letter, kind, demo = read_demonstration_file(server.out_dir / "P_HD_001.json")
    assert (letter, kind, demo.kind) == ("P", "HD", "HD")
    assert demo.x[demo.keyframe].tolist() == [[100, 270], [100, 50], [100, 160]]
    (start, stop), = demo.trajectory_segments
    assert start == 2 and stop - start >= len(bowl)
    drawn = demo.x[start:stop]
    np.testing.assert_allclose(drawn[0], [165, 50], atol=1)
    np.testing.assert_allclose(drawn[-1], [165, 160], atol=1)
    radius = np.linalg.norm(drawn - [165, 105], axis=1)
    assert np.all(np.abs(radius - 55) <= 1.5)
    assert np.all(np.diff(demo.t) > 0)


@pytest.mark.slow
def test_a_trajectory_o_and_a_refused_single_click_in_the_browser(browser, server):
    page, at = _open(browser, server, "O", "TD")
    loop = [(160 + 75 * math.cos(a), 160 + 110 * math.sin(a)) for a in np.radians(np.linspace(90, 450, 40))]
    _drag(page, at, loop)
    page.click("#save")
    page.wait_for_selector("#status.ok")
    assert "O as TD from 1 demonstration(s): KLfD cost" in page.inner_text("#learned-summary")
    _drag(page, at, [(x + 4, y - 3) for x, y in loop])
    page.click("#save")
    page.wait_for_function("document.getElementById('learned-summary').textContent.includes('GMM+GMR cost')",
                           timeout=60000)
    summary = page.inner_text("#learned-summary")
    assert "from 2 demonstration(s)" in summary and "GMM+GMR cost" in summary
    _click(page, at, 150, 270)
    page.click("#save")
    page.wait_for_selector("#status.error")
    assert "at least two points" in page.inner_text("#status")
    page.close()
    cells, problems = read_directory(server.out_dir)
    assert problems == [] and list(cells) == [("O", "TD")]
    (_, demo), (_, second) = cells["O", "TD"]
    assert demo.kind == "TD" and demo.n_samples >= len(loop)
    np.testing.assert_allclose(demo.x[0], [160, 270], atol=1)
    # what the page showed is what learning from the saved files gives
    from workstation.letters.experiment import Cell, ExperimentConfig, learn_cell, score_against_template

    rows = score_against_template(learn_cell(Cell("O", "TD", [demo, second], ["1", "2"]), ExperimentConfig()))
    cost = {row["method"]: row["cost"] for row in rows if row["method"] != "demos"}
    learned = server.live.result("O", "TD")
    assert (learned["klfd"]["cost"] == pytest.approx(cost["klfd"])
            and learned["gmm_gmr"]["cost"] == pytest.approx(cost["gmm_gmr"]))
    assert f"KLfD cost {cost['klfd']:.2f}" in summary and f"GMM+GMR cost {cost['gmm_gmr']:.2f}" in summary
