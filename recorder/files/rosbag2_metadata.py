"""What rosbag2 (ROS 2 Jazzy, bag metadata version 9) writes into an MCAP
file beside the messages, so that ``ros2 bag play`` publishes every topic
with the QoS it was offered with (``docs/ros-interop.md``):

- per channel, metadata ``offered_qos_profiles``: a YAML list of QoS
  profiles (:func:`offered_qos_profiles`). Latched topics (``/tf_static``,
  ``/robot_description``) are offered ``transient_local``, ``reliable``,
  ``keep_last`` depth 1, as tf2's static broadcaster and
  robot_state_publisher offer them, so a subscriber that joins late still
  gets them; every other topic ``volatile``, ``reliable``, depth 10;
- a Metadata record ``rosbag2`` with ``ROS_DISTRO`` and
  ``serialized_metadata``: the bag's ``metadata.yaml`` text
  (:func:`bag_metadata_yaml`), whose ``version: 9`` tells a reader that the
  QoS policies are written by name (``keep_last``), not by number.

Durations are ``RMW_DURATION_INFINITE`` (9223372036 s 854775807 ns), as
rosbag2 records them for publishers that set none.
"""

from __future__ import annotations

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
RECORD_NAME = "rosbag2"
QOS_KEY = "offered_qos_profiles"
LATCHED_DEPTH = 1
VOLATILE_DEPTH = 10
_INFINITE = (9223372036, 854775807)


def qos_profile(latched: bool) -> list[tuple[str, object]]:
    """One QoS profile as (policy, value) pairs in rosbag2's order."""
    return [
        ("history", "keep_last"),
        ("depth", LATCHED_DEPTH if latched else VOLATILE_DEPTH),
        ("reliability", "reliable"),
        ("durability", "transient_local" if latched else "volatile"),
        ("deadline", _INFINITE),
        ("lifespan", _INFINITE),
        ("liveliness", "automatic"),
        ("liveliness_lease_duration", _INFINITE),
        ("avoid_ros_namespace_conventions", False),
    ]


def _profile_lines(latched: bool, indent: str) -> list[str]:
    lines = []
    for k, (key, value) in enumerate(qos_profile(latched)):
        lead = f"{indent}- " if k == 0 else f"{indent}  "
        if isinstance(value, tuple):
            lines += [f"{lead}{key}:", f"{indent}    sec: {value[0]}", f"{indent}    nsec: {value[1]}"]
        elif isinstance(value, bool):
            lines.append(f"{lead}{key}: {'true' if value else 'false'}")
        else:
            lines.append(f"{lead}{key}: {value}")
    return lines


def offered_qos_profiles(latched: bool) -> str:
    """The channel metadata value: a YAML list with one profile."""
    return "\n".join(_profile_lines(latched, ""))


def bag_metadata_yaml(file_name: str, topics: list[tuple[str, str, bool, int]], start_ns: int, end_ns: int) -> str:
    """The ``metadata.yaml`` text of a one-file bag.

    file_name : the MCAP file's name (e.g. ``"003.mcap"``).
    topics : ``(topic, type, latched, message count)`` for every channel.
    start_ns, end_ns : first and last message log time (ns).
    """
    duration = max(0, end_ns - start_ns)
    total = sum(count for *_, count in topics)
    lines = [
        "rosbag2_bagfile_information:",
        f"  version: {METADATA_VERSION}",
        "  storage_identifier: mcap",
        "  duration:",
        f"    nanoseconds: {duration}",
        "  starting_time:",
        f"    nanoseconds_since_epoch: {start_ns}",
        f"  message_count: {total}",
        "  topics_with_message_count:",
    ]
    for topic, type_name, latched, count in topics:
        lines += [
            "    - topic_metadata:",
            f"        name: {topic}",
            f"        type: {type_name}",
            "        serialization_format: cdr",
            "        offered_qos_profiles:",
            *_profile_lines(latched, "          "),
            '        type_description_hash: ""',
            f"      message_count: {count}",
        ]
    lines += [
        '  compression_format: ""',
        '  compression_mode: ""',
        "  relative_file_paths:",
        f"    - {file_name}",
        "  files:",
        f"    - path: {file_name}",
        "      starting_time:",
        f"        nanoseconds_since_epoch: {start_ns}",
        "      duration:",
        f"        nanoseconds: {duration}",
        f"      message_count: {total}",
        "  custom_data: ~",
        f"  ros_distro: {ROS_DISTRO}",
    ]
    return "\n".join(lines) + "\n"


def bag_record(file_name: str, topics: list[tuple[str, str, bool, int]], start_ns: int, end_ns: int) -> dict[str, str]:
    """The ``rosbag2`` metadata record's fields (arguments as for :func:`bag_metadata_yaml`)."""
    return {"ROS_DISTRO": ROS_DISTRO, "serialized_metadata": bag_metadata_yaml(file_name, topics, start_ns, end_ns)}
