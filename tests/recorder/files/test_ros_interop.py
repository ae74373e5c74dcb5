"""Demonstration files open in tools other than ours (issue 14, items 11-14;
docs/ros-interop.md): read by rosbags (an independent ROS 2 bag library), by
Foxglove's MCAP and ROS 2 message libraries (node) and by Rerun's own MCAP
loader, the robot description resolved through
ROS_PACKAGE_PATH as Rerun and Foxglove resolve it, on a copy of the shipped
package folder (another machine has no pybullet_data at our path).

- the arm's meshes arrive in Rerun for every link, from package:// URIs;
- latched topics are offered transient_local (the QoS rosbag2 writes);
- the klfd_msgs message files are the schemas written into the files;
- a file declares only the channels it writes, in every skill."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pybullet_data
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rerun.chunk import RrdReader

from recorder.daemon.client import DaemonClient
from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.socket_server import ControlServer
from recorder.files import rosbag2_metadata
from recorder.files.mcap_writer import URDF_ATTACHMENT
from recorder.files.ros2_messages import DEFINITIONS, LATCHED_TOPICS, TOPICS
from recorder.world.assets import TOOLS, description_urdf_name, description_urdf_text
from recorder.world.world_config import WorldConfig
from ros_packages import DESCRIPTION_PACKAGE, MESSAGE_PACKAGE, ROS_PACKAGE_PATH, package_dir

rosbags = pytest.importorskip("rosbags", reason="rosbags (test extra) reads the files as ROS 2 tools do")

SKILLS = {
    "scoop": WorldConfig(skill="scoop", goal_xy=(0.74, -0.08), n_beans=6, settle_time=0.1),
    "pour": WorldConfig(skill="pour", goal_xy=(0.72, 0.08), spoon_load=4, settle_time=0.1),
    "place": WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0),
}
ARM_LINKS = [f"lbr_iiwa_link_{i}" for i in range(8)]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """One short keyframe demonstration (the hand moves the tool 2 cm down and
    back, a keyframe after each 0.15 s move) per skill: {skill: its .mcap}."""
    files = {}
    for skill, config in SKILLS.items():
        directory = tmp_path_factory.mktemp(skill) / "session"
        daemon = TeachingDaemon(directory, config, session={"skill": skill}, pace="fast")
        server = ControlServer(daemon.handle, port=0)
        server.start_thread()
        try:
            with DaemonClient(port=server.address[1]) as client:
                pose = client.call("status")["tool_pose_base"]
                client.call("start", type="keyframe")
                client.call("hand", waypoints=[[0.15, pose[0], pose[1], pose[2] - 0.02, *pose[3:]]])
                client.call("keyframe")
                client.call("hand", waypoints=[[0.15, *pose]])
                client.call("keyframe")
                assert client.call("end")["status"] == "complete"
        finally:
            server.close()
            daemon.close()
        files[skill] = directory / "demos" / "000.mcap"
    return files


def _summary(path: Path):
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        return reader.get_summary(), {m.name: dict(m.metadata) for m in reader.iter_metadata()}


def _urdf(path: Path) -> str:
    with open(path, "rb") as stream:
        return next(a.data for a in make_reader(stream).iter_attachments() if a.name == URDF_ATTACHMENT).decode()


# ----------------------------------------------------------------- item 14
def test_every_declared_channel_is_written_in_every_skill(recordings):
    for skill, path in recordings.items():
        summary, _ = _summary(path)
        counts = summary.statistics.channel_message_counts
        declared = {c.topic: counts.get(c.id, 0) for c in summary.channels.values()}
        assert all(n > 0 for n in declared.values()), (skill, declared)
        assert ("/block_position" in declared) == (skill == "place"), skill
        assert set(declared) == set(TOPICS) - ({"/block_position"} if skill != "place" else set())
        assert {summary.schemas[c.schema_id].name for c in summary.channels.values()} == \
            {s.name for s in summary.schemas.values()}  # no schema without a channel


# ----------------------------------------------------------------- item 12
def test_latched_topics_are_offered_transient_local_as_rosbag2_reads_them(recordings):
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability
    from rosbags.rosbag2.storage_mcap import McapReader

    reader = McapReader(recordings["scoop"])
    reader.open()
    try:
        offers = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    finally:
        reader.close()
    assert set(offers) == {"/block_position"} ^ set(TOPICS)
    for topic, profiles in offers.items():
        assert len(profiles) == 1, topic
        qos = profiles[0]
        assert qos.reliability == QosReliability.RELIABLE and qos.history == QosHistory.KEEP_LAST, topic
        if topic in LATCHED_TOPICS:
            assert qos.durability == QosDurability.TRANSIENT_LOCAL and qos.depth == 1, topic
        else:
            assert qos.durability == QosDurability.VOLATILE, topic


def test_the_rosbag2_record_describes_the_file_as_jazzy_metadata_version_9(recordings):
    from rosbags.rosbag2.metadata import parse_qos
    from ruamel.yaml import YAML

    summary, metadata = _summary(recordings["place"])
    assert metadata["rosbag2"]["ROS_DISTRO"] == "jazzy"
    bag = YAML(typ="safe").load(metadata["rosbag2"]["serialized_metadata"])["rosbag2_bagfile_information"]
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["relative_file_paths"] == ["000.mcap"]
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]} == counts
    assert bag["message_count"] == summary.statistics.message_count
    assert bag["starting_time"]["nanoseconds_since_epoch"] == summary.statistics.message_start_time
    assert bag["duration"]["nanoseconds"] == summary.statistics.message_end_time - summary.statistics.message_start_time
    static = next(t for t in bag["topics_with_message_count"] if t["topic_metadata"]["name"] == "/tf_static")
    assert parse_qos(static["topic_metadata"]["offered_qos_profiles"])[0].durability.name == "TRANSIENT_LOCAL"


def test_a_file_recovered_from_a_crash_gets_the_rosbag2_record_of_what_it_kept(tmp_path):
    from ruamel.yaml import YAML

    from recorder.files.mcap_writer import DemoWriter
    from recorder.files.recovery import recover_partial
    from recorder.world.world import TeachingWorld

    world = TeachingWorld(SKILLS["place"])
    try:
        writer = DemoWriter(tmp_path / "000.mcap", {"skill": "place"}, world.description_urdf, world.joint_names,
                            world.base_link_name, world.object_frame, world.time, block_frame=True)
        for _ in range(150):
            world.step()
            writer.write_state(world.state())
        crashed = tmp_path / "copy" / "000.mcap.part"
        crashed.parent.mkdir()
        shutil.copy(writer.part, crashed)
        writer.close()
    finally:
        world.close()
    result = recover_partial(crashed, crashed.with_name("000.mcap"))
    summary, metadata = _summary(result.path)
    bag = YAML(typ="safe").load(metadata["rosbag2"]["serialized_metadata"])["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]} == \
        {c.topic: result.topic_counts.get(c.topic, 0) for c in summary.channels.values()}
    assert 0 < bag["message_count"] == result.messages < 5 * 151
    assert [c.metadata["offered_qos_profiles"] for c in summary.channels.values() if c.topic == "/tf_static"] == \
        [rosbag2_metadata.offered_qos_profiles(True)]


# ----------------------------------------------------------------- item 13
def test_message_package_files_are_the_schemas_and_decode_the_files(recordings):
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    package = package_dir(MESSAGE_PACKAGE)
    files = sorted((package / "msg").glob("*.msg"))
    assert [f.stem for f in files] == ["BeanCounts", "DemoEvent"]
    cmake = (package / "CMakeLists.txt").read_text()
    assert re.findall(r'"msg/(\w+)\.msg"', cmake) == ["DemoEvent", "BeanCounts"]
    assert ElementTree.parse(package / "package.xml").getroot().findtext("name") == MESSAGE_PACKAGE
    summary, _ = _summary(recordings["scoop"])
    written = {s.name: s.data.decode() for s in summary.schemas.values()}
    for msg in files:
        name = f"{MESSAGE_PACKAGE}/msg/{msg.stem}"
        assert written[name].split("\n" + "=" * 80 + "\n")[0] == msg.read_text(), name
        assert DEFINITIONS[name] == written[name]
    # rosbags, with the types from the message files, decodes what mcap-ros2-support decodes
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({k: v for f in files
                    for k, v in get_types_from_msg(f.read_text(), f"{MESSAGE_PACKAGE}/msg/{f.stem}").items()})
    reader = McapReader(recordings["scoop"])
    reader.open()
    try:
        ours = [(c.topic, store.deserialize_cdr(bytes(data), c.msgtype))
                for c, _, data in reader.messages(reader.connections)
                if c.topic in ("/events", "/beans")]
    finally:
        reader.close()
    with open(recordings["scoop"], "rb") as stream:
        reference = [(c.topic, m) for _, c, _, m in make_reader(stream, decoder_factories=[DecoderFactory()])
                     .iter_decoded_messages(topics=["/events", "/beans"], log_time_order=False)]
    events = [m.event for topic, m in ours if topic == "/events"]
    assert events == ["start", "keyframe", "keyframe", "end"]
    assert len(ours) == len(reference) and sorted(t for t, _ in ours) == sorted(t for t, _ in reference)
    fields = {"/events": ("event", "demo_type", "demo_index", "keyframe_count", "sample_index"),
              "/beans": ("beans_in_spoon", "beans_in_cup", "grams_in_spoon", "grams_in_cup")}
    for (topic, a), (_, b) in zip(sorted(ours, key=lambda x: (x[0], x[1].header.stamp.sec, x[1].header.stamp.nanosec)),
                                  sorted(reference,
                                         key=lambda x: (x[0], x[1].header.stamp.sec, x[1].header.stamp.nanosec))):
        assert [getattr(a, f) for f in fields[topic]] == [getattr(b, f) for f in fields[topic]]


FOXGLOVE_READER = Path(__file__).with_name("foxglove_reader")


@pytest.mark.skipif(shutil.which("node") is None or not (FOXGLOVE_READER / "node_modules" / "@mcap" / "core").is_dir(),
                    reason="Foxglove's libraries are not installed (install.sh runs npm ci in "
                           "tests/recorder/files/foxglove_reader)")
def test_foxglove_libraries_decode_every_message_with_the_written_schemas(recordings):
    import json

    for skill, path in recordings.items():
        result = subprocess.run(["node", str(FOXGLOVE_READER / "read_mcap.mjs"), str(path)], capture_output=True,
                                text=True, timeout=120)
        assert result.returncode == 0, result.stderr[-2000:]
        seen = json.loads(result.stdout)
        summary, _ = _summary(path)
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert seen["counts"] == counts, skill
        assert [e["event"] for e in seen["events"]] == ["start", "keyframe", "keyframe", "end"], skill
        assert seen["events"][-1]["keyframe_count"] == 2 and seen["events"][-1]["demo_type"] == "keyframe"
        assert set(seen["beans"]) == {"header", "beans_in_spoon", "beans_in_cup", "grams_in_spoon", "grams_in_cup"}
        assert seen["durability"] == {t: "transient_local" if t in LATCHED_TOPICS else "volatile" for t in counts}


# ----------------------------------------------------------------- item 11
def test_description_package_is_the_recorded_robot_with_pybullets_meshes():
    package = package_dir(DESCRIPTION_PACKAGE)
    for tool in TOOLS:
        assert (package / "urdf" / description_urdf_name(tool)).read_text() == description_urdf_text(tool), (
            f"ros_packages/{DESCRIPTION_PACKAGE}/urdf is out of date: write description_urdf_text({tool!r}) there")
    source = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "meshes"
    shipped = sorted(p.name for p in (package / "meshes").iterdir())
    assert shipped == sorted(f"link_{i}.{ext}" for i in range(8) for ext in ("obj", "mtl"))
    for name in shipped:
        assert (package / "meshes" / name).read_bytes() == (source / name).read_bytes(), name
    assert "Robert Krug" in (package / "LICENSE").read_text()  # the meshes' licence travels with them
    # Foxglove's lookup: a ROS_PACKAGE_PATH entry's subfolder whose package.xml <name> is the package
    names = {d.name: ElementTree.parse(d / "package.xml").getroot().findtext("name")
             for d in ROS_PACKAGE_PATH.iterdir() if (d / "package.xml").is_file()}
    assert names == {DESCRIPTION_PACKAGE: DESCRIPTION_PACKAGE, MESSAGE_PACKAGE: MESSAGE_PACKAGE}


def test_recorded_urdf_names_every_mesh_by_a_package_uri_the_package_holds(recordings):
    for skill, path in recordings.items():
        urdf = _urdf(path)
        meshes = re.findall(r'filename="([^"]*)"', urdf)
        assert len(meshes) == len(ARM_LINKS) and "<collision" not in urdf, skill
        for uri in meshes:
            assert uri.startswith(f"package://{DESCRIPTION_PACKAGE}/"), uri
            assert (ROS_PACKAGE_PATH / uri[len("package://"):]).is_file(), uri


def _mesh_blobs(rrd: Path) -> dict[str, bytes]:
    """Link name -> bytes of its visual ``Asset3D``."""
    blobs = {}
    for chunk in RrdReader(str(rrd)).stream().to_chunks():
        batch = chunk.to_record_batch()
        if "/visual_geometries/" in chunk.entity_path and "Asset3D:blob" in batch.schema.names:
            blobs[chunk.entity_path.split("/")[3]] = bytes(batch.column("Asset3D:blob").to_pylist()[0][0])
    return blobs


def _archetypes(rrd: Path) -> dict[str, set[str]]:
    """Entity path -> archetype names of its columns."""
    found: dict[str, set[str]] = {}
    for chunk in RrdReader(str(rrd)).stream().to_chunks():
        names = chunk.to_record_batch().schema.names
        found.setdefault(chunk.entity_path, set()).update(n.split(":")[0] for n in names if ":" in n)
    return found


def _convert_with_rerun(mcap: Path, out: Path, package_path: Path | None) -> dict[str, set[str]]:
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    env["RERUN_DISABLE_ANALYTICS"] = "1"
    if package_path is not None:
        env["ROS_PACKAGE_PATH"] = str(package_path)
    result = subprocess.run([sys.executable, "-m", "rerun_cli", "mcap", "convert", str(mcap), "-o", str(out)],
                            capture_output=True, text=True, env=env, cwd=out.parent, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    return _archetypes(out)


def test_rerun_mcap_loader_draws_every_arm_link_from_a_copied_package_folder(recordings, tmp_path):
    """Another machine: only the description package folder, copied
    elsewhere, on ROS_PACKAGE_PATH."""
    elsewhere = tmp_path / "other_machine" / "ros_packages"
    shutil.copytree(package_dir(DESCRIPTION_PACKAGE), elsewhere / DESCRIPTION_PACKAGE)
    for skill, tool_visuals in (("scoop", 1 + 5), ("place", 1)):  # spoon: handle + 5 scoop boxes; holder plate
        found = _convert_with_rerun(recordings[skill], tmp_path / f"{skill}.rrd", elsewhere)
        robot = f"/lbr_iiwa_{'spoon' if skill == 'scoop' else 'holder'}/visual_geometries"
        meshes = {e.split("/")[3] for e, kinds in found.items() if e.startswith(robot) and "Asset3D" in kinds}
        assert meshes == set(ARM_LINKS), (skill, sorted(found))
        boxes = [e for e, kinds in found.items() if e.startswith(robot) and "Boxes3D" in kinds]
        assert len(boxes) == tool_visuals, skill
        assert not any("collision_geometries" in e for e in found), skill
    meshes = elsewhere / DESCRIPTION_PACKAGE / "meshes"
    assert _mesh_blobs(tmp_path / "place.rrd") == {f"lbr_iiwa_link_{i}": (meshes / f"link_{i}.obj").read_bytes()
                                                   for i in range(8)}
    # without the package on ROS_PACKAGE_PATH the arm's meshes are not found: the file does not lean on this install
    bare = _convert_with_rerun(recordings["place"], tmp_path / "bare.rrd", None)
    assert not any("Asset3D" in kinds for kinds in bare.values())


def test_learn_side_robot_model_loads_the_recorded_urdf_without_ros_package_path(recordings, tmp_path, monkeypatch):
    import rerun as rr

    from viewer_blueprints.robot_model import RobotModel

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(_urdf(recordings["place"]))
    model = RobotModel(urdf)
    out = tmp_path / "robot.rrd"
    rec = rr.RecordingStream("klfd_test_robot")
    rec.save(str(out))
    model.log_static(rec)
    rec.flush()
    rec.disconnect()
    found = _archetypes(out)
    meshes = {e.split("/")[3] for e, kinds in found.items() if "/visual_geometries/" in e and "Asset3D" in kinds}
    assert meshes == set(ARM_LINKS)
