"""Writing the log contract in MCAP files (ROS 2 messages, CDR), in bulk.

Writing makes the file the ``mcap`` package's writer makes, byte for byte, with the schemas
``ros2 bag record -s mcap`` writes, so that standard tools (Foxglove, ``ros2 bag``,
``mcap-ros2-support``) read our files; the messages are laid out as records in bulk with numpy.

May import: numpy, ``mcap``, ``zstandard``, :mod:`fsw_ident.logs.cdr`,
:mod:`fsw_ident.logs.mcap_records`, :mod:`fsw_ident.files`.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap import records
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode

from fsw_ident.files.atomic_write import open_new_file
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_records import _FOOTER, _MESSAGE, _MESSAGE_HEADER, _MESSAGE_INDEX, MAGIC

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


#: A Message record's header as numpy lays it out (packed, little-endian): opcode, record length,
#: channel, sequence, log time, publish time.
_MESSAGE_RECORD = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"),
                            ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8")])
_WINDOW = 1 << 16                         # messages turned into records at a time


class LogWriter:
    """Writes the log contract into an MCAP file as ``ros2 bag record -s mcap`` would.

    The file is, byte for byte, what the ``mcap`` package's ``Writer`` makes of the same calls
    (zstd chunks of ``chunk_size`` uncompressed bytes, message indexes, summary with statistics
    and chunk indexes, CRCs of chunks and summary), but messages are laid out in bulk with numpy,
    not one Python call each; the package's record classes write the other records.
    ``flush()`` pushes completed chunks to disk, so a crash loses at most the chunk being filled.
    """

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20,
                 metadata: dict[str, str] | None = None):
        self.path = Path(path)
        self._stream = open_new_file(self.path)      # never over a file, never through a link
        self._chunk_size = chunk_size
        self._position = 0
        self._schemas: dict[str, records.Schema] = {}
        self._channels: dict[str, records.Channel] = {}
        self._types: dict[str, str] = {}
        self._sequence: dict[int, int] = {}
        self._chunk = bytearray()                         # records of the chunk being filled
        self._chunk_index: dict[int, list[np.ndarray]] = {}   # channel -> (K, 2) time, offset
        self._chunk_times: list[int] = []                 # its first and last log time
        self._chunk_indexes: list[records.ChunkIndex] = []
        self._counts: dict[int, int] = {}                 # messages per channel, first seen first
        self._times: list[int] = []                       # first and last log time of the file
        self._metadata: list[records.MetadataIndex] = []
        self._emit(MAGIC + _record(records.Header(profile="ros2", library="fsw-toolkit")))
        if metadata:
            record = _record(records.Metadata(name="fsw_toolkit", metadata=metadata))
            self._metadata.append(records.MetadataIndex(self._position, len(record),
                                                        "fsw_toolkit"))
            self._emit(record)

    def channel(self, topic: str, message_type: str) -> int:
        """The channel id of ``topic``, registering it (and its schema) on first use."""
        if topic in self._types and self._types[topic] != message_type:
            raise ValueError(f"topic {topic} is {self._types[topic]}, not {message_type}")
        if topic not in self._channels:
            self._register(topic, message_type, MESSAGE_DEFINITIONS[message_type], "")
        return self._channels[topic].id

    def _register(self, topic: str, message_type: str, definition: str, qos: str) -> None:
        if message_type not in self._schemas:
            schema = records.Schema(id=len(self._schemas) + 1, data=definition.encode(),
                                    encoding="ros2msg", name=message_type)
            self._schemas[message_type] = schema
            self._add_record(schema)
        channel = records.Channel(id=len(self._channels) + 1, topic=topic,
                                  message_encoding="cdr",
                                  schema_id=self._schemas[message_type].id,
                                  metadata={"offered_qos_profiles": qos})
        self._channels[topic] = channel
        self._types[topic] = message_type
        self._sequence[channel.id] = 0
        self._add_record(channel)

    def write(self, data: TopicData) -> None:
        """Write the messages of ``data`` in their order, logged at its log times."""
        self._write_sources([(self.channel(data.topic, data.message_type), data.rows(),
                              data.log_times())], merge=False)

    def write_interleaved(self, topics: list[TopicData]) -> None:
        """Write several topics' messages merged in time order (stable: messages of one time
        keep the order of ``topics`` and of their rows), as a recorder receives them."""
        sources = [(self.channel(t.topic, t.message_type), t.rows(), t.log_times())
                   for t in topics]
        self._write_sources(sources, merge=True)

    def write_serialized(self, topic: str, message_type: str, definition: str,
                         times_ns: np.ndarray, payloads: list[bytes],
                         qos_profiles: str = "") -> None:
        """Write messages already in CDR (``payloads``) on a topic of a type outside the log
        contract, with its ros2msg ``definition`` and the ``offered_qos_profiles`` metadata a
        recorder stores (YAML, e.g. a latched topic's transient-local durability)."""
        if topic not in self._channels:
            self._register(topic, message_type, definition, qos_profiles)
        self._write_sources([(self._channels[topic].id, payloads,
                              np.asarray(times_ns, dtype=np.int64))], merge=False)

    def _write_sources(self, sources: list, merge: bool) -> None:
        """Write ``(channel, rows, log times)`` sources: rows an ``(N, L)`` byte matrix or a list
        of N payloads; log time is publish time, each channel's sequence counts on."""
        if not sources:
            return
        matrices, group, row = [], [], []
        for _, rows, _ in sources:
            groups, of_row, in_group = _payload_groups(rows)
            group.append(of_row + len(matrices))
            row.append(in_group)
            matrices += groups
        group, row = np.concatenate(group), np.concatenate(row)
        times = np.concatenate([times for _, _, times in sources])
        channel = np.concatenate([np.full(len(times), number, dtype=np.int64)
                                  for number, _, times in sources])
        if merge:
            order = np.argsort(times, kind="stable")
            times, channel, group, row = times[order], channel[order], group[order], row[order]
        sequence = np.empty(len(times), dtype=np.int64)
        for number in np.unique(channel):
            mine = np.flatnonzero(channel == number)
            sequence[mine] = self._sequence[number] + np.arange(len(mine))
            self._sequence[number] += len(mine)
        lengths = np.array([m.shape[1] for m in matrices], dtype=np.int64)
        for begin in range(0, len(times), _WINDOW):
            part = slice(begin, begin + _WINDOW)
            buffer, starts, ends = _message_records(channel[part], sequence[part], times[part],
                                                    matrices, lengths, group[part], row[part])
            self._add_messages(buffer, starts, ends, channel[part], times[part])

    def _add_record(self, record) -> None:
        """A schema or channel record into the chunk being filled."""
        self._chunk += _record(record)
        if len(self._chunk) > self._chunk_size:
            self._finish_chunk()

    def _add_messages(self, buffer: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                      channel: np.ndarray, times: np.ndarray) -> None:
        """Message records (``buffer[starts[k]:ends[k]]``) into chunks: a chunk is finished after
        the message that takes it beyond ``chunk_size`` bytes."""
        first = 0
        while first < len(starts):
            base = len(self._chunk)
            over = np.searchsorted(ends, self._chunk_size - base + starts[first], side="right")
            last = min(max(int(over), first) + 1, len(starts))
            self._chunk += buffer[starts[first]:ends[last - 1]].tobytes()
            offsets = starts[first:last] - starts[first] + base
            mine, at = channel[first:last], times[first:last]
            self._note_times(self._chunk_times, at)
            self._note_times(self._times, at)
            numbers, seen = np.unique(mine, return_index=True)
            for number in numbers[np.argsort(seen)]:
                taken = mine == number
                self._chunk_index.setdefault(int(number), []).append(
                    np.stack([at[taken], offsets[taken]], axis=1))
                self._counts[int(number)] = self._counts.get(int(number), 0) + int(taken.sum())
            if len(self._chunk) > self._chunk_size:
                self._finish_chunk()
            first = last

    @staticmethod
    def _note_times(span: list[int], times: np.ndarray) -> None:
        if len(times):
            low, high = int(times.min()), int(times.max())
            span[:] = [min(span[0], low), max(span[1], high)] if span else [low, high]

    def _finish_chunk(self) -> None:
        """Compress and write the chunk being filled, then its message indexes (a chunk without
        messages is not written, its schema and channel records then only in the summary)."""
        if not self._chunk_index:
            return
        import zstandard
        data = bytes(self._chunk)
        compressed = zstandard.compress(data)
        start, end = self._chunk_times
        chunk = _record(records.Chunk(compression="zstd", data=compressed,
                                      message_start_time=start, message_end_time=end,
                                      uncompressed_crc=zlib.crc32(data),
                                      uncompressed_size=len(data)))
        chunk_start = self._position
        self._emit(chunk)
        offsets, indexes, position = {}, [], self._position
        for number, parts in self._chunk_index.items():
            entries = np.concatenate(parts).astype("<u8").tobytes()
            offsets[number] = position
            indexes.append(struct.pack("<BQHI", _MESSAGE_INDEX, 6 + len(entries), number,
                                       len(entries)) + entries)
            position += len(indexes[-1])
        self._emit(b"".join(indexes))
        self._chunk_indexes.append(records.ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=len(chunk), message_index_offsets=offsets,
            message_index_length=position - chunk_start - len(chunk), compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._chunk = bytearray()
        self._chunk_index = {}
        self._chunk_times = []

    def _emit(self, data: bytes) -> None:
        self._stream.write(data)
        self._position += len(data)

    def flush(self) -> None:
        self._stream.flush()

    def close(self) -> None:
        """Finish the file (summary and index) and close it."""
        if self._stream.closed:
            return
        self._finish_chunk()
        self._emit(_record(records.DataEnd(data_section_crc=0)))
        summary_start = self._position
        start, end = self._times or (0, 0)
        statistics = records.Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata), chunk_count=len(self._chunk_indexes),
            message_start_time=start, message_end_time=end,
            channel_message_counts=self._counts)
        groups = [(Opcode.SCHEMA, list(self._schemas.values())),
                  (Opcode.CHANNEL, list(self._channels.values())),
                  (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                  (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, self._metadata)]
        summary, offsets = b"", []
        for opcode, group in groups:
            data = b"".join(_record(record) for record in group)
            offsets.append(records.SummaryOffset(group_opcode=opcode,
                                                 group_start=summary_start + len(summary),
                                                 group_length=len(data)))
            summary += data
        offset_start = summary_start + len(summary)
        summary += b"".join(_record(offset) for offset in offsets)
        crc = zlib.crc32(struct.pack("<BQQQ", _FOOTER, 8 + 8 + 4, summary_start, offset_start),
                         zlib.crc32(summary))
        self._emit(summary + _record(records.Footer(summary_start=summary_start,
                                                    summary_offset_start=offset_start,
                                                    summary_crc=crc)) + MAGIC)
        self._stream.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _record(record) -> bytes:
    """The bytes of one MCAP record (the ``mcap`` package's encoding)."""
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _payload_groups(rows) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Payloads as byte matrices of one length each: ``(matrices, group of each row, its row
    in that matrix)``; ``rows`` an ``(N, L)`` uint8 matrix or a list of N ``bytes``."""
    if isinstance(rows, np.ndarray):
        return [rows], np.zeros(len(rows), np.int64), np.arange(len(rows))
    sizes = np.array([len(payload) for payload in rows], dtype=np.int64)
    values, group = np.unique(sizes, return_inverse=True)
    group = group.reshape(-1)
    matrices, in_group = [], np.empty(len(rows), np.int64)
    for number, size in enumerate(values):
        members = np.flatnonzero(group == number)
        in_group[members] = np.arange(len(members))
        joined = b"".join(rows[k] for k in members)
        matrices.append(np.frombuffer(joined, np.uint8).reshape(len(members), int(size)))
    return matrices, group, in_group


def _message_records(channel, sequence, times, matrices, lengths, group, row):
    """``(buffer, starts, ends)``: Message records, one after the other, of messages with the
    given channel, sequence, log (= publish) time and payload ``matrices[group][row]``."""
    payload = lengths[group] if len(group) else np.zeros(0, np.int64)
    ends = np.cumsum(_MESSAGE_HEADER + payload)
    starts = ends - _MESSAGE_HEADER - payload
    buffer = np.empty(int(ends[-1]) if len(ends) else 0, np.uint8)
    header = np.empty(len(times), _MESSAGE_RECORD)
    header["opcode"] = _MESSAGE
    header["length"] = _MESSAGE_HEADER - 9 + payload
    header["channel"], header["sequence"] = channel, sequence
    header["log_time"] = header["publish_time"] = times
    if len(times):
        window = np.lib.stride_tricks.sliding_window_view(buffer, _MESSAGE_HEADER,
                                                          writeable=True)
        window[starts] = header.view(np.uint8).reshape(len(times), _MESSAGE_HEADER)
    for number in np.unique(group):
        size = int(lengths[number])
        if size:
            mine = np.flatnonzero(group == number)
            window = np.lib.stride_tricks.sliding_window_view(buffer, size, writeable=True)
            window[starts[mine] + _MESSAGE_HEADER] = matrices[number][row[mine]]
    return buffer, starts, ends


def write_log(path: str | Path, topics: list[TopicData],
              metadata: dict[str, str] | None = None) -> Path:
    """Write a whole recording (the topics merged in time order) to a new MCAP file."""
    with LogWriter(path, metadata=metadata) as writer:
        writer.write_interleaved(topics)
    return Path(path)
