"""Fast CDR (little-endian, ROS 2) encoding for the messages recorded every step.

A general CDR encoder walks the message definition for every message; that
costs tens of microseconds per message in Python, which is more than the
recording budget (10 % of one physics step). The messages recorded every step
have a layout that never changes within a demonstration: the strings (frame
ids, joint names) and array lengths are fixed. So each encoder lays the
message out once into a byte template and, per message, only packs the
numbers into their known offsets (``struct.pack_into``), about 1-2 µs.

Layout rules (OMG CDR as used by ROS 2): a 4-byte encapsulation header
``00 01 00 00`` (CDR little-endian), then fields in order, each primitive
aligned to its own size counted from the end of the header; a string is a
uint32 length (including the terminating NUL) and the bytes; a sequence is a
uint32 count and its elements. ``tests/test_mcap_recording.py`` checks every
encoder against the reference decoder of mcap-ros2-support.

Times are nanoseconds of simulated time; ``stamp`` = (sec, nanosec).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"
_STAMP = struct.Struct("<iI")


class _Layout:
    """Builds a byte template and records where the variable numbers go."""

    def __init__(self) -> None:
        self._data = bytearray(ENCAPSULATION)

    @property
    def offset(self) -> int:
        """Offset from the end of the encapsulation header (alignment origin)."""
        return len(self._data) - 4

    def align(self, size: int) -> None:
        self._data.extend(b"\x00" * ((-self.offset) % size))

    def constant(self, code: str, value) -> None:
        size = struct.calcsize("<" + code)
        self.align(size)
        self._data.extend(struct.pack("<" + code, value))

    def string(self, text: str) -> None:
        raw = text.encode("utf-8") + b"\x00"
        self.constant("I", len(raw))
        self._data.extend(raw)

    def slot(self, code: str, count: int = 1) -> tuple[int, struct.Struct]:
        """Reserve ``count`` repetitions of ``code`` (one primitive size);
        returns (byte offset, Struct)."""
        self.align(struct.calcsize("<" + code[0]))
        where = len(self._data)
        packer = struct.Struct("<" + code * count)
        self._data.extend(b"\x00" * packer.size)
        return where, packer

    def header(self, frame_id: str) -> int:
        where, _ = self.slot("iI")
        self.string(frame_id)
        return where

    def template(self) -> bytes:
        return bytes(self._data)


def _split_time(t_ns: int) -> tuple[int, int]:
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


class JointStateEncoder:
    """``sensor_msgs/msg/JointState`` with fixed joint names.

    ``encode(t_ns, position (n,), velocity (n,), effort (n,))``: radians,
    rad/s and N·m.
    """

    def __init__(self, joint_names: Sequence[str], frame_id: str = "") -> None:
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        layout.constant("I", len(joint_names))
        for name in joint_names:
            layout.string(name)
        n = len(joint_names)
        blocks = []
        for _ in range(3):
            layout.constant("I", n)
            blocks.append(layout.slot("d", n))
        (self._p, self._packer), (self._v, _), (self._e, _) = blocks
        self._template = layout.template()

    def encode(self, t_ns: int, position, velocity, effort) -> bytes:
        buffer = bytearray(self._template)
        _STAMP.pack_into(buffer, self._stamp, *_split_time(t_ns))
        self._packer.pack_into(buffer, self._p, *position)
        self._packer.pack_into(buffer, self._v, *velocity)
        self._packer.pack_into(buffer, self._e, *effort)
        return bytes(buffer)


class PoseStampedEncoder:
    """``geometry_msgs/msg/PoseStamped``; ``encode(t_ns, pose (7,) [px, py, pz, qx, qy, qz, qw])``
    (metres, unit quaternion x-y-z-w)."""

    def __init__(self, frame_id: str) -> None:
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        self._pose, self._packer = layout.slot("d", 7)
        self._template = layout.template()

    def encode(self, t_ns: int, pose) -> bytes:
        buffer = bytearray(self._template)
        _STAMP.pack_into(buffer, self._stamp, *_split_time(t_ns))
        self._packer.pack_into(buffer, self._pose, *pose)
        return bytes(buffer)


class WrenchStampedEncoder:
    """``geometry_msgs/msg/WrenchStamped``; ``encode(t_ns, wrench (6,) [fx, fy, fz, tx, ty, tz])``
    (N and N·m)."""

    def __init__(self, frame_id: str) -> None:
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        self._wrench, self._packer = layout.slot("d", 6)
        self._template = layout.template()

    def encode(self, t_ns: int, wrench) -> bytes:
        buffer = bytearray(self._template)
        _STAMP.pack_into(buffer, self._stamp, *_split_time(t_ns))
        self._packer.pack_into(buffer, self._wrench, *wrench)
        return bytes(buffer)


class TFMessageEncoder:
    """``tf2_msgs/msg/TFMessage`` for a fixed list of (child, parent) frames.

    ``encode(t_ns, transforms)`` with ``transforms`` a sequence, in the order
    of ``frames``, of (position (3,), quaternion xyzw (4,)).
    """

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        layout = _Layout()
        layout.constant("I", len(frames))
        self._slots = []
        packer = None
        for child, parent in frames:
            stamp = layout.header(parent)
            layout.string(child)
            where, packer = layout.slot("d", 7)
            self._slots.append((stamp, where))
        self._packer = packer
        self._template = layout.template()
        self.frames = list(frames)

    def encode(self, t_ns: int, transforms) -> bytes:
        buffer = bytearray(self._template)
        stamp = _split_time(t_ns)
        for (stamp_at, pose_at), (position, quaternion) in zip(self._slots, transforms):
            _STAMP.pack_into(buffer, stamp_at, *stamp)
            self._packer.pack_into(buffer, pose_at, *position, *quaternion)
        return bytes(buffer)


class BeanCountsEncoder:
    """``klfd_msgs/msg/BeanCounts``; ``encode(t_ns, in_spoon, in_cup, grams_spoon, grams_cup)``."""

    def __init__(self, frame_id: str = "") -> None:
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        self._counts, self._count_packer = layout.slot("I", 2)
        self._grams, self._gram_packer = layout.slot("d", 2)
        self._template = layout.template()

    def encode(self, t_ns: int, in_spoon: int, in_cup: int, grams_spoon: float, grams_cup: float) -> bytes:
        buffer = bytearray(self._template)
        _STAMP.pack_into(buffer, self._stamp, *_split_time(t_ns))
        self._count_packer.pack_into(buffer, self._counts, int(in_spoon), int(in_cup))
        self._gram_packer.pack_into(buffer, self._grams, float(grams_spoon), float(grams_cup))
        return bytes(buffer)


def encode_string(text: str) -> bytes:
    """``std_msgs/msg/String``."""
    layout = _Layout()
    layout.string(text)
    return layout.template()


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
    """``klfd_msgs/msg/DemoEvent`` (written a few times per demonstration)."""
    layout = _Layout()
    sec, nanosec = _split_time(t_ns)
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
    return layout.template()
