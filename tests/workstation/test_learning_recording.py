"""The learning recording's process (workstation/learning_recording_process.py): a
child that fails is one error line and leaves no partial file, a child whose
parent goes away removes its partial file, and ``klfd learn`` starts one
only when it will write the recording. (The recording it writes is checked
in tests/workstation/test_learn_session.py.)"""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

from workstation.cli.learn import early_start
from workstation.learning_recording_process import RecordingEnd, RecordingFailed, RecordingProcess, RecordingStart


def test_a_failing_child_is_one_error_line_and_leaves_no_partial_file(tmp_path):
    process = RecordingProcess()
    process.send(RecordingStart(directory=str(tmp_path), used=["000.mcap"], urdf=b"not a URDF",
                                times=np.zeros(2), joint_positions=np.zeros((2, 7))))
    process.send(RecordingEnd())
    with pytest.raises(RecordingFailed) as caught:
        process.result(tmp_path)
    message = str(caught.value)
    assert message.startswith("learn.rrd not written: ") and "\n" not in message
    assert isinstance(caught.value, OSError)  # the command line prints it as one line
    assert not any(tmp_path.iterdir())


def test_a_child_whose_parent_goes_away_removes_its_partial_file(tmp_path):
    start = pickle.dumps(RecordingStart(directory=str(tmp_path), used=["000.mcap", "001.mcap"]))
    result = subprocess.run([sys.executable, "-m", "workstation.learning_recording_process"], input=start,
                            capture_output=True, timeout=120)
    assert result.returncode == 1, result.stderr.decode()[-2000:]
    assert not any(tmp_path.iterdir())


def test_cancel_ends_the_child():
    process = RecordingProcess()
    process.cancel()
    assert process._process.poll() is not None


@pytest.mark.parametrize("argv", [["runs/scoop", "--no-recording"], ["--help"], ["runs/scoop", "-h"]])
def test_no_process_for_help_or_without_the_recording(argv):
    assert early_start(argv) is None


def test_klfd_learn_starts_it_before_its_imports():
    process = early_start(["runs/scoop"])
    try:
        assert isinstance(process, RecordingProcess)
    finally:
        process.cancel()
