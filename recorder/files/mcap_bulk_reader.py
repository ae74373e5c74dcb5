"""Read the messages of chosen MCAP channels in bulk, with numpy.

``mcap``'s reader with the ROS 2 decoder costs tens of microseconds per
message in Python; a six-demonstration session has about 100 000 messages.
A demonstration file's recorded channels have one byte layout per channel
(their strings and array lengths never change within a file, see
``recorder.files.cdr``), so their payloads can be cut out of the decompressed
chunks as one ``(n, size)`` byte array per channel and their numbers read as
columns of it.

:func:`read_mcap` reads the whole file once: Channel, Metadata and Attachment records, every
Chunk, and the Channel records of the summary (writers such as ``mcap``'s
put a channel's first definition inside a chunk); the MessageIndex records after a chunk give each
channel's message offsets inside it (both this project's writer and the
``mcap`` library's write them; a chunk without them is scanned record by
record). Only chunks that hold a wanted channel are decompressed (zstd,
lz4 or none). Messages outside chunks are read too.

Damage is refused, never decoded (:class:`McapFormatError`): the CRCs the
file carries are checked (every decompressed chunk's, the data section's
in the DataEnd record, the summary's in the Footer; a CRC of 0 means the
writer computed none), and every message index entry must point at a
Message record of its channel and log time. A flipped bit anywhere in a
file written by this project's writer (which fills all three CRCs) is
found: before the checks 14 of 60 single-bit flips changed the decoded
data silently. Record layout: the MCAP
specification (https://mcap.dev/spec), opcodes in ``mcap.opcode``.

:class:`ChannelMessages` holds one channel's messages in log-time order:
``log_time`` (n,) int64 ns and, when every payload has the same size,
``payloads`` (n, size) uint8; :meth:`ChannelMessages.float64` reads ``count``
float64 values at a byte offset of every payload as an (n, count) array.
Where payload sizes differ, ``payload_list`` gives them one by one.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
_SCHEMA = 3
_CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _ATTACHMENT, _METADATA, _DATA_END, _FOOTER = 4, 5, 6, 7, 9, 12, 15, 2
_MESSAGE_HEAD = 1 + 8 + 2 + 4 + 8 + 8
"""Bytes of a Message record before its payload: opcode, length, channel,
sequence, log time, publish time."""
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_U16 = struct.Struct("<H")


class McapFormatError(ValueError):
    """The bytes are not a complete, well-formed MCAP file."""


@dataclass
class ChannelMessages:
    """One channel's messages in log-time order (see the module docstring)."""

    topic: str
    log_time: np.ndarray
    payloads: np.ndarray | None
    payload_list: list[bytes]

    def __len__(self) -> int:
        return len(self.log_time)

    @property
    def fixed(self) -> bool:
        """Every payload has the same size (``payloads`` is set)."""
        return self.payloads is not None

    def first(self) -> bytes:
        """The first payload (raises IndexError when there is none)."""
        if self.payloads is not None:
            return self.payloads[0].tobytes()
        return self.payload_list[0]

    def column(self, offset: int, dtype: str, count: int) -> np.ndarray:
        """``count`` values of ``dtype`` (e.g. "<f8") at byte ``offset`` of every
        payload: an (n, count) array (needs ``fixed``)."""
        size = np.dtype(dtype).itemsize * count
        block = np.ascontiguousarray(self.payloads[:, offset:offset + size])
        return block.view(dtype).reshape(len(self.log_time), count)

    def float64(self, offset: int, count: int) -> np.ndarray:
        """(n, count) float64 values at byte ``offset`` of every payload."""
        return self.column(offset, "<f8", count).astype(float, copy=False)


class McapContents:
    """What :func:`read_mcap` found: ``metadata`` {name: {key: value}},
    ``topics`` {topic: channel id}, ``types`` {topic: schema name} (the
    message type its channel declares, "" without a schema), ``channels`` {topic: ChannelMessages}
    for the wanted topics present, ``attachments`` {name: bytes}. :meth:`gather` reads more channels from
    the bytes already read and decompressed (kept while this object lives)."""

    def __init__(self, data, metadata, topics, chunks, loose) -> None:
        self.metadata: dict[str, dict[str, str]] = metadata
        self.topics: dict[str, int] = topics
        self.types: dict[str, str] = {}
        self.channels: dict[str, ChannelMessages] = {}
        self.attachments: dict[str, bytes] = {}
        self._data, self._chunks, self._loose = data, chunks, loose

    def gather(self, topics) -> dict[str, ChannelMessages]:
        """ChannelMessages of those ``topics`` the file has (also added to ``channels``)."""
        for topic in set(topics) & set(self.topics):
            if topic not in self.channels:
                channel = self.topics[topic]
                self.channels[topic] = _gather(self._data, topic, channel, self._chunks, self._loose.get(channel, []))
        return {topic: self.channels[topic] for topic in topics if topic in self.channels}


def _string(data, at: int) -> tuple[str, int]:
    n = _U32.unpack_from(data, at)[0]
    return bytes(data[at + 4:at + 4 + n]).decode("utf-8"), at + 4 + n


def _string_map(data, at: int) -> dict[str, str]:
    end = at + 4 + _U32.unpack_from(data, at)[0]
    at += 4
    out = {}
    while at < end:
        key, at = _string(data, at)
        value, at = _string(data, at)
        out[key] = value
    return out


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise McapFormatError(f"unknown chunk compression {compression!r}")


class _Chunk:
    """One chunk: where its records are in the file, and the message offsets
    per channel from the MessageIndex records after it."""

    def __init__(self, data, body: int, end: int) -> None:
        self.offset = body - 9
        self.uncompressed_size = _U64.unpack_from(data, body + 16)[0]
        self.crc = _U32.unpack_from(data, body + 24)[0]
        self.compression, at = _string(data, body + 28)
        size = _U64.unpack_from(data, at)[0]
        self.records = (at + 8, at + 8 + size)
        if at + 8 + size > end:
            raise McapFormatError("chunk records overrun the chunk")
        self.index: dict[int, np.ndarray] = {}
        self._buffer: np.ndarray | None = None

    def buffer(self, data) -> np.ndarray:
        if self._buffer is None:
            start, end = self.records
            raw = _decompress(self.compression, data[start:end], self.uncompressed_size)
            if len(raw) != self.uncompressed_size:
                raise McapFormatError(f"chunk at byte {self.offset}: {len(raw)} bytes decompressed, "
                                      f"its record says {self.uncompressed_size}")
            if self.crc and zlib.crc32(raw) != self.crc:
                raise McapFormatError(f"chunk at byte {self.offset}: CRC mismatch (damaged data)")
            self._buffer = np.frombuffer(raw, dtype=np.uint8)
        return self._buffer

    def scan(self, data) -> dict[int, list[int]]:
        """Message record offsets per channel, found by walking the records."""
        buffer = self.buffer(data).tobytes()
        out: dict[int, list[int]] = {}
        at = 0
        while at + 9 <= len(buffer):
            opcode, length = buffer[at], _U64.unpack_from(buffer, at + 1)[0]
            if opcode == _MESSAGE:
                out.setdefault(_U16.unpack_from(buffer, at + 9)[0], []).append(at)
            at += 9 + length
        return out


def read_mcap(path, topics) -> McapContents:
    """Metadata, channel ids and the messages of ``topics`` (iterable of
    names) of the MCAP file ``path``; raises :class:`McapFormatError` (or
    OSError) when the file cannot be read."""
    data = memoryview(Path(path).read_bytes())
    if bytes(data[:8]) != MAGIC:
        raise McapFormatError("not an MCAP file (bad magic)")
    wanted = list(topics)
    metadata: dict[str, dict[str, str]] = {}
    channel_topics: dict[int, str] = {}
    channel_schemas: dict[int, int] = {}
    schema_names: dict[int, str] = {}
    chunks: list[_Chunk] = []
    attachments: dict[str, bytes] = {}
    loose: dict[int, list[tuple[int, bytes]]] = {}
    at, size, ended, footer = 8, len(data), False, False
    while at + 9 <= size:
        opcode, length = data[at], _U64.unpack_from(data, at + 1)[0]
        body, end = at + 9, at + 9 + length
        if end > size:
            raise McapFormatError(f"record at byte {at} is cut off (truncated file)")
        if opcode == _CHANNEL:
            topic, _ = _string(data, body + 4)
            channel = _U16.unpack_from(data, body)[0]
            if channel_topics.get(channel, topic) != topic:
                raise McapFormatError(f"channel {channel} is defined twice, "
                                      f"as {channel_topics[channel]!r} and {topic!r}")
            channel_topics[channel] = topic
            channel_schemas[channel] = _U16.unpack_from(data, body + 2)[0]
        elif opcode == _SCHEMA:
            schema_names[_U16.unpack_from(data, body)[0]], _ = _string(data, body + 2)
        elif opcode == _METADATA and not ended:
            name, after = _string(data, body)
            metadata[name] = _string_map(data, after)
        elif opcode == _CHUNK and not ended:
            chunks.append(_Chunk(data, body, end))
        elif opcode == _ATTACHMENT and not ended:
            name, after = _string(data, body + 16)
            _, after = _string(data, after)  # media type
            length_of_data = _U64.unpack_from(data, after)[0]
            attachments[name] = bytes(data[after + 8:after + 8 + length_of_data])
        elif opcode == _MESSAGE_INDEX and chunks and not ended:
            channel = _U16.unpack_from(data, body)[0]
            pairs = np.frombuffer(data[body + 6:end], dtype="<u8").reshape(-1, 2)
            chunks[-1].index[channel] = pairs
        elif opcode == _MESSAGE and not ended:
            channel = _U16.unpack_from(data, body)[0]
            loose.setdefault(channel, []).append((_U64.unpack_from(data, body + 6)[0], bytes(data[body + 22:end])))
        elif opcode == _DATA_END and not ended:
            ended = True  # the summary after it repeats the channels (some writers define them in chunks)
            crc = _U32.unpack_from(data, body)[0]
            if crc and zlib.crc32(data[:at]) != crc:
                raise McapFormatError("data section CRC mismatch (damaged data)")
        elif opcode == _FOOTER:
            if not ended:
                raise McapFormatError("footer before the data-end record")
            summary_start, crc = _U64.unpack_from(data, body)[0], _U32.unpack_from(data, body + 16)[0]
            start = summary_start or at  # 0: no summary, the CRC covers the footer's fields alone
            if crc and (not 0 < start <= at or zlib.crc32(data[start:body + 16]) != crc):
                raise McapFormatError("summary CRC mismatch (damaged summary)")
            if bytes(data[end:]) != MAGIC:
                raise McapFormatError("the footer is not followed by the closing magic (damaged or extended file)")
            footer = True
            break
        at = end
    if not ended:
        raise McapFormatError("no data-end record (truncated file)")
    if not footer:
        raise McapFormatError("no footer (truncated file)")
    ids = {topic: channel for channel, topic in channel_topics.items()}
    if len(ids) != len(channel_topics):
        raise McapFormatError("two channels have one topic")
    contents = McapContents(data, metadata, ids, chunks, loose)
    contents.types = {topic: schema_names.get(channel_schemas[channel], "") for topic, channel in ids.items()}
    contents.attachments = attachments
    contents.gather(wanted)
    return contents


def _rows(buffer: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """(len(starts), size) uint8 copy of ``buffer[start:start + size]`` for each
    start. Evenly spaced starts (this project's writer lays a channel's
    records out at a fixed stride) are copied through a strided view, the
    rest by fancy indexing."""
    n = len(starts)
    if n > 1:
        stride = int(starts[1] - starts[0])
        if stride >= size and np.all(np.diff(starts) == stride):
            view = np.lib.stride_tricks.as_strided(buffer[int(starts[0]):], shape=(n, size), strides=(stride, 1),
                                                   writeable=False)
            return view.copy()
    return buffer[starts[:, None] + np.arange(size)]


def _gather(data, topic: str, channel: int, chunks: list[_Chunk], loose) -> ChannelMessages:
    """One channel's messages from every chunk (and outside chunks), in log-time order."""
    times, blocks, heads, index_times, indexed_times = [], [], [], [], []
    for chunk in chunks:
        if chunk.index:
            pairs = chunk.index.get(channel)
            if pairs is None or not len(pairs):
                continue
            offsets = pairs[:, 1].astype(np.int64)
        else:
            found = chunk.scan(data).get(channel)
            if not found:
                continue
            offsets = np.asarray(found, dtype=np.int64)
        buffer = chunk.buffer(data)
        if int(offsets.min()) < 0 or int(offsets.max()) + _MESSAGE_HEAD > len(buffer):
            raise McapFormatError(f"{topic}: message index points past its chunk")
        head = _rows(buffer, offsets, _MESSAGE_HEAD)
        heads.append(head[:, :11])
        lengths = head[:, 1:9].copy().view("<u8")[:, 0].astype(np.int64) - (_MESSAGE_HEAD - 9)
        record_times = head[:, 15:23].copy().view("<u8")[:, 0].astype(np.int64)
        if chunk.index:
            index_times.append(pairs[:, 0])
            indexed_times.append(record_times)
        times.append(record_times)
        start = offsets + _MESSAGE_HEAD
        if np.all(lengths == lengths[0]) and lengths[0] >= 0 and int(start.max() + lengths[0]) <= len(buffer):
            blocks.append(_rows(buffer, start, int(lengths[0])))
        else:
            if np.any(lengths < 0) or int((start + lengths).max()) > len(buffer):
                raise McapFormatError(f"{topic}: a message overruns the chunk at byte {chunk.offset}")
            blocks.append([buffer[s:s + n].tobytes() for s, n in zip(start.tolist(), lengths.tolist())])
    if heads:  # every index entry points at a Message record of this channel, at the index's time
        head = np.concatenate(heads)
        if np.any(head[:, 0] != _MESSAGE) or np.any(head[:, 9:11].copy().view("<u2")[:, 0] != channel):
            raise McapFormatError(f"{topic}: a message index points at no message of its channel")
        if index_times and not np.array_equal(np.concatenate(index_times).astype(np.int64),
                                              np.concatenate(indexed_times)):
            raise McapFormatError(f"{topic}: message index times differ from the messages'")
    if loose:
        times.append(np.array([t for t, _ in loose], dtype=np.int64))
        blocks.append([payload for _, payload in loose])
    if not times:
        return ChannelMessages(topic, np.zeros(0, dtype=np.int64), np.zeros((0, 0), dtype=np.uint8), [])
    log_time = np.concatenate(times)
    order = np.argsort(log_time, kind="stable")
    sizes = {b.shape[1] for b in blocks if isinstance(b, np.ndarray)}
    if all(isinstance(b, np.ndarray) for b in blocks) and len(sizes) == 1:
        payloads = np.concatenate(blocks)[order]
        return ChannelMessages(topic, log_time[order], payloads, [])
    listed: list[bytes] = []
    for b in blocks:
        listed += [row.tobytes() for row in b] if isinstance(b, np.ndarray) else list(b)
    return ChannelMessages(topic, log_time[order], None, [listed[k] for k in order.tolist()])
