"""CDR (little-endian, ROS 2) encoding with fixed layouts, one message or a
whole batch at once.

A general CDR encoder walks the message definition for every message, tens
of microseconds per message in Python: more than the recording budget (10 %
of one physics step). The messages recorded every step have a layout that
never changes within a demonstration, since their strings (frame ids, joint
names) and array lengths are fixed. So each message type is laid out once
into a :class:`FixedMessage`: a byte template plus the offset, struct code
and count of every variable field. One message is then a few
``struct.pack_into`` calls; a batch of ``n`` messages is a numpy structured
array filled column by column (``recorder.files.mcap_batch``).

Layout rules (OMG CDR as used by ROS 2): a 4-byte encapsulation header
``00 01 00 00`` (CDR little-endian), then the fields in order, each primitive
aligned to its own size counted from the end of that header; a string is a
uint32 length (including the terminating NUL) and the bytes; a sequence is a
uint32 count and its elements. ``tests/recorder/files/test_mcap_recording.py`` checks every
layout against the reference decoder of mcap-ros2-support.

Times are integer nanoseconds of simulated time; a header stamp is
``stamp = (sec, nanosec)``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

ENCAPSULATION = b"\x00\x01\x00\x00"


@dataclass(frozen=True)
class Field:
    """A variable field of a fixed layout: byte ``offset`` in the message,
    struct ``code`` of one element and ``count`` elements."""

    offset: int
    code: str
    count: int


class FixedMessage:
    """A CDR message whose layout is fixed: ``template`` bytes and the
    variable ``fields`` by name. ``"stamp"`` fields have code ``"iI"``."""

    def __init__(self, template: bytes, fields: dict[str, Field]) -> None:
        self.template = template
        self.fields = fields
        self._packers = {name: (f.offset, struct.Struct("<" + f.code * f.count)) for name, f in fields.items()}

    @property
    def size(self) -> int:
        return len(self.template)

    def encode(self, t_ns: int, **values) -> bytes:
        """One message; every field named ``stamp*`` gets ``t_ns``."""
        buffer = bytearray(self.template)
        stamp = split_time(t_ns)
        for name, (offset, packer) in self._packers.items():
            if name.startswith("stamp"):
                packer.pack_into(buffer, offset, *stamp)
            else:
                value = values[name]
                packer.pack_into(buffer, offset, *(value if isinstance(value, (list, tuple)) else list(value)))
        return bytes(buffer)


class _Layout:
    """Lays a message out field by field."""

    def __init__(self) -> None:
        self._data = bytearray(ENCAPSULATION)
        self.fields: dict[str, Field] = {}

    @property
    def offset(self) -> int:
        """Offset from the end of the encapsulation header (the alignment origin)."""
        return len(self._data) - 4

    def align(self, size: int) -> None:
        self._data.extend(b"\x00" * ((-self.offset) % size))

    def constant(self, code: str, value) -> None:
        self.align(struct.calcsize("<" + code))
        self._data.extend(struct.pack("<" + code, value))

    def string(self, text: str) -> None:
        raw = text.encode("utf-8") + b"\x00"
        self.constant("I", len(raw))
        self._data.extend(raw)

    def variable(self, name: str, code: str, count: int = 1) -> None:
        """Reserve ``count`` repetitions of ``code`` (aligned to its first primitive)."""
        self.align(struct.calcsize("<" + code[0]))
        self.fields[name] = Field(len(self._data), code, count)
        self._data.extend(b"\x00" * struct.calcsize("<" + code * count))

    def header(self, frame_id: str, name: str = "stamp") -> None:
        self.variable(name, "iI")
        self.string(frame_id)

    def build(self) -> FixedMessage:
        return FixedMessage(bytes(self._data), dict(self.fields))


def split_time(t_ns: int) -> tuple[int, int]:
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


# --------------------------------------------------------------- fixed layouts
def joint_state_layout(joint_names: Sequence[str], frame_id: str = "") -> FixedMessage:
    """``sensor_msgs/msg/JointState``: fields position, velocity, effort (n,)
    (rad, rad/s, N·m)."""
    layout = _Layout()
    layout.header(frame_id)
    layout.constant("I", len(joint_names))
    for name in joint_names:
        layout.string(name)
    for name in ("position", "velocity", "effort"):
        layout.constant("I", len(joint_names))
        layout.variable(name, "d", len(joint_names))
    return layout.build()


def _stamped_layout(frame_id: str, field: str, size: int) -> FixedMessage:
    """A header followed by one field of ``size`` float64 values."""
    layout = _Layout()
    layout.header(frame_id)
    layout.variable(field, "d", size)
    return layout.build()


def pose_stamped_layout(frame_id: str) -> FixedMessage:
    """``geometry_msgs/msg/PoseStamped``: field pose (7,) [px, py, pz, qx, qy, qz, qw]."""
    return _stamped_layout(frame_id, "pose", 7)


def point_stamped_layout(frame_id: str) -> FixedMessage:
    """``geometry_msgs/msg/PointStamped``: field point (3,) [x, y, z] (m)."""
    return _stamped_layout(frame_id, "point", 3)


def wrench_stamped_layout(frame_id: str) -> FixedMessage:
    """``geometry_msgs/msg/WrenchStamped``: field wrench (6,) [fx, fy, fz, tx, ty, tz] (N, N·m)."""
    return _stamped_layout(frame_id, "wrench", 6)


def bean_counts_layout(frame_id: str = "") -> FixedMessage:
    """``klfd_msgs/msg/BeanCounts``: fields counts (2,) uint32 [spoon, cup],
    grams (2,) [spoon, cup]."""
    layout = _Layout()
    layout.header(frame_id)
    layout.variable("counts", "I", 2)
    layout.variable("grams", "d", 2)
    return layout.build()


def clock_layout() -> FixedMessage:
    """``rosgraph_msgs/msg/Clock``: only its time (field ``stamp``)."""
    layout = _Layout()
    layout.variable("stamp", "iI")
    return layout.build()


def tf_message_layout(frames: Sequence[tuple[str, str]]) -> FixedMessage:
    """``tf2_msgs/msg/TFMessage`` for fixed (child, parent) frames: fields
    ``stamp<i>`` and ``transform<i>`` (7,) [x, y, z, qx, qy, qz, qw] per frame."""
    layout = _Layout()
    layout.constant("I", len(frames))
    for i, (child, parent) in enumerate(frames):
        layout.header(parent, name=f"stamp{i}")
        layout.string(child)
        layout.variable(f"transform{i}", "d", 7)
    return layout.build()


# ------------------------------------------------------- occasional messages
def encode_string(text: str) -> bytes:
    """``std_msgs/msg/String``."""
    layout = _Layout()
    layout.string(text)
    return layout.build().template


def encode_demo_event(
    t_ns: int,
    event: str,
    demo_type: str,
    demo_index: int,
    keyframe_count: int,
    segment_count: int,
    sample_index: int,
    detail: str = "",
) -> bytes:
    """``klfd_msgs/msg/DemoEvent`` (a few per demonstration)."""
    layout = _Layout()
    sec, nanosec = split_time(t_ns)
    layout.constant("i", sec)
    layout.constant("I", nanosec)
    layout.string("")
    layout.string(event)
    layout.string(demo_type)
    layout.constant("I", demo_index)
    layout.constant("I", keyframe_count)
    layout.constant("I", segment_count)
    layout.constant("q", sample_index)
    layout.string(detail)
    return layout.build().template
