"""The MCAP log layer: CDR codec, bulk reader, writer, independent decoders, cut-off files."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from fsw_ident.errors import InputError
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_reader import read_log
from fsw_ident.logs.mcap_writer import MESSAGE_DEFINITIONS, TopicData, write_log

NAMES = tuple(f"joint_{i}" for i in range(1, 7))
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
text = st.text(st.characters(codec="utf-8", exclude_characters="\0"), max_size=12)


@settings(max_examples=100, deadline=None)
@given(frame=text, names=st.lists(text, min_size=0, max_size=7, unique=True),
       count=st.integers(1, 5), data=st.data())
def test_joint_state_round_trip(frame, names, count, data):
    n = len(names)
    position = data.draw(arrays(float, (count, n), elements=finite))
    effort = data.draw(arrays(float, (count, data.draw(st.sampled_from([0, n]))), elements=finite))
    stamps = data.draw(arrays(np.int64, count,
                              elements=st.integers(-2 ** 31 * 10 ** 9, 2 ** 31 * 10 ** 9 - 1)))
    rows = cdr.encode_messages(cdr.JOINT_STATE, stamps, frame, {
        "position": position, "velocity": np.zeros((count, 0)), "effort": effort}, tuple(names))
    (group,) = cdr.decode_messages(cdr.JOINT_STATE, rows)
    assert group.layout.frame_id == frame and group.layout.names == tuple(names)
    np.testing.assert_array_equal(group.arrays["position"], position)
    np.testing.assert_array_equal(group.arrays["effort"], effort)
    seconds, nanoseconds = np.divmod(stamps, 10 ** 9)
    np.testing.assert_allclose(group.stamp, seconds + nanoseconds * 1e-9, rtol=1e-15)


@given(frames=st.lists(text, min_size=1, max_size=4),
       wrench=arrays(float, (4, 6), elements=finite))
def test_messages_of_several_layouts_decode_apart(frames, wrench):
    rows = np.concatenate([cdr.encode_messages(cdr.WRENCH_STAMPED, np.arange(4), frame,
                                               {"wrench": wrench}) for frame in frames[:1]])
    groups = cdr.decode_messages(cdr.WRENCH_STAMPED, rows)
    np.testing.assert_array_equal(groups[0].arrays["wrench"], wrench)
    # two frame ids of the same length interleaved: two layouts, each message in one of them
    a = cdr.encode_messages(cdr.WRENCH_STAMPED, np.arange(4), "aa", {"wrench": wrench})
    b = cdr.encode_messages(cdr.WRENCH_STAMPED, np.arange(4), "bb", {"wrench": -wrench})
    mixed = np.empty((8, a.shape[1]), dtype=np.uint8)
    mixed[0::2], mixed[1::2] = a, b
    first, second = cdr.decode_messages(cdr.WRENCH_STAMPED, mixed)
    assert (first.layout.frame_id, second.layout.frame_id) == ("aa", "bb")
    np.testing.assert_array_equal(first.index, [0, 2, 4, 6])
    np.testing.assert_array_equal(second.arrays["wrench"], -wrench)


def test_stamps_beyond_the_int32_seconds_are_refused():
    with pytest.raises(ValueError, match="int32"):
        cdr.encode_messages(cdr.POINT_STAMPED, np.array([2 ** 31 * 10 ** 9]), "",
                            {"point": np.zeros((1, 3))})


def test_known_bytes_of_a_point():
    rows = cdr.encode_messages(cdr.POINT_STAMPED, np.array([1_000_000_002]), "map",
                               {"point": np.array([[1.0, 2.0, 3.0]])})
    expected = (b"\x00\x01\x00\x00" + b"\x01\x00\x00\x00" + b"\x02\x00\x00\x00"
                + b"\x04\x00\x00\x00map\x00"    # 16 bytes after the header: aligned for float64
                + np.array([1.0, 2.0, 3.0], "<f8").tobytes())
    assert rows[0].tobytes() == expected


def test_truncated_or_garbled_messages_are_refused():
    with pytest.raises(cdr.CdrError):
        cdr.parse_layout(cdr.POINT_STAMPED, b"\x00\x01\x00\x00\x01\x00")
    with pytest.raises(cdr.CdrError, match="bytes left"):
        rows = cdr.encode_messages(cdr.POINT_STAMPED, np.array([0]), "", {"point": np.ones((1, 3))})
        cdr.parse_layout(cdr.POINT_STAMPED, rows[0].tobytes() + b"\0" * 8)


def _topics(count=3000):
    rng = np.random.default_rng(0)
    stamps = 1_700_000_000_000_000_000 + np.arange(count) * 1_000_000
    return [
        TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED, stamps, "ft_sensor",
                  {"wrench": rng.normal(size=(count, 6))}),
        TopicData("/joint_states", cdr.JOINT_STATE, stamps[::2], "",
                  {"position": rng.normal(size=(count // 2, 6)),
                   "velocity": np.zeros((count // 2, 0)),
                   "effort": rng.normal(size=(count // 2, 6))}, NAMES),
        TopicData("/tracker/point", cdr.POINT_STAMPED, stamps[::10], "base_link",
                  {"point": rng.normal(size=(count // 10, 3))}),
    ]


WANTED = {"/ft_sensor/wrench": cdr.WRENCH_STAMPED, "/joint_states": cdr.JOINT_STATE,
          "/tracker/point": cdr.POINT_STAMPED}


def _values(log, topic, name):
    return np.concatenate([g.arrays[name] for g in log.decoded[topic].groups])


def test_our_files_read_back_with_us_and_with_mcap_ros2_support(tmp_path):
    topics = _topics()
    path = write_log(tmp_path / "log.mcap", topics)
    log = read_log(path, WANTED)
    assert log.warnings == []
    assert {t: i.count for t, i in log.topics.items()} == {
        "/ft_sensor/wrench": 3000, "/joint_states": 1500, "/tracker/point": 300}
    np.testing.assert_array_equal(_values(log, "/ft_sensor/wrench", "wrench"),
                                  topics[0].arrays["wrench"])
    np.testing.assert_array_equal(_values(log, "/joint_states", "effort"),
                                  topics[1].arrays["effort"])
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = {"/ft_sensor/wrench": [], "/joint_states": [], "/tracker/point": []}
        for _, channel, _, message in reader.iter_decoded_messages():
            decoded[channel.topic].append(message)
    wrench = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                        m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                       for m in decoded["/ft_sensor/wrench"]])
    np.testing.assert_array_equal(wrench, topics[0].arrays["wrench"])
    first = decoded["/joint_states"][0]
    assert tuple(first.name) == NAMES and first.header.frame_id == ""
    np.testing.assert_array_equal(first.effort, topics[1].arrays["effort"][0])
    point = decoded["/tracker/point"][-1]
    assert point.header.frame_id == "base_link"
    assert point.header.stamp.sec == int(topics[2].stamp_ns[-1] // 10 ** 9)


def test_files_written_by_mcap_ros2_support_read_with_us(tmp_path):
    path = tmp_path / "ros2.mcap"
    rng = np.random.default_rng(1)
    position = rng.normal(size=(50, 6))
    with open(path, "wb") as stream:
        writer = Ros2Writer(stream)
        schema = writer.register_msgdef(cdr.JOINT_STATE, MESSAGE_DEFINITIONS[cdr.JOINT_STATE])
        for k in range(50):
            writer.write_message("/joint_states", schema, {
                "header": {"stamp": {"sec": 100 + k, "nanosec": 500}, "frame_id": "base"},
                "name": list(NAMES), "position": position[k].tolist(), "velocity": [],
                "effort": []}, log_time=k, publish_time=k)
        writer.finish()
    log = read_log(path, {"/joint_states": cdr.JOINT_STATE})
    np.testing.assert_array_equal(_values(log, "/joint_states", "position"), position)
    stamps = np.concatenate([g.stamp for g in log.decoded["/joint_states"].groups])
    np.testing.assert_allclose(stamps, 100 + np.arange(50) + 500e-9)


def test_a_cut_off_recording_is_read_up_to_its_last_complete_chunk(tmp_path):
    path = write_log(tmp_path / "log.mcap", _topics(60_000))
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    log = read_log(cut, WANTED)
    assert len(log.warnings) == 1 and "cut off" in log.warnings[0]
    wrench = _values(log, "/ft_sensor/wrench", "wrench")
    assert 0 < len(wrench) < 60_000
    np.testing.assert_array_equal(wrench, _topics(60_000)[0].arrays["wrench"][:len(wrench)])
    assert f"with {sum(info.count for info in log.topics.values())} messages" in log.warnings[0]


def test_files_that_are_not_mcap(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("hello, this is not a recording")
    with pytest.raises(InputError, match="notes.mcap: not an MCAP file"):
        read_log(text, WANTED)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match="not an MCAP file"):
        read_log(empty, WANTED)
    with pytest.raises(InputError, match="no such file"):
        read_log(tmp_path / "missing.mcap", WANTED)


def test_a_topic_of_another_type_is_refused(tmp_path):
    topics = _topics()
    topics[2] = TopicData("/joint_states", cdr.POINT_STAMPED, topics[2].stamp_ns, "base",
                          topics[2].arrays)
    path = write_log(tmp_path / "log.mcap", [topics[0], topics[2]])
    with pytest.raises(InputError, match="topic /joint_states has type "
                                         "geometry_msgs/msg/PointStamped, expected "
                                         "sensor_msgs/msg/JointState"):
        read_log(path, WANTED)


def test_a_writer_that_dies_loses_at_most_the_chunk_it_was_filling(tmp_path):
    from fsw_ident.logs.mcap_writer import LogWriter
    path = tmp_path / "crash.mcap"
    writer = LogWriter(path, chunk_size=64 * 1024)
    wrench = np.random.default_rng(2).normal(size=(20_000, 6))
    writer.write(TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED,
                           np.arange(20_000) * 1_000_000, "ft_sensor", {"wrench": wrench}))
    writer.flush()                  # the process dies here: no summary, no footer
    log = read_log(path, WANTED)
    assert "cut off" in log.warnings[0]
    recovered = _values(log, "/ft_sensor/wrench", "wrench")
    per_chunk = 64 * 1024 // (31 + 84)
    assert 20_000 - 2 * per_chunk < len(recovered) < 20_000
    np.testing.assert_array_equal(recovered, wrench[:len(recovered)])


# -- damaged files: every offset checked, CRCs compared ------------------------------------------

def _layout(path):
    """The ``mcap`` package's reading of a file's summary (chunk indexes) and the summary's
    start, from the footer."""
    data = path.read_bytes()
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    return data, summary.chunk_indexes, int.from_bytes(data[-28:-20], "little")


def _damaged(tmp_path, data, offset, value=None):
    damaged = bytearray(data)
    if value is None:
        damaged[offset] ^= 0x10
    else:
        damaged[offset:offset + len(value)] = value
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(damaged))
    return path


def test_a_bit_flip_in_a_chunk_is_refused_by_its_crc_or_read_with_a_warning(tmp_path):
    path = write_log(tmp_path / "log.mcap", _topics(30_000))
    data, chunks, _ = _layout(path)
    chunk = chunks[1]
    damaged = _damaged(tmp_path, data, chunk.chunk_start_offset + chunk.chunk_length - 100)
    with pytest.raises(InputError, match=rf"damaged.mcap: damaged MCAP file: the chunk at byte "
                                         rf"{chunk.chunk_start_offset} "):
        read_log(damaged, WANTED)
    log = read_log(damaged, WANTED, check_crc=False)
    assert any(f"chunk at byte {chunk.chunk_start_offset} fails its CRC check" in warning
               for warning in log.warnings)


def test_the_summary_crc_is_checked_and_offsets_are_checked_without_it(tmp_path):
    path = write_log(tmp_path / "log.mcap", _topics(30_000))
    data, chunks, summary_start = _layout(path)
    far = (len(data) * 4).to_bytes(8, "little")
    where = data.index(chunks[0].chunk_start_offset.to_bytes(8, "little"), summary_start)
    damaged = _damaged(tmp_path, data, where, far)      # the chunk index's chunk start offset
    with pytest.raises(InputError, match="the summary fails its CRC check"):
        read_log(damaged, WANTED)
    with pytest.raises(InputError, match="outside the data section"):
        read_log(damaged, WANTED, check_crc=False)


def test_a_message_index_pointing_beyond_its_chunk_is_refused(tmp_path):
    path = write_log(tmp_path / "log.mcap", _topics(30_000))
    data, chunks, _ = _layout(path)
    index = chunks[0].message_index_offsets
    channel = min(index)
    entry = index[channel] + 9 + 2 + 4 + 8            # the first entry's offset in the chunk
    damaged = _damaged(tmp_path, data, entry, (1 << 40).to_bytes(8, "little"))
    with pytest.raises(InputError, match=f"message index of channel {channel} of the chunk at "
                                         f"byte {chunks[0].chunk_start_offset} points beyond"):
        read_log(damaged, WANTED)
    damaged = _damaged(tmp_path, data, entry, (17).to_bytes(8, "little"))   # not a record start
    with pytest.raises(InputError, match="not a message of it"):
        read_log(damaged, WANTED)


def test_the_data_section_crc_is_checked_when_the_writer_stored_one(tmp_path):
    from mcap.writer import Writer
    path = tmp_path / "crc.mcap"
    rows = cdr.encode_messages(cdr.WRENCH_STAMPED, np.arange(100) * 10 ** 6 + 10 ** 18, "s",
                               {"wrench": np.ones((100, 6))})
    with path.open("wb") as stream:
        writer = Writer(stream, enable_data_crcs=True)
        writer.start(profile="ros2")
        schema = writer.register_schema(cdr.WRENCH_STAMPED, "ros2msg",
                                        MESSAGE_DEFINITIONS[cdr.WRENCH_STAMPED].encode())
        channel = writer.register_channel("/ft_sensor/wrench", "cdr", schema)
        for k, row in enumerate(rows):
            writer.add_message(channel, k, bytes(row), k)
        writer.finish()
    assert read_log(path, WANTED).warnings == []
    data, chunks, _ = _layout(path)
    # the log time of a message index entry: read by nothing, covered by the data section CRC
    entry = chunks[0].message_index_offsets[channel] + 9 + 2 + 4
    with pytest.raises(InputError, match="the data section fails its CRC check"):
        read_log(_damaged(tmp_path, data, entry), WANTED)


def test_a_damaged_complete_chunk_of_a_cut_off_recording_is_refused_not_skipped(tmp_path):
    path = write_log(tmp_path / "log.mcap", _topics(30_000))
    data, chunks, _ = _layout(path)
    chunk = chunks[0]
    cut = bytearray(data[:chunks[-1].chunk_start_offset + 100])
    cut[chunk.chunk_start_offset + chunk.chunk_length - 100] ^= 0x10
    (tmp_path / "cut.mcap").write_bytes(bytes(cut))
    with pytest.raises(InputError, match=f"chunk at byte {chunk.chunk_start_offset}"):
        read_log(tmp_path / "cut.mcap", WANTED)


def test_stamps_that_do_not_advance_are_refused_with_the_topic(tmp_path):
    from fsw_ident.logs.recording_stream import read_recording
    topics = _topics(3000)
    topics[0].stamp_ns = np.full(3000, topics[0].stamp_ns[0])
    topics[0].log_time_ns = np.full(3000, topics[0].stamp_ns[0])
    deflection = TopicData("/joint_deflection", cdr.JOINT_STATE, topics[1].stamp_ns, "",
                           topics[1].arrays, topics[1].names)
    path = write_log(tmp_path / "log.mcap", topics + [deflection])
    with pytest.raises(InputError, match="topic /ft_sensor/wrench: 2999 of 3000 samples have "
                                         "the time of the one before"):
        read_recording([path])


def test_the_plateau_search_refuses_windows_on_stamps_that_do_not_advance():
    from fsw_ident.logs.plateaus import PlateauSettings, find_poses
    with pytest.raises(InputError, match="do not advance"):
        find_poses(np.zeros(50), np.zeros((50, 6)), PlateauSettings())


def test_fit_refuses_a_crc_mismatch_and_no_crc_check_writes_the_warning(tmp_path, capsys):
    import json
    from pathlib import Path

    from fsw_ident.cli import main
    sample = Path(__file__).resolve().parent.parent / "data" / "samples" / "sample.mcap"
    data, chunks, _ = _layout(sample)
    chunk = chunks[0].chunk_start_offset
    damaged = _damaged(tmp_path, data, chunk + 9 + 24)           # the chunk's stored CRC
    fit = ["fit", str(damaged), "--setup", "joint", "-o", str(tmp_path / "k.json")]
    assert main(fit) == 2
    assert f"the chunk at byte {chunk} fails its CRC check" in capsys.readouterr().err
    assert not (tmp_path / "k.json").exists()
    assert main(fit + ["--no-crc-check"]) == 0
    warnings = json.loads((tmp_path / "k.json").read_text())["warnings"]
    assert any(f"the chunk at byte {chunk} fails its CRC check" in w for w in warnings)



def test_crcs_an_earlier_reading_compared_are_not_compared_again(tmp_path):
    from fsw_ident.logs.mcap_reader import LogStream
    path = write_log(tmp_path / "log.mcap", _topics(30_000))
    data, chunks, _ = _layout(path)
    damaged = _damaged(tmp_path, data, chunks[1].chunk_start_offset + 9 + 24)   # stored CRC
    with pytest.raises(InputError, match="fails its CRC check"):
        read_log(damaged, WANTED)
    with LogStream(damaged, WANTED, crc_checked=True) as stream:
        count = sum(batch["/ft_sensor/wrench"].count for batch in stream.batches())
        assert count == 30_000 and not stream.warnings
