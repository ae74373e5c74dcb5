"""Reading CDR (little-endian, ROS 2) payloads of the demonstration files:
where the numbers of a fixed-layout message lie, and the few variable ones
decoded whole.

The layout rules are ``recorder.files.cdr``'s (4-byte encapsulation header, each
primitive aligned to its size counted from the end of that header, strings
as uint32 length with NUL, sequences as uint32 count). The offset finders
walk one payload of a channel and return byte offsets valid for every
payload of that channel, since a channel's layout is fixed within a file
(``recorder.files.mcap_bulk_reader`` then reads the columns of all payloads at
once).
"""

from __future__ import annotations

import struct

_ENCAPSULATION = 4


class CdrCursor:
    """Walks a CDR payload; ``at`` is the byte offset in the payload."""

    def __init__(self, payload: bytes) -> None:
        if len(payload) < _ENCAPSULATION or payload[1] != 1:
            raise ValueError("not a little-endian CDR payload")
        self.data = payload
        self.at = _ENCAPSULATION

    def align(self, size: int) -> None:
        self.at += (-(self.at - _ENCAPSULATION)) % size

    def read(self, code: str):
        s = struct.Struct("<" + code)
        self.align(s.size if len(code) == 1 else struct.calcsize("<" + code[0]))
        value = s.unpack_from(self.data, self.at)
        self.at += s.size
        return value[0] if len(value) == 1 else value

    def string(self) -> str:
        n = self.read("I")
        text = self.data[self.at:self.at + n - 1].decode("utf-8")
        self.at += n
        return text

    def header(self) -> tuple[int, int, str]:
        """(sec, nanosec, frame_id) of a std_msgs/Header."""
        sec, nanosec = self.read("i"), self.read("I")
        return sec, nanosec, self.string()

    def skip(self, code: str, count: int) -> int:
        """Offset of ``count`` values of ``code`` here (aligned); moves past them."""
        size = struct.calcsize("<" + code)
        self.align(size)
        offset = self.at
        self.at += size * count
        return offset


def joint_state_offsets(payload: bytes) -> tuple[int, dict[str, int]]:
    """``sensor_msgs/msg/JointState``: (joint count n, {"position",
    "velocity", "effort": byte offset of its n float64}); names are skipped."""
    cursor = CdrCursor(payload)
    cursor.header()
    n = cursor.read("I")
    for _ in range(n):
        cursor.string()
    offsets = {}
    for name in ("position", "velocity", "effort"):
        count = cursor.read("I")
        if count != n:
            raise ValueError(f"JointState {name} has {count} values for {n} joints")
        offsets[name] = cursor.skip("d", count)
    return n, offsets


def stamped_offset(payload: bytes) -> int:
    """Offset of the float64 body after the header of a ``*Stamped`` message
    (PoseStamped: 7 values, WrenchStamped: 6, PointStamped: 3)."""
    cursor = CdrCursor(payload)
    cursor.header()
    return cursor.skip("d", 1)


def bean_counts_offsets(payload: bytes) -> tuple[int, int]:
    """``klfd_msgs/msg/BeanCounts``: offsets of (beans_in_spoon, beans_in_cup)
    uint32 and of (grams_in_spoon, grams_in_cup) float64."""
    cursor = CdrCursor(payload)
    cursor.header()
    counts = cursor.skip("I", 2)
    return counts, cursor.skip("d", 2)


def decode_demo_event(payload: bytes) -> dict:
    """``klfd_msgs/msg/DemoEvent`` as a dict of its fields (header stamp left out)."""
    cursor = CdrCursor(payload)
    cursor.header()
    return {"event": cursor.string(), "demo_type": cursor.string(), "demo_index": cursor.read("I"),
            "keyframe_count": cursor.read("I"), "segment_count": cursor.read("I"),
            "sample_index": cursor.read("q"), "detail": cursor.string()}
