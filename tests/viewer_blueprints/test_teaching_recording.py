"""The live teaching recording (viewer_blueprints/teaching_recording.py) fed
by the real teaching daemon and world: teach.rrd holds the moving robot,
tool and hand poses, force, beans, events and demonstration state on a
sim_time clock that keeps running across world resets; rows equal the steps
kept; values equal the world's; it never overwrites a recording; it streams
only to a loopback viewer."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from klfd.errors import UserError
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.protocol import Request
from recorder.world.world import WorldConfig
from viewer_blueprints.recording_files import partial_path
from viewer_blueprints.rrd_contents import blueprint_timeline, blueprint_views, column_values, entity_rows
from viewer_blueprints.teaching_recording import (
    RESET_GAP,
    TeachingRecording,
    attach_teaching_recording,
    check_loopback_url,
)

SCOOP = WorldConfig(skill="scoop", goal_xy=(0.74, -0.08), n_beans=12, settle_time=0.2)
SECOND_GOAL = (0.78, 0.0)


def _move(daemon, seconds: float, dz: float) -> None:
    pose = daemon.world.state().tool_pose_base.tolist()
    up = [pose[0], pose[1], pose[2] + dz, *pose[3:]]
    reply = daemon.handle(Request("hand", {"waypoints": [[seconds / 2, *up], [seconds, *pose]]}))
    assert reply["ok"], reply


class StateLog:
    """A second observer: what the daemon handed to observers."""

    def __init__(self):
        self.states, self.events = [], []

    def __call__(self, state, event):
        (self.states if event is None else self.events).append(state if event is None else event)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    directory = tmp_path_factory.mktemp("teach") / "session"
    daemon = TeachingDaemon(directory, SCOOP, pace="fast")
    seen = StateLog()
    daemon.observers.append(seen)
    recording = attach_teaching_recording(daemon, rate_hz=240.0)  # keep every 240 Hz step here
    first_goal_frame = daemon.world.object_frame
    try:
        assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
        _move(daemon, 0.5, 0.03)
        assert daemon.handle(Request("end"))["ok"]
        assert daemon.handle(Request("reset", {"goal_xy": list(SECOND_GOAL), "seed": 1}))["ok"]
        assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
        _move(daemon, 0.25, 0.02)
        assert daemon.handle(Request("discard", {"reason": "test"}))["ok"]
        second_goal_frame = daemon.world.object_frame
    finally:
        daemon.close("test finished")
    return directory, recording, seen, (first_goal_frame, second_goal_frame)


def test_teach_rrd_and_its_blueprint_are_written_beside_the_demos(session):
    directory, recording, _, _ = session
    assert recording.path == directory / "teach.rrd" and recording.path.is_file()
    assert not partial_path(recording.path).exists()
    assert (directory / "demos" / "000.mcap").is_file()
    views = {v["name"]: v for v in blueprint_views(directory / "teach.rbl")}
    assert {"Teaching scene", "Teacher's hand force (N)", "Beans (g)", "Demonstration events",
            "Demonstration state"} <= set(views)
    assert any(c.endswith("/collision_geometries/**") and c.startswith("- ")
               for c in views["Teaching scene"]["contents"])
    assert blueprint_timeline(directory / "teach.rbl") == "sim_time"
    assert ({v["application_id"] for v in views.values()} == {recording.app_id}
            == {"klfd_teach-scoop-session"})  # skill, directory
    result = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(recording.path)],
                            capture_output=True, text=True, env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"),
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]


def test_teach_rrd_opened_alone_shows_the_visual_meshes_with_collision_hidden(session):
    """The recording carries its own blueprint (a viewer given teach.rrd alone,
    or streamed to live, shows the same): the 3D view leaves out the collision
    meshes, which are in the file (they can be shown) and lie on the visual ones."""
    from rerun.chunk import RrdReader

    directory, recording, _, _ = session
    robot = recording.robot.name
    views = {v["name"]: v for v in blueprint_views(recording.path)}
    assert views.keys() == {v["name"] for v in blueprint_views(directory / "teach.rbl")}
    scene = views["Teaching scene"]
    assert scene["kind"] == "3D" and f"- /{robot}/collision_geometries/**" in scene["contents"]
    assert not any(c.startswith("-") and "visual_geometries" in c for c in scene["contents"])
    kinds: dict[str, set[str]] = {}
    for chunk in RrdReader(str(recording.path)).stream().to_chunks():
        kinds.setdefault(chunk.entity_path, set()).update(
            n.split(":")[0] for n in chunk.to_record_batch().schema.names if ":" in n)
    links = [f"lbr_iiwa_link_{i}" for i in range(8)]
    for group in ("visual_geometries", "collision_geometries"):
        meshes = {e.split("/")[-2] for e, k in kinds.items() if e.startswith(f"/{robot}/{group}/") and "Asset3D" in k}
        assert meshes == set(links), group


def test_every_step_is_one_row_of_robot_tool_force_and_plots(session):
    _, recording, seen, _ = session
    rows = entity_rows(recording.path, "sim_time")
    n = len(seen.states)
    assert n > 150 and recording.rows_sent["steps"] == n
    for entity in ("/world/tool", "/world/hand_force", "/plots/hand_force", "/plots/beans", "/plots/joints/q"):
        assert rows[entity] == n, entity
    assert rows["/robot_joints/transforms"] == n * len(recording.robot.joint_names)
    assert rows["/world/hand"] == sum(s.hand_target is not None for s in seen.states)


def test_values_are_the_worlds(session):
    _, recording, seen, _ = session
    _, translations = column_values(recording.path, "/world/tool", "Transform3D:translation", "sim_time")
    expected = np.array([s.tool_pose_base[:3] for s in seen.states])
    np.testing.assert_allclose(np.array([t[0] for t in translations]), expected, atol=1e-6)
    _, force = column_values(recording.path, "/plots/hand_force", "Scalars:scalars", "sim_time")
    np.testing.assert_allclose(np.array(force), np.array([s.hand_wrench[:3] for s in seen.states]), atol=1e-9)
    _, q = column_values(recording.path, "/plots/joints/q", "Scalars:scalars", "sim_time")
    np.testing.assert_allclose(np.array(q), np.array([s.q for s in seen.states]), atol=1e-12)


def test_session_clock_keeps_running_across_a_world_reset(session):
    _, recording, seen, frames = session
    times, _ = column_values(recording.path, "/world/tool", "Transform3D:translation", "sim_time")
    world_t = np.array([s.t for s in seen.states])
    restart = int(np.flatnonzero(np.diff(world_t) < 0)[0]) + 1
    assert np.all(np.diff(times) > 0)
    assert times[restart] - times[restart - 1] == pytest.approx(RESET_GAP + world_t[restart], abs=1e-6)
    stamps, origins = column_values(recording.path, "/world/object_frame", "Transform3D:translation", "sim_time")
    assert len(stamps) == 2 and stamps[1] == pytest.approx(times[restart - 1] + RESET_GAP, abs=1e-6)
    np.testing.assert_allclose(origins[0][0], frames[0][0], atol=1e-6)
    np.testing.assert_allclose(origins[1][0], frames[1][0], atol=1e-6)


def test_events_and_demonstration_state(session):
    _, recording, seen, _ = session
    times, texts = column_values(recording.path, "/events", "TextLog:text", "sim_time")
    assert ([t[0].split(" · ")[0] for t in texts] == [e["event"] for e in seen.events]
            == ["start", "end", "start", "discard"])
    assert "demo 0" in texts[0][0] and "trajectory" in texts[0][0] and "test" in texts[3][0]
    _, states = column_values(recording.path, "/demo/state", "StateChange:state", "sim_time")
    assert [s[0] for s in states] == ["recording trajectory", "idle", "recording trajectory", "idle"]
    _, levels = column_values(recording.path, "/events", "TextLog:level", "sim_time")
    assert levels[3] == ["WARN"]


def test_bean_snapshots_every_tenth_of_a_second(session):
    _, recording, seen, _ = session
    times, beans = column_values(recording.path, "/world/beans", "Points3D:positions", "sim_time")
    assert len(beans) == recording.rows_sent["beans"] >= 6
    assert all(len(b) == SCOOP.n_beans for b in beans)
    within_run = np.diff(times)[np.diff(times) < RESET_GAP]
    assert np.all(within_run >= 0.1 - 1e-6)


def test_steps_are_thinned_to_the_recording_rate(tmp_path):
    daemon = TeachingDaemon(tmp_path / "s", SCOOP, pace="fast")
    seen = StateLog()
    daemon.observers.append(seen)
    recording = attach_teaching_recording(daemon)  # default 60 Hz
    try:
        _move(daemon, 0.5, 0.02)
    finally:
        daemon.close()
    rows = entity_rows(recording.path, "sim_time")["/world/tool"]
    assert rows == int(np.ceil(len(seen.states) / 4))


class CountLog:
    """An observer that reads no bean counts: when each state's were taken."""

    def __init__(self):
        self.t, self.counted_at = [], []

    def wants_bean_counts(self, world_t):
        return False

    def __call__(self, state, event):
        if event is None:
            self.t.append(state.t)
            self.counted_at.append(state.beans_counted_at)


def test_the_daemon_counts_beans_only_for_the_steps_the_recording_keeps(tmp_path):
    daemon = TeachingDaemon(tmp_path / "s", SCOOP, pace="fast")
    counts = CountLog()
    daemon.observers.append(counts)
    recording = attach_teaching_recording(daemon)  # default 60 Hz: every fourth 240 Hz step
    try:
        _move(daemon, 0.5, 0.02)
        assert daemon.handle(Request("reset", {"goal_xy": list(SECOND_GOAL), "seed": 1}))["ok"]
        _move(daemon, 0.25, 0.02)
    finally:
        daemon.close()
    times, grams = column_values(recording.path, "/plots/beans", "Scalars:scalars", "sim_time")
    fresh = [t == c for t, c in zip(counts.t, counts.counted_at)]
    assert len(grams) == sum(fresh) < len(counts.t) / 3  # counted exactly at the kept steps, and only there
    world_t = np.array(counts.t)
    restart = int(np.flatnonzero(np.diff(world_t) < 0)[0]) + 1
    session_t = np.where(np.arange(len(world_t)) < restart, world_t,
                         world_t + world_t[restart - 1] + RESET_GAP - world_t[restart])
    np.testing.assert_allclose(np.array(times), session_t[np.array(fresh)], atol=1e-6)



def test_while_a_demonstration_records_the_recording_keeps_its_files_bean_steps(tmp_path):
    """The kept steps of a demonstration are its MCAP file's /beans steps,
    so the beans are counted once for both (not on two 60 Hz grids)."""
    from recorder.files.mcap_bulk_reader import read_mcap

    daemon = TeachingDaemon(tmp_path / "s", SCOOP, pace="fast")
    counts = CountLog()
    daemon.observers.append(counts)
    recording = attach_teaching_recording(daemon)
    try:
        _move(daemon, 0.13, 0.01)  # 31 steps before the start: off the file's grid
        assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
        start = daemon.world.time
        _move(daemon, 0.5, 0.02)
        assert daemon.handle(Request("end", {}))["ok"]
    finally:
        daemon.close()
    beans = read_mcap(tmp_path / "s" / "demos" / "000.mcap", ["/beans"]).channels["/beans"]
    file_t = (beans.log_time - daemon.clock_offset_ns) / 1e9  # the files' clock: wall-clock start + simulated time
    times, _ = column_values(recording.path, "/plots/beans", "Scalars:scalars", "sim_time")
    kept = np.array([t for t in times if start + 1e-6 < t < file_t[-1] + 1e-6])
    np.testing.assert_allclose(kept, file_t[1:][file_t[1:] > start + 1e-6], atol=1e-6)
    during = [c for t, c in zip(counts.t, counts.counted_at) if start + 1e-6 < t <= file_t[-1] + 1e-6]
    np.testing.assert_allclose(sorted(set(during)), file_t, atol=1e-9)  # counted at the /beans steps only

def test_a_recording_is_never_overwritten(session, tmp_path):
    directory = session[0]
    with pytest.raises(UserError, match="never overwritten"):
        TeachingRecording(directory / "teach.rrd")
    daemon = TeachingDaemon(directory, SCOOP, pace="fast")
    try:
        second = attach_teaching_recording(daemon)
    finally:
        daemon.close()
    assert second.path.name == "teach-2.rrd" and second.path.is_file()


@pytest.mark.parametrize("url", ["rerun+http://10.1.2.3:9876/proxy", "rerun+http://0.0.0.0:9876/proxy",
                                 "rerun+http://example.org:9876/proxy", "http://127.0.0.1:9876/proxy",
                                 "rerun+http://127.0.0.1:9876/other"])
def test_streaming_only_to_a_loopback_viewer(url, tmp_path):
    with pytest.raises(UserError, match="viewer URL"):
        check_loopback_url(url)
    with pytest.raises(UserError):
        TeachingRecording(tmp_path / "teach.rrd", viewer_url=url)
    assert not (tmp_path / "teach.rrd.part").exists()


def test_loopback_urls_are_accepted():
    for url in ("rerun+http://127.0.0.1:9876/proxy", "rerun+http://localhost:1234/proxy", "rerun+http://[::1]:9/proxy"):
        assert check_loopback_url(url) == url


def test_bad_rates_are_refused(tmp_path):
    with pytest.raises(ValueError, match="rate_hz"):
        TeachingRecording(tmp_path / "x.rrd", rate_hz=0)
    with pytest.raises(ValueError, match="flush_period"):
        TeachingRecording(tmp_path / "x.rrd", flush_period=float("nan"))


def _has_mesa() -> bool:
    return subprocess.run(["dpkg", "-s", "mesa-vulkan-drivers"], capture_output=True).returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(not _has_mesa(), reason="Debian's mesa-vulkan-drivers is not installed: no headless viewer")
def test_streams_live_to_a_viewer_on_loopback(tmp_path):
    from rerun.experimental import ViewerClient

    from viewer_blueprints.viewer_process import free_port, start_viewer, stop_group, wait_for_port

    port = free_port()
    viewer = start_viewer([sys.executable, "-m", "rerun_cli", "--headless", "--bind", "127.0.0.1", "--port", str(port)],
                          quiet=True)
    try:
        assert wait_for_port(port, viewer), "headless viewer did not start"
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        daemon = TeachingDaemon(tmp_path / "s", SCOOP, pace="fast")
        recording = attach_teaching_recording(daemon, viewer_url=url)
        try:
            assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
            _move(daemon, 0.25, 0.01)
            recording.flush()
            recording.rec.flush()
            client = ViewerClient.connect(url)
            deadline = time.monotonic() + 20
            seen = []
            while time.monotonic() < deadline:
                seen = [r for r in client.get_state().recordings
                        if r.store_id.startswith(f"Recording:{recording.app_id}:")]
                if seen and any(t.name == "sim_time" and t.end > 0 for t in seen[0].timelines):
                    break
                time.sleep(0.2)
            assert seen and any(t.name == "sim_time" and t.end > 0 for t in seen[0].timelines), seen
        finally:
            daemon.close()
        assert recording.path.is_file()  # the file is written as well
    finally:
        stop_group(viewer)


def test_every_step_is_also_on_the_wall_clock_of_the_demonstration_files(session):
    """``wall_time`` (nanoseconds since 1970) is the files' clock: the
    daemon's offset plus the session clock; the MCAP's /tool_pose/object
    stamps are among its values."""
    from recorder.files.mcap_bulk_reader import read_mcap

    directory, recording, _, _ = session
    sim, _ = column_values(recording.path, "/plots/beans", "Scalars:scalars", "sim_time")
    wall, _ = column_values(recording.path, "/plots/beans", "Scalars:scalars", "wall_time")
    assert len(wall) == len(sim) > 0
    # sim read back as float s
    assert np.abs(wall - (np.round(sim * 1e9).astype(np.int64) + recording.clock_offset_ns)).max() <= 1
    assert abs(wall[0] - time.time_ns()) < 3600 * 1e9  # today, not 1970
    file_ns = read_mcap(directory / "demos" / "000.mcap", ["/tool_pose/object"]).channels["/tool_pose/object"].log_time
    missing = sorted(set(file_ns.tolist()) - set(wall.tolist()))
    # every step (240 Hz) at the same instant, but the file's first sample (the state taken at "start")
    assert len(file_ns) > 100 and missing == [int(file_ns[0])], missing
