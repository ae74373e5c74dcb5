"""The screenshot ``docs/station-scoop.png``: the scoop station's page in
headless Chromium (the tests' browser and arguments, software GL) with the
Rerun viewer embedded, mid-demonstration with the scoop in the bowl.

    python docs/make_station_screenshot.py              # writes docs/station-scoop.png
    python docs/make_station_screenshot.py --out x.png

The small scoop session; a trajectory demonstration is started on the page
(``T``) and the teacher's hand is led along the scripted teacher's scoop
(``recorder.teacher.virtual_teacher.teacher_script``) in real time, as a
hand on the page would move it, until the scoop drags along the bowl's
floor; there the hand holds while the 3D view catches up with the
simulation (its lag, ``Station.view_lag``, under 2 s) and the page is shot.
The script checks that the scoop is inside the bowl when it shoots.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[1]
if str(REPOSITORY) not in sys.path:
    sys.path.insert(0, str(REPOSITORY))

#: The scripted scoop's waypoint in the bowl (``recorder.teacher.skill_plans.SCOOP``: the drag along its floor).
IN_THE_BOWL = "drag"
#: The view is shot once it is less than this behind the simulation (s), or after VIEW_WAIT_S anyway.
CAUGHT_UP_S = 2.0
VIEW_WAIT_S = 120.0


def main(argv=None) -> int:
    from playwright.sync_api import sync_playwright

    from recorder.teacher.session_config import load_session
    from recorder.teacher.skill_plans import PLANS
    from recorder.teacher.virtual_teacher import teacher_script
    from tests.conftest import CHROMIUM, CHROMIUM_ARGS
    from workstation.station.teaching_station import Station

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=REPOSITORY / "docs" / "station-scoop.png")
    args = parser.parse_args(argv)

    config = load_session(REPOSITORY / "sessions/scoop.toml", small=True)
    with tempfile.TemporaryDirectory() as out:
        station = Station(Path(out) / "session", config.world_config(), session=config.to_dict(), port=0,
                          viewer=True, log=lambda line: None)
        try:
            world = station.daemon.world
            script = teacher_script("scoop", "trajectory", world.object_frame, seed=0)
            drag = next(w.position for w in PLANS["scoop"].waypoints if w.name == IN_THE_BOWL)
            until = int(np.argmin(np.linalg.norm(script.position_object - np.asarray(drag), axis=1)))
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": 1280, "height": 720})
                page.goto(station.url)
                page.wait_for_function("document.getElementById('state').textContent === 'idle'", timeout=120000)
                page.frame_locator("#viewer").locator("canvas").first.wait_for(timeout=240000)
                page.locator("#pad").focus()
                page.keyboard.press("t")
                page.wait_for_function("document.getElementById('state').textContent === 'recording'",
                                       timeout=120000)
                station.target.grab(station._tool_pose())
                began = time.perf_counter()
                for k in range(until + 1):  # the hand along the script, at the script's pace
                    wait = float(script.t[k]) - (time.perf_counter() - began)
                    if wait > 0:
                        time.sleep(wait)
                    station.target.place(np.concatenate([script.position[k], script.quaternion[k]]))
                deadline = time.monotonic() + VIEW_WAIT_S
                while time.monotonic() < deadline:
                    lag = station.view_lag.last(1)
                    if lag and lag[0] < CAUGHT_UP_S:
                        break
                    page.wait_for_timeout(500)
                page.wait_for_timeout(3000)  # a few of the viewer's frames with the scoop held in the bowl
                tool = np.asarray(world.state(count_beans=False).tool_pose_base[:3])
                in_bowl = np.linalg.norm(tool[:2] - world.object_frame[0][:2])
                page.screenshot(path=str(args.out), timeout=120000)
                print(f"{args.out}: scoop {in_bowl * 1000:.0f} mm from the bowl's axis at height "
                      f"{tool[2] * 1000:.0f} mm; view {station.view_lag.last(1)} s behind; "
                      f"page says 3D view behind {page.inner_text('#view-lag')}")
                browser.close()
                if in_bowl > 0.08:
                    print("the scoop is not in the bowl", file=sys.stderr)
                    return 1
        finally:
            station.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
