"""Reading a session back (recorder/files/session_reader.py): trajectory, keyframe
and hybrid demonstrations become klfd.Demonstrations in the object frame with
the right samples marked; unusable, corrupt and truncated files are skipped
with a warning naming them."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files.manifest import SessionManifest
from recorder.files.session_reader import read_demo_file, read_session
from recorder.world.poses import compose, inverse
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)


def _move(c, seconds, dz):
    pose = c.call("status")["tool_pose_base"]
    target = [pose[0], pose[1], pose[2] + dz, *pose[3:]]
    c.call("hand", waypoints=[[seconds, *target]])


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    directory = tmp_path_factory.mktemp("reader") / "session"
    daemon = TeachingDaemon(directory, PLACE, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    with DaemonClient(port=server.address[1]) as c:
        c.call("start", type="trajectory")                 # demo 0: TD, 1 + 120 samples
        _move(c, 0.5, -0.02)
        c.call("end")
        c.call("start", type="keyframe")                   # demo 1: KD, keyframes at 24, 48, 72
        for _ in range(3):
            _move(c, 0.1, 0.01)
            c.call("keyframe")
        c.call("end")
        c.call("start", type="hybrid")                     # demo 2: HD
        _move(c, 0.1, -0.01)
        c.call("keyframe")                                 # sample 24
        c.call("segment", state="on")                      # samples 24..72 ...
        _move(c, 0.2, -0.02)
        c.call("segment", state="off")
        _move(c, 0.1, 0.01)
        c.call("keyframe")                                 # sample 96
        c.call("end")
        c.call("start", type="trajectory")                 # demo 3: discarded
        _move(c, 0.1, 0.01)
        c.call("discard")
    server.close()
    daemon.close()
    return directory


def test_every_kept_demonstration_is_read_in_order(session):
    demos = read_session(session)
    assert [(d.index, d.demo_type, d.status, d.usable) for d in demos] == [
        (0, "trajectory", "complete", True), (1, "keyframe", "complete", True), (2, "hybrid", "complete", True)]
    assert all(d.skill == "place" and d.goal_xy == (0.62, -0.05) for d in demos)


def test_trajectory_demonstration_keeps_every_sample(session):
    demo = read_session(session)[0]
    d = demo.demonstration
    assert d.kind == "TD" and d.n_samples == 121 and d.n_dims == 7
    np.testing.assert_allclose(d.t, np.arange(121) / 240, atol=1e-9)
    np.testing.assert_array_equal(d.x, demo.tool_pose_object)


def test_keyframe_demonstration_keeps_only_the_marked_samples(session):
    demo = read_session(session)[1]
    d = demo.demonstration
    assert d.kind == "KD" and list(demo.keyframe_samples) == [24, 48, 72]
    np.testing.assert_allclose(d.t, [0.1, 0.2, 0.3], atol=1e-9)
    np.testing.assert_array_equal(d.x, demo.tool_pose_object[[24, 48, 72]])
    assert demo.times.shape == (73,)


def test_hybrid_demonstration_has_a_segment_and_isolated_keyframes(session):
    demo = read_session(session)[2]
    d = demo.demonstration
    assert d.kind == "HD" and demo.segments == [(24, 72)] and list(demo.keyframe_samples) == [24, 96]
    # the keyframe at the segment's first sample stays a keyframe; the segment follows it
    assert d.n_samples == (72 - 24 + 1) + 1
    assert list(d.keyframe_indices) == [0, d.n_samples - 1]
    assert d.trajectory_segments == [(1, 49)]
    np.testing.assert_allclose(d.t[[0, -1]], [0.1, 0.4], atol=1e-9)


def test_poses_are_in_the_object_frame(session):
    demo = read_session(session)[0]
    frame = demo.object_frame
    np.testing.assert_allclose(frame[0], [0.62, -0.05, 0.0])
    base = demo.tool_pose_base
    position, quaternion = compose(inverse(frame), (base[:, :3], base[:, 3:]))
    np.testing.assert_allclose(position, demo.tool_pose_object[:, :3], atol=1e-9)
    # same rotation (pybullet's quaternions are unit to ~2e-7 only)
    np.testing.assert_allclose(np.abs(np.sum(quaternion * demo.tool_pose_object[:, 3:], axis=1)), 1.0, atol=1e-6)


def test_raw_data_comes_along(session):
    demo = read_session(session)[0]
    assert demo.joint_positions.shape == demo.joint_velocities.shape == demo.joint_efforts.shape == (121, 7)
    assert demo.hand_wrench.shape == (121, 6) and np.isfinite(demo.hand_wrench).all()
    assert len(demo.bean_times) == len(demo.beans_in_spoon) == len(demo.grams_in_cup) >= 30
    assert [e["event"] for e in demo.events] == ["start", "end"]
    assert demo.metadata["klfd.demo"]["demo_type"] == "trajectory"


def test_unusable_corrupt_and_truncated_files_are_skipped_with_a_warning(session, tmp_path):
    directory = tmp_path / "copy"
    shutil.copytree(session, directory, ignore=shutil.ignore_patterns(".daemon.lock"))
    demos = directory / "demos"
    (demos / "004.mcap").write_bytes(b"\x89MCAP0\r\nthis is not a recording")
    data = (demos / "000.mcap").read_bytes()
    (demos / "005.mcap").write_bytes(data[: len(data) // 2])
    manifest = SessionManifest.load(directory)
    manifest.upsert(4, file="demos/004.mcap", status="complete", usable=True)
    manifest.upsert(5, file="demos/005.mcap", status="complete", usable=True)
    manifest.upsert(2, usable=False, status="recovered")
    manifest.save()
    with pytest.warns(UserWarning) as caught:
        demos_read = read_session(directory)
    messages = [str(w.message) for w in caught]
    assert any("004.mcap" in m and "unreadable" in m for m in messages)
    assert any("005.mcap" in m for m in messages)
    assert [d.index for d in demos_read] == [0, 1]
    with pytest.warns(UserWarning):
        assert [d.index for d in read_session(directory, include_unusable=True)] == [0, 1, 2]


def test_a_file_reads_on_its_own_without_the_manifest(session):
    demo = read_demo_file(session / "demos" / "001.mcap")
    assert (demo.index, demo.demo_type, demo.status, demo.usable) == (1, "keyframe", "complete", True)
    discarded = read_demo_file(session / "demos" / "003.mcap")
    assert discarded.status == "discarded" and not discarded.usable
