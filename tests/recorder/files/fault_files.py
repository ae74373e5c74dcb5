"""Real sessions and damaged copies of their files, for the fault and fuzz
tests of the recorder's files (issue 23).

- :func:`record_session`: a small real session (place skill, no beans)
  recorded by the daemon itself, a few 0.1 s trajectory demonstrations;
- :func:`rewrite_mcap`: a file rewritten record by record with the ``mcap``
  library's own writer (valid CRCs), with records changed on the way: a
  consistent file that holds wrong content, as a writer bug or a person
  would make it, so the reader's checks beyond the CRCs are tried;
- :func:`flip_bit`, :func:`reading`: damage and the outcome of reading.
"""

from __future__ import annotations

import struct
from pathlib import Path

from mcap.records import Attachment, Channel, DataEnd, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.protocol import Request
from recorder.files.cdr_reader import stamped_offset
from recorder.world.world import WorldConfig

PLACE = WorldConfig(skill="place", goal_xy=(0.62, -0.05), n_beans=0, settle_time=0.0)
SESSION = {"skill": "place", "evaluation_goal": [0.6, 0.0]}


def handle(daemon: TeachingDaemon, cmd: str, **args) -> dict:
    reply = daemon.handle(Request(cmd, args))
    assert "\n" not in reply.get("error", ""), reply
    return reply


def record_demo(daemon: TeachingDaemon, seconds: float = 0.1, dz: float = 0.02) -> dict:
    """One complete trajectory demonstration: start, a short hand motion, end."""
    assert handle(daemon, "start", type="trajectory", facts={})["ok"]
    pose = handle(daemon, "status")["tool_pose_base"]
    reply = handle(daemon, "hand", waypoints=[[seconds, pose[0], pose[1], pose[2] + dz, *pose[3:]]], frame="base",
                   interpolation="linear", duration=seconds)
    assert reply["ok"], reply
    reply = handle(daemon, "end")
    assert reply["ok"], reply
    return reply


def open_daemon(directory: Path, session: dict | None = None, **options) -> TeachingDaemon:
    return TeachingDaemon(directory, PLACE, session=dict(session or SESSION), pace="fast", **options)


def record_session(directory: Path, demos: int = 3, session: dict | None = None) -> Path:
    """A real session of ``demos`` complete trajectory demonstrations."""
    daemon = open_daemon(directory, session)
    try:
        for k in range(demos):
            record_demo(daemon, dz=0.01 * (k + 1))
    finally:
        daemon.close("test finished")
    return directory


def rewrite_mcap(source: Path, target: Path, change=None) -> None:
    """Copy ``source`` to ``target`` record by record with the ``mcap`` writer;
    ``change(record)`` returns the record to write (or None to drop it).
    Schema and channel ids are those of ``source``'s records as changed."""
    change = change or (lambda record: record)
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with open(source, "rb") as stream, open(target, "wb") as out:
        writer = None
        for record in StreamReader(stream, validate_crcs=True).records:
            if isinstance(record, Header):
                writer = Writer(out, compression=CompressionType.ZSTD, enable_data_crcs=True)
                writer.start(profile=record.profile, library=record.library)
                continue
            if isinstance(record, DataEnd):  # the summary after it repeats schemas and channels
                break
            record = change(record)
            if record is None:
                continue
            if isinstance(record, Schema):
                schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                              schemas.get(record.schema_id, 0), record.metadata)
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(channels[record.channel_id], record.log_time, record.data, record.publish_time,
                                   record.sequence)
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                      record.data)
        writer.finish()


def channel_ids(path: Path) -> dict[str, int]:
    """{topic: channel id} of an MCAP file."""
    with open(path, "rb") as stream:
        return {r.topic: r.id for r in StreamReader(stream).records if isinstance(r, Channel)}


def with_pose_value(source: Path, target: Path, value: float, sample: int = 5) -> None:
    """``source`` with the tool's x on ``/tool_pose/object`` at ``sample`` set to ``value``."""
    pose_channel = channel_ids(source)["/tool_pose/object"]
    seen = [0]

    def change(record):
        if isinstance(record, Message) and record.channel_id == pose_channel:
            if seen[0] == sample:
                data = bytearray(record.data)
                struct.pack_into("<d", data, stamped_offset(record.data), value)
                record = Message(channel_id=record.channel_id, sequence=record.sequence, log_time=record.log_time,
                                 publish_time=record.publish_time, data=bytes(data))
            seen[0] += 1
        return record

    rewrite_mcap(source, target, change)


def with_facts(source: Path, target: Path, **facts: str) -> None:
    """``source`` with fields of its ``klfd.demo`` metadata replaced."""
    def change(record):
        if isinstance(record, Metadata) and record.name == "klfd.demo":
            record = Metadata(name=record.name, metadata={**record.metadata, **facts})
        return record

    rewrite_mcap(source, target, change)


def flip_bit(data: bytes, bit: int) -> bytes:
    out = bytearray(data)
    out[bit // 8] ^= 1 << (bit % 8)
    return bytes(out)
