"""Recover a demonstration file left behind by a crash (``NNN.mcap.part``).

A writer killed mid-demonstration leaves a file without summary or footer;
seeking readers refuse it. Recovery is a streaming rewrite
(``docs/rerun-mcap.md``): read records front to back with
``mcap.stream_reader.StreamReader``, copy schemas, channels, messages,
metadata and attachments into a new file, and stop at the first incomplete
or corrupt record. Everything flushed before the crash (at most
``RecordingConfig.flush_period`` seconds of simulated time before it, and
every event) survives.

The rewrite goes to ``NNN.mcap.recovering``, is fsynced, checked with the
seeking reader, and renamed to ``NNN.mcap``; then the ``.part`` is deleted
(its remaining bytes are the torn record). A metadata record
``klfd.recovery`` says what happened; the ``rosbag2`` record a clean close
writes (``recorder.files.rosbag2_metadata``) is added for what was kept when
the ``.part`` has none. Existing ``NNN.mcap`` files are never touched.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from recorder.files import rosbag2_metadata
from recorder.files.record_names import RECOVERY_METADATA  # noqa: F401 - re-exported
from recorder.files.ros2_messages import LATCHED_TOPICS


@dataclass(frozen=True)
class RecoveryResult:
    """What a recovery kept: ``messages`` in total, ``last_time`` (simulated
    seconds of the last message, or None), ``events`` (names on /events, in
    order), ``topic_counts`` (messages per topic) and ``stopped_at`` (why reading stopped: "end of file" or the
    error)."""

    path: Path
    messages: int
    topic_counts: dict
    last_time: float | None
    events: tuple[str, ...]
    stopped_at: str


def _read_complete_records(part: Path):
    """Yield records of ``part`` until the first one that is torn; the last
    item yielded is a string saying why reading stopped."""
    with open(part, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                yield record
            yield "end of file"
        except Exception as error:  # noqa: BLE001 - any torn or corrupt record ends the file
            yield f"{type(error).__name__}: {error}".strip()


def recover_partial(part: Path, final: Path) -> RecoveryResult:
    """Rewrite the readable prefix of ``part`` into ``final``; delete ``part``.

    Raises FileExistsError if ``final`` exists (a finished recording is
    never replaced).
    """
    part, final = Path(part), Path(final)
    if final.exists():
        raise FileExistsError(f"{final}: exists; refusing to replace a finished recording with {part.name}")
    temporary = final.with_name(final.name + ".recovering")
    decoders = DecoderFactory()
    schemas: dict[int, Schema] = {}
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    channel_topics: dict[int, str] = {}
    topic_counts: dict[str, int] = {}
    event_decoder = None
    event_channel = None
    channel_types: dict[str, str] = {}
    metadata_names: set[str] = set()
    messages = 0
    first_ns = None
    last_ns = None
    events: list[str] = []
    stopped = "end of file"
    with open(temporary, "wb") as stream:
        writer = None
        for record in _read_complete_records(part):
            if isinstance(record, str):
                stopped = record
                break
            if isinstance(record, Header):
                writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
                writer.start(profile=record.profile, library=f"{record.library} (recovered)")
            elif writer is None or isinstance(record, Footer):
                break
            elif isinstance(record, Schema):
                schemas[record.id] = record
                schema_map[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channel_map[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_map.get(record.schema_id, 0), record.metadata
                )
                channel_topics[record.id] = record.topic
                channel_types[record.topic] = schemas[record.schema_id].name if record.schema_id in schemas else ""
                if record.topic == "/events" and record.schema_id in schemas:
                    event_channel = record.id
                    event_decoder = decoders.decoder_for(record.message_encoding, schemas[record.schema_id])
            elif isinstance(record, Message) and record.channel_id in channel_map:
                writer.add_message(
                    channel_map[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                )
                messages += 1
                topic = channel_topics[record.channel_id]
                topic_counts[topic] = topic_counts.get(topic, 0) + 1
                last_ns = record.log_time if last_ns is None else max(last_ns, record.log_time)
                first_ns = record.log_time if first_ns is None else min(first_ns, record.log_time)
                if record.channel_id == event_channel and event_decoder is not None:
                    events.append(str(event_decoder(record.data).event))
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                metadata_names.add(record.name)
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)
        if writer is None:
            writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
            writer.start(profile="ros2", library="klfd-recorder (recovered)")
        if rosbag2_metadata.RECORD_NAME not in metadata_names and channel_types:
            topics = [(topic, kind, topic in LATCHED_TOPICS, topic_counts.get(topic, 0))
                      for topic, kind in channel_types.items()]
            writer.add_metadata(rosbag2_metadata.RECORD_NAME,
                                rosbag2_metadata.bag_record(final.name, topics, first_ns or 0, last_ns or 0))
        writer.add_metadata(
            RECOVERY_METADATA,
            {"source": part.name, "messages": str(messages), "stopped_at": stopped[:500],
             "last_time_ns": "" if last_ns is None else str(last_ns)},
        )
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    with open(temporary, "rb") as check:
        make_reader(check).get_summary()
    os.rename(temporary, final)
    part.unlink()
    return RecoveryResult(final, messages, topic_counts, None if last_ns is None else last_ns * 1e-9, tuple(events),
                          stopped)
