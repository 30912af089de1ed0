"""``fsw-ident inspect`` of a recording that is not a load test lists what it holds (every topic
with its type, message count, first and last log time and rate, as ``ros2 bag info``) and says
what a load test would need, with exit code 0; ``fit`` still refuses it."""

import json

import pytest
from mcap.writer import IndexType, Writer

from fsw_ident.cli import main
from fsw_ident.logs.inventory import recording_inventory

START = 1_700_000_000_000_000_000
STRING = b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00"       # std_msgs/msg/String "hi" in CDR


def _other_recording(path, **options):
    """100 messages at 100 Hz on /chatter and one on /camera/info, 0.5 s in."""
    with open(path, "wb") as stream:
        writer = Writer(stream, **options)
        writer.start(profile="ros2", library="tests")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        chatter = writer.register_channel("/chatter", "cdr", schema, {})
        info = writer.register_channel("/camera/info", "cdr", schema, {})
        for k in range(100):
            writer.add_message(chatter, START + k * 10_000_000, STRING, START + k * 10_000_000)
            if k == 50:
                writer.add_message(info, START + 500_000_000, STRING, START + 500_000_000)
        writer.finish()
    return path


@pytest.mark.parametrize("options", [{}, {"index_types": IndexType.CHUNK},
                                     {"use_chunking": False}, {"repeat_channels": False}])
def test_the_inventory_gives_every_topic_its_count_and_span(tmp_path, options):
    inventory = recording_inventory([_other_recording(tmp_path / "other.mcap", **options)])
    entries = {entry.topic: entry for entry in inventory.topics}
    assert list(entries) == ["/camera/info", "/chatter"] and inventory.warnings == []
    chatter = entries["/chatter"]
    assert (chatter.message_type, chatter.count) == ("std_msgs/msg/String", 100)
    assert (chatter.first_log_ns, chatter.last_log_ns) == (START, START + 990_000_000)
    assert chatter.rate_hz == pytest.approx(100.0)
    assert entries["/camera/info"].count == 1 and entries["/camera/info"].rate_hz is None


def test_two_files_add_up(tmp_path):
    first = _other_recording(tmp_path / "a.mcap")
    inventory = recording_inventory([first, first])
    chatter = next(entry for entry in inventory.topics if entry.topic == "/chatter")
    assert chatter.count == 200 and chatter.last_log_ns == START + 990_000_000


def test_inspect_lists_a_recording_that_is_not_a_load_test(tmp_path, capsys):
    path = _other_recording(tmp_path / "other.mcap")
    assert main(["inspect", str(path), "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["load_test"] is False
    chatter = document["topics"]["/chatter"]
    assert (chatter["topic"], chatter["type"], chatter["count"]) == (
        "/chatter", "std_msgs/msg/String", 100)
    assert chatter["first_log_time_ns"] == START
    assert chatter["last_log_time_ns"] == START + 990_000_000
    assert any("no messages on topic /ft_sensor/wrench" in w for w in document["warnings"])
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "/chatter" in out and "/camera/info" in out
    assert "warning: not a static load test recording" in out


def test_fit_still_refuses_it(tmp_path, capsys):
    path = _other_recording(tmp_path / "other.mcap")
    assert main(["fit", str(path), "-o", str(tmp_path / "k.json")]) == 2
    assert "no messages on topic /joint_states" in capsys.readouterr().err
    assert not (tmp_path / "k.json").exists()
