"""The teaching station's page on a touch screen (Chromium's touch
emulation: touch points sent through the DevTools protocol, as a tablet's
touches arrive) against a real place station with the Rerun viewer
embedded: one finger drags the tool like the mouse, two fingers move its
height; each move reaches the station soon after its event (a generous
bound; the benchmark has the tight one); and the page's rough edges: the
place skill shows no bean rows, ``?noviewer`` says so, an error is logged
with its command named once."""

import time
from pathlib import Path

import numpy as np
import pytest

REPOSITORY = Path(__file__).resolve().parents[3]
#: Generous, for the median move: the machine running the tests is shared (a load average of 20 on its 2 cores
#: gave medians of 0.7-1.4 s and single moves of up to 10 s); bench_station_speed.py --page measures the real
#: figures. With the viewer in the page's own renderer process the page's input starved for minutes.
INPUT_DELAY_BOUND_MS = 5000.0

pytestmark = pytest.mark.slow


def _touch(cdp, kind, points):
    cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [
        {"x": x, "y": y, "id": i, "radiusX": 5, "radiusY": 5, "force": 1} for i, (x, y) in enumerate(points)]})


def _swipe(page, cdp, station, starts, step, count):
    """Touch down at ``starts`` (one (x, y) per finger), move all by ``step``
    ``count`` times, lift; the hand target (7,) just before lifting (letting
    go puts the target where the tool is)."""
    points = [list(p) for p in starts]
    _touch(cdp, "touchStart", points)
    for _ in range(count):
        for p in points:
            p[0] += step[0]
            p[1] += step[1]
        _touch(cdp, "touchMove", points)
        page.wait_for_timeout(40)
    page.wait_for_timeout(500)
    held = station.target.pose()
    _touch(cdp, "touchEnd", [])
    page.wait_for_timeout(300)
    return held


def test_touch_drags_like_the_mouse_and_two_fingers_move_the_height(browser, station):
    context = browser.new_context(viewport={"width": 900, "height": 600}, has_touch=True)
    page = context.new_page()
    page.goto(station.url)
    page.wait_for_function("document.getElementById('state').textContent === 'idle'")
    page.frame_locator("#viewer").locator("canvas").first.wait_for(timeout=240000)  # a loaded machine: over a minute
    assert page.inner_text("#role").startswith("this tab controls")
    cdp = context.new_cdp_session(page)
    box = page.locator("#pad").bounding_box(timeout=120000)
    centre = (box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)

    before = station.target.pose()[:3]
    moved = _swipe(page, cdp, station, [centre], (5, 0), 12)[:3] - before  # one finger, rightwards: table plane
    assert np.linalg.norm(moved[:2]) > 0.03 and abs(moved[2]) < 0.002, moved

    before = station.target.pose()[:3]
    fingers = [(centre[0] - 60, centre[1]), (centre[0] + 60, centre[1])]
    moved = _swipe(page, cdp, station, fingers, (0, -4), 12)[:3] - before  # two fingers upwards: height
    assert moved[2] > 0.02 and np.linalg.norm(moved[:2]) < 0.005, moved

    delays = station.input_delay.last(station.input_delay.count)
    print(f"input delay with the viewer embedded: median {np.median(delays):.0f} ms, worst {max(delays):.0f} ms "
          f"over {len(delays)} moves")
    assert len(delays) >= 20 and np.median(delays) < INPUT_DELAY_BOUND_MS, delays
    page.wait_for_function("document.getElementById('input-delay').textContent.endsWith(' ms')")
    context.close()


def test_the_place_page_shows_no_bean_rows_names_noviewer_and_logs_each_error_once(browser, station):
    from viewer_blueprints.rrd_contents import column_values

    # the demonstration state panel has a state before the first demonstration (the live file, still .part)
    station.recording.rec.flush()
    for attempt in range(50):  # the live file grows while it is read: a frame may be half written at its end
        try:
            _, states = column_values(station.out_dir / "teach.rrd.part", "/demo/state", "StateChange:state",
                                      "sim_time")
            break
        except RuntimeError as error:
            assert "exceeds file size" in str(error) and attempt < 49, error
            time.sleep(0.1)
    assert states and "idle" in str(states[0]), states

    page = browser.new_page(viewport={"width": 900, "height": 600})
    page.goto(station.url + "?noviewer")
    page.wait_for_function("document.getElementById('state').textContent === 'idle'")
    assert "?noviewer" in page.inner_text("#no-viewer") and "--no-viewer" not in page.inner_text("#no-viewer")
    assert not page.locator("#grams-now").is_visible() and not page.locator("#last-grams").is_visible()
    assert page.locator("#rtf").is_visible()
    page.keyboard.press("Enter")  # end while idle
    page.wait_for_function("document.getElementById('log').textContent.includes('no demonstration')")
    line = page.locator("#log div").first.inner_text()
    assert line.startswith("end: ") and not line.startswith("end: end:"), line
    page.close()
