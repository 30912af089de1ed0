"""MCAP files of every shape the specification allows and rosbag2 writes, read with the
messages they hold: written by the mcap package's own Writer with rosbag2's storage presets
(``fastwrite``, ``zstd_fast``, ``zstd_small``) and options (``noMessageIndex``,
``noRepeatedChannels``, ``noRepeatedSchemas``, ``noChunkIndex``, ``noStatistics``,
``noSummaryOffsets``, no compression, lz4, small chunks). A chunk whose index lists no message
index is read whole, as the specification asks; channels the summary does not repeat are taken
from the data section."""

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType

from fsw_ident.logs import cdr, read_log
from reference_mcap import ReferenceWriter
from test_mcap_log import WANTED, _topics, _values

#: The index types the mcap Writer writes when rosbag2's ``noMessageIndex`` is set.
NO_MESSAGE_INDEX = IndexType.CHUNK | IndexType.ATTACHMENT | IndexType.METADATA
SHAPES = {
    "default": {},
    "fastwrite (noChunking, noCRC)": {"use_chunking": False, "enable_crcs": False},
    "zstd_fast (noCRC)": {"enable_crcs": False},
    "zstd_small (4 MiB chunks)": {"chunk_size": 4 << 20},
    "noMessageIndex": {"index_types": NO_MESSAGE_INDEX},
    "noMessageIndex, small chunks": {"index_types": NO_MESSAGE_INDEX, "chunk_size": 2048},
    "noRepeatedChannels and Schemas": {"repeat_channels": False, "repeat_schemas": False},
    "noRepeatedChannels, noMessageIndex": {"repeat_channels": False,
                                           "index_types": NO_MESSAGE_INDEX},
    "noChunkIndex": {"index_types": IndexType.NONE},
    "noStatistics, noSummaryOffsets": {"use_statistics": False, "use_summary_offsets": False},
    "nothing in the summary": {"index_types": IndexType.NONE, "repeat_channels": False,
                               "repeat_schemas": False, "use_statistics": False,
                               "use_summary_offsets": False},
    "no compression": {"compression": CompressionType.NONE},
    "lz4": {"compression": CompressionType.LZ4},
    "data section CRC": {"enable_data_crcs": True},
}


@pytest.mark.parametrize("shape", SHAPES)
def test_every_shape_reads_with_its_messages(tmp_path, shape):
    topics = _topics(1200)
    path = tmp_path / "shape.mcap"
    writer = ReferenceWriter(path, **{"chunk_size": 64 << 10, **SHAPES[shape]})
    writer.write_interleaved(topics)
    writer.close()
    log = read_log(path, WANTED)
    assert log.warnings == []
    assert {topic: info.count for topic, info in log.topics.items()} == {
        topic.topic: len(topic.stamp_ns) for topic in topics}
    for topic, name in (("/ft_sensor/wrench", "wrench"), ("/joint_states", "effort"),
                        ("/tracker/point", "point")):
        written = next(t for t in topics if t.topic == topic)
        stamps = np.concatenate([g.stamp for g in log.decoded[topic].groups])
        order = np.argsort(stamps, kind="stable")
        np.testing.assert_array_equal(_values(log, topic, name)[order], written.arrays[name])
        # seconds as float64 near 1.7e9 s: to a fraction of a microsecond
        np.testing.assert_allclose(stamps[order], written.stamp_ns * 1e-9, rtol=0, atol=1e-6)


def test_a_topic_of_another_type_is_refused_in_the_data_section_too(tmp_path):
    path = tmp_path / "other.mcap"
    writer = ReferenceWriter(path, repeat_channels=False, index_types=NO_MESSAGE_INDEX)
    writer.write_serialized("/joint_states", cdr.POINT_STAMPED, None, [1, 2],
                            [bytes(next(t for t in _topics(20)
                                        if t.topic == "/tracker/point").rows()[0])] * 2)
    writer.close()
    with pytest.raises(Exception, match="topic /joint_states has type geometry_msgs/msg/Point"):
        read_log(path, WANTED)


def _rewritten(source, path, **options):
    """``source`` copied record by record into ``path`` by the mcap package's Writer."""
    from mcap.reader import make_reader
    from mcap.writer import Writer
    with open(source, "rb") as stream, open(path, "wb") as out:
        writer = Writer(out, **options)
        writer.start(profile="ros2", library="rosbag2 shapes")
        schemas, channels = {}, {}
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id],
                    channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()
    return path


@pytest.mark.parametrize("shape", ["noMessageIndex", "noRepeatedChannels, noMessageIndex",
                                   "fastwrite (noChunking, noCRC)"])
def test_the_sample_in_rosbag2s_shapes_fits_as_it_is(tmp_path, shape):
    import json

    import fsw_ident
    from reference_outputs import REFERENCE, SAMPLE
    path = _rewritten(SAMPLE, tmp_path / "sample.mcap", **SHAPES[shape])
    frame = fsw_ident.fit_recordings([path], target_frame="tracker_target").to_frame()
    written = json.loads((REFERENCE / "stiffness.json").read_text())
    np.testing.assert_allclose(frame["k_theta"], written["k_theta"], rtol=1e-9)


@pytest.mark.parametrize("content_size", [True, False])
def test_messages_compressed_one_by_one_are_read(tmp_path, content_size):
    """rosbag2's ``--compression-mode message``: each payload a zstd frame (which may or may
    not state its size), the chunks not compressed."""
    import zstandard
    topics = _topics(600)
    compress = zstandard.ZstdCompressor(write_content_size=content_size).compress
    path = tmp_path / "message-compressed.mcap"
    writer = ReferenceWriter(path, compression=CompressionType.NONE)
    for topic in topics:
        writer.write_serialized(topic.topic, topic.message_type, None, topic.log_times(),
                                [compress(bytes(row)) for row in topic.rows()])
    writer.close()
    log = read_log(path, WANTED)
    for topic, name in (("/ft_sensor/wrench", "wrench"), ("/joint_states", "position")):
        written = next(t for t in topics if t.topic == topic)
        np.testing.assert_array_equal(_values(log, topic, name), written.arrays[name])


def test_a_damaged_compressed_message_is_refused_with_its_topic(tmp_path):
    import zstandard
    topic = _topics(20)[0]
    frames = [zstandard.ZstdCompressor().compress(bytes(row)) for row in topic.rows()]
    frames[3] = frames[3][:8]
    path = tmp_path / "damaged.mcap"
    writer = ReferenceWriter(path)
    writer.write_serialized(topic.topic, topic.message_type, None, topic.log_times(), frames)
    writer.close()
    with pytest.raises(Exception, match="topic /ft_sensor/wrench: a message compressed with zstd "
                                        r"\(rosbag2 --compression-mode message\) does not"):
        read_log(path, WANTED)
