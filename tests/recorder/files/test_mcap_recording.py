"""Demonstration files (recorder/files/mcap_writer.py, recorder/files/mcap_batch.py,
recorder/files/cdr.py): ROS 2 profile, CDR that the reference encoder agrees with,
every topic with the right count, events in order, session facts as metadata,
the URDF attached, flushes that bound what a crash can lose, and files Rerun
reads."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as ReferenceWriter

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files import cdr
from recorder.files.mcap_writer import DemoWriter
from recorder.files.recovery import recover_partial
from recorder.files.ros2_messages import DEFINITIONS, TOPICS
from recorder.world.world import TeachingWorld, WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
STAMP = {"sec": 12, "nanosec": 345_678_901}
T_NS = 12_345_678_901


def _reference_bytes(type_name: str, message: dict) -> bytes:
    """The CDR bytes mcap-ros2-support's own encoder writes for ``message``."""
    stream = io.BytesIO()
    writer = ReferenceWriter(stream)
    schema = writer.register_msgdef(type_name, DEFINITIONS[type_name])
    writer.write_message("/x", schema, message, log_time=0)
    writer.finish()
    stream.seek(0)
    return next(make_reader(stream).iter_messages())[2].data


def test_fixed_layouts_match_the_reference_encoder():
    names = [f"joint_{i}" for i in range(7)]
    q, qd, tau = [0.1 * i for i in range(7)], [-0.2 * i for i in range(7)], [1.5 + i for i in range(7)]
    pose = [0.5, -0.1, 0.3, 0.0, 0.38268343, 0.0, 0.92387953]
    cases = [
        ("sensor_msgs/msg/JointState",
         cdr.joint_state_layout(names, "base").encode(T_NS, position=q, velocity=qd, effort=tau),
         {"header": {"stamp": STAMP, "frame_id": "base"}, "name": names, "position": q, "velocity": qd, "effort": tau}),
        ("geometry_msgs/msg/PoseStamped", cdr.pose_stamped_layout("object").encode(T_NS, pose=pose),
         {"header": {"stamp": STAMP, "frame_id": "object"},
          "pose": {"position": dict(zip("xyz", pose[:3])), "orientation": dict(zip("xyzw", pose[3:]))}}),
        ("geometry_msgs/msg/WrenchStamped", cdr.wrench_stamped_layout("b").encode(T_NS, wrench=[1, 2, 3, 4, 5, 6]),
         {"header": {"stamp": STAMP, "frame_id": "b"},
          "wrench": {"force": {"x": 1, "y": 2, "z": 3}, "torque": {"x": 4, "y": 5, "z": 6}}}),
        ("tf2_msgs/msg/TFMessage",
         cdr.tf_message_layout([("link_1", "base"), ("tool", "link_1")]).encode(T_NS, transform0=pose, transform1=pose),
         {"transforms": [{"header": {"stamp": STAMP, "frame_id": parent}, "child_frame_id": child,
                          "transform": {"translation": dict(zip("xyz", pose[:3])),
                                        "rotation": dict(zip("xyzw", pose[3:]))}}
                         for child, parent in [("link_1", "base"), ("tool", "link_1")]]}),
        ("klfd_msgs/msg/BeanCounts", cdr.bean_counts_layout("").encode(T_NS, counts=[92, 3], grams=[32.2, 1.05]),
         {"header": {"stamp": STAMP, "frame_id": ""}, "beans_in_spoon": 92, "beans_in_cup": 3,
          "grams_in_spoon": 32.2, "grams_in_cup": 1.05}),
        ("klfd_msgs/msg/DemoEvent", cdr.encode_demo_event(T_NS, "keyframe", "hybrid", 3, 2, 1, 417, "x"),
         {"header": {"stamp": STAMP, "frame_id": ""}, "event": "keyframe", "demo_type": "hybrid", "demo_index": 3,
          "keyframe_count": 2, "segment_count": 1, "sample_index": 417, "detail": "x"}),
        ("std_msgs/msg/String", cdr.encode_string("<robot/>"), {"data": "<robot/>"}),
    ]
    for type_name, ours, message in cases:
        assert ours == _reference_bytes(type_name, message), type_name


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One keyframe demonstration (3 keyframes, block released) and one
    trajectory demonstration recorded through the API."""
    directory = tmp_path_factory.mktemp("recorded") / "session"
    daemon = TeachingDaemon(directory, PLACE, session={"skill": "place", "evaluation_goal": [0.6, 0.0]}, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    replies = {}
    with DaemonClient(port=server.address[1]) as c:
        pose = c.call("status")["tool_pose_base"]
        low = [pose[0], pose[1], pose[2] - 0.03, *pose[3:]]
        c.call("start", type="keyframe", facts={"teacher_seed": 7})
        c.call("hand", waypoints=[[0.4, *low]])
        c.call("keyframe")
        c.call("hand", waypoints=[[0.4, *pose]])
        c.call("keyframe")
        c.call("release")
        c.call("settle", seconds=0.25)  # the hand lets go: no /hand_target for these steps
        c.call("keyframe")
        replies["keyframe"] = c.call("end")
        c.call("start", type="trajectory")
        c.call("hand", waypoints=[[1.0, *low]])
        replies["trajectory"] = c.call("end")
    server.close()
    urdf = daemon.world.description_urdf
    daemon.close()
    return directory, replies, urdf


def _read(path: Path):
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        header = reader.get_header()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
        messages = [(c.topic, m.log_time, d) for _, c, m, d in reader.iter_decoded_messages(log_time_order=True)]
    return header, summary, metadata, attachments, messages


def test_files_use_the_ros2_profile_with_ros2msg_schemas_and_cdr(recorded):
    directory, _, _ = recorded
    header, summary, _, _, _ = _read(directory / "demos" / "000.mcap")
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert topics == TOPICS


def test_message_counts_follow_the_samples(recorded):
    directory, replies, _ = recorded
    _, summary, _, _, messages = _read(directory / "demos" / "000.mcap")
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    samples = replies["keyframe"]["samples"]
    assert samples == 1 + 96 + 96 + 60
    for topic in ("/joint_states", "/tool_pose/base", "/tool_pose/object", "/teacher_wrench"):
        assert counts[topic] == samples
    assert counts["/hand_target"] == 96 + 96  # only while the hand holds the tool (not at start, not settling)
    duration = (samples - 1) / 240
    assert abs(counts["/tf"] - (duration * 60 + 1)) <= 1 and counts["/beans"] == counts["/tf"]
    assert 0 < counts["/block_position"] == counts["/tf"]
    assert counts["/robot_description"] == counts["/tf_static"] == 1
    joint_times = [t for topic, t, _ in messages if topic == "/joint_states"]
    assert joint_times == sorted(joint_times) and len(set(joint_times)) == samples
    assert np.allclose(np.diff(joint_times), 1e9 / 240, atol=1)


def test_events_in_order_with_type_index_and_marked_samples(recorded):
    directory, _, _ = recorded
    _, _, _, _, messages = _read(directory / "demos" / "000.mcap")
    events = [m for topic, _, m in messages if topic == "/events"]
    assert [e.event for e in events] == ["start", "keyframe", "keyframe", "release", "keyframe", "end"]
    assert {e.demo_type for e in events} == {"keyframe"} and {e.demo_index for e in events} == {0}
    assert [e.sample_index for e in events if e.event == "keyframe"] == [96, 192, 252]
    assert [e.keyframe_count for e in events] == [0, 1, 2, 2, 3, 3]
    trajectory = [m.event for topic, _, m in _read(directory / "demos" / "001.mcap")[4] if topic == "/events"]
    assert trajectory == ["start", "end"]


def test_session_facts_and_urdf_are_in_the_file(recorded):
    directory, _, urdf = recorded
    _, _, metadata, attachments, messages = _read(directory / "demos" / "000.mcap")
    facts = metadata["klfd.demo"]
    assert facts["skill"] == "place" and facts["demo_index"] == "0" and facts["demo_type"] == "keyframe"
    assert json.loads(facts["goal_xy"]) == [0.62, -0.05] and facts["seed"] == "0"
    assert float(facts["time_step"]) == pytest.approx(1 / 240)
    assert facts["version.pybullet"] == "3.2.7" and facts["version.mcap"].startswith("1.6")
    assert facts["client.teacher_seed"] == "7"
    assert json.loads(facts["session"])["evaluation_goal"] == [0.6, 0.0]
    assert metadata["klfd.demo_end"]["status"] == "complete"
    assert attachments["robot.urdf"].data.decode() == urdf and attachments["robot.urdf"].media_type == "application/xml"
    description = [m.data for topic, _, m in messages if topic == "/robot_description"]
    assert description == [urdf]


def test_tf_matches_the_world_link_frames(recorded):
    """/tf (from joint states and the URDF) equals the world's own link frames."""
    world = TeachingWorld(PLACE)
    try:
        pose = world.tool_pose()
        for _ in range(120):
            world.step(hand_target=(pose[0] + np.array([0.03, 0.02, -0.02]), pose[1]))
        links = {child: (parent, np.concatenate((p, q))) for child, parent, p, q in world.link_poses()}
        from recorder.world.urdf_kinematics import UrdfKinematics

        kinematics = UrdfKinematics(Path(world.urdf_path).read_text(), world.joint_names)
        rows = kinematics.transforms(world.state().q[None])[0]
        assert {c for c, _ in kinematics.frames} == set(links) - {"object", "block"}
        for (child, parent), row in zip(kinematics.frames, rows):
            assert links[child][0] == parent
            np.testing.assert_allclose(row[:3], links[child][1][:3], atol=1e-6)
            assert abs(np.dot(row[3:], links[child][1][3:])) == pytest.approx(1.0, abs=1e-6)
    finally:
        world.close()
    directory, _, _ = recorded
    messages = _read(directory / "demos" / "000.mcap")[4]
    tf = [m for topic, _, m in messages if topic == "/tf"]
    assert [(t.child_frame_id, t.header.frame_id) for t in tf[0].transforms] == kinematics.frames + [("block", "world")]
    # the block's tf frame is where /block_position puts it, turning with the block
    points = [m.point for topic, _, m in messages if topic == "/block_position"]
    blocks = [m.transforms[-1].transform for m in tf]
    assert len(points) == len(blocks)
    np.testing.assert_array_equal([[b.translation.x, b.translation.y, b.translation.z] for b in blocks],
                                  [[p.x, p.y, p.z] for p in points])
    quaternions = np.array([[b.rotation.x, b.rotation.y, b.rotation.z, b.rotation.w] for b in blocks])
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-9)
    assert np.ptp(quaternions, axis=0).max() > 1e-4  # released, it settles on the ground in its own way


def test_rerun_reads_the_joint_states(recorded):
    import rerun.chunk as rc

    directory, replies, _ = recorded
    reader = rc.McapReader(directory / "demos" / "000.mcap", timeline_type="duration_ns")
    info = reader.info()
    assert info.message_count > 0 and info.profile == "ros2"
    joint = [c for c in info.channels if c.topic == "/joint_states"][0]
    assert joint.message_count == replies["keyframe"]["samples"]
    paths = {str(chunk.entity_path) for chunk in reader.stream()}
    assert "/joint_states/position" in paths and "/robot_description" in paths


def test_flushes_bound_what_a_crash_loses(tmp_path):
    """A copy of the .part taken mid-recording (no close) recovers every
    event and all samples up to the last flush, at most 0.5 s back."""
    world = TeachingWorld(PLACE)
    try:
        path = tmp_path / "000.mcap"
        writer = DemoWriter(path, {"skill": "place"}, Path(world.urdf_path).read_text(), world.joint_names,
                            world.base_link_name, world.object_frame, world.time)
        for k in range(int(1.3 * 240)):
            world.step()
            state = world.state()
            writer.write_state(state)
            if k == 100:
                writer.write_event(state.t, "keyframe", "keyframe", 0, 1, 0, k)
        last = state.t
        crashed = tmp_path / "copy" / "000.mcap.part"
        crashed.parent.mkdir()
        shutil.copy(writer.part, crashed)
        result = recover_partial(crashed, crashed.with_name("000.mcap"))
        assert result.events == ("keyframe",)
        assert last - 0.5 - 1e-9 <= result.last_time <= last
        assert result.topic_counts["/joint_states"] >= int((last - 0.5) * 240)
        writer.close()
    finally:
        world.close()


def test_an_existing_recording_is_never_overwritten(recorded, tmp_path):
    directory, _, _ = recorded
    existing = directory / "demos" / "000.mcap"
    before = existing.read_bytes()
    robot = '<robot name="r"><link name="base"/></robot>'
    frame = (np.zeros(3), np.array([0, 0, 0, 1.0]))
    with pytest.raises(FileExistsError, match="never overwritten"):
        DemoWriter(existing, {}, robot, ["j"] * 7, "base", frame, 0.0)
    assert existing.read_bytes() == before
    (tmp_path / "001.mcap.part").write_bytes(b"half a take")
    with pytest.raises(FileExistsError):
        DemoWriter(tmp_path / "001.mcap", {}, robot, ["j"] * 7, "base", frame, 0.0)
    assert (tmp_path / "001.mcap.part").read_bytes() == b"half a take"


@pytest.mark.slow
def test_beans_on_the_file_are_the_worlds_counts_at_their_steps(tmp_path):
    """Without observers the daemon counts beans only for the states that go
    to /beans; those counts equal the same pour played on a bare world and
    counted at every step."""
    from recorder.teacher.script_runner import run_script
    from recorder.teacher.teach_session import play_script
    from recorder.teacher.virtual_teacher import teacher_script

    config = WorldConfig(skill="pour", goal_xy=(0.72, 0.08), spoon_load=30, settle_time=0.2)
    world = TeachingWorld(config)
    try:
        script = teacher_script("pour", "trajectory", world.object_frame, seed=6, tempo=3.0)
        direct = run_script(world, script, record_every=1, tail=0.0)
    finally:
        world.close()
    expected = {round(t * 1e9): (s, c) for t, s, c in zip(direct.t, direct.beans_in_spoon, direct.beans_in_cup)}
    daemon = TeachingDaemon(tmp_path / "s", config, pace="fast")
    server = ControlServer(daemon.handle, port=0)
    server.start_thread()
    try:
        with DaemonClient(port=server.address[1]) as client:
            assert play_script(client, script, config.time_step, tail=0.0)["status"] == "complete"
    finally:
        server.close()
        daemon.close()
    recorded = {t - daemon.clock_offset_ns: (m.beans_in_spoon, m.beans_in_cup)  # back to simulated ns
                for topic, t, m in _read(tmp_path / "s" / "demos" / "000.mcap")[4] if topic == "/beans"}
    common = [t for t in recorded if t in expected]
    assert len(common) >= len(recorded) - 2 and len(common) > 60
    assert [recorded[t] for t in common] == [expected[t] for t in common]
    assert max(c for _, c in recorded.values()) > 0  # beans reached the cup while recording
