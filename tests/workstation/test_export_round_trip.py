"""The taught small scooping session (tests/conftest.py) exported as a
LeRobot v3 dataset and as a robomimic file: lerobot-doctor finds no
failure, and learning from the dataset writes the same model files, byte for
byte, as learning from the session did (slow: uses the taught session)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from workstation.cli.main import main


def test_scoop_session_exports_and_learns_the_same_models(learned_small_scoop, tmp_path, capsys):
    dataset = tmp_path / "scoop-lerobot"
    assert main(["export", str(learned_small_scoop), "--format", "lerobot", "--out", str(dataset)]) == 0
    assert "2 episodes" in capsys.readouterr().out
    if pytest.importorskip("lerobot_doctor"):
        run = subprocess.run([sys.executable, "-m", "lerobot_doctor.cli", "check", str(dataset), "--fail-on", "fail"],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0 and "[FAIL]" not in run.stdout, run.stdout
    out = tmp_path / "from-dataset"
    assert main(["learn", str(dataset), "--out", str(out), "--no-recording"]) == 0
    names = sorted(p.name for p in (learned_small_scoop / "model").glob("*.json"))
    assert "gmm_gmr.json" in names and "klfd.spd.json" in names
    for name in names:
        assert (out / "model" / name).read_bytes() == (learned_small_scoop / "model" / name).read_bytes(), name
    robomimic = tmp_path / "scoop.hdf5"
    assert main(["export", str(learned_small_scoop), "--format", "robomimic", "--out", str(robomimic)]) == 0
    from tests.recorder.datasets.test_robomimic_export import robomimic_layout_problems

    assert robomimic_layout_problems(robomimic) == []
