"""Test-wide settings: small linear algebra single-threaded, no analytics,
property tests derandomized (the same generated examples on every run, so a
run on CI is the run here)."""

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(variable, "1")
os.environ.setdefault("RERUN_DISABLE_ANALYTICS", "1")

import shutil  # noqa: E402 - after the thread settings above
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("reproducible", derandomize=True)
settings.load_profile("reproducible")

REPOSITORY = Path(__file__).resolve().parents[1]


def pytest_collection_modifyitems(items):
    """Every test that uses the taught and learned session below teaches a
    session (the first one to run pays for it): marked slow."""
    for item in items:
        if "learned_small_scoop" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def _pristine_learned_small_scoop(tmp_path_factory):
    """``klfd teach sessions/scoop.toml --small`` then ``klfd learn --no-recording``, once per test run."""
    from workstation.cli.main import main

    directory = tmp_path_factory.mktemp("pristine") / "scoop-small"
    assert main(["teach", str(REPOSITORY / "sessions/scoop.toml"), "--out", str(directory), "--small", "--quiet"]) == 0
    assert main(["learn", str(directory), "--no-recording"]) == 0
    return directory


@pytest.fixture(scope="module")
def learned_small_scoop(_pristine_learned_small_scoop, tmp_path_factory):
    """A copy of the small scooping session with both models learned, for one test module to change freely."""
    target = tmp_path_factory.mktemp("scoop-small") / "session"
    shutil.copytree(_pristine_learned_small_scoop, target)
    return target


CHROMIUM = "/usr/bin/chromium"
#: Headless Debian Chromium without a sandbox or background network traffic, WebGL
#: through ANGLE's software renderer (the Rerun web viewer paints with it).
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--use-gl=angle", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"]


@pytest.fixture(scope="module")
def browser():
    """Debian's Chromium driven by Playwright (skipped where either is missing)."""
    playwright = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    with playwright.sync_playwright() as p:
        launched = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield launched
        launched.close()
