"""Reading the log contract from MCAP files (ROS 2 messages, CDR), in bulk.

Reading goes beneath the ``mcap`` package's per-message iterator: the MCAP index says where each
message of a channel lies inside its chunk (the MessageIndex records), so every chunk holding a
wanted topic is decompressed once and its messages are gathered into a byte matrix with numpy and
handed to :func:`fsw_ident.logs.cdr.decode_messages`. No Python object is made per message.

A file without a summary (a recorder that crashed) is scanned record by record instead, and read up
to its last complete chunk; the reader then says what it recovered in a warning.

Every offset and length read from the file (footer, summary, chunk index, message index, the
records inside a chunk) is checked against the file before use, and the CRCs the writer stored
(each chunk's uncompressed records, the summary, the data section when present; 0 means none) are
compared with ``zlib.crc32``. A damaged file is refused with one line naming it and the damaged
record's byte offset; ``check_crc=False`` reads past CRC mismatches with a warning instead.

May import: numpy, :mod:`fsw_ident.logs.cdr`, :mod:`fsw_ident.logs.mcap_records`,
:mod:`fsw_ident.errors`.
"""

from __future__ import annotations

import hashlib
import mmap
import os
import stat
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.errors import InputError
from fsw_ident.logs.mcap_records import (MAGIC, _CHANNEL, _CHUNK, _CHUNK_INDEX, _DATA_END,
                                         _FOOTER, _FOOTER_RECORD, _LOG_TIME, _MESSAGE,
                                         _MESSAGE_HEADER, _MESSAGE_INDEX, _SCHEMA)

_BATCH_CHUNKS = 32                        # chunks decompressed together, at least
_BATCH_BYTES = 32 << 20                   # and more small ones, up to this many bytes
_SMALL_CHUNK = 64 << 10                   # chunks below this (mean) are decoded as one buffer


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


def read_log(path: str | Path, wanted: dict[str, str], check_crc: bool = True) -> LogFile:
    """Read an MCAP file, decoding the topics of ``wanted`` (topic -> expected message type).

    A wanted topic that is absent is not an error here (a recording may be split over files);
    one of another type or encoding is. ``check_crc``: a CRC mismatch is refused (default), or
    only warned about.
    """
    with LogStream(path, wanted, check_crc, digest=False) as stream:
        decoded: dict[str, DecodedTopic] = {}
        for batch in stream.batches():
            for topic, groups in batch.items():
                decoded.setdefault(topic, DecodedTopic(topic, groups.message_type)
                                   ).groups.extend(groups.groups)
        return LogFile(stream.path, stream.topics, decoded, stream.warnings)


class LogStream:
    """An MCAP file read a batch of chunks at a time, in time order (see :meth:`batches`).

    The file is mapped, not read whole: the pages of the chunks decoded are given back after
    each batch, so the memory does not grow with the file. With ``digest``, its SHA-256 is
    computed on the way (:attr:`sha256`, once :meth:`batches` has run to the end). With
    ``crc_checked`` (an earlier reading of the file compared its CRCs already), the CRCs are
    not computed again.
    """

    def __init__(self, path: str | Path, wanted: dict[str, str], check_crc: bool = True,
                 digest: bool = True, crc_checked: bool = False):
        self.path = Path(path)
        try:
            with open(self.path, "rb") as stream:
                status = os.fstat(stream.fileno())
                size = status.st_size
                if not stat.S_ISREG(status.st_mode):
                    raise InputError(f"{self.path}: not a regular file (a pipe or a device): "
                                     "the log is read twice, give the file itself")
                if size < len(MAGIC):
                    raise InputError(f"{self.path}: not an MCAP file (only {size} bytes)")
                self._map = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        except FileNotFoundError:
            raise InputError(f"{self.path}: no such file") from None
        except IsADirectoryError:
            raise InputError(f"{self.path}: is a folder, not an MCAP file") from None
        except PermissionError:
            raise InputError(f"{self.path}: cannot be read (permission denied)") from None
        except OSError as error:              # a name too long, a loop of links, an I/O error
            raise InputError(f"{str(self.path)[:80]}: cannot be read "
                             f"({os.strerror(error.errno or 0).lower()})") from None
        self.size = size
        self._reader = _Reader(self.path, self._map, wanted, check_crc, crc_checked)
        self._digest = hashlib.sha256() if digest else None
        self._hashed = 0
        self.sha256: str | None = None

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Every channel's info (message counts complete once :meth:`batches` has run)."""
        return {info.topic: info for info in self._reader.channels.values()}

    @property
    def warnings(self) -> list[str]:
        return self._reader.warnings

    def first_log_time(self) -> int | None:
        """The log time its first chunk starts at (ns), from the summary; for a file without
        one (cut off), the first chunk's or message's in the file; None if it has neither."""
        if bytes(self._map[:len(MAGIC)]) != MAGIC:
            return None
        self._reader._summary()
        if self._reader.first_log_time is not None:
            return self._reader.first_log_time
        return self._reader.first_record_time()

    def batches(self):
        """The wanted topics' messages, a batch of chunks at a time in the chunks' time order:
        ``{topic: DecodedTopic}`` of each batch (groups in file order within it)."""
        for batch, end in self._reader.batches():
            yield batch
            self._release(end)
        self._release(self.size)
        if self._digest is not None:
            self.sha256 = self._digest.hexdigest()

    def _release(self, end: int) -> None:
        """Hash the file up to byte ``end`` (with ``digest``) and give back the pages read so
        far."""
        while self._hashed < end:
            block = min(end, self._hashed + (8 << 20))
            if self._digest is not None:
                self._digest.update(memoryview(self._map)[self._hashed:block])
            self._hashed = block
        pages = (self._hashed // mmap.PAGESIZE) * mmap.PAGESIZE
        if pages and hasattr(self._map, "madvise"):
            self._map.madvise(mmap.MADV_DONTNEED, 0, pages)

    def close(self) -> None:
        try:
            self._map.close()
        except BufferError:       # numpy views of it still alive: the mapping goes with them
            pass

    def __enter__(self) -> "LogStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Reader:
    def __init__(self, path: Path, buffer, wanted: dict[str, str], check_crc: bool,
                 crc_checked: bool = False):
        self.path, self.buffer, self.wanted, self.check_crc = path, buffer, wanted, check_crc
        self.crc_checked = crc_checked
        self.bytes = np.frombuffer(buffer, dtype=np.uint8)
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, TopicInfo] = {}
        self.decoded: dict[str, DecodedTopic] = {}
        self.warnings: list[str] = []
        self.first_log_time: int | None = None      # of the first chunk, ns (from the summary)

    def batches(self):
        """``(decoded topics of a batch, the file offset it read up to)`` in turn."""
        if bytes(self.buffer[:len(MAGIC)]) != MAGIC:
            raise InputError(f"{self.path}: not an MCAP file (no MCAP magic at the start)")
        chunk_indexes = self._summary()
        steps = self._read_indexed(chunk_indexes) if chunk_indexes else self._scan()
        for end in steps:
            if self.decoded:
                yield self.decoded, end
                self.decoded = {}

    # -- damage ---------------------------------------------------------------------------------

    def _corrupt(self, what: str) -> InputError:
        """The refusal of a file whose structure is damaged (``what`` names where)."""
        return InputError(f"{self.path}: damaged MCAP file: {what}")

    def _crc(self, what: str, stored: int, computed: int) -> None:
        """Compare a stored CRC (0: none was written) with the one computed."""
        if stored == 0 or computed == stored:
            return
        if self.check_crc:
            raise InputError(f"{self.path}: damaged MCAP file: {what} fails its CRC check "
                             "(--no-crc-check reads it anyway)")
        self.warnings.append(f"{self.path}: {what} fails its CRC check; read anyway "
                             "(--no-crc-check): the data may be wrong")

    def _data_end(self, position: int) -> None:
        """Check the data section's CRC, if the DataEnd record at ``position`` has one."""
        if position + 13 <= len(self.buffer) and self.buffer[position] == _DATA_END:
            stored = struct.unpack_from("<I", self.buffer, position + 9)[0]
            if stored and not self.crc_checked:
                self._crc("the data section", stored,
                          zlib.crc32(memoryview(self.buffer)[:position]))

    # -- the summary section (complete files) ------------------------------------------------

    def _summary(self) -> list[tuple[int, dict[int, int]]] | None:
        """Chunk indexes ``(chunk offset, {channel: message index offset})`` from the summary,
        with schemas, channels and message counts; ``None`` if the file has no usable summary."""
        size = len(self.buffer)
        footer = size - len(MAGIC) - _FOOTER_RECORD
        if (footer < len(MAGIC) or bytes(self.buffer[size - len(MAGIC):]) != MAGIC
                or self.buffer[footer] != _FOOTER):
            return None
        summary_start, _, summary_crc = struct.unpack_from("<QQI", self.buffer, footer + 9)
        if summary_start == 0:
            return None
        if not len(MAGIC) + 13 <= summary_start < footer:
            raise self._corrupt(f"the footer puts the summary at byte {summary_start}, outside "
                                f"the file's {size} bytes")
        if summary_crc and not self.crc_checked:
            self._crc("the summary", summary_crc,
                      zlib.crc32(memoryview(self.buffer)[summary_start:footer + 9 + 16]))
        chunk_indexes = []
        for opcode, start, end in self._records(self.buffer, summary_start, footer):
            if opcode == _SCHEMA:
                self._schema(self.buffer, start, end)
            elif opcode == _CHANNEL:
                self._channel(self.buffer, start, end)
            elif opcode == _CHUNK_INDEX:
                chunk_indexes.append(self._chunk_index(start, end, summary_start))
        self._check_wanted_channels()
        if chunk_indexes:
            self._data_end(summary_start - 13)
        chunk_indexes.sort(key=lambda index: index[0])         # in time order
        if chunk_indexes:
            self.first_log_time = chunk_indexes[0][0]
        return [index[1:] for index in chunk_indexes] or None

    def _chunk_index(self, start: int, end: int, data_end: int
                     ) -> tuple[int, int, dict[int, int]]:
        """``(first log time, chunk offset, {channel: message index offset})`` of a ChunkIndex
        record, each offset checked to lie in the data section (which ends at ``data_end``)."""
        where = f"the chunk index at byte {start - 9}"
        if start + 36 > end:
            raise self._corrupt(f"{where} is too short")
        chunk_start, chunk_length, length = struct.unpack_from("<QQI", self.buffer, start + 16)
        if start + 36 + length > end or length % 10:
            raise self._corrupt(f"{where} has a message index map of {length} bytes")
        chunk_end = chunk_start + chunk_length
        if not len(MAGIC) <= chunk_start < chunk_end <= data_end:
            raise self._corrupt(f"{where} puts a chunk at bytes {chunk_start} to {chunk_end}, "
                                f"outside the data section (bytes {len(MAGIC)} to {data_end})")
        entries = {}
        for k in range(length // 10):
            channel, offset = struct.unpack_from("<HQ", self.buffer, start + 36 + 10 * k)
            if not chunk_end <= offset <= data_end - 15:
                raise self._corrupt(f"{where} puts the message index of channel {channel} at "
                                    f"byte {offset}, outside the data section after the chunk")
            entries[channel] = offset
        return struct.unpack_from("<Q", self.buffer, start)[0], chunk_start, entries

    def _read_indexed(self, chunk_indexes: list[tuple[int, dict[int, int]]]):
        """Count every channel's messages from the chunks' indexes; decompress the chunks that
        hold wanted messages, a batch at a time on all cores, and decode those messages.
        Yields after each batch the file offset read up to."""
        pending = []   # (chunk content start, [(channel, message index offset)])
        sizes = []     # their uncompressed sizes
        for number, (chunk_start, message_indexes) in enumerate(chunk_indexes):
            if number % _BATCH_CHUNKS == 0:
                self._forget()          # the pages of the indexes counted so far
            if self.buffer[chunk_start] != _CHUNK:
                raise self._corrupt(f"the chunk index points at byte {chunk_start}, which is "
                                    "not a chunk")
            wanted = []
            for channel, index_offset in message_indexes.items():
                count = self._message_index_length(index_offset, channel) // 16
                self._count(channel, count)
                if self._is_wanted(channel) and count:
                    wanted.append((channel, index_offset))
            if wanted:
                pending.append((chunk_start + 9, wanted))
                sizes.append(self._uncompressed_size(chunk_start + 9))
        self._forget()
        for group in _batches(list(zip(pending, sizes)), sizes):
            end = max(offset for (_, wanted), _ in group for _, offset in wanted)
            group = [((start, [(channel, self._message_index(offset, channel)[:, 1]
                                .astype(np.int64)) for channel, offset in wanted]), size)
                     for (start, wanted), size in group]
            self._decode_batch(group)
            yield end

    def _forget(self) -> None:
        """Give back the pages of a mapped file read so far (they are read again if needed)."""
        if hasattr(self.buffer, "madvise"):
            self.buffer.madvise(mmap.MADV_DONTNEED)

    def _decode_batch(self, group) -> None:
        decompressed = self._decompress([start for (start, _), _ in group])
        for ((start, wanted), _), content in zip(group, decompressed):
            for channel, offsets in wanted:
                self._check_bounds(content, channel, offsets, start - 9)
        if sum(size for _, size in group) >= len(group) * _SMALL_CHUNK:
            for ((start, wanted), _), content in zip(group, decompressed):
                for channel, offsets in wanted:
                    self._gather(content, channel, offsets, len(content),
                                 f"the chunk at byte {start - 9}")
            return
        # many small chunks: their messages are decoded together, as one buffer
        bases = np.cumsum([0] + [len(content) for content in decompressed])
        content = np.concatenate(decompressed)
        by_channel: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        for base, end, ((_, wanted), _) in zip(bases, bases[1:], group):
            for channel, offsets in wanted:
                starts, ends = by_channel.setdefault(channel, ([], []))
                starts.append(offsets + base)
                ends.append(np.full(len(offsets), end, dtype=np.uint64))
        where = (f"one of the chunks at bytes {group[0][0][0] - 9} to "
                 f"{group[-1][0][0] - 9}")
        for channel, (starts, ends) in by_channel.items():
            self._gather(content, channel, np.concatenate(starts), np.concatenate(ends),
                         where)

    def _message_index_length(self, offset: int, channel: int) -> int:
        """The length of the entries of a MessageIndex record (16 bytes each), checked."""
        where = f"the message index of channel {channel} at byte {offset}"
        opcode, record_length, indexed, length = struct.unpack_from("<BQHI", self.buffer, offset)
        if opcode != _MESSAGE_INDEX or indexed != channel:
            raise self._corrupt(f"{where} is not a message index of that channel")
        if length % 16 or 6 + length > record_length or offset + 15 + length > len(self.buffer):
            raise self._corrupt(f"{where} has {length} bytes of entries, beyond its record")
        return length

    def _message_index(self, offset: int, channel: int) -> np.ndarray:
        """The ``(N, 2)`` (log time, offset in the chunk) entries of a MessageIndex record."""
        length = self._message_index_length(offset, channel)
        return np.frombuffer(self.buffer, dtype="<u8", count=length // 8,
                             offset=offset + 15).reshape(-1, 2)

    def _check_bounds(self, records: np.ndarray, channel: int, offsets: np.ndarray,
                      chunk: int) -> None:
        """Every offset of a message index must leave room for a message header inside the
        chunk's records (:meth:`_gather` checks the records found there)."""
        size = len(records)
        if offsets.min() < 0 or offsets.max() > size - _MESSAGE_HEADER:
            raise self._corrupt(f"the message index of channel {channel} of the chunk at byte "
                                f"{chunk} points beyond the chunk's {size} bytes of records")

    # -- linear scan (files without a summary or without chunk indexes) ----------------------

    def first_record_time(self) -> int | None:
        """The log time (ns) of the first chunk's start or loose message in file order, read
        from its record header alone; None if the file has none (or is cut off before)."""
        position, size = len(MAGIC), len(self.buffer)
        while position + 9 <= size:
            opcode, length = struct.unpack_from("<BQ", self.buffer, position)
            start, end = position + 9, position + 9 + length
            if opcode == 0 or opcode in (_DATA_END, _FOOTER):
                return None
            if opcode == _CHUNK and start + 8 <= size:
                return struct.unpack_from("<Q", self.buffer, start)[0]
            if opcode == _MESSAGE and start + 14 <= size:
                return struct.unpack_from("<Q", self.buffer, start + 6)[0]
            if end > size:
                return None
            position = end
        return None

    def _scan(self):
        """Read the records in file order; yields the offset read up to every
        :data:`_BATCH_CHUNKS` chunks."""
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
                messages += self._scan_chunk(self._chunk_records(start), position)
                chunks += 1
                if chunks % _BATCH_CHUNKS == 0:
                    yield end
            elif opcode == _SCHEMA:
                self._schema(self.buffer, start, end)
            elif opcode == _CHANNEL:
                self._channel(self.buffer, start, end)
            elif opcode == _MESSAGE:
                if length < _MESSAGE_HEADER - 9:
                    raise self._corrupt(f"the message at byte {position} is too short")
                channel = struct.unpack_from("<H", self.buffer, start)[0]
                loose.setdefault(channel, []).append(position)
                messages += 1
            elif opcode in (_DATA_END, _FOOTER):
                if opcode == _DATA_END:
                    self._data_end(position)
                complete = True
                break
            position = end
        for channel, offsets in loose.items():
            self._count(channel, len(offsets))
            if self._is_wanted(channel):
                self._gather(self.bytes, channel, np.array(offsets, dtype=np.int64),
                             len(self.bytes), "the file")
        self._check_wanted_channels()
        if not complete:
            self.warnings.append(
                f"{self.path}: the recording is cut off (no end of data); recovered {chunks} "
                f"complete chunk(s) with {messages} messages, the last {size - position} of "
                f"{size} bytes were incomplete and are skipped")
        yield position

    def _scan_chunk(self, content: np.ndarray, chunk: int) -> int:
        buffer = content.data
        offsets: dict[int, list[int]] = {}
        for opcode, start, end in self._records(buffer, 0, len(buffer), chunk):
            if opcode == _MESSAGE:
                if end - start < _MESSAGE_HEADER - 9:
                    raise self._corrupt(f"a message in the chunk at byte {chunk} is too short")
                channel = struct.unpack_from("<H", buffer, start)[0]
                offsets.setdefault(channel, []).append(start - 9)
            elif opcode == _SCHEMA:
                self._schema(buffer, start, end)
            elif opcode == _CHANNEL:
                self._channel(buffer, start, end)
        self._check_wanted_channels()
        for channel, positions in offsets.items():
            self._count(channel, len(positions))
            if self._is_wanted(channel):
                self._gather(content, channel, np.array(positions, dtype=np.int64),
                             len(content), f"the chunk at byte {chunk}")
        return sum(len(positions) for positions in offsets.values())

    # -- records ------------------------------------------------------------------------------

    def _records(self, buffer, start: int, end: int, chunk: int | None = None):
        """``(opcode, content start, content end)`` of each record between two offsets (of the
        records of the chunk at byte ``chunk``, if given)."""
        position = start
        while position + 9 <= end:
            opcode, length = struct.unpack_from("<BQ", buffer, position)
            if position + 9 + length > end:
                inside = "" if chunk is None else f" of the chunk at byte {chunk}"
                raise self._corrupt(f"the record at byte {position}{inside} runs past its end")
            yield opcode, position + 9, position + 9 + length
            position += 9 + length
        if position != end:
            raise self._corrupt(f"{end - position} stray bytes before byte {end}")

    def _chunk_records(self, start: int) -> np.ndarray:
        """The decompressed records of the chunk whose content starts at ``start``."""
        return self._decompress([start])[0]

    def _uncompressed_size(self, start: int) -> int:
        try:
            return struct.unpack_from("<Q", self.buffer, start + 16)[0]
        except struct.error:
            return 0        # _chunk_payload names the broken chunk

    def _chunk_payload(self, start: int) -> tuple[str, int, int, memoryview]:
        """Compression, uncompressed size, CRC and compressed records of a chunk."""
        where = f"the chunk at byte {start - 9}"
        record_end = start + struct.unpack_from("<Q", self.buffer, start - 8)[0]
        if record_end > len(self.buffer):
            raise self._corrupt(f"{where} runs past the end of the file")
        try:
            uncompressed_size, crc, name_length = struct.unpack_from("<QII", self.buffer,
                                                                     start + 16)
            data_start = start + 32 + name_length + 8
            if data_start > record_end:
                raise self._corrupt(f"{where} has a compression name of {name_length} bytes")
            compression = bytes(self.buffer[start + 32:data_start - 8]).decode()
            data_length = struct.unpack_from("<Q", self.buffer, data_start - 8)[0]
        except (struct.error, UnicodeDecodeError) as error:
            raise self._corrupt(f"{where} cannot be read ({error})") from None
        if data_start + data_length != record_end:
            raise self._corrupt(f"{where} holds {data_length} bytes of records, not the "
                                f"{record_end - data_start} its record has")
        if compression not in ("", "zstd", "lz4"):
            raise InputError(f"{self.path}: {where} has unknown compression '{compression}'")
        if uncompressed_size > max(1024 * data_length, 64 << 20):
            raise self._corrupt(f"{where} claims {uncompressed_size} bytes uncompressed")
        return compression, uncompressed_size, crc, memoryview(self.buffer)[data_start:record_end]

    def _decompress(self, starts: list[int]) -> list[np.ndarray]:
        """The records of several chunks; zstd ones are decompressed in parallel threads."""
        payloads = [self._chunk_payload(start) for start in starts]
        out: list[np.ndarray | None] = [None] * len(payloads)
        zstd = [k for k, (kind, _, _, _) in enumerate(payloads) if kind == "zstd"]
        try:
            if zstd:
                import zstandard
                sizes = np.array([payloads[k][1] for k in zstd], dtype="<u8").tobytes()
                frames = zstandard.ZstdDecompressor().multi_decompress_to_buffer(
                    [payloads[k][3] for k in zstd], decompressed_sizes=sizes, threads=-1)
                for k, frame in zip(zstd, frames):
                    out[k] = np.frombuffer(frame, dtype=np.uint8)
            for k, (kind, size, _, data) in enumerate(payloads):
                if kind == "lz4":
                    import lz4.frame
                    out[k] = np.frombuffer(lz4.frame.decompress(data), dtype=np.uint8)
                elif kind == "":
                    out[k] = np.frombuffer(data, dtype=np.uint8)
        except Exception as error:  # noqa: BLE001 - any decoder failure means a corrupt chunk
            where = (f"the chunk at byte {starts[0] - 9}" if len(starts) == 1 else
                     f"one of the chunks at bytes {starts[0] - 9} to {starts[-1] - 9}")
            raise self._corrupt(f"{where} cannot be decompressed ({error})") from None
        for k, content in enumerate(out):
            if len(content) != payloads[k][1]:
                raise self._corrupt(f"the chunk at byte {starts[k] - 9} decompresses to "
                                    f"{len(content)} bytes instead of {payloads[k][1]}")
        if self.crc_checked:
            return out
        crcs = _crc32s([content if payload[2] else b"" for payload, content in zip(payloads, out)])
        for start, payload, crc in zip(starts, payloads, crcs):
            self._crc(f"the chunk at byte {start - 9}", payload[2], crc)
        return out

    def _string(self, buffer, position: int, end: int, what: str) -> tuple[str, int]:
        """A length-prefixed UTF-8 string of a record ending at ``end``, and what follows."""
        if position + 4 > end:
            raise self._corrupt(f"the {what} record at byte {position} is too short")
        length = struct.unpack_from("<I", buffer, position)[0]
        if position + 4 + length > end:
            raise self._corrupt(f"a string of the {what} record at byte {position} runs past "
                                "its end")
        try:
            return bytes(buffer[position + 4:position + 4 + length]).decode(), position + 4 + length
        except UnicodeDecodeError:
            raise self._corrupt(f"a string of the {what} record at byte {position} is not "
                                "UTF-8") from None

    def _schema(self, buffer, start: int, end: int) -> None:
        if start + 2 > end:
            raise self._corrupt(f"the schema record at byte {start - 9} is too short")
        schema_id = struct.unpack_from("<H", buffer, start)[0]
        self.schemas[schema_id] = self._string(buffer, start + 2, end, "schema")[0]

    def _channel(self, buffer, start: int, end: int) -> None:
        if start + 4 > end:
            raise self._corrupt(f"the channel record at byte {start - 9} is too short")
        channel_id, schema_id = struct.unpack_from("<HH", buffer, start)
        topic, position = self._string(buffer, start + 4, end, "channel")
        encoding, _ = self._string(buffer, position, end, "channel")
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

    def _gather(self, records: np.ndarray, channel: int, offsets: np.ndarray,
                ends: int | np.ndarray, where: str) -> None:
        """Decode the messages of ``channel`` whose records start at ``offsets`` in ``records``,
        each a whole Message record of that channel ending by ``ends`` (where its chunk ends;
        ``where`` names the chunk), with room for its header."""
        info = self.channels[channel]
        header = _rows(records, offsets, _LOG_TIME + 8)             # opcode .. log time
        record_lengths = header[:, 1:9].copy().view("<u8")[:, 0]
        if np.any(header[:, 0] != _MESSAGE) or np.any(
                header[:, 9:11].copy().view("<u2")[:, 0] != channel):
            raise self._corrupt(f"the message index of channel {channel} of {where} points at "
                                "a record that is not a message of it")
        if np.any(record_lengths < _MESSAGE_HEADER - 9) or np.any(
                record_lengths > ends - 9 - offsets.astype(np.uint64)):
            raise self._corrupt(f"the message index of channel {channel} of {where} points at "
                                "a message that runs past the chunk")
        lengths = record_lengths.astype(np.int64) - (_MESSAGE_HEADER - 9)
        log_ns = header[:, _LOG_TIME:].copy().view("<u8")[:, 0].astype(np.int64)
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


def _crc32s(buffers: list) -> list[int]:
    """``zlib.crc32`` of each buffer (MCAP's CRC), in threads: zlib releases the GIL."""
    if len(buffers) < 2:
        return [zlib.crc32(buffer) for buffer in buffers]
    with ThreadPoolExecutor(max_workers=min(len(buffers), os.cpu_count() or 1)) as pool:
        return list(pool.map(zlib.crc32, buffers))


def _rows(buffer: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """``(N, length)`` copy of the byte runs starting at ``starts`` (one memcpy per row)."""
    if length == 0:
        return np.zeros((len(starts), 0), dtype=np.uint8)
    return np.lib.stride_tricks.sliding_window_view(buffer, length)[starts]
