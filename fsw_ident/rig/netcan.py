"""The F/T sensor's CAN wire protocol (ATI Net CAN OEM style): a pure codec, bytes in and out.

The reference is ``protocols/netcan.md``. Every frame has an 11-bit identifier
``(base_id << 4) | opcode`` (``base_id`` 0..0x7F, default 0x7F) and a big-endian payload. The host
sends a request with the opcode; the sensor answers with one or more frames. Nothing here touches
a bus: :mod:`fsw_ident.rig.ft_sensor` and :mod:`fsw_ident.rig.ft_acquisition` carry the frames.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

READ_GAUGES = 0x0        # request: no data; replies 0x0 (status, SG0, SG2, SG4), 0x1 (SG1, SG3, SG5)
GAUGES_SECOND = 0x1
READ_MATRIX = 0x2        # request: row u8 (0..5 = Fx..Tz); replies 0x2, 0x3, 0x4 (float32 pairs)
MATRIX_SECOND = 0x3
MATRIX_THIRD = 0x4
SERIAL_NUMBER = 0x5      # reply: 8 ASCII bytes
SET_CALIBRATION = 0x6    # request: index u8 (0..15); reply: the active index u8
COUNTS_PER_UNIT = 0x7    # reply: counts per force u32, counts per torque u32
UNITS = 0x8              # reply: force unit u8, torque unit u8
FIRMWARE_VERSION = 0xF   # reply: major u8, minor u8, build u16

#: Request opcodes and the length of their payload.
REQUESTS = {READ_GAUGES: 0, READ_MATRIX: 1, SERIAL_NUMBER: 0, SET_CALIBRATION: 1,
            COUNTS_PER_UNIT: 0, UNITS: 0, FIRMWARE_VERSION: 0}

#: Reply opcodes and the length of their payload: a frame with a reply's identifier and another
#: length (a request: its own echo, or another host's) is not a reply.
REPLIES = {READ_GAUGES: 8, GAUGES_SECOND: 6, READ_MATRIX: 8, MATRIX_SECOND: 8, MATRIX_THIRD: 8,
           SERIAL_NUMBER: 8, SET_CALIBRATION: 1, COUNTS_PER_UNIT: 8, UNITS: 2,
           FIRMWARE_VERSION: 4}

#: Unit codes of opcode 0x8 and their value in SI (N, N*m).
FORCE_UNITS = {1: ("lbf", 4.4482216152605), 2: ("N", 1.0), 3: ("klbf", 4448.2216152605),
               4: ("kN", 1000.0), 5: ("kg", 9.80665), 6: ("g", 0.00980665)}
TORQUE_UNITS = {1: ("lbf*in", 0.1129848290276167), 2: ("lbf*ft", 1.3558179483314004),
                3: ("N*m", 1.0), 4: ("N*mm", 0.001), 5: ("kg*cm", 0.0980665),
                6: ("kN*m", 1000.0)}

#: Status word bits (opcode 0x0).
STATUS_BITS = {0: "watchdog reset", 1: "ADC/DAC reading too high", 2: "ADC/DAC reading too low",
               3: "analog ground out of range", 4: "supply too high", 5: "supply too low",
               6: "bad active calibration", 7: "EEPROM failure", 8: "configuration invalid",
               11: "temperature too high", 12: "temperature too low", 14: "CAN bus error",
               15: "error"}
ANY_ERROR = 1 << 15
SATURATION = (1 << 1) | (1 << 2)


class ProtocolError(ValueError):
    """A frame that is not a valid frame of this protocol."""


@dataclass(frozen=True)
class Frame:
    """A classic CAN frame: 11-bit identifier and 0..8 data bytes."""

    arbitration_id: int
    data: bytes

    def __post_init__(self):
        if not 0 <= self.arbitration_id < 0x800:
            raise ProtocolError(f"identifier {self.arbitration_id:#x} is not an 11-bit id")
        if len(self.data) > 8:
            raise ProtocolError(f"{len(self.data)} data bytes do not fit a CAN frame")

    @property
    def opcode(self) -> int:
        return self.arbitration_id & 0xF

    @property
    def base_id(self) -> int:
        return self.arbitration_id >> 4


#: The largest base id: the identifier's upper 7 bits.
MAX_BASE_ID = 0x7F
#: The bit rates of classical CAN (bit/s), and the fastest sample rate (Hz) a host asks for.
MIN_BITRATE, MAX_BITRATE = 5_000, 1_000_000
MAX_RATE_HZ = 100_000.0


def identifier(base_id: int, opcode: int) -> int:
    """The 11-bit identifier of ``opcode`` for a sensor at ``base_id``."""
    if not 0 <= base_id <= MAX_BASE_ID:
        raise ProtocolError(f"base id {base_id:#x} is outside 0..0x7f")
    if not 0 <= opcode <= 0xF:
        raise ProtocolError(f"opcode {opcode:#x} is outside 0..0xf")
    return (base_id << 4) | opcode


def request(base_id: int, opcode: int, argument: int | None = None) -> Frame:
    """A request frame; ``argument`` is the row (0x2) or the calibration index (0x6)."""
    if opcode not in REQUESTS:
        raise ProtocolError(f"opcode {opcode:#x} is not a request")
    if REQUESTS[opcode]:
        limit = 5 if opcode == READ_MATRIX else 15
        if argument is None or not 0 <= argument <= limit:
            raise ProtocolError(f"opcode {opcode:#x} needs an argument 0..{limit}")
        return Frame(identifier(base_id, opcode), bytes([argument]))
    return Frame(identifier(base_id, opcode), b"")


def parse_request(frame: Frame) -> tuple[int, int | None]:
    """``(opcode, argument)`` of a request frame; ProtocolError if it is none."""
    opcode = frame.opcode
    if opcode not in REQUESTS:
        raise ProtocolError(f"unknown request opcode {opcode:#x}")
    if len(frame.data) != REQUESTS[opcode]:
        raise ProtocolError(f"request {opcode:#x} with {len(frame.data)} data bytes, "
                            f"expected {REQUESTS[opcode]}")
    return opcode, (frame.data[0] if frame.data else None)


def gauges_reply(base_id: int, status: int, gauges) -> tuple[Frame, Frame]:
    """The two frames answering 0x0: status and SG0, SG2, SG4; then SG1, SG3, SG5 (int16)."""
    g = [int(v) for v in gauges]
    return (Frame(identifier(base_id, READ_GAUGES), struct.pack(">Hhhh", status, g[0], g[2], g[4])),
            Frame(identifier(base_id, GAUGES_SECOND), struct.pack(">hhh", g[1], g[3], g[5])))


def parse_gauges(first: bytes, second: bytes) -> tuple[int, tuple[int, ...]]:
    """``(status, (SG0..SG5))`` from the two reply payloads of 0x0."""
    _expect(first, 8, READ_GAUGES)
    _expect(second, 6, GAUGES_SECOND)
    status, g0, g2, g4 = struct.unpack(">Hhhh", first)
    g1, g3, g5 = struct.unpack(">hhh", second)
    return status, (g0, g1, g2, g3, g4, g5)


def matrix_row_reply(base_id: int, row_values) -> tuple[Frame, Frame, Frame]:
    """The three frames answering 0x2: float32 pairs (SG0, SG1), (SG2, SG3), (SG4, SG5)."""
    v = [float(x) for x in row_values]
    return tuple(Frame(identifier(base_id, opcode), struct.pack(">ff", v[2 * k], v[2 * k + 1]))
                 for k, opcode in enumerate((READ_MATRIX, MATRIX_SECOND, MATRIX_THIRD)))


def parse_matrix_row(payloads: list[bytes]) -> tuple[float, ...]:
    """The six float32 values of a matrix row from the three reply payloads of 0x2."""
    values = []
    for payload, opcode in zip(payloads, (READ_MATRIX, MATRIX_SECOND, MATRIX_THIRD)):
        _expect(payload, 8, opcode)
        values += struct.unpack(">ff", payload)
    return tuple(values)


def serial_reply(base_id: int, serial: str) -> Frame:
    raw = serial.encode("ascii")
    if len(raw) > 8:
        raise ProtocolError(f"serial number '{serial}' is longer than 8 characters")
    return Frame(identifier(base_id, SERIAL_NUMBER), raw.ljust(8, b"\0"))


def parse_serial(payload: bytes) -> str:
    _expect(payload, 8, SERIAL_NUMBER)
    return payload.rstrip(b"\0").decode("ascii", errors="replace")


def calibration_reply(base_id: int, index: int) -> Frame:
    return Frame(identifier(base_id, SET_CALIBRATION), bytes([index]))


def parse_calibration(payload: bytes) -> int:
    _expect(payload, 1, SET_CALIBRATION)
    return payload[0]


def counts_reply(base_id: int, counts_per_force: int, counts_per_torque: int) -> Frame:
    return Frame(identifier(base_id, COUNTS_PER_UNIT),
                 struct.pack(">II", counts_per_force, counts_per_torque))


def parse_counts(payload: bytes) -> tuple[int, int]:
    _expect(payload, 8, COUNTS_PER_UNIT)
    return struct.unpack(">II", payload)


def units_reply(base_id: int, force_unit: int, torque_unit: int) -> Frame:
    return Frame(identifier(base_id, UNITS), bytes([force_unit, torque_unit]))


def parse_units(payload: bytes) -> tuple[int, int]:
    _expect(payload, 2, UNITS)
    force, torque = payload
    if force not in FORCE_UNITS or torque not in TORQUE_UNITS:
        raise ProtocolError(f"unknown unit codes force {force}, torque {torque}")
    return force, torque


def firmware_reply(base_id: int, major: int, minor: int, build: int) -> Frame:
    return Frame(identifier(base_id, FIRMWARE_VERSION), struct.pack(">BBH", major, minor, build))


def parse_firmware(payload: bytes) -> tuple[int, int, int]:
    _expect(payload, 4, FIRMWARE_VERSION)
    return struct.unpack(">BBH", payload)


def describe_status(status: int) -> list[str]:
    """Names of the bits set in a status word."""
    return [name for bit, name in STATUS_BITS.items() if status & (1 << bit)]


def frame_bits(data_length: int) -> int:
    """Bits on the wire of a classic base-format data frame with ``data_length`` bytes: 44 bits of
    framing plus the data, worst-case bit stuffing over the stuffed region, and 3 bits of
    interframe space."""
    stuffed = 34 + 8 * data_length
    return 44 + 8 * data_length + (stuffed - 1) // 4 + 3


#: Bits on the wire of one gauge reading: the request and its two reply frames.
GAUGE_READING_BITS = frame_bits(0) + frame_bits(8) + frame_bits(6)


def _expect(payload: bytes, length: int, opcode: int) -> None:
    if len(payload) != length:
        raise ProtocolError(f"reply {opcode:#x} with {len(payload)} data bytes, expected {length}")
