"""The MCAP writer: byte for byte the file of the mcap package's Writer fed one message per call."""

import numpy as np
import pytest
from reference_mcap import ReferenceWriter

from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_reader import read_log
from fsw_ident.logs.mcap_writer import LogWriter, TopicData

NAMES = ("joint_1", "joint_2", "joint_3")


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
