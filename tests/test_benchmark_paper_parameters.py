"""benchmarks/paper_parameters.py: the rule that picks the paper chain's
threshold, and the script end to end on the small scooping session (one
threshold, one trial at each left-out teaching location)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[1]
SCRIPT = REPOSITORY / "benchmarks" / "paper_parameters.py"


def _script():
    spec = importlib.util.spec_from_file_location("paper_parameters", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_largest_threshold_within_the_tie_of_the_best_mean_is_chosen():
    chosen = _script().chosen_threshold
    means = {0.01: 20.0, 0.005: 30.0, 0.0025: 30.5, 0.00125: 31.2}
    assert chosen(means, tie=1.0) == 0.0025  # 30.5 is within 1 g of 31.2, 30.0 is not
    assert chosen(means, tie=0.0) == 0.00125
    assert chosen(means, tie=20.0) == 0.01
    assert chosen({0.01: 0.02, 0.005: 0.004, 0.0025: 0.0045}, tie=0.001, lower_is_better=True) == 0.005


@pytest.mark.slow
def test_the_script_scores_each_left_out_teaching_location(learned_small_scoop):
    environment = dict(os.environ, PYTHONPATH=str(REPOSITORY))
    finished = subprocess.run([sys.executable, str(SCRIPT), str(learned_small_scoop), "--thresholds", "0.005",
                               "--trials", "1", "--workers", "1"], capture_output=True, text=True, timeout=600,
                              env=environment, cwd=REPOSITORY)
    assert finished.returncode == 0, finished.stderr
    lines = finished.stdout.splitlines()
    assert "scoop, 2 demonstrations at 2 locations, 2 trials" in lines[0]
    assert lines[1].startswith("| threshold | keyframes per demo | clusters | (0.74, -0.08) | (0.80, 0.00) | mean |")
    teacher = next(line for line in lines if line.startswith("| teacher's demonstrations"))
    row = next(line for line in lines if line.startswith("| 0.005 |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[-1] == "2/2"  # every trial at a left-out location completed
    assert all(float(value) >= 0.0 for value in cells[3:6])
    assert [float(v) for v in teacher.strip("|").split("|")[3:5]] != [0.0, 0.0]
    assert lines[-1].startswith("chosen threshold: 0.005 ")
