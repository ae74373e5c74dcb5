"""Headless screenshots of a recording with a blueprint, sent the way
``klfd view`` sends them (viewer_blueprints/viewer_process.py: the
recording then the blueprint on the viewer's standard input), and a pixel
measure of how much data they draw against the same blueprint over an
empty recording of the same application."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np

from viewer_blueprints import viewer_process as vp

WINDOW = (1200, 800)


def has_mesa() -> bool:
    """Debian's software Vulkan renderer (mesa-vulkan-drivers), which a headless viewer needs."""
    return subprocess.run(["dpkg", "-s", "mesa-vulkan-drivers"], capture_output=True).returncode == 0


def screenshot(rrd: Path, blueprint: Path | None, out: Path, timeout: float = 300.0, attempts: int = 2) -> float:
    """Screenshot of ``rrd`` with ``blueprint`` as ``klfd view`` streams them;
    returns the seconds until the viewer wrote it. The viewer's process
    group is stopped whole on a time-out. On the loaded test machine the
    headless viewer now and then took no screenshot within minutes (4 of
    14 runs under a load average of 17-20, none of 12 under less; the same
    views otherwise take 5-15 s); it is then started once more."""
    for attempt in range(attempts):
        command = vp.viewer_command(rrd, blueprint, web=False, web_port=0, grpc_port=vp.free_port())
        assert command[-1] == vp.STANDARD_INPUT
        command[-1:-1] = ["--headless", "--window-size", f"{WINDOW[0]}x{WINDOW[1]}", "--screenshot-to", str(out)]
        clock = time.monotonic()
        viewer = vp.start_viewer(command, quiet=True, stream=vp.streamed_files(rrd, blueprint))
        try:
            code = viewer.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            if attempt + 1 == attempts:
                raise
            continue
        finally:
            vp.stop_group(viewer)
        assert code == 0 and out.is_file(), f"headless viewer exit code {code}, no {out.name}"
        return time.monotonic() - clock


def empty_recording(path: Path, blueprint: Path) -> Path:
    """A recording with nothing in it, of the application ``blueprint`` applies to."""
    from viewer_blueprints.recording_files import new_recording
    from viewer_blueprints.rrd_contents import blueprint_views

    rec = new_recording("learn", app_id=blueprint_views(blueprint)[0]["application_id"])
    rec.save(str(path))
    rec.flush()
    rec.disconnect()
    return path


def drawn_over_blank(rrd: Path, blueprint: Path, directory: Path) -> tuple[float, float]:
    """(:func:`drawn_fraction` of ``rrd`` with ``blueprint`` against the same
    blueprint over :func:`empty_recording`, seconds until the viewer wrote
    the shot of ``rrd``); the files go into ``directory``."""
    seconds = screenshot(rrd, blueprint, directory / "shot.png")
    screenshot(empty_recording(directory / "empty.rrd", blueprint), blueprint, directory / "blank.png")
    return drawn_fraction(directory / "shot.png", directory / "blank.png"), seconds


def drawn_fraction(shot: Path, blank: Path) -> float:
    """Fraction of the views' area (below the top bar, above the time panel,
    without the corner where the viewer's notices pop up) whose colour
    differs clearly (> 60 of 255 in some channel) between ``shot`` and
    ``blank``."""
    from PIL import Image

    a = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    b = np.asarray(Image.open(blank).convert("RGB")).astype(int)
    assert a.shape == b.shape, (a.shape, b.shape)
    h, w, _ = a.shape
    differs = np.abs(a - b).max(axis=2) > 60
    region = np.zeros((h, w), dtype=bool)
    region[int(0.05 * h): int(0.68 * h), :] = True
    region[: int(0.35 * h), int(0.72 * w):] = False  # notices
    return float(np.count_nonzero(differs & region)) / float(np.count_nonzero(region))


def web_screenshots(rrd: Path, view: str | None, out: Path, shots: int = 2, timeout: float = 120.0) -> list[Path]:
    """``klfd view RRD --web [--view VIEW]`` opened in headless Chromium (software GL): screenshots of
    the page, ``shots`` of them 3 s apart, once the viewer's canvas is up and 5 s have passed; the
    paths ``out`` with suffixes ``_0.png``, ``_1.png``, ... The command's process group is stopped."""
    import os
    import signal
    import sys

    from playwright.sync_api import sync_playwright

    from tests.conftest import CHROMIUM, CHROMIUM_ARGS

    port = vp.free_port()
    command = [sys.executable, "-m", "workstation.cli.main", "view", str(rrd), "--web", "--port", str(port)]
    command += ["--view", view] if view else []
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                               start_new_session=True, env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"))
    paths = [out.with_name(f"{out.stem}_{k}.png") for k in range(shots)]
    try:
        process.stdout.readline()
        address = process.stdout.readline().strip()
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": WINDOW[0], "height": WINDOW[1]})
                page.goto(address, timeout=timeout * 1000)
                page.locator("canvas").first.wait_for(timeout=timeout * 1000)
                page.wait_for_timeout(5000)
                for path in paths:
                    page.screenshot(path=str(path))
                    page.wait_for_timeout(3000)
            finally:
                browser.close()
    finally:
        try:
            os.killpg(process.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        process.wait(timeout=30)
    return paths
