"""Scripted sessions end to end through the API (recorder/teacher/teach_session.py,
`klfd teach`): small versions of the shipped sessions."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from recorder.files.manifest import SessionManifest
from recorder.files.session_reader import read_session
from recorder.teacher.session_config import load_session
from recorder.teacher.teach_session import _step_chunks, teach_session
from recorder.teacher.virtual_teacher import teacher_script

SESSIONS = Path(__file__).resolve().parents[3] / "sessions"


def test_script_chunks_cut_at_events_and_hold_the_script_targets():
    frame = (np.array([0.62, -0.05, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    script = teacher_script("place", "keyframe", frame, seed=3, tempo=3.0)
    dt = 1 / 240
    chunks = list(_step_chunks(script, dt, tail=0.3, chunk_seconds=0.5))
    events = [e for chunk_events, _, _ in chunks for e in chunk_events]
    assert events == [name for _, name in script.events]
    steps = sum(n for _, _, n in chunks)
    assert steps == int(np.ceil((script.duration + 0.3) / dt - 1e-9))
    assert all(n <= 120 for _, _, n in chunks)
    # replaying the chunks' hold waypoints gives the script's zero-order hold at every step
    targets, step = [], 0
    for _, waypoints, n in chunks:
        for k in range(n):
            row = waypoints[np.searchsorted(waypoints[:, 0], k * dt + 1e-9, side="right") - 1]
            targets.append(row[1:])
        step += n
    latest = np.searchsorted(script.t, np.arange(steps) * dt + 1e-9, side="right") - 1
    expected = np.hstack((script.position, script.quaternion))[latest]
    np.testing.assert_allclose(np.array(targets), expected, atol=1e-12)


@pytest.mark.slow
def test_streaming_through_the_api_reproduces_the_direct_run_exactly(tmp_path):
    """The same script played on a bare world (recorder.teacher.script_runner) and
    through the daemon ends in bit-identical states: the API adds nothing
    to the physics."""
    from recorder.daemon.client import DaemonClient
    from recorder.daemon.daemon import TeachingDaemon
    from recorder.daemon.socket_server import ControlServer
    from recorder.teacher.script_runner import run_script
    from recorder.teacher.teach_session import play_script
    from recorder.world.world import TeachingWorld, WorldConfig

    config = WorldConfig(skill="place", goal_xy=(0.62, -0.12), n_beans=0, settle_time=0.0, seed=4)
    world = TeachingWorld(config)
    script = teacher_script("place", "hybrid", world.object_frame, seed=9, tempo=3.0)
    direct = run_script(world, script, tail=0.3).final
    world.close()
    daemon = TeachingDaemon(tmp_path / "s", config, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    try:
        with DaemonClient(port=server.address[1]) as client:
            end = play_script(client, script, config.time_step, tail=0.3)
            streamed = daemon.world.state()
    finally:
        server.close()
        daemon.close()
    assert end["status"] == "complete" and end["keyframes"] == len(script.event_times("keyframe"))
    assert streamed.t == direct.t
    np.testing.assert_array_equal(streamed.q, direct.q)
    np.testing.assert_array_equal(streamed.block_position, direct.block_position)


@pytest.mark.slow
def test_small_scoop_session_records_beans(tmp_path):
    config = load_session(SESSIONS / "scoop.toml", small=True)
    summary = teach_session(config, tmp_path / "scoop", progress=False)
    assert [d["status"] for d in summary.demos] == ["complete"] * config.n_demos
    assert summary.real_time_factor > 0 and summary.simulated_seconds > 5
    manifest = SessionManifest.load(tmp_path / "scoop")
    assert manifest.session["evaluation_goal"] == list(config.evaluation_goal)
    demos = read_session(tmp_path / "scoop")
    assert [d.goal_xy for d in demos] == [tuple(g) for g in config.teaching_goals]
    assert all(d.demonstration.kind == "TD" for d in demos)
    assert max(int(d.beans_in_spoon.max()) for d in demos) > 0
    assert sum(d["beans_in_spoon"] for d in summary.demos) > 0


@pytest.mark.slow
def test_klfd_teach_with_a_daemon_subprocess(tmp_path):
    out = tmp_path / "place"
    result = subprocess.run([sys.executable, "-m", "workstation.cli.main", "teach", str(SESSIONS / "place.toml"),
                             "--out", str(out), "--small", "--subprocess", "--quiet"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("complete") == 2 and "real time" in result.stderr
    demos = read_session(out)
    assert [d.demonstration.kind for d in demos] == ["KD", "KD"]
    assert all(len(d.keyframe_samples) == 5 and "release" in [e["event"] for e in d.events] for d in demos)
    assert not (out / "daemon.json").exists()
    import rerun.chunk as rc  # the daemon's live teaching recording, closed cleanly

    assert (out / "teach.rrd").exists() and not (out / "teach.rrd.part").exists()
    paths = {str(chunk.entity_path) for chunk in rc.RrdReader(out / "teach.rrd").stream()}
    assert "/events" in paths
