"""Random command sequences against a real daemon (issue 14, bounded):
whatever order a client sends start, keyframe, segment, hand, settle,
release, reset, end and discard in, the manifest afterwards says exactly
what the replies said, and every file reads back, finite, with the sample
count the manifest gives (recorder/files/session_audit.py)."""

from __future__ import annotations

import random

import pytest

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files.session_audit import audit_session
from recorder.files.session_reader import read_session
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
GOALS = ([0.62, -0.05], [0.6, 0.1], [0.66, 0.0])
COMMANDS = ("start", "start", "keyframe", "keyframe", "segment", "hand", "hand", "hand", "settle", "end", "end",
            "discard", "reset", "release", "status")


def _request(rng: random.Random, client: DaemonClient, pose) -> tuple[str, dict]:
    cmd = rng.choice(COMMANDS)
    if cmd == "start":
        return cmd, {"type": rng.choice(["trajectory", "keyframe", "hybrid"])}
    if cmd == "segment":
        return cmd, {"state": rng.choice(["on", "off"])}
    if cmd == "hand":
        target = [pose[i] + rng.uniform(-0.03, 0.03) for i in range(3)] + list(pose[3:])
        return cmd, {"waypoints": [[rng.uniform(0.02, 0.15), *target]], "pace": "fast"}
    if cmd == "settle":
        return cmd, {"seconds": rng.uniform(0.01, 0.1), "pace": "fast"}
    if cmd == "discard":
        return cmd, {"reason": f"random {rng.randrange(100)}"}
    if cmd == "reset":
        return cmd, {"goal_xy": rng.choice(GOALS), "seed": rng.randrange(5)}
    return cmd, {}


@pytest.mark.parametrize("seed", range(4))
def test_random_command_sequences_leave_a_consistent_session(tmp_path, seed):
    rng = random.Random(seed)
    directory = tmp_path / "session"
    daemon = TeachingDaemon(directory, PLACE, session={"skill": "place"}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    expected: dict[int, dict] = {}  # demo index -> what the replies said
    current = None
    accepted = 0
    try:
        with DaemonClient(port=server.address[1]) as client:
            pose = client.call("status")["tool_pose_base"]
            for _ in range(60):
                cmd, fields = _request(rng, client, pose)
                reply = client.request(cmd, **fields)
                assert "\n" not in reply.get("error", ""), reply
                if not reply["ok"]:
                    continue
                accepted += 1
                if cmd == "start":
                    current = reply["demo_index"]
                    expected[current] = {"status": "recording", "keyframes": 0, "demo_type": reply["demo_type"]}
                elif cmd == "keyframe":
                    expected[current]["keyframes"] = reply["keyframes"]
                elif cmd in ("end", "discard"):
                    assert reply["demo_index"] == current
                    expected[current]["status"] = reply["status"]
                    expected[current]["samples"] = reply["samples"]
                    current = None
                elif cmd in ("reset", "hand", "settle"):
                    pose = client.call("status")["tool_pose_base"]
    finally:
        server.close()
        daemon.close("test finished")
    if current is not None:
        expected[current]["status"] = "interrupted"
    assert accepted >= 10 and expected  # the sequence did record something

    audit = audit_session(directory)
    assert audit.problems == []
    entries = {entry["index"]: entry for entry in audit.manifest.demos}
    assert set(entries) == set(expected)
    for index, facts in expected.items():
        entry = entries[index]
        assert entry["status"] == facts["status"] and entry["demo_type"] == facts["demo_type"]
        assert entry["usable"] is (facts["status"] == "complete")
        assert entry["keyframes"] == facts["keyframes"]
        if "samples" in facts:
            assert entry["samples"] == facts["samples"]
    assert sorted(p.name for p in (directory / "demos").iterdir()) == sorted(f"{i:03d}.mcap" for i in expected)
    complete = sorted(i for i, facts in expected.items() if facts["status"] == "complete")
    assert [demo.index for demo in read_session(directory)] == complete
