"""A small MCAP writer that writes messages in batches, built with numpy.

``mcap.writer.Writer`` costs about 3.5 µs per message in Python; at four to
five messages per 40 µs physics step that alone would exceed the recording
budget. Here the messages of many steps are encoded at once: a
:class:`RecordGroup` lays out, for one row (one step), the complete MCAP
Message records of several channels (record header, sequence, times, CDR
payload from ``recorder.files.cdr``) as one numpy structured dtype, so a batch of
``n`` steps is ``n`` rows filled column by column, and its bytes go into one
chunk with its message indexes (also built with numpy).

File layout (MCAP spec, profile "ros2"): magic, Header, Schema and Channel
records in the data section (outside chunks, so a streaming reader of a
truncated file sees them first), Metadata and Attachment records, then one
Chunk (+ MessageIndex records) per flush; on :meth:`McapFile.finish` the
DataEnd (with the CRC-32 of the whole data section, which readers check,
``recorder.files.mcap_bulk_reader``), a summary (schemas, channels, statistics, chunk / attachment /
metadata indexes, summary offsets), the Footer and the closing magic.
Within a chunk each channel's messages are in time order; channels are
written one block after another (the message indexes give time order
across channels).
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from recorder.files.cdr import FixedMessage

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_HEADER = 31  # opcode 1, length 8, channel 2, sequence 4, log time 8, publish time 8


ZSTD_LEVEL = -3
"""zstd's fast mode: on a demonstration's chunks 2.5× less CPU than level 1
for files 8 % larger (2.6 MB of records: 3.3 ms and 910 kB against 8.4 ms
and 839 kB; compression was the largest part of the recording's cost,
``benchmarks/bench_recording.py``). Readers need nothing new: the level is
not part of the format."""


def _compressor(compression: str):
    """A function bytes -> bytes for the chunk compression ("zstd" at
    ``ZSTD_LEVEL``, "lz4" or "none"); the zstd context is made once per file
    (making one costs about as much as compressing a chunk)."""
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    return bytes


class RecordGroup:
    """Message records of several channels laid side by side, one row per step.

    ``members``: list of (channel id, FixedMessage). Row layout: member 0's
    full record, then member 1's, ... Field names in :meth:`encode`'s
    ``values`` are ``(member index, field name)``.
    """

    def __init__(self, members: list[tuple[int, FixedMessage]]) -> None:
        names, formats, offsets = [], [], []
        template = bytearray()
        self.bases = []
        for i, (channel, message) in enumerate(members):
            base = len(template)
            self.bases.append(base)
            template += struct.pack("<BQHIQQ", Opcode.MESSAGE, _MESSAGE_HEADER - 9 + message.size, channel, 0, 0, 0)
            template += message.template
            for name, code, at in (("seq", "<u4", 11), ("log", "<u8", 15), ("pub", "<u8", 23)):
                names.append(f"{i}.{name}")
                formats.append(code)
                offsets.append(base + at)
            for name, f in message.fields.items():
                at = base + _MESSAGE_HEADER + f.offset
                if f.code == "iI":
                    names += [f"{i}.{name}.sec", f"{i}.{name}.nsec"]
                    formats += ["<i4", "<u4"]
                    offsets += [at, at + 4]
                else:
                    names.append(f"{i}.{name}")
                    formats.append((f"<{ {'d': 'f8', 'I': 'u4'}[f.code] }", (f.count,)))
                    offsets.append(at)
        self.channels = [channel for channel, _ in members]
        self.messages = [message for _, message in members]
        self.row_size = len(template)
        self.template = np.frombuffer(bytes(template), dtype=np.uint8)
        self.dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": self.row_size})
        self._field_names()

    def encode(self, t_ns: np.ndarray, sequences: list[int], values: dict) -> np.ndarray:
        """Rows for times ``t_ns`` (n,) int64; member ``i``'s sequence numbers
        start at ``sequences[i]``; ``values[(i, field)]`` is an (n, count) array.
        Returns the structured array (its bytes are the records)."""
        n = len(t_ns)
        raw = np.empty((n, self.row_size), dtype=np.uint8)
        raw[:] = self.template
        rows = raw.reshape(-1).view(self.dtype)
        sec, nsec = np.divmod(t_ns, 1_000_000_000)
        steps = np.arange(n, dtype=np.uint32)
        for name, i in self._sequence_fields:
            rows[name] = steps + np.uint32(sequences[i])
        for name in self._time_fields:
            rows[name] = t_ns
        for sec_name, nsec_name in self._stamp_fields:
            rows[sec_name] = sec
            rows[nsec_name] = nsec
        for name, key in self._value_fields:
            rows[name] = values[key]
        return rows

    def _field_names(self) -> None:
        """Names in the row dtype of every field :meth:`encode` fills, by kind."""
        self._sequence_fields, self._time_fields, self._stamp_fields, self._value_fields = [], [], [], []
        for i, message in enumerate(self.messages):
            self._sequence_fields.append((f"{i}.seq", i))
            self._time_fields += [f"{i}.log", f"{i}.pub"]
            for name, f in message.fields.items():
                if f.code == "iI":
                    self._stamp_fields.append((f"{i}.{name}.sec", f"{i}.{name}.nsec"))
                else:
                    self._value_fields.append((f"{i}.{name}", (i, name)))


class McapFile:
    """Writes an MCAP file to a binary ``stream`` (see the module docstring)."""

    def __init__(self, stream, profile: str = "ros2", library: str = "", compression: str = "zstd") -> None:
        self._stream = stream
        self.compression = compression
        self._compress = _compressor(compression)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._start_time: int | None = None
        self._end_time = 0
        self._attachments = 0
        self._metadata = 0
        self._pending: list[tuple[bytes, dict[int, list]]] = []  # (record bytes, {channel: [(t, offset)]})
        self._pending_size = 0
        self._chunk_start: int | None = None
        self._chunk_end = 0
        self._data_crc = 0  # CRC-32 of every byte of the data section so far (the DataEnd record's)
        self._write_data(MAGIC)
        self._write_record(Header(profile=profile, library=library))

    def tell(self) -> int:
        return self._stream.tell()

    def _write_data(self, data: bytes) -> None:
        """Write bytes of the data section, adding them to its CRC (about 1 ms per MB)."""
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._stream.write(data)

    def _write_record(self, record) -> tuple[int, int]:
        """Write one record; returns (length in bytes, file offset)."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        offset = self._stream.tell()
        self._write_data(data)
        return len(data), offset

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write_record(schema)
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._write_record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        length, offset = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._metadata += 1

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        attachment = Attachment(create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data)
        length, offset = self._write_record(attachment)
        self._attachment_indexes.append(AttachmentIndex(
            offset=offset, length=length, create_time=create_time, log_time=log_time, data_size=len(data),
            name=name, media_type=media_type))
        self._attachments += 1

    # ----------------------------------------------------------- messages
    def add_rows(self, group: RecordGroup, rows: np.ndarray) -> None:
        """Queue encoded rows of a group for the next chunk."""
        n = len(rows)
        if n == 0:
            return
        times = rows["0.log"].astype(np.uint64)  # every member of a row has the row's time
        starts = np.arange(n, dtype=np.uint64) * np.uint64(group.row_size)
        index = {}
        for channel, base in zip(group.channels, group.bases):
            index[channel] = (times, starts + np.uint64(base))
            self._counts[channel] += n
        self._queue(rows.tobytes(), index, int(times.min()), int(times.max()))

    def add_message(self, channel: int, t_ns: int, data: bytes, sequence: int) -> None:
        """Queue one message for the next chunk."""
        record = struct.pack("<BQHIQQ", Opcode.MESSAGE, _MESSAGE_HEADER - 9 + len(data), channel, sequence, t_ns,
                             t_ns) + data
        self._counts[channel] += 1
        index = {channel: (np.array([t_ns], dtype=np.uint64), np.zeros(1, dtype=np.uint64))}
        self._queue(record, index, t_ns, t_ns)

    def _queue(self, data: bytes, index: dict, start: int, end: int) -> None:
        self._pending.append((data, index, self._pending_size))
        self._pending_size += len(data)
        self._start_time = start if self._start_time is None else min(self._start_time, start)
        self._end_time = max(self._end_time, end)
        self._chunk_start = start if self._chunk_start is None else min(self._chunk_start, start)
        self._chunk_end = max(self._chunk_end, end)

    @property
    def time_range(self) -> tuple[int, int]:
        """(first, last) message log time queued or written so far (ns); (0, 0) before any."""
        return (self._start_time or 0, self._end_time)

    @property
    def pending_bytes(self) -> int:
        return self._pending_size

    def write_chunk(self) -> None:
        """Write everything queued as one chunk with its message indexes."""
        if not self._pending:
            return
        data = b"".join(part for part, _, _ in self._pending)
        per_channel: dict[int, list] = defaultdict(list)
        for _, index, base in self._pending:
            for channel, entry in index.items():
                per_channel[channel].append((entry, base))
        compressed = self._compress(data)
        compression = "" if self.compression == "none" else self.compression
        name = compression.encode()
        # the Chunk record (mcap.records.Chunk's layout), written without copying the compressed bytes again
        header = (struct.pack("<BQQQQI", Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed),
                              self._chunk_start, self._chunk_end, len(data), zlib.crc32(data))
                  + struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed)))
        chunk_offset = self._stream.tell()
        self._write_data(header)
        self._write_data(compressed)
        chunk_length = len(header) + len(compressed)
        index_start = self._stream.tell()
        index_offsets = {}
        blocks = []
        position = index_start
        for channel in sorted(per_channel):
            parts = per_channel[channel]
            pairs = np.empty((sum(len(times) for (times, _), _ in parts), 2), dtype="<u8")
            k = 0
            for (times, offsets), base in parts:  # queued in time order, each part in time order
                pairs[k:k + len(times), 0] = times
                pairs[k:k + len(times), 1] = offsets
                pairs[k:k + len(times), 1] += np.uint64(base)
                k += len(times)
            if len(parts) > 1 and np.any(pairs[1:, 0] < pairs[:-1, 0]):
                pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
            block = (struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + pairs.nbytes, channel, pairs.nbytes)
                     + pairs.tobytes())
            index_offsets[channel] = position
            position += len(block)
            blocks.append(block)
        self._write_data(b"".join(blocks))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end, chunk_start_offset=chunk_offset,
            chunk_length=chunk_length, message_index_offsets=index_offsets,
            message_index_length=position - index_start, compression=compression,
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._pending.clear()
        self._pending_size = 0
        self._chunk_start, self._chunk_end = None, 0

    def flush(self) -> None:
        """Write the queued chunk and hand the bytes to the operating system."""
        self.write_chunk()
        self._stream.flush()

    # -------------------------------------------------------------- finish
    def finish(self) -> None:
        """Write the summary and footer (the stream stays open)."""
        self.write_chunk()
        self._write_record(DataEnd(data_section_crc=self._data_crc))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets = []

        def group(opcode, records):
            start = builder.count
            for record in records:
                record.write(builder)
            if builder.count > start:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                             group_length=builder.count - start))

        statistics = Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=self._attachments, metadata_count=self._metadata,
            chunk_count=len(self._chunk_indexes), message_start_time=self._start_time or 0,
            message_end_time=self._end_time, channel_message_counts=dict(self._counts))
        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), crc)
        self._stream.write(summary)
        self._write_record(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                  summary_crc=crc))
        self._stream.write(MAGIC)
        self._stream.flush()
