"""The MCAP writer: byte for byte the file of the mcap package's Writer fed one message per call."""

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from fsw_ident import cdr
from fsw_ident.mcap_log import MESSAGE_DEFINITIONS, LogWriter, TopicData, read_log

NAMES = ("joint_1", "joint_2", "joint_3")


class ReferenceWriter:
    """The same calls as :class:`LogWriter`, each message handed to the mcap package's Writer
    by itself (the way the log was written before it was laid out in bulk)."""

    def __init__(self, path, chunk_size=1 << 20, metadata=None):
        self.stream = open(path, "wb")
        self.writer = Writer(self.stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="fsw-toolkit")
        if metadata:
            self.writer.add_metadata("fsw_toolkit", metadata)
        self.schemas, self.channels, self.sequence = {}, {}, {}

    def channel(self, topic, message_type, definition=None, qos=""):
        if topic not in self.channels:
            if message_type not in self.schemas:
                self.schemas[message_type] = self.writer.register_schema(
                    message_type, "ros2msg", (definition or MESSAGE_DEFINITIONS[message_type]
                                              ).encode())
            self.channels[topic] = self.writer.register_channel(
                topic, "cdr", self.schemas[message_type], {"offered_qos_profiles": qos})
            self.sequence[self.channels[topic]] = 0
        return self.channels[topic]

    def add(self, channel, time, payload):
        self.writer.add_message(channel, int(time), bytes(payload), int(time),
                                self.sequence[channel])
        self.sequence[channel] += 1

    def write(self, data):
        channel = self.channel(data.topic, data.message_type)
        for time, payload in zip(data.log_times(), data.rows()):
            self.add(channel, time, payload)

    def write_interleaved(self, topics):
        sources = [(self.channel(t.topic, t.message_type), t.rows(), t.log_times())
                   for t in topics]
        merged = sorted((int(time), k, row) for k, (_, _, times) in enumerate(sources)
                        for row, time in enumerate(times))
        for time, k, row in merged:
            self.add(sources[k][0], time, sources[k][1][row])

    def write_serialized(self, topic, message_type, definition, times, payloads, qos=""):
        channel = self.channel(topic, message_type, definition, qos)
        for time, payload in zip(times, payloads):
            self.add(channel, time, payload)

    def close(self):
        self.writer.finish()
        self.stream.close()


def recording(rng, count):
    """Topics of several layouts: times shared across topics, a topic out of time order, the
    same topic twice, pre-encoded payloads of several lengths."""
    wrench_times = np.sort(rng.integers(0, 10 ** 9, count))
    joint_times = np.sort(rng.choice(wrench_times, count // 2))
    return [
        TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED, wrench_times, "ft_sensor",
                  {"wrench": rng.normal(size=(count, 6))}),
        TopicData("/joint_states", cdr.JOINT_STATE, joint_times, "",
                  {"position": rng.normal(size=(len(joint_times), 3)),
                   "velocity": np.zeros((len(joint_times), 0)),
                   "effort": rng.normal(size=(len(joint_times), 3))}, NAMES),
        TopicData("/tracker/point", cdr.POINT_STAMPED, rng.permutation(wrench_times[:9]),
                  "base_link", {"point": rng.normal(size=(9, 3))}),
        TopicData("/tf_static", cdr.TF_MESSAGE, np.array([0, 5, 5]), "", {},
                  encoded=[b"\x00\x01\x00\x00" + bytes(n) for n in (12, 40, 3)]),
        TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED, wrench_times[:5], "ft_sensor",
                  {"wrench": rng.normal(size=(5, 6))}),
    ]


@pytest.mark.parametrize("chunk_size", [1 << 20, 4096, 333, 1])
@pytest.mark.parametrize("metadata", [None, {"robot": "zk3000_500", "seed": "7"}])
def test_the_bulk_writer_writes_the_mcap_writers_bytes(tmp_path, chunk_size, metadata):
    paths = []
    for kind in (ReferenceWriter, LogWriter):
        rng = np.random.default_rng(11)
        path = tmp_path / f"{kind.__name__}.mcap"
        writer = kind(path, chunk_size, metadata)
        writer.write_interleaved(recording(rng, 700))
        writer.write(recording(rng, 30)[1])
        writer.write_serialized("/plan/markers", "visualization_msgs/msg/Marker", "int32 id\n",
                                np.array([3, 1, 2]), [b"\x00\x01\x00\x00" + bytes(k)
                                                      for k in (4, 8, 4)],
                                "- durability: transient_local\n")
        writer.write(recording(rng, 10)[3])
        writer.write_interleaved(recording(rng, 40))
        writer.close()
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    log = read_log(paths[1], {"/ft_sensor/wrench": cdr.WRENCH_STAMPED})
    assert log.decoded["/ft_sensor/wrench"].count == 700 + 5 + 40 + 5


def test_a_log_without_messages_is_the_mcap_writers_too(tmp_path):
    for kind in (ReferenceWriter, LogWriter):
        writer = kind(tmp_path / f"{kind.__name__}.mcap", metadata={"a": "b"})
        writer.channel("/joint_states", cdr.JOINT_STATE)
        writer.close()
    assert ((tmp_path / "ReferenceWriter.mcap").read_bytes()
            == (tmp_path / "LogWriter.mcap").read_bytes())
