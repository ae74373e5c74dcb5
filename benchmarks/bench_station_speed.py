"""Can the teaching station keep up with the wall clock with the full bowl?

    python benchmarks/bench_station_speed.py            # 4 simulated seconds per case
    python benchmarks/bench_station_speed.py --seconds 10
    python benchmarks/bench_station_speed.py --page     # the real page in Chromium, place and scoop
    python benchmarks/bench_station_speed.py --page --page-seconds 60 --full
    python benchmarks/bench_station_speed.py --page --page-seconds 20 --before --hog   # every figure

The scoop scene with 450 beans, a trajectory demonstration recorded while
the hand follows a slow circle, streamed as the station's hand driver does
(``hand`` requests of 1/30 s through ``TeachingDaemon.handle``), at fast
pace so the measurement is the cost, not the pacing. Cases, in one run:
the daemon recording only; with the station's observers (the live teaching
recording, without a viewer process, and the in-memory demonstrations).

Printed: simulated seconds per CPU second of the stepping thread
(``time.thread_time``, load-independent: above 1 the scene keeps up on one
free core) and per wall second (what this machine gave now), and the
ratio of each case's CPU cost to the recording-only case.

``--page``: the station as a person uses it, for place and scoop, with and
without relearning (``Station(relearn=...)``): headless Chromium (the test
environment's, software GL) opens the page with the Rerun viewer embedded,
and for each of three trajectory demonstrations the mouse drags the tool in
a circle for ``--page-seconds`` while the hand driver's real-time factor is
sampled five times a second; then ``end``. Printed per case: the real-time
factor (median and lowest over the samples of demonstrations 2 and 3, when
GMM+GMR of the earlier ones fits in the background), the input delay of the
page's moves (``workstation.station.input_delay``: median, 95th percentile,
worst), the 3D view's lag behind the simulation while teaching
(``Station.view_lag``: the session time now minus the time the viewer's
cursor shows, reported twice a second; median, 95th percentile, worst),
KLfD's relearning (ms, the station's own measure) and how long after the
last ``end`` GMM+GMR's model was ready. The load average is printed before
and after: the machine is shared, and the figures are what it gave then.

``--before``: also the cases without relearning with the page as it was
before the viewer had its own site and the moves their own event: the
viewer framed from the page's own loopback name (``?sameviewer``: one
renderer process for the page and the viewer) and the moves taken from
``pointermove`` (``?pointermove``: dispatched with the page's animation
frames), to compare in one run. ``--hog``: every case again
with a CPU hog (a process spinning on one core) running beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def run_case(seconds: float, observers: str) -> tuple[float, float]:
    from recorder.daemon.daemon import TeachingDaemon
    from recorder.daemon.protocol import parse_request
    from recorder.teacher.session_config import load_session
    from viewer_blueprints.teaching_recording import attach_teaching_recording
    from workstation.station.live_demonstrations import LiveDemonstrations

    config = load_session(REPOSITORY / "sessions/scoop.toml")
    with tempfile.TemporaryDirectory() as out:
        daemon = TeachingDaemon(out, config.world_config(), session=config.to_dict(), pace="fast")
        try:
            if observers != "none":
                attach_teaching_recording(daemon)
                demos = LiveDemonstrations(lambda live: None, lambda: daemon.world.object_frame)
                daemon.observers.append(demos)
            daemon.handle(parse_request('{"cmd": "start", "type": "trajectory"}'))
            start = daemon.world.state(count_beans=False).tool_pose_base.tolist()
            chunk = 1.0 / 30.0
            cpu, wall = time.thread_time(), time.perf_counter()
            for k in range(int(round(seconds / chunk))):
                a = 2 * math.pi * k * chunk / 4.0
                pose = [start[0] + 0.05 * math.cos(a) - 0.05, start[1] + 0.05 * math.sin(a), start[2], *start[3:]]
                reply = daemon.handle(parse_request(json.dumps({"cmd": "hand", "waypoints": [[chunk, *pose]]})))
                assert reply["ok"], reply
            cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
            daemon.handle(parse_request('{"cmd": "end"}'))
        finally:
            daemon.close()
    return seconds / cpu, seconds / wall


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"]


#: The view has caught up with the simulation when its lag is below this (s), and is waited for at most
#: CATCH_UP_TIMEOUT_S after the page was opened before the demonstrations start anyway.
CAUGHT_UP_S = 2.0
CATCH_UP_TIMEOUT_S = 90.0


def view_catch_up(station, page, started: float) -> float | None:
    """Seconds from opening the page until the 3D view was less than
    :data:`CAUGHT_UP_S` behind the simulation (it first reads the data
    server's backlog); None when it was not within :data:`CATCH_UP_TIMEOUT_S`."""
    while time.perf_counter() - started < CATCH_UP_TIMEOUT_S:
        recent = station.view_lag.last(1)
        if recent and recent[0] < CAUGHT_UP_S:
            return time.perf_counter() - started
        page.wait_for_timeout(250)
    return None


def page_case(skill: str, relearn: bool, seconds: float, small: bool, before: bool = False) -> dict:
    """One station driven through its page (module docstring, ``--page``)."""
    import os
    import statistics

    from playwright.sync_api import sync_playwright

    from recorder.teacher.session_config import load_session
    from workstation.station.teaching_station import Station

    config = load_session(REPOSITORY / f"sessions/{skill}.toml", small=small)
    rtf, delays, lags, klfd_ms = [], [], [], []
    with tempfile.TemporaryDirectory() as out:
        station = Station(Path(out) / "session", config.world_config(), session=config.to_dict(), port=0,
                          viewer=True, log=lambda line: None, relearn=relearn)
        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": 1280, "height": 720})
                opened = time.perf_counter()
                page.goto(station.url + ("?sameviewer&pointermove" if before else ""))
                page.wait_for_function("document.getElementById('state').textContent === 'idle'", timeout=120000)
                page.frame_locator("#viewer").locator("canvas").first.wait_for(timeout=120000)
                box = page.locator("#pad").bounding_box(timeout=120000)
                catch_up = view_catch_up(station, page, started=opened)
                teaching_started = time.perf_counter()
                cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
                ended = None
                for demo in range(3):
                    page.click("#start-trajectory", timeout=120000)  # buttons: the viewer's frame may hold the focus
                    page.wait_for_function("document.getElementById('state').textContent === 'recording'",
                                           timeout=120000)
                    page.mouse.move(cx + 60, cy)
                    page.mouse.down()
                    started = time.perf_counter()
                    last_sample = started
                    before, lags_before = station.input_delay.count, station.view_lag.count
                    while (now := time.perf_counter()) - started < seconds:
                        a = 2 * math.pi * (now - started) / 8.0
                        page.mouse.move(cx + 60 * math.cos(a), cy + 40 * math.sin(a))
                        if now - last_sample >= 0.2:
                            last_sample = now
                            factor = station.driver.speed()["realtime_factor"]
                            if demo >= 1 and factor is not None:
                                rtf.append(factor)
                        page.wait_for_timeout(50)
                    page.mouse.up()
                    delays.extend(station.input_delay.last(station.input_delay.count - before))
                    lags.extend(station.view_lag.last(station.view_lag.count - lags_before))
                    page.click("#end", timeout=120000)
                    page.wait_for_function(f"document.getElementById('recorded').textContent === '{demo + 1}'",
                                           timeout=120000)
                    ended = time.perf_counter()
                teaching_s = ended - teaching_started
                gmm_ready = gmm_fit = None
                if relearn:
                    station.learner.wait_idle(600)
                    gmm_ready = time.perf_counter() - ended
                    gmm_fit = station.learner.baseline_status().get("seconds")  # the last fit's own duration
                    learned = station.learned or {}
                    klfd_ms = [learned.get("milliseconds", {}).get("klfd")]
                browser.close()
        finally:
            station.close()
    return {"skill": skill, "relearn": relearn, "before": before, "teaching_s": teaching_s,
            "catch_up_s": catch_up,
            "lag_median": statistics.median(lags) if lags else None,
            "lag_p95": sorted(lags)[int(0.95 * (len(lags) - 1))] if lags else None,
            "lag_max": max(lags) if lags else None, "lag_reports": len(lags),
            "rtf_median": statistics.median(rtf) if rtf else None, "rtf_min": min(rtf) if rtf else None,
            "delay_median": statistics.median(delays) if delays else None,
            "delay_p95": sorted(delays)[int(0.95 * (len(delays) - 1))] if delays else None,
            "delay_max": max(delays) if delays else None, "moves": len(delays),
            "klfd_ms": klfd_ms[-1] if klfd_ms else None, "gmm_ready_s": gmm_ready, "gmm_fit_s": gmm_fit,
            "load": os.getloadavg()}


def start_hog():
    """A process spinning on one core (``while True: pass``) beside the station."""
    import subprocess

    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def page_main(args) -> int:
    import os

    print(f"load average before: {' '.join(f'{x:.1f}' for x in os.getloadavg())} ({os.cpu_count()} CPUs)")
    print(f"station through its page: 3 trajectory demonstrations of {args.page_seconds:g} s each, "
          f"{'full' if args.full else 'small'} sessions, viewer embedded from its own site, moves from "
          "pointerrawupdate, unless 'as before' (viewer on the page's site, moves from pointermove)")
    header = (f"{'case':<34} {'RTF med':>7} {'RTF min':>7} {'delay med':>9} {'p95':>5} {'max':>5} {'moves':>5} "
              f"{'lag med':>7} {'p95':>5} {'max':>5} {'catch-up s':>10} {'KLfD ms':>7} {'GMM ready s':>11} "
              f"{'GMM fit s':>9} {'teach s':>7} {'load 1m':>7}")
    print(header)
    fmt = lambda x, d=2: "-" if x is None else f"{x:.{d}f}"  # noqa: E731
    cases = [(skill, relearn, False) for skill in ("place", "scoop") for relearn in (False, True)]
    if args.before:
        cases = [case for skill in ("place", "scoop") for case in
                 [(skill, False, True)] + [c for c in cases if c[0] == skill]]
    for hog in ((False, True) if args.hog else (False,)):
        hog_process = start_hog() if hog else None
        try:
            for skill, relearn, before in cases:
                row = page_case(skill, relearn, args.page_seconds, small=not args.full, before=before)
                name = (f"{skill}, {'relearning' if relearn else 'no relearning'}"
                        f"{', as before' if before else ''}{', CPU hog' if hog else ''}")
                print(f"{name:<34} {fmt(row['rtf_median']):>7} {fmt(row['rtf_min']):>7} "
                      f"{fmt(row['delay_median'], 0):>9} {fmt(row['delay_p95'], 0):>5} {fmt(row['delay_max'], 0):>5} "
                      f"{row['moves']:>5} {fmt(row['lag_median'], 1):>7} {fmt(row['lag_p95'], 1):>5} "
                      f"{fmt(row['lag_max'], 1):>5} {fmt(row['catch_up_s'], 0):>10} {fmt(row['klfd_ms'], 1):>7} "
                      f"{fmt(row['gmm_ready_s'], 1):>11} {fmt(row['gmm_fit_s'], 1):>9} "
                      f"{row['teaching_s']:>7.0f} {row['load'][0]:>7.1f}", flush=True)
        finally:
            if hog_process is not None:
                hog_process.kill()
                hog_process.wait()
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print("delay: ms from the pointer event to the station (target < 100 ms); lag: s the 3D view's cursor is behind "
          "the simulation while teaching (targets: place < 2 s, scoop < 5 s); RTF over demonstrations 2 and 3 "
          "(target: with relearning >= 0.95 x without); KLfD relearning (target < 100 ms); GMM+GMR ready after "
          "the last end (target < 10 s; from when the page shows it recorded); GMM fit s: the last fit's own time "
          "in its process; catch-up: s from opening the page until the view was < 2 s behind "
          "(the demonstrations start then, or after 90 s); teach s: wall seconds from the first start to the last end")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per case")
    parser.add_argument("--page", action="store_true", help="drive the real page in Chromium (place and scoop)")
    parser.add_argument("--page-seconds", type=float, default=15.0, help="seconds of dragging per demonstration")
    parser.add_argument("--full", action="store_true", help="the full sessions (450 beans), not their [small] part")
    parser.add_argument("--before", action="store_true",
                        help="--page: also the cases without relearning with the page as before "
                             "(?sameviewer&pointermove)")
    parser.add_argument("--hog", action="store_true", help="--page: every case again beside a CPU hog on one core")
    args = parser.parse_args(argv)
    if args.page:
        return page_main(args)
    rows = [(name, *run_case(args.seconds, name)) for name in ("none", "station")]
    print(f"scoop, 450 beans, {args.seconds:g} simulated s per case")
    print(f"{'observers':<18} {'sim s / CPU s':>14} {'sim s / wall s':>15} {'CPU cost vs none':>17}")
    for name, per_cpu, per_wall in rows:
        print(f"{name:<18} {per_cpu:14.2f} {per_wall:15.2f} {rows[0][1] / per_cpu:17.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
