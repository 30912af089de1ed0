"""ROS 2 CDR (XCDR1, as rmw writes it) for the message types of the log contract, in bulk.

Supported types: ``sensor_msgs/msg/JointState``, ``geometry_msgs/msg/WrenchStamped`` and
``geometry_msgs/msg/PointStamped``. A message is a 4-byte encapsulation header (byte 1: 0 big-,
1 little-endian) and the fields in order, each primitive aligned to its size counted from the end
of the header; strings are a uint32 length (with the NUL) and the bytes.

Bulk decoding: messages of one topic almost always share one byte layout (same frame id, same
joint names). :func:`decode_messages` parses the first message of each layout in Python, checks
every other message's structural bytes (lengths, names, padding) against it with one numpy
comparison and reads the stamps and float64 payloads of all matching messages as array views.
Messages with another layout get their own; no Python work is done per message.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"

#: float64 payloads of each type: (name, count) in message order; ``None`` = a sequence.
PAYLOADS = {
    JOINT_STATE: (("position", None), ("velocity", None), ("effort", None)),
    WRENCH_STAMPED: (("wrench", 6),),
    POINT_STAMPED: (("point", 3),),
}

#: The most distinct layouts one topic may have before decoding gives up on it.
MAX_LAYOUTS = 64


class CdrError(ValueError):
    """A message that is not a valid CDR encoding of its type."""


@dataclass(frozen=True)
class Layout:
    """Where the fields of one message sit, and which of its bytes are structural."""

    length: int
    little_endian: bool
    frame_id: str
    names: tuple[str, ...] | None
    slots: dict[str, tuple[int, int]]      # payload name -> (byte offset, count of float64)
    structural: np.ndarray = field(repr=False)  # bool mask over the bytes: not stamp, not payload


@dataclass
class DecodedGroup:
    """Messages of one layout: ``stamp`` (N,) s, ``arrays`` name -> (N, count) float64."""

    layout: Layout
    index: np.ndarray      # positions of these messages in the input
    stamp: np.ndarray
    arrays: dict[str, np.ndarray]


class _Cursor:
    """Sequential reader of one message that records where things are."""

    def __init__(self, data: bytes):
        if len(data) < 4 or data[1] not in (0, 1):
            raise CdrError("no CDR encapsulation header")
        self.data, self.offset = data, 4
        self.order = "<" if data[1] == 1 else ">"

    def align(self, size: int) -> None:
        self.offset += (-(self.offset - 4)) % size

    def unpack(self, code: str, size: int):
        self.align(size)
        if self.offset + size > len(self.data):
            raise CdrError("message ends early")
        value = struct.unpack_from(self.order + code, self.data, self.offset)[0]
        self.offset += size
        return value

    def string(self) -> str:
        length = self.unpack("I", 4)
        if self.offset + length > len(self.data):
            raise CdrError("string runs past the end of the message")
        raw = self.data[self.offset:self.offset + length]
        self.offset += length
        return raw.rstrip(b"\0").decode("utf-8", errors="replace")

    def float64s(self, count: int) -> tuple[int, int]:
        if count:
            self.align(8)
        start = self.offset
        self.offset += 8 * count
        if self.offset > len(self.data):
            raise CdrError("float64 array runs past the end of the message")
        return start, count


def parse_layout(message_type: str, data: bytes) -> Layout:
    """The layout of one message of ``message_type`` (one of :data:`PAYLOADS`)."""
    cursor = _Cursor(data)
    cursor.unpack("i", 4)       # header.stamp.sec
    cursor.unpack("I", 4)       # header.stamp.nanosec
    frame_id = cursor.string()
    names = None
    if message_type == JOINT_STATE:
        names = tuple(cursor.string() for _ in range(cursor.unpack("I", 4)))
    slots = {}
    for name, count in PAYLOADS[message_type]:
        if count is None:
            count = cursor.unpack("I", 4)
        slots[name] = cursor.float64s(count)
    if cursor.offset != len(data):
        raise CdrError(f"{len(data) - cursor.offset} bytes left after the last field")
    structural = np.ones(len(data), dtype=bool)
    structural[4:12] = False
    for start, count in slots.values():
        structural[start:start + 8 * count] = False
    return Layout(len(data), cursor.order == "<", frame_id, names, slots, structural)


def decode_messages(message_type: str, rows: np.ndarray) -> list[DecodedGroup]:
    """Decode ``rows``, an ``(N, L)`` uint8 matrix of N messages of L bytes each.

    Returns one :class:`DecodedGroup` per distinct layout, in order of first appearance.
    Raises :class:`CdrError` for a message that does not parse.
    """
    groups = []
    remaining = np.arange(len(rows))
    candidates = rows
    while remaining.size:
        if len(groups) == MAX_LAYOUTS:
            raise CdrError(f"more than {MAX_LAYOUTS} different layouts (frame ids or names)")
        first = candidates[0]
        layout = parse_layout(message_type, first.tobytes())
        records = candidates.view(_record_dtype(layout))[:, 0]
        matches = _same_structure(records, records[0], layout)
        if matches.all():
            groups.append(_decode_group(layout, remaining, candidates))
            break
        groups.append(_decode_group(layout, remaining[matches], candidates[matches]))
        remaining, candidates = remaining[~matches], candidates[~matches]
    return groups


def _record_dtype(layout: Layout) -> np.dtype:
    """A structured dtype over one message's bytes: stamp fields, payloads and the runs of
    structural bytes, so that fields are read and compared without copying the messages."""
    order = "<" if layout.little_endian else ">"
    names, formats, offsets = ["sec", "nanosec"], [order + "i4", order + "u4"], [4, 8]
    for name, (start, count) in layout.slots.items():
        if count:
            names.append(name)
            formats.append((order + "f8", (count,)))
            offsets.append(start)
    edges = np.flatnonzero(np.diff(np.concatenate([[False], layout.structural, [False]])))
    for k, (start, end) in enumerate(zip(edges[0::2], edges[1::2])):
        names.append(f"structure_{k}")
        formats.append(f"V{end - start}")
        offsets.append(int(start))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": layout.length})


def _same_structure(records: np.ndarray, first, layout: Layout) -> np.ndarray:
    """Which messages have the structural bytes of ``first``, run by run."""
    same = np.ones(len(records), dtype=bool)
    for name in records.dtype.names:
        if name.startswith("structure_"):
            same &= records[name] == first[name]
    return same


def _decode_group(layout: Layout, index: np.ndarray, rows: np.ndarray) -> DecodedGroup:
    records = rows.view(_record_dtype(layout))[:, 0]
    stamp = records["sec"].astype(np.float64) + records["nanosec"].astype(np.float64) * 1e-9
    arrays = {}
    for name, (_, count) in layout.slots.items():
        arrays[name] = (records[name].astype(np.float64) if count
                        else np.zeros((len(rows), 0)))
    return DecodedGroup(layout, index, stamp, arrays)


def encode_messages(message_type: str, stamp_ns: np.ndarray, frame_id: str,
                    arrays: dict[str, np.ndarray], names: tuple[str, ...] | None = None
                    ) -> np.ndarray:
    """Encode N messages of one layout (little-endian) as an ``(N, L)`` uint8 matrix.

    ``stamp_ns`` (N,) int64 nanoseconds; ``arrays`` name -> (N, count) float64 for every payload
    of the type (a JointState sequence may have count 0).
    """
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    counts = {name: np.asarray(arrays[name]).shape[1] for name, _ in PAYLOADS[message_type]}
    template = _encode_template(message_type, frame_id, names, counts)
    layout = parse_layout(message_type, template)
    rows = np.tile(np.frombuffer(template, dtype=np.uint8), (len(stamp_ns), 1))
    seconds, nanoseconds = np.divmod(stamp_ns, 1_000_000_000)
    if seconds.size and (seconds.min() < -2 ** 31 or seconds.max() >= 2 ** 31):
        raise ValueError("stamps must fit header.stamp.sec, an int32 (years 1901 to 2038)")
    rows[:, 4:8] = seconds.astype("<i4").view(np.uint8).reshape(-1, 4)
    rows[:, 8:12] = nanoseconds.astype("<u4").view(np.uint8).reshape(-1, 4)
    for name, (start, count) in layout.slots.items():
        values = np.ascontiguousarray(arrays[name], dtype="<f8")
        rows[:, start:start + 8 * count] = values.view(np.uint8).reshape(len(stamp_ns), -1)
    return rows


def _encode_template(message_type, frame_id, names, counts) -> bytes:
    out = bytearray(b"\x00\x01\x00\x00")

    def align(size):
        out.extend(b"\0" * ((-(len(out) - 4)) % size))

    def put(code, size, value):
        align(size)
        out.extend(struct.pack("<" + code, value))

    def put_string(text):
        raw = text.encode("utf-8") + b"\0"
        put("I", 4, len(raw))
        out.extend(raw)

    put("i", 4, 0)
    put("I", 4, 0)
    put_string(frame_id)
    if message_type == JOINT_STATE:
        put("I", 4, len(names))
        for name in names:
            put_string(name)
    for name, fixed in PAYLOADS[message_type]:
        count = counts[name]
        if fixed is None:
            put("I", 4, count)
        elif count != fixed:
            raise ValueError(f"{message_type}.{name} needs {fixed} values, got {count}")
        if count:
            align(8)
            out.extend(b"\0" * (8 * count))
    return bytes(out)
