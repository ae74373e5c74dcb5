"""``klfd station`` on the terminal: Ctrl-C on an idle station says nothing
of an open demonstration; a start that fails prints one error line naming
the fact that differs (the skill), and nothing of pybullet's build banner."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[3]

pytestmark = pytest.mark.slow


def _station(session: str, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "workstation.cli.main", "station", "--session", str(REPOSITORY / "sessions" / session),
         "--small", "--out", str(out), "--no-viewer", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(REPOSITORY)})


def test_ctrl_c_on_an_idle_station_and_a_start_refused_for_another_skill(tmp_path):
    out = tmp_path / "session"
    station = _station("place.toml", out)
    try:
        first = station.stdout.readline()
        assert "open http://127.0.0.1:" in first, first
        time.sleep(0.5)
        station.send_signal(signal.SIGINT)
        stdout, stderr = station.communicate(timeout=60)
    finally:
        station.kill()
    assert station.returncode == 0, stderr
    assert "pybullet build time" not in first + stdout
    assert "klfd station: stopping" in stderr and "interrupted" not in stderr, stderr

    # the same directory with another skill: one line, the skill named (not demo_types), no banner
    refused = _station("scoop.toml", out)
    stdout, stderr = refused.communicate(timeout=120)
    assert refused.returncode != 0
    assert stdout == "", stdout
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "'skill' is 'place' in manifest.json, 'scoop' now" in lines[0], lines[0]
