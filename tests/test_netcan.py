"""The sensor's CAN wire codec: property-based round trips and byte-exact frames."""

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw_ident.rig import netcan

base_ids = st.integers(0, 0x7F)
int16 = st.integers(-32768, 32767)
float32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@given(base=base_ids, status=st.integers(0, 0xFFFF), gauges=st.lists(int16, min_size=6,
                                                                      max_size=6))
def test_gauges_round_trip(base, status, gauges):
    first, second = netcan.gauges_reply(base, status, gauges)
    assert first.arbitration_id == (base << 4) | 0x0 and second.arbitration_id == (base << 4) | 1
    assert netcan.parse_gauges(first.data, second.data) == (status, tuple(gauges))


@given(base=base_ids, row=st.lists(float32, min_size=6, max_size=6))
def test_matrix_row_round_trip(base, row):
    frames = netcan.matrix_row_reply(base, row)
    assert [f.opcode for f in frames] == [0x2, 0x3, 0x4]
    assert netcan.parse_matrix_row([f.data for f in frames]) == tuple(row)


@given(base=base_ids, cpf=st.integers(0, 2 ** 32 - 1), cpt=st.integers(0, 2 ** 32 - 1),
       major=st.integers(0, 255), minor=st.integers(0, 255), build=st.integers(0, 65535),
       serial=st.text("ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789", min_size=1, max_size=8),
       units=st.tuples(st.sampled_from(sorted(netcan.FORCE_UNITS)),
                       st.sampled_from(sorted(netcan.TORQUE_UNITS))))
def test_configuration_replies_round_trip(base, cpf, cpt, major, minor, build, serial, units):
    assert netcan.parse_counts(netcan.counts_reply(base, cpf, cpt).data) == (cpf, cpt)
    assert netcan.parse_firmware(netcan.firmware_reply(base, major, minor, build).data) == (
        major, minor, build)
    assert netcan.parse_serial(netcan.serial_reply(base, serial).data) == serial
    assert netcan.parse_units(netcan.units_reply(base, *units).data) == units
    assert netcan.parse_calibration(netcan.calibration_reply(base, minor % 16).data) == minor % 16


@given(base=base_ids, opcode=st.sampled_from(sorted(netcan.REQUESTS)), argument=st.integers(0, 5))
def test_requests_round_trip(base, opcode, argument):
    frame = netcan.request(base, opcode, argument if netcan.REQUESTS[opcode] else None)
    parsed = netcan.parse_request(frame)
    assert parsed == (opcode, argument if netcan.REQUESTS[opcode] else None)
    assert frame.base_id == base


def test_known_frames_byte_for_byte():
    first, second = netcan.gauges_reply(0x7F, 0x8002, [1, -1, 256, 2, -32768, 32767])
    assert first.arbitration_id == 0x7F0 and second.arbitration_id == 0x7F1
    assert first.data == bytes.fromhex("8002 0001 0100 8000".replace(" ", ""))
    assert second.data == bytes.fromhex("ffff 0002 7fff".replace(" ", ""))
    assert netcan.request(0x7F, netcan.READ_MATRIX, 3) == netcan.Frame(0x7F2, b"\x03")
    assert netcan.matrix_row_reply(0x10, [1.0, -2.0, 0, 0, 0, 0])[0].data == struct.pack(
        ">ff", 1.0, -2.0)
    assert netcan.matrix_row_reply(0x10, [1.0] * 6)[0].arbitration_id == 0x102
    assert netcan.counts_reply(0x7F, 1_000_000, 1000).data == bytes.fromhex("000f4240000003e8")
    assert netcan.units_reply(0x7F, 2, 3) == netcan.Frame(0x7F8, b"\x02\x03")
    assert netcan.firmware_reply(0x7F, 2, 3, 117).data == bytes.fromhex("02030075")
    assert netcan.serial_reply(0x7F, "FT31020").data == b"FT31020\0"
    assert netcan.describe_status(0x8012) == ["ADC/DAC reading too high", "supply too high",
                                             "error"]


def test_what_the_codec_refuses():
    with pytest.raises(netcan.ProtocolError, match="base id"):
        netcan.identifier(0x80, 0)
    with pytest.raises(netcan.ProtocolError, match="not a request"):
        netcan.request(0x7F, 0x1)
    with pytest.raises(netcan.ProtocolError, match="needs an argument 0..5"):
        netcan.request(0x7F, netcan.READ_MATRIX, 6)
    with pytest.raises(netcan.ProtocolError, match="expected 8"):
        netcan.parse_gauges(b"\0" * 7, b"\0" * 6)
    with pytest.raises(netcan.ProtocolError, match="unknown request opcode 0x9"):
        netcan.parse_request(netcan.Frame(0x7F9, b""))
    with pytest.raises(netcan.ProtocolError, match="unknown unit"):
        netcan.parse_units(b"\x09\x03")
    with pytest.raises(netcan.ProtocolError, match="do not fit"):
        netcan.Frame(0x7F0, b"\0" * 9)


def test_bits_of_a_gauge_reading_bound_the_sample_rate():
    bits = netcan.frame_bits(0) + netcan.frame_bits(8) + netcan.frame_bits(6)
    assert (netcan.frame_bits(0), netcan.frame_bits(8), netcan.frame_bits(6)) == (55, 135, 115)
    assert 1_000_000 / bits == pytest.approx(3278.7, abs=0.1)
