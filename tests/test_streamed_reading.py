"""The streamed reading of recordings (fsw_ident.logs.recording_stream) on what a single pass over
the chunks can get wrong: a topic's file read before the joint states' file, and statistics
whose values drift through the recording, found again in further readings."""

import json
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from synthetic import TINY, TRUE_K

from fsw_ident.cli import main
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_reader import LogStream
from fsw_ident.logs.mcap_writer import LogWriter, TopicData, write_log
from fsw_ident.logs.plateaus import noise_level
from fsw_ident.logs.recording_stream import read_recording
from fsw_ident.rig.load_test import simulate_static_test


@pytest.fixture(scope="module")
def topics(robot):
    return simulate_static_test(robot, TINY, TRUE_K, np.random.default_rng(11),
                                target_frame="tracker_target")


def _part(topic, first_ns, last_ns):
    keep = (topic.stamp_ns >= first_ns) & (topic.stamp_ns < last_ns)
    return replace(topic, stamp_ns=topic.stamp_ns[keep],
                   arrays={k: v[keep] for k, v in topic.arrays.items()})


def _fit(capsys, *logs):
    out = Path(tempfile.mkdtemp()) / "k.json"
    code = main(["fit", *map(str, logs), "--target-frame", "tracker_target", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads(out.read_text())


def test_a_wrench_file_read_before_the_joint_states_loses_no_sample(capsys, tmp_path, topics):
    # the F/T computer's recorder starts first and splits its bag; the robot's starts later
    start = min(int(t.stamp_ns[0]) for t in topics)
    wrench = [t for t in topics if t.topic == "/ft_sensor/wrench"]
    split = start + 30 * 10 ** 9
    first = write_log(tmp_path / "wrench-0.mcap", [_part(t, 0, split) for t in wrench])
    second = write_log(tmp_path / "wrench-1.mcap", [_part(t, split, 2 ** 62) for t in wrench])
    robot_side = write_log(tmp_path / "robot.mcap", [
        _part(t, start + 2 * 10 ** 8, 2 ** 62) for t in topics
        if t.topic != "/ft_sensor/wrench"])
    whole = write_log(tmp_path / "whole.mcap", [
        t if t.topic == "/ft_sensor/wrench" else _part(t, start + 2 * 10 ** 8, 2 ** 62)
        for t in topics])
    split_fit, whole_fit = _fit(capsys, first, second, robot_side), _fit(capsys, whole)
    assert split_fit["plateaus"] == whole_fit["plateaus"]
    np.testing.assert_allclose(split_fit["k_theta"], whole_fit["k_theta"], rtol=1e-12)


def test_a_wrench_noise_that_changes_midway_is_found_exactly(capsys, tmp_path):
    # 10 min, the sensor's noise ten times larger after 4 min: the survey's first reading loses
    # the ranks of its medians and trims; further readings find them, all in the same ones
    rng = np.random.default_rng(0)
    t0, seconds = 1_700_000_000 * 10 ** 9, 600.0
    joint_time = np.arange(0, seconds, 1 / 100)
    pose = np.floor(joint_time / 60.0)
    q = np.radians(10.0) * (pose + np.clip((joint_time % 60.0) / 5.0, 0, 1))[:, None] * np.ones(6)
    wrench_time = np.arange(0, seconds, 1 / 1000)
    noise = np.where(wrench_time < 240.0, 1.0, 10.0)
    wrench = (100.0 * ((wrench_time % 60.0) > 30.0))[:, None] \
        + noise[:, None] * rng.normal(size=(len(wrench_time), 6))
    names = tuple(f"joint_{k}" for k in range(1, 7))
    log = write_log(tmp_path / "drift.mcap", [
        TopicData("/joint_states", cdr.JOINT_STATE, (t0 + joint_time * 1e9).astype(np.int64), "",
                  {"position": q, "velocity": np.zeros((len(q), 0)),
                   "effort": np.zeros((len(q), 0))}, names),
        TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED,
                  (t0 + wrench_time * 1e9).astype(np.int64), "ft_sensor", {"wrench": wrench})])
    code = main(["inspect", str(log), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    np.testing.assert_allclose(json.loads(out)["wrench_noise"], noise_level(wrench), rtol=1e-12)


def test_tf_between_two_model_frames_is_not_kept(tmp_path, topics, robot):
    # robot_state_publisher's /tf at the joint states' rate: the robot's own links, which
    # nothing reads; a transform to a frame the model does not have is kept
    stamps = topics[0].stamp_ns[::10]
    message = cdr.encode_tf_message(int(stamps[0]), [
        ("link_1", "link_2", (0.0, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0)),
        ("base_link", "laser_tracker", (1.0, 2.0, 0.5), (0.0, 0.0, 0.0, 1.0))])
    log = write_log(tmp_path / "tf.mcap", list(topics) + [TopicData(
        "/tf", cdr.TF_MESSAGE, stamps, "", {}, encoded=[message] * len(stamps))])
    recording = read_recording([log], robot_joints=robot.joint_names, robot_name=robot.name,
                               robot_frames=frozenset(robot.frames))
    assert [(t.parent, t.child, len(t.stamp)) for t in recording.transforms] == [
        ("base_link", "laser_tracker", len(stamps))]
    everything = read_recording([log], robot_joints=robot.joint_names, robot_name=robot.name)
    assert len(everything.transforms) == 2


def test_a_log_that_is_not_a_regular_file_is_one_line(capsys):
    code = main(["inspect", "/dev/null"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "/dev/null: not a regular file (a pipe or a device)" in err


def test_a_file_cut_off_before_its_summary_is_still_placed_by_its_first_log_time(tmp_path,
                                                                                topics):
    # a recorder that crashed and was restarted: the cut file comes first in time
    with LogWriter(tmp_path / "whole.mcap", chunk_size=4096) as writer:
        writer.write_interleaved(list(topics))
    data = (tmp_path / "whole.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * 0.97)])
    first = min(int(t.stamp_ns[0]) for t in topics)
    for path in (tmp_path / "whole.mcap", cut):
        with LogStream(path, {}) as stream:
            assert stream.first_log_time() == first
    (tmp_path / "header-only.mcap").write_bytes(data[:20])
    with LogStream(tmp_path / "header-only.mcap", {}) as stream:
        assert stream.first_log_time() is None


def _same(a, b, where=""):
    """Equal to the last bit: dataclasses field by field, arrays element by element."""
    if hasattr(a, "__dataclass_fields__"):
        assert type(a) is type(b), where
        for name in a.__dataclass_fields__:
            _same(getattr(a, name), getattr(b, name), f"{where}.{name}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _same(a[key], b[key], f"{where}[{key}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b, where


def _small_batches(monkeypatch):
    """Batches of a few 4 kB chunks: a short recording is read in many."""
    from fsw_ident.logs import mcap_chunks
    monkeypatch.setattr(mcap_chunks, "_BATCH_BYTES", 32 << 10)


def _written(path, topics):
    with LogWriter(path, chunk_size=4096) as writer:
        writer.write_interleaved(list(topics))
    return path


def test_a_recording_whose_blocks_the_survey_kept_is_not_read_again(
        tmp_path, topics, robot, monkeypatch):
    # two files in many batches: kept whole (decoded once) or, a byte over the budget or the
    # files' size, read twice; the same recording either way
    from fsw_ident.logs import mcap_reader, recording_survey
    _small_batches(monkeypatch)
    middle = int(np.median(np.concatenate([t.stamp_ns for t in topics])))
    paths = [_written(tmp_path / "a.mcap", [_part(t, 0, middle) for t in topics]),
             _written(tmp_path / "b.mcap", [_part(t, middle, 2 ** 62) for t in topics])]
    decoded, kept = [], []
    original = mcap_reader._Reader._decode_batch
    monkeypatch.setattr(mcap_reader._Reader, "_decode_batch",
                        lambda self, group: decoded.append(1) or original(self, group))

    class Kept(recording_survey._Kept):
        def __init__(self, budget, files_bytes):
            super().__init__(budget, files_bytes)
            kept.append(self)

    monkeypatch.setattr(recording_survey, "_Kept", Kept)

    def read(budget, files_bytes=1 << 40):
        monkeypatch.setattr(recording_survey, "KEPT_BYTES", budget)
        monkeypatch.setattr(recording_survey, "KEPT_FILES_BYTES", files_bytes)
        decoded.clear()
        recording = read_recording(paths, robot_joints=robot.joint_names,
                                   robot_name=robot.name)
        return recording, len(decoded)

    once, batches = read(1 << 40)
    assert batches >= 10 and kept[-1].batches == []        # taken, and let go
    everything = kept[-1].size
    files = sum(path.stat().st_size for path in paths)
    for budget, files_bytes in ((0, files), (everything - 1, files), (everything, files - 1)):
        twice, count = read(budget, files_bytes)
        assert count == 2 * batches and kept[-1].batches is None
        _same(once.plateaus, twice.plateaus)
        _same(once.joint_states, twice.joint_states)
        assert once.warnings == twice.warnings
    assert read(everything, files)[1] == batches


def test_joint_states_some_of_whose_messages_have_no_efforts_are_not_held_whole(
        tmp_path, topics, robot, monkeypatch):
    # the first half of the messages without efforts, the rest with: no efforts, as the reader
    # that held whole topics read them, and read a batch at a time
    from fsw_ident.logs import recording_survey
    _small_batches(monkeypatch)
    states = next(t for t in topics if t.topic == "/joint_states")
    middle = int(states.stamp_ns[len(states.stamp_ns) // 2])

    def without_efforts(part):
        return replace(part, arrays={**part.arrays, "effort": np.zeros((len(part.stamp_ns), 0))})

    others = [t for t in topics if t is not states]
    some = _written(tmp_path / "some.mcap", others + [
        without_efforts(_part(states, 0, middle)), _part(states, middle, 2 ** 62)])
    none = _written(tmp_path / "none.mcap", others + [without_efforts(states)])
    held = []
    original = recording_survey._held
    monkeypatch.setattr(recording_survey, "_held",
                        lambda t, dropped: held.append(t.topic) or original(t, dropped))
    found = [read_recording([path], robot_joints=robot.joint_names, robot_name=robot.name)
             for path in (some, none)]
    assert held == []
    assert found[0].plateaus.effort is None
    _same(found[0].plateaus, found[1].plateaus)
