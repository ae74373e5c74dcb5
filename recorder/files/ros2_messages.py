"""ROS 2 message definitions (``ros2msg`` text) for the demonstration files.

Each MCAP schema record carries the full definition of its type followed by
the definitions it depends on, separated by ``=`` lines and ``MSG: pkg/Type``
headers, the way ROS 2 bag writers store them. Standard types are used where
ROS 2 has one; two project types carry what it lacks, defined by the message
files of the shipped ROS package ``ros_packages/klfd_msgs`` (their one
source: these schemas are those files' text):

- ``klfd_msgs/DemoEvent``: one teaching event (start, keyframe, segment_on,
  segment_off, end, discard, release, interrupted) with the demonstration
  type and index, the running keyframe and segment counts and the index of
  the joint-state sample it marks.
- ``klfd_msgs/BeanCounts``: beans (and grams) in the spoon and in the cup.

``TOPICS`` maps every topic of a demonstration file to its message type.
``LATCHED_TOPICS`` are written once and offered as latched
(``transient_local``); ``BLOCK_TOPICS`` are declared only in files of a
skill with a block.
"""

from __future__ import annotations

from ros_packages import message_definition

_SEPARATOR = "=" * 80

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_POINT = "float64 x\nfloat64 y\nfloat64 z\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_POSE = "Point position\nQuaternion orientation\n"
_WRENCH = "Vector3 force\nVector3 torque\n"
_TRANSFORM = "Vector3 translation\nQuaternion rotation\n"
_TRANSFORM_STAMPED = "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"

_DEPENDENCIES = {
    "builtin_interfaces/Time": _TIME,
    "std_msgs/Header": _HEADER,
    "geometry_msgs/Point": _POINT,
    "geometry_msgs/Vector3": _VECTOR3,
    "geometry_msgs/Quaternion": _QUATERNION,
    "geometry_msgs/Pose": _POSE,
    "geometry_msgs/Wrench": _WRENCH,
    "geometry_msgs/Transform": _TRANSFORM,
    "geometry_msgs/TransformStamped": _TRANSFORM_STAMPED,
}


def _definition(body: str, *dependencies: str) -> str:
    parts = [body]
    for name in dependencies:
        parts.append(f"{_SEPARATOR}\nMSG: {name}\n{_DEPENDENCIES[name]}")
    return "\n".join(parts)


DEFINITIONS: dict[str, str] = {
    "sensor_msgs/msg/JointState": _definition(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ),
    "geometry_msgs/msg/PoseStamped": _definition(
        "std_msgs/Header header\nPose pose\n",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ),
    "geometry_msgs/msg/PointStamped": _definition(
        "std_msgs/Header header\nPoint point\n",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Point",
    ),
    "geometry_msgs/msg/WrenchStamped": _definition(
        "std_msgs/Header header\nWrench wrench\n",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Wrench",
        "geometry_msgs/Vector3",
    ),
    "tf2_msgs/msg/TFMessage": _definition(
        "geometry_msgs/TransformStamped[] transforms\n",
        "geometry_msgs/TransformStamped",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3",
        "geometry_msgs/Quaternion",
    ),
    "std_msgs/msg/String": "string data\n",
    "rosgraph_msgs/msg/Clock": _definition("builtin_interfaces/Time clock\n", "builtin_interfaces/Time"),
    "klfd_msgs/msg/DemoEvent": _definition(
        message_definition("klfd_msgs/msg/DemoEvent"),
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ),
    "klfd_msgs/msg/BeanCounts": _definition(
        message_definition("klfd_msgs/msg/BeanCounts"),
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ),
}

TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tool_pose/base": "geometry_msgs/msg/PoseStamped",
    "/tool_pose/object": "geometry_msgs/msg/PoseStamped",
    "/hand_target": "geometry_msgs/msg/PoseStamped",
    "/teacher_wrench": "geometry_msgs/msg/WrenchStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
    "/events": "klfd_msgs/msg/DemoEvent",
    "/beans": "klfd_msgs/msg/BeanCounts",
    "/block_position": "geometry_msgs/msg/PointStamped",
    "/clock": "rosgraph_msgs/msg/Clock",
}

LATCHED_TOPICS = frozenset({"/tf_static", "/robot_description"})
"""Topics written once at the start and offered latched, as ROS publishes them."""
BLOCK_TOPICS = frozenset({"/block_position"})
"""Topics only a skill with a block (place) writes."""

OBJECT_FRAME = "object"
"""tf frame name of the goal object (bowl, cup or target area)."""
BLOCK_FRAME = "block"
"""tf frame name of the block (place skill), child of the world frame on ``/tf``."""
