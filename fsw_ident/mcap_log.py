"""Reading and writing the log contract in MCAP files (ROS 2 messages, CDR), in bulk.

Reading goes beneath the ``mcap`` package's per-message iterator: the MCAP index says where each
message of a channel lies inside its chunk (the MessageIndex records), so every chunk holding a
wanted topic is decompressed once and its messages are gathered into a byte matrix with numpy and
handed to :func:`fsw_ident.cdr.decode_messages`. No Python object is made per message.

A file without a summary (a recorder that crashed) is scanned record by record instead, and read up
to its last complete chunk; the reader then says what it recovered in a warning.

Writing uses the ``mcap`` package's writer with the schemas ``ros2 bag record -s mcap`` writes, so
that standard tools (Foxglove, ``ros2 bag``, ``mcap-ros2-support``) read our files.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from fsw_ident import cdr
from fsw_ident.atomic_write import open_new_file
from fsw_ident.errors import InputError

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _CHUNK_INDEX = range(1, 9)
_DATA_END = 0x0F
_FOOTER_RECORD = 1 + 8 + 20
_BATCH_CHUNKS = 32                        # chunks decompressed together, at least
_BATCH_BYTES = 32 << 20                   # and more small ones, up to this many bytes
_SMALL_CHUNK = 64 << 10                   # chunks below this (mean) are decoded as one buffer
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8   # opcode, length, channel, sequence, log and publish time
_LOG_TIME = 1 + 8 + 2 + 4                 # where the log time sits in a message record

_HEADER_DEFINITION = """================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""
_VECTOR_DEFINITION = """================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z"""

#: ros2msg definitions as ``ros2 bag record`` stores them in the MCAP schemas.
MESSAGE_DEFINITIONS = {
    cdr.JOINT_STATE: "std_msgs/Header header\nstring[] name\nfloat64[] position\n"
                     "float64[] velocity\nfloat64[] effort\n" + _HEADER_DEFINITION,
    cdr.WRENCH_STAMPED: "std_msgs/Header header\nWrench wrench\n" + _HEADER_DEFINITION
                        + "\n================================================================"
                          "================\nMSG: geometry_msgs/Wrench\nVector3  force\n"
                          "Vector3  torque\n" + _VECTOR_DEFINITION,
    cdr.POINT_STAMPED: "std_msgs/Header header\nPoint point\n" + _HEADER_DEFINITION
                       + "\n================================================================"
                         "================\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\n"
                         "float64 z",
    cdr.TF_MESSAGE: "geometry_msgs/TransformStamped[] transforms\n"
                    "================================================================"
                    "================\nMSG: geometry_msgs/TransformStamped\n"
                    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
                    + _HEADER_DEFINITION
                    + "\n================================================================"
                      "================\nMSG: geometry_msgs/Transform\nVector3 translation\n"
                      "Quaternion rotation\n" + _VECTOR_DEFINITION
                    + "\n================================================================"
                      "================\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\n"
                      "float64 y 0\nfloat64 z 0\nfloat64 w 1",
}


@dataclass
class TopicInfo:
    """A channel of a file: its message type and how many messages it has."""

    topic: str
    message_type: str
    encoding: str
    count: int = 0


@dataclass
class DecodedTopic:
    """The decoded messages of one topic of one file, as groups of one layout each."""

    topic: str
    message_type: str
    groups: list[cdr.DecodedGroup] = field(default_factory=list)

    @property
    def count(self) -> int:
        return sum(len(group.stamp) for group in self.groups)


@dataclass
class LogFile:
    """What one MCAP file holds: every topic's info, the wanted topics decoded, warnings."""

    path: Path
    topics: dict[str, TopicInfo]
    decoded: dict[str, DecodedTopic]
    warnings: list[str]


def read_log(path: str | Path, wanted: dict[str, str]) -> LogFile:
    """Read an MCAP file, decoding the topics of ``wanted`` (topic -> expected message type).

    A wanted topic that is absent is not an error here (a recording may be split over files);
    one of another type or encoding is.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not an MCAP file") from None
    except PermissionError:
        raise InputError(f"{path}: cannot be read (permission denied)") from None
    if len(data) < len(MAGIC):
        raise InputError(f"{path}: not an MCAP file (only {len(data)} bytes)")
    return _Reader(path, data, wanted).read()


class _Reader:
    def __init__(self, path: Path, buffer: bytes, wanted: dict[str, str]):
        self.path, self.buffer, self.wanted = path, buffer, wanted
        self.bytes = np.frombuffer(buffer, dtype=np.uint8)
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, TopicInfo] = {}
        self.decoded: dict[str, DecodedTopic] = {}
        self.warnings: list[str] = []

    def read(self) -> LogFile:
        if bytes(self.buffer[:len(MAGIC)]) != MAGIC:
            raise InputError(f"{self.path}: not an MCAP file (no MCAP magic at the start)")
        chunk_indexes = self._summary()
        if chunk_indexes:
            self._read_indexed(chunk_indexes)
        else:
            self._scan()
        topics = {info.topic: info for info in self.channels.values()}
        return LogFile(self.path, topics, self.decoded, self.warnings)

    # -- the summary section (complete files) ------------------------------------------------

    def _summary(self) -> list[tuple[int, dict[int, int]]] | None:
        """Chunk indexes ``(chunk offset, {channel: message index offset})`` from the summary,
        with schemas, channels and message counts; ``None`` if the file has no usable summary."""
        size = len(self.buffer)
        footer = size - len(MAGIC) - _FOOTER_RECORD
        if (footer < len(MAGIC) or bytes(self.buffer[size - len(MAGIC):]) != MAGIC
                or self.buffer[footer] != _FOOTER):
            return None
        summary_start = struct.unpack_from("<Q", self.buffer, footer + 9)[0]
        if summary_start == 0 or summary_start >= footer:
            return None
        chunk_indexes = []
        for opcode, start, _ in self._records(self.buffer, summary_start, footer):
            if opcode == _SCHEMA:
                self._schema(self.buffer, start)
            elif opcode == _CHANNEL:
                self._channel(self.buffer, start)
            elif opcode == _CHUNK_INDEX:
                chunk_start = struct.unpack_from("<Q", self.buffer, start + 16)[0]
                length = struct.unpack_from("<I", self.buffer, start + 32)[0]
                entries = {}
                for k in range(length // 10):
                    channel, offset = struct.unpack_from("<HQ", self.buffer, start + 36 + 10 * k)
                    entries[channel] = offset
                chunk_indexes.append((chunk_start, entries))
        self._check_wanted_channels()
        return chunk_indexes or None

    def _read_indexed(self, chunk_indexes: list[tuple[int, dict[int, int]]]) -> None:
        """Count every channel's messages from the chunks' indexes; decompress the chunks that
        hold wanted messages, a batch at a time on all cores, and decode those messages."""
        pending = []   # (chunk content start, [(channel, message offsets)])
        for chunk_start, message_indexes in chunk_indexes:
            wanted = []
            for channel, index_offset in message_indexes.items():
                index_start = index_offset + 9
                length = struct.unpack_from("<I", self.buffer, index_start + 2)[0]
                self._count(channel, length // 16)
                if self._is_wanted(channel) and length:
                    entries = np.frombuffer(self.buffer, dtype="<u8", count=length // 8,
                                            offset=index_start + 6).reshape(-1, 2)
                    wanted.append((channel, entries[:, 1].astype(np.int64)))
            if wanted:
                pending.append((chunk_start + 9, wanted))
        sizes = [self._uncompressed_size(start) for start, _ in pending]
        for group in _batches(list(zip(pending, sizes)), sizes):
            decompressed = self._decompress([start for (start, _), _ in group])
            if sum(size for _, size in group) >= len(group) * _SMALL_CHUNK:
                for ((_, wanted), _), records in zip(group, decompressed):
                    for channel, offsets in wanted:
                        self._gather(records, channel, offsets)
                continue
            # many small chunks: their messages are decoded together, as one buffer
            bases = np.cumsum([0] + [len(records) for records in decompressed])
            records = np.concatenate(decompressed)
            by_channel: dict[int, list[np.ndarray]] = {}
            for base, ((_, wanted), _) in zip(bases, group):
                for channel, offsets in wanted:
                    by_channel.setdefault(channel, []).append(offsets + base)
            for channel, offsets in by_channel.items():
                self._gather(records, channel, np.concatenate(offsets))

    # -- linear scan (files without a summary or without chunk indexes) ----------------------

    def _scan(self) -> None:
        self.schemas.clear()
        self.channels.clear()
        position, size = len(MAGIC), len(self.buffer)
        chunks = messages = 0
        loose: dict[int, list[int]] = {}
        complete = False
        while position + 9 <= size:
            opcode, length = struct.unpack_from("<BQ", self.buffer, position)
            start, end = position + 9, position + 9 + length
            if end > size or opcode == 0:
                break
            if opcode == _CHUNK:
                try:
                    records = self._chunk_records(start)
                except InputError:
                    break
                messages += self._scan_chunk(records)
                chunks += 1
            elif opcode == _SCHEMA:
                self._schema(self.buffer, start)
            elif opcode == _CHANNEL:
                self._channel(self.buffer, start)
            elif opcode == _MESSAGE:
                channel = struct.unpack_from("<H", self.buffer, start)[0]
                loose.setdefault(channel, []).append(position)
                messages += 1
            elif opcode in (_DATA_END, _FOOTER):
                complete = True
                break
            position = end
        for channel, offsets in loose.items():
            self._count(channel, len(offsets))
            if self._is_wanted(channel):
                self._gather(self.bytes, channel, np.array(offsets, dtype=np.int64))
        self._check_wanted_channels()
        if not complete:
            self.warnings.append(
                f"{self.path}: the recording is cut off (no end of data); recovered {chunks} "
                f"complete chunk(s) with {messages} messages, the last {size - position} of "
                f"{size} bytes were incomplete and are skipped")

    def _scan_chunk(self, records: np.ndarray) -> int:
        buffer = records.data
        offsets: dict[int, list[int]] = {}
        for opcode, start, _ in self._records(buffer, 0, len(buffer)):
            if opcode == _MESSAGE:
                channel = struct.unpack_from("<H", buffer, start)[0]
                offsets.setdefault(channel, []).append(start - 9)
            elif opcode == _SCHEMA:
                self._schema(buffer, start)
            elif opcode == _CHANNEL:
                self._channel(buffer, start)
        for channel, positions in offsets.items():
            self._count(channel, len(positions))
            if self._is_wanted(channel):
                self._gather(records, channel, np.array(positions, dtype=np.int64))
        return sum(len(positions) for positions in offsets.values())

    # -- records ------------------------------------------------------------------------------

    def _records(self, buffer, start: int, end: int):
        """``(opcode, content start, content end)`` of each record between two offsets."""
        position = start
        while position + 9 <= end:
            opcode, length = struct.unpack_from("<BQ", buffer, position)
            if position + 9 + length > end:
                raise InputError(f"{self.path}: corrupt MCAP record at byte {position}")
            yield opcode, position + 9, position + 9 + length
            position += 9 + length

    def _chunk_records(self, start: int) -> np.ndarray:
        """The decompressed records of the chunk whose content starts at ``start``."""
        return self._decompress([start])[0]

    def _uncompressed_size(self, start: int) -> int:
        try:
            return struct.unpack_from("<Q", self.buffer, start + 16)[0]
        except struct.error:
            return 0        # _chunk_payload names the broken chunk

    def _chunk_payload(self, start: int) -> tuple[str, int, memoryview]:
        """Compression, uncompressed size and compressed records of a chunk."""
        try:
            uncompressed_size = struct.unpack_from("<Q", self.buffer, start + 16)[0]
            name_length = struct.unpack_from("<I", self.buffer, start + 28)[0]
            compression = bytes(self.buffer[start + 32:start + 32 + name_length]).decode()
            data_start = start + 32 + name_length + 8
            data_length = struct.unpack_from("<Q", self.buffer, data_start - 8)[0]
        except (struct.error, UnicodeDecodeError) as error:
            raise InputError(f"{self.path}: chunk at byte {start - 9} cannot be read "
                             f"({error})") from None
        data = memoryview(self.buffer)[data_start:data_start + data_length]
        if len(data) != data_length:
            raise InputError(f"{self.path}: chunk at byte {start - 9} runs past the end of "
                             "the file")
        if compression not in ("", "zstd", "lz4"):
            raise InputError(f"{self.path}: chunk at byte {start - 9} has unknown compression "
                             f"'{compression}'")
        return compression, uncompressed_size, data

    def _decompress(self, starts: list[int]) -> list[np.ndarray]:
        """The records of several chunks; zstd ones are decompressed in parallel threads."""
        payloads = [self._chunk_payload(start) for start in starts]
        out: list[np.ndarray | None] = [None] * len(payloads)
        zstd = [k for k, (kind, _, _) in enumerate(payloads) if kind == "zstd"]
        try:
            if zstd:
                import zstandard
                sizes = np.array([payloads[k][1] for k in zstd], dtype="<u8").tobytes()
                frames = zstandard.ZstdDecompressor().multi_decompress_to_buffer(
                    [payloads[k][2] for k in zstd], decompressed_sizes=sizes, threads=-1)
                for k, frame in zip(zstd, frames):
                    out[k] = np.frombuffer(frame, dtype=np.uint8)
            for k, (kind, size, data) in enumerate(payloads):
                if kind == "lz4":
                    import lz4.frame
                    out[k] = np.frombuffer(lz4.frame.decompress(data), dtype=np.uint8)
                elif kind == "":
                    out[k] = np.frombuffer(data, dtype=np.uint8)
        except Exception as error:  # noqa: BLE001 - any decoder failure means a corrupt chunk
            raise InputError(f"{self.path}: a chunk cannot be decompressed ({error})") from None
        for k, records in enumerate(out):
            if len(records) != payloads[k][1]:
                raise InputError(f"{self.path}: chunk at byte {starts[k] - 9} decompresses to "
                                 f"{len(records)} bytes instead of {payloads[k][1]}")
        return out

    def _schema(self, buffer, start: int) -> None:
        schema_id, name_length = struct.unpack_from("<HI", buffer, start)
        self.schemas[schema_id] = bytes(buffer[start + 6:start + 6 + name_length]).decode()

    def _channel(self, buffer, start: int) -> None:
        channel_id, schema_id, topic_length = struct.unpack_from("<HHI", buffer, start)
        topic = bytes(buffer[start + 8:start + 8 + topic_length]).decode()
        position = start + 8 + topic_length
        encoding_length = struct.unpack_from("<I", buffer, position)[0]
        encoding = bytes(buffer[position + 4:position + 4 + encoding_length]).decode()
        if channel_id not in self.channels:
            self.channels[channel_id] = TopicInfo(topic, self.schemas.get(schema_id, ""), encoding)

    def _count(self, channel: int, count: int) -> None:
        if channel in self.channels:
            self.channels[channel].count += count

    def _is_wanted(self, channel: int) -> bool:
        info = self.channels.get(channel)
        return info is not None and info.topic in self.wanted

    def _check_wanted_channels(self) -> None:
        for info in self.channels.values():
            expected = self.wanted.get(info.topic)
            if expected is None:
                continue
            if info.message_type != expected:
                raise InputError(f"{self.path}: topic {info.topic} has type "
                                 f"{info.message_type or 'unknown'}, expected {expected}")
            if info.encoding != "cdr":
                raise InputError(f"{self.path}: topic {info.topic} is encoded as "
                                 f"'{info.encoding}', expected 'cdr'")

    def _gather(self, records: np.ndarray, channel: int, offsets: np.ndarray) -> None:
        """Decode the messages of ``channel`` whose records start at ``offsets`` in ``records``."""
        info = self.channels[channel]
        header = _rows(records, offsets + 1, _LOG_TIME + 8 - 1)    # length .. log time
        lengths = header[:, :8].copy().view("<u8")[:, 0].astype(np.int64) - (_MESSAGE_HEADER - 9)
        log_ns = header[:, _LOG_TIME - 1:].copy().view("<u8")[:, 0].astype(np.int64)
        seconds, nanoseconds = np.divmod(log_ns, 1_000_000_000)
        log_times = seconds.astype(np.float64) + nanoseconds.astype(np.float64) * 1e-9  # as stamps
        topic = self.decoded.setdefault(info.topic, DecodedTopic(info.topic, info.message_type))
        distinct = [lengths[0]] if lengths.min() == lengths.max() else np.unique(lengths)
        for length in distinct:
            selected = lengths == length if len(distinct) > 1 else slice(None)
            starts = offsets[selected] + _MESSAGE_HEADER
            rows = _rows(records, starts, int(length))
            try:
                groups = cdr.decode_messages(info.message_type, rows)
            except cdr.CdrError as error:
                raise InputError(f"{self.path}: topic {info.topic}: a message is not a valid "
                                 f"{info.message_type} ({error})") from None
            for group in groups:
                group.log_time = log_times[selected][group.index]
            topic.groups.extend(groups)


def _batches(items: list, sizes: list[int]):
    """Consecutive runs of ``items``: at least :data:`_BATCH_CHUNKS` of them (many small chunks
    are decoded together, not one by one) and at most :data:`_BATCH_BYTES` beyond that."""
    batch, total = [], 0
    for item, size in zip(items, sizes):
        if len(batch) >= _BATCH_CHUNKS and total + size > _BATCH_BYTES:
            yield batch
            batch, total = [], 0
        batch.append(item)
        total += size
    if batch:
        yield batch


def _rows(buffer: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """``(N, length)`` copy of the byte runs starting at ``starts`` (one memcpy per row)."""
    if length == 0:
        return np.zeros((len(starts), 0), dtype=np.uint8)
    return np.lib.stride_tricks.sliding_window_view(buffer, length)[starts]


@dataclass
class TopicData:
    """Messages of one topic to write: ``stamp_ns`` (N,), ``arrays`` name -> (N, count)."""

    topic: str
    message_type: str
    stamp_ns: np.ndarray
    frame_id: str
    arrays: dict[str, np.ndarray]
    names: tuple[str, ...] | None = None
    log_time_ns: np.ndarray | None = None     # the recorder's receive times (default: stamps)
    encoded: list[bytes] | None = None        # messages encoded already (e.g. TFMessage)

    def rows(self) -> list[bytes] | np.ndarray:
        """The encoded messages, one per stamp."""
        if self.encoded is not None:
            return self.encoded
        return cdr.encode_messages(self.message_type, self.stamp_ns, self.frame_id, self.arrays,
                                   self.names)

    def log_times(self) -> np.ndarray:
        return np.asarray(self.stamp_ns if self.log_time_ns is None else self.log_time_ns,
                          dtype=np.int64)


class LogWriter:
    """Writes the log contract into an MCAP file as ``ros2 bag record -s mcap`` would.

    Messages go into zstd chunks of ``chunk_size`` bytes; ``flush()`` pushes completed chunks to
    disk, so a crash loses at most the chunk being filled.
    """

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20,
                 metadata: dict[str, str] | None = None):
        self.path = Path(path)
        self._stream = open_new_file(self.path)      # never over a file, never through a link
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="fsw-toolkit")
        if metadata:
            self._writer.add_metadata("fsw_toolkit", metadata)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self._sequence: dict[int, int] = {}

    def channel(self, topic: str, message_type: str) -> int:
        """The channel id of ``topic``, registering it (and its schema) on first use."""
        if topic in self._types and self._types[topic] != message_type:
            raise ValueError(f"topic {topic} is {self._types[topic]}, not {message_type}")
        self._types[topic] = message_type
        if topic not in self._channels:
            if message_type not in self._schemas:
                self._schemas[message_type] = self._writer.register_schema(
                    message_type, "ros2msg", MESSAGE_DEFINITIONS[message_type].encode())
            self._channels[topic] = self._writer.register_channel(
                topic, "cdr", self._schemas[message_type],
                {"offered_qos_profiles": ""})
            self._sequence[self._channels[topic]] = 0
        return self._channels[topic]

    def write(self, data: TopicData, log_time_ns: np.ndarray | None = None) -> None:
        """Write the messages of ``data`` (logged at ``log_time_ns``, else its own log times)."""
        channel = self.channel(data.topic, data.message_type)
        times = (data.log_times() if log_time_ns is None
                 else np.asarray(log_time_ns, dtype=np.int64))
        self._write_rows(channel, data.rows(), times)

    def write_interleaved(self, topics: list[TopicData]) -> None:
        """Write several topics' messages merged in time order, as a recorder receives them."""
        encoded = [(self.channel(t.topic, t.message_type), t.rows(), t.log_times())
                   for t in topics]
        times = np.concatenate([e[2] for e in encoded])
        which = np.concatenate([np.full(len(e[2]), k) for k, e in enumerate(encoded)])
        row = np.concatenate([np.arange(len(e[2])) for e in encoded])
        add = self._writer.add_message
        for k in np.argsort(times, kind="stable"):
            channel, rows, _ = encoded[which[k]]
            sequence = self._sequence[channel]
            self._sequence[channel] = sequence + 1
            add(channel, int(times[k]), bytes(rows[row[k]]), int(times[k]), sequence)

    def write_serialized(self, topic: str, message_type: str, definition: str,
                         times_ns: np.ndarray, payloads: list[bytes],
                         qos_profiles: str = "") -> None:
        """Write messages already in CDR (``payloads``) on a topic of a type outside the log
        contract, with its ros2msg ``definition`` and the ``offered_qos_profiles`` metadata a
        recorder stores (YAML, e.g. a latched topic's transient-local durability)."""
        if topic not in self._channels:
            schema = self._writer.register_schema(message_type, "ros2msg", definition.encode())
            self._channels[topic] = self._writer.register_channel(
                topic, "cdr", schema, {"offered_qos_profiles": qos_profiles})
            self._types[topic] = message_type
            self._sequence[self._channels[topic]] = 0
        channel = self._channels[topic]
        for time_ns, payload in zip(np.asarray(times_ns, dtype=np.int64), payloads):
            self._writer.add_message(channel, int(time_ns), payload, int(time_ns),
                                     self._sequence[channel])
            self._sequence[channel] += 1

    def _write_rows(self, channel: int, rows: np.ndarray, times: np.ndarray) -> None:
        add = self._writer.add_message
        sequence = self._sequence[channel]
        for k in range(len(rows)):
            add(channel, int(times[k]), bytes(rows[k]), int(times[k]), sequence + k)
        self._sequence[channel] = sequence + len(rows)

    def flush(self) -> None:
        self._stream.flush()

    def close(self) -> None:
        """Finish the file (summary and index) and close it."""
        if not self._stream.closed:
            self._writer.finish()
            self._stream.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_log(path: str | Path, topics: list[TopicData],
              metadata: dict[str, str] | None = None) -> Path:
    """Write a whole recording (the topics merged in time order) to a new MCAP file."""
    with LogWriter(path, metadata=metadata) as writer:
        writer.write_interleaved(topics)
    return Path(path)
