"""A small session recorded by the real teaching daemon for the export tests."""

from __future__ import annotations

import pytest

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.server import ControlServer
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)


def _move(c, seconds, dz):
    pose = c.call("status")["tool_pose_base"]
    c.call("hand", waypoints=[[seconds, pose[0], pose[1], pose[2] + dz, *pose[3:]]])


@pytest.fixture(scope="session")
def session(tmp_path_factory):
    """Two trajectory, one keyframe, one hybrid and one discarded demonstration (fast pace)."""
    directory = tmp_path_factory.mktemp("export") / "session"
    daemon = TeachingDaemon(directory, PLACE, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    with DaemonClient(port=server.address[1]) as c:
        for dz in (-0.03, -0.04):
            c.call("start", type="trajectory")
            _move(c, 0.4, dz)
            _move(c, 0.3, -dz)
            c.call("end")
        c.call("start", type="keyframe")
        for _ in range(3):
            _move(c, 0.1, -0.01)
            c.call("keyframe")
        c.call("end")
        c.call("start", type="hybrid")
        _move(c, 0.1, -0.01)
        c.call("keyframe")
        c.call("segment", state="on")
        _move(c, 0.2, -0.02)
        c.call("segment", state="off")
        _move(c, 0.1, 0.01)
        c.call("keyframe")
        c.call("end")
        c.call("start", type="trajectory")
        _move(c, 0.1, 0.01)
        c.call("discard")
    server.close()
    daemon.close()
    return directory
