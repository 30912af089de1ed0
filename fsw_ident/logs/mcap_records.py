"""The MCAP format as the reader and the writer of :mod:`fsw_ident.logs` lay it out (the magic,
the records' opcodes and the sizes of the fixed records), and the records of a mapped file read
with the checks every reading makes of them (:class:`_File`).

May import: numpy, :mod:`fsw_ident.errors`.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _CHUNK_INDEX = range(1, 9)
_DATA_END = 0x0F
_FOOTER_RECORD = 1 + 8 + 20
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8   # opcode, length, channel, sequence, log and publish time
_LOG_TIME = 1 + 8 + 2 + 4                 # where the log time sits in a message record


class _File:
    """The records of a mapped MCAP file (``buffer``; ``bytes``, the same as a uint8 array), each
    offset and length checked against the file before use, and the CRCs the writer stored
    compared: a mismatch is refused (``check_crc``) or warned about (``warnings``, what was read
    anyway); ``crc_checked``, an earlier reading compared them already."""

    def __init__(self, path: Path, buffer, check_crc: bool, crc_checked: bool):
        self.path, self.buffer, self.check_crc = path, buffer, check_crc
        self.crc_checked = crc_checked
        self.bytes = np.frombuffer(buffer, dtype=np.uint8)
        self.warnings: list[str] = []

    # -- damage ---------------------------------------------------------------------------------

    def corrupt(self, what: str) -> InputError:
        """The refusal of a file whose structure is damaged (``what`` names where)."""
        return InputError(f"{self.path}: damaged MCAP file: {what}")

    def crc(self, what: str, stored: int, computed: int) -> None:
        """Compare a stored CRC (0: none was written) with the one computed."""
        if stored == 0 or computed == stored:
            return
        if self.check_crc:
            raise InputError(f"{self.path}: damaged MCAP file: {what} fails its CRC check "
                             "(--no-crc-check reads it anyway)")
        self.warnings.append(f"{self.path}: {what} fails its CRC check; read anyway "
                             "(--no-crc-check): the data may be wrong")

    def data_end(self, position: int) -> None:
        """Check the data section's CRC, if the DataEnd record at ``position`` has one."""
        if position + 13 <= len(self.buffer) and self.buffer[position] == _DATA_END:
            stored = struct.unpack_from("<I", self.buffer, position + 9)[0]
            if stored and not self.crc_checked:
                self.crc("the data section", stored,
                         zlib.crc32(memoryview(self.buffer)[:position]))

    # -- the summary section and the indexes (complete files) --------------------------------

    def summary(self) -> tuple[int, int] | None:
        """Where the summary section starts and ends (the footer's offset), its CRC compared;
        ``None`` if the file has no footer (it is cut off) or the footer no summary."""
        size = len(self.buffer)
        footer = size - len(MAGIC) - _FOOTER_RECORD
        if (footer < len(MAGIC) or bytes(self.buffer[size - len(MAGIC):]) != MAGIC
                or self.buffer[footer] != _FOOTER):
            return None
        summary_start, _, summary_crc = struct.unpack_from("<QQI", self.buffer, footer + 9)
        if summary_start == 0:
            return None
        if not len(MAGIC) + 13 <= summary_start < footer:
            raise self.corrupt(f"the footer puts the summary at byte {summary_start}, outside "
                               f"the file's {size} bytes")
        if summary_crc and not self.crc_checked:
            self.crc("the summary", summary_crc,
                     zlib.crc32(memoryview(self.buffer)[summary_start:footer + 9 + 16]))
        return summary_start, footer

    def chunk_index(self, start: int, end: int, data_end: int
                    ) -> tuple[int, int, dict[int, int]]:
        """``(first log time, chunk offset, {channel: message index offset})`` of a ChunkIndex
        record, each offset checked to lie in the data section (which ends at ``data_end``)."""
        where = f"the chunk index at byte {start - 9}"
        if start + 36 > end:
            raise self.corrupt(f"{where} is too short")
        chunk_start, chunk_length, length = struct.unpack_from("<QQI", self.buffer, start + 16)
        if start + 36 + length > end or length % 10:
            raise self.corrupt(f"{where} has a message index map of {length} bytes")
        chunk_end = chunk_start + chunk_length
        if not len(MAGIC) <= chunk_start < chunk_end <= data_end:
            raise self.corrupt(f"{where} puts a chunk at bytes {chunk_start} to {chunk_end}, "
                               f"outside the data section (bytes {len(MAGIC)} to {data_end})")
        entries = {}
        for k in range(length // 10):
            channel, offset = struct.unpack_from("<HQ", self.buffer, start + 36 + 10 * k)
            if not chunk_end <= offset <= data_end - 15:
                raise self.corrupt(f"{where} puts the message index of channel {channel} at "
                                   f"byte {offset}, outside the data section after the chunk")
            entries[channel] = offset
        return struct.unpack_from("<Q", self.buffer, start)[0], chunk_start, entries

    def message_index_length(self, offset: int, channel: int) -> int:
        """The length of the entries of a MessageIndex record (16 bytes each), checked."""
        where = f"the message index of channel {channel} at byte {offset}"
        opcode, record_length, indexed, length = struct.unpack_from("<BQHI", self.buffer, offset)
        if opcode != _MESSAGE_INDEX or indexed != channel:
            raise self.corrupt(f"{where} is not a message index of that channel")
        if length % 16 or 6 + length > record_length or offset + 15 + length > len(self.buffer):
            raise self.corrupt(f"{where} has {length} bytes of entries, beyond its record")
        return length

    def message_index(self, offset: int, channel: int) -> np.ndarray:
        """The ``(N, 2)`` (log time, offset in the chunk) entries of a MessageIndex record."""
        length = self.message_index_length(offset, channel)
        return np.frombuffer(self.buffer, dtype="<u8", count=length // 8,
                             offset=offset + 15).reshape(-1, 2)

    # -- records ------------------------------------------------------------------------------

    def records(self, buffer, start: int, end: int, chunk: int | None = None):
        """``(opcode, content start, content end)`` of each record between two offsets (of the
        records of the chunk at byte ``chunk``, if given)."""
        position = start
        while position + 9 <= end:
            opcode, length = struct.unpack_from("<BQ", buffer, position)
            if position + 9 + length > end:
                inside = "" if chunk is None else f" of the chunk at byte {chunk}"
                raise self.corrupt(f"the record at byte {position}{inside} runs past its end")
            yield opcode, position + 9, position + 9 + length
            position += 9 + length
        if position != end:
            raise self.corrupt(f"{end - position} stray bytes before byte {end}")

    def string(self, buffer, position: int, end: int, what: str) -> tuple[str, int]:
        """A length-prefixed UTF-8 string of a record ending at ``end``, and what follows."""
        if position + 4 > end:
            raise self.corrupt(f"the {what} record at byte {position} is too short")
        length = struct.unpack_from("<I", buffer, position)[0]
        if position + 4 + length > end:
            raise self.corrupt(f"a string of the {what} record at byte {position} runs past "
                               "its end")
        try:
            return bytes(buffer[position + 4:position + 4 + length]).decode(), position + 4 + length
        except UnicodeDecodeError:
            raise self.corrupt(f"a string of the {what} record at byte {position} is not "
                               "UTF-8") from None

    def uncompressed_size(self, start: int) -> int:
        try:
            return struct.unpack_from("<Q", self.buffer, start + 16)[0]
        except struct.error:
            return 0        # chunk_payload names the broken chunk

    def chunk_payload(self, start: int) -> tuple[str, int, int, memoryview]:
        """Compression, uncompressed size, CRC and compressed records of a chunk."""
        where = f"the chunk at byte {start - 9}"
        record_end = start + struct.unpack_from("<Q", self.buffer, start - 8)[0]
        if record_end > len(self.buffer):
            raise self.corrupt(f"{where} runs past the end of the file")
        try:
            uncompressed_size, crc, name_length = struct.unpack_from("<QII", self.buffer,
                                                                     start + 16)
            data_start = start + 32 + name_length + 8
            if data_start > record_end:
                raise self.corrupt(f"{where} has a compression name of {name_length} bytes")
            compression = bytes(self.buffer[start + 32:data_start - 8]).decode()
            data_length = struct.unpack_from("<Q", self.buffer, data_start - 8)[0]
        except (struct.error, UnicodeDecodeError) as error:
            raise self.corrupt(f"{where} cannot be read ({error})") from None
        if data_start + data_length != record_end:
            raise self.corrupt(f"{where} holds {data_length} bytes of records, not the "
                               f"{record_end - data_start} its record has")
        if compression not in ("", "zstd", "lz4"):
            raise InputError(f"{self.path}: {where} has unknown compression '{compression}'")
        if uncompressed_size > max(1024 * data_length, 64 << 20):
            raise self.corrupt(f"{where} claims {uncompressed_size} bytes uncompressed")
        return compression, uncompressed_size, crc, memoryview(self.buffer)[data_start:record_end]
