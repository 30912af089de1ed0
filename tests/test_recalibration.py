"""Recalibration: the drift test, the history and its lock, end to end through the CLI."""

import json
import multiprocessing
import subprocess
import sys
import threading

import numpy as np
import pytest
from conftest import NOMINAL_STIFFNESS, ROOT
from synthetic import TINY, TRUE_K, write_synthetic_log

from fsw_ident.cli import main
from fsw_ident.errors import InputError
from fsw_ident.files import path_seen_from
from fsw_ident.lifecycle.history import INDEX, append_calibration, locked, read_history
from fsw_ident.lifecycle.recalibration import (DRIFTED, NOT_IDENTIFIED, SIGNIFICANT, UNCERTAIN,
                                               UNCHANGED, compare_calibrations)
from fsw_ident.model.stiffness_file import JointStiffness, write_stiffness

NAMES = tuple(f"joint_{i}" for i in range(1, 7))


def run(capsys, *arguments):
    code = main([str(a) for a in arguments])
    out, err = capsys.readouterr()
    return code, out, err


def _stiffness(k, std, **metadata):
    return JointStiffness(NAMES, np.array(k, float), {"k_theta_std": list(std), **metadata})


def test_the_significance_test_by_hand():
    previous = _stiffness([100.0] * 6, [2.0] * 6)
    new = _stiffness([100, 112, 108, 130, 115, 90], [1.5, 1.5, 1.5, 20, 1.5, 1.5],
                     identified=[True] * 6, from_prior=[False] * 5 + [True])
    changes = compare_calibrations(previous, new, z_threshold=3.0, max_change=0.1)
    assert changes[1].z == pytest.approx(12 / 2.5) and changes[1].change == pytest.approx(0.12)
    assert [c.status for c in changes] == [UNCHANGED, DRIFTED, SIGNIFICANT, UNCERTAIN, DRIFTED,
                                           NOT_IDENTIFIED]
    # a previous value without std (the nominal file) counts as exact
    nominal = JointStiffness(NAMES, np.full(6, 100.0))
    assert compare_calibrations(nominal, new, 3.0, 0.1)[1].z == pytest.approx(12 / 1.5)


@pytest.mark.xdist_group("repeated_fits")   # the fixture is made once, on one worker
@pytest.mark.parametrize("setup", ["tracker", "joint"])
def test_no_alarm_on_unchanged_stiffness_across_12_seeds(repeated_fits, setup):
    fits = [c.stiffness() for c in repeated_fits[setup]]
    z, alarms = [], []
    for i in range(len(fits)):
        changes = compare_calibrations(fits[i], fits[(i + 1) % len(fits)], 3.0, 0.1)
        alarms += [c.name for c in changes if c.status == DRIFTED]
        z += [c.z for c in changes]
    z = np.array(z)
    print(f"{setup}: {len(fits)} comparisons, {len(alarms)} alarms, "
          f"{np.count_nonzero(np.abs(z) > 3)} of {z.size} joints with |z| > 3, "
          f"RMS z {np.sqrt(np.mean(z ** 2)):.2f}")
    assert alarms == []
    # the z are honest: about unit variance (a test that only ever says "no" would pass above)
    assert 0.6 < np.sqrt(np.mean(z ** 2)) < 1.5
    assert np.count_nonzero(np.abs(z) > 3) <= 2


@pytest.fixture(scope="module")
def drift_logs(tmp_path_factory, robot):
    folder = tmp_path_factory.mktemp("drift")
    drifted = TRUE_K.copy()
    drifted[2] *= 0.85                                    # joint_3 loses 15 %
    return {"first": write_synthetic_log(folder / "first.mcap", robot, seed=41,
                                         test_protocol=TINY),
            "same": write_synthetic_log(folder / "same.mcap", robot, seed=42,
                                        test_protocol=TINY),
            # the tracker's target on the axis of joint 6 (the TCP): k_6 is not identifiable
            "tcp": write_synthetic_log(folder / "tcp.mcap", robot, seed=42, test_protocol=TINY,
                                       target_frame="tcp"),
            "drifted": write_synthetic_log(folder / "drifted.mcap", robot, k_theta=drifted,
                                           seed=43, test_protocol=TINY),
            "folder": folder}


def test_recalibrate_end_to_end_flags_a_15_percent_drift(capsys, tmp_path, drift_logs):
    first = tmp_path / "first.json"
    assert main(["fit", str(drift_logs["first"]), "--target-frame", "tracker_target", "-o",
                 str(first)]) == 0
    history = tmp_path / "history"
    code, out, err = run(capsys, "recalibrate", drift_logs["same"], "--previous", first,
                         "--history", history)
    assert code == 0, err
    assert "no significant change" in out and DRIFTED not in out
    assert f"wrote {history / 'calibration-0001.json'}" in out
    # the next one compares with the history's latest by default
    code, out, err = run(capsys, "recalibrate", drift_logs["drifted"], "--history", history)
    assert code == 4
    assert err.count("\n") == 1 and "stiffness drifted: joint_3 -1" in err
    assert "joint_1" not in err
    index = json.loads((history / INDEX).read_text())
    assert [e["number"] for e in index["calibrations"]] == [1, 2]
    assert index["calibrations"][1]["drifted"] == ["joint_3"]
    assert index["calibrations"][1]["previous"] == "calibration-0001.json"     # in the history
    assert index["calibrations"][0]["previous"] == "../first.json"           # beside it
    change = index["calibrations"][1]["changes"][2]
    assert change["change"] == pytest.approx(-0.15, abs=0.02) and change["z"] < -10
    stored = json.loads((history / "calibration-0002.json").read_text())
    assert stored["k_theta"][2] == pytest.approx(TRUE_K[2] * 0.85, rel=0.01)
    # history: the table and the plot
    code, out, err = run(capsys, "history", history)
    assert code == 0, err
    assert "2 calibration(s)" in out and "calibration-0002.json" in out and "joint_3" in out
    assert (history / "history-2.png").read_bytes()[:4] == b"\x89PNG"


def test_fit_history_starts_the_history_that_recalibrate_compares_with(capsys, tmp_path,
                                                                      drift_logs):
    first, history = tmp_path / "first.json", tmp_path / "history"
    code, out, err = run(capsys, "fit", drift_logs["first"], "--target-frame", "tracker_target",
                         "-o", first, "--history", history)
    assert code == 0, err
    assert f"wrote {history / 'calibration-0001.json'}" in out
    (entry,) = json.loads((history / INDEX).read_text())["calibrations"]
    assert entry["previous"] is None and entry["changes"] == [] and "kind" not in entry
    assert entry["k_theta"] == json.loads(first.read_text())["k_theta"]
    assert entry["sources"][0]["path"] == path_seen_from(history, drift_logs["first"])
    code, out, err = run(capsys, "recalibrate", drift_logs["same"], "--history", history)
    assert code == 0, err
    second = json.loads((history / INDEX).read_text())["calibrations"][1]
    assert second["previous"] == "calibration-0001.json"
    other = tmp_path / "other"
    append_calibration(other, JointStiffness(NAMES, TRUE_K), "kr16", _entry(TRUE_K))
    code, out, err = run(capsys, "fit", drift_logs["first"], "--target-frame", "tracker_target",
                         "-o", tmp_path / "again.json", "--history", other)
    assert code == 2 and "is the history of robot kr16, not zk3000_500" in err
    assert not (tmp_path / "again.json").exists()


def test_a_joint_the_new_logs_cannot_identify_is_never_unchanged(capsys, tmp_path, drift_logs):
    history = tmp_path / "history"
    previous = write_stiffness(tmp_path / "truth.json", JointStiffness(NAMES, TRUE_K))
    code, out, err = run(capsys, "recalibrate", drift_logs["tcp"], "--previous",
                         previous, "--history", history, "--setup", "tracker",
                         "--target-frame", "tcp", "--max-relative-std", "10")
    assert code == 3
    assert "cannot identify joint_6" in err and "carried over" in err
    assert any(line.startswith("joint_6") and line.endswith(NOT_IDENTIFIED)
               for line in out.splitlines())
    index = json.loads((history / INDEX).read_text())
    entry = index["calibrations"][0]
    assert entry["changes"][5]["status"] == NOT_IDENTIFIED and not entry["identified"][5]


def test_bad_histories_and_files_give_one_line(capsys, tmp_path, drift_logs, robot):
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / INDEX).write_text('{"format": "fsw-ident calibration history", "version": 1,')
    strangers = tmp_path / "strangers"
    strangers.mkdir()
    (strangers / "notes.txt").write_text("hello")
    empty = tmp_path / "empty"
    empty.mkdir()
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"joint_names": list(NAMES), "k_theta": TRUE_K.tolist(),
                                 "robot": "kr16"}))
    log = drift_logs["same"]
    cases = [(["history", corrupt], f"history index {corrupt / INDEX}: corrupt, not valid JSON"),
             (["history", empty], "no calibrations yet"),
             (["history", strangers], "not a calibration history"),
             (["recalibrate", log, "--history", corrupt, "--previous", NOMINAL_STIFFNESS],
              "corrupt"),
             (["recalibrate", log, "--history", empty], "give --previous"),
             (["recalibrate", log, "--history", empty, "--previous", other],
              "is for robot kr16, not zk3000_500")]
    before = (corrupt / INDEX).read_text()
    for arguments, message in cases:
        code, out, err = run(capsys, *arguments)
        assert code == 2 and err.count("\n") == 1 and message in err, (arguments, err)
    assert (corrupt / INDEX).read_text() == before
    assert list(empty.iterdir()) == []


def _entry(k):
    return {"k_theta": list(k), "k_theta_std": [1.0] * 6, "interval95": [[0, 1]] * 6,
            "identified": [True] * 6}


def _append_many(folder, worker, count):
    for j in range(count):
        k = TRUE_K * (1 + 0.001 * (10 * worker + j))
        append_calibration(folder, JointStiffness(NAMES, k), "zk3000_500", _entry(k),
                           timeout_s=30)


def test_concurrent_appends_keep_a_valid_history(tmp_path):
    folder = tmp_path / "history"
    context = multiprocessing.get_context("fork")
    workers = [context.Process(target=_append_many, args=(folder, w, 3)) for w in range(4)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(60)
        assert worker.exitcode == 0
    history = read_history(folder)
    assert [e["number"] for e in history.entries] == list(range(1, 13))
    assert len({e["file"] for e in history.entries}) == 12 and history.orphans() == []
    for entry in history.entries:
        stored = json.loads((folder / entry["file"]).read_text())
        assert stored["k_theta"] == entry["k_theta"]


def test_a_held_lock_makes_the_second_writer_fail_clearly_and_write_nothing(tmp_path):
    folder = tmp_path / "history"
    _append_many(folder, 0, 1)
    before = (folder / INDEX).read_text()
    with locked(folder, 1.0):
        with pytest.raises(InputError, match="another recalibration has held .lock"):
            append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500",
                               _entry(TRUE_K), timeout_s=0.3)
    assert (folder / INDEX).read_text() == before
    assert sorted(p.name for p in folder.glob("calibration-*")) == ["calibration-0001.json"]
    # an orphan (written before a crash, not in the index) keeps its number
    write_stiffness(folder / "calibration-0002.json", JointStiffness(NAMES, TRUE_K))
    path = append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500",
                              _entry(TRUE_K))
    assert path.name == "calibration-0003.json"
    assert read_history(folder).orphans() == ["calibration-0002.json"]


def test_a_crash_during_the_first_calibration_leaves_a_usable_history(tmp_path):
    folder = tmp_path / "history"
    folder.mkdir()
    write_stiffness(folder / "calibration-0001.json", JointStiffness(NAMES, TRUE_K))
    (folder / ".index.json.x1y2.tmp").write_text("{")          # a rename that never happened
    assert read_history(folder, must_exist=False).orphans() == ["calibration-0001.json"]
    path = append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500",
                              _entry(TRUE_K))
    assert path.name == "calibration-0002.json"
    assert [e["file"] for e in read_history(folder).entries] == ["calibration-0002.json"]


@pytest.mark.parametrize("existing", [0, 1])
def test_an_index_that_cannot_be_written_leaves_nothing_behind(tmp_path, monkeypatch, existing):
    """A full disk when the index is written: the calibration's file goes again, and a history
    that this calibration would have started is not left as an empty folder."""
    import fsw_ident.lifecycle.history as history
    folder = tmp_path / "history"
    for k in range(existing):
        append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500", _entry(TRUE_K))
    before = sorted(p.name for p in folder.iterdir()) if existing else None

    def full_disk(path, *args, **kwargs):
        raise InputError(f"{path}: cannot be written (no space left on device)")
    monkeypatch.setattr(history, "write_text_atomic", full_disk)
    with pytest.raises(InputError, match="no space left"):
        append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500", _entry(TRUE_K))
    if existing:
        assert sorted(p.name for p in folder.iterdir()) == before
        assert [e["file"] for e in read_history(folder).entries] == ["calibration-0001.json"]
    else:
        assert not folder.exists()


def test_a_calibration_compared_with_an_outdated_latest_is_refused(tmp_path):
    folder = tmp_path / "history"
    _append_many(folder, 0, 2)
    before = (folder / INDEX).read_text()
    with pytest.raises(InputError, match="another recalibration added calibration-0002.json"):
        append_calibration(folder, JointStiffness(NAMES, TRUE_K), "zk3000_500", _entry(TRUE_K),
                           compared_with_latest="calibration-0001.json")
    assert (folder / INDEX).read_text() == before
    assert not (folder / "calibration-0003.json").exists()


def test_an_index_without_joint_names_or_with_short_entries_is_one_line(tmp_path, capsys):
    folder = tmp_path / "history"
    _append_many(folder, 0, 1)
    index = json.loads((folder / INDEX).read_text())
    for broken, message in ((dict(index, joint_names=None), "'joint_names' must be a list"),
                            (dict(index, calibrations=[dict(index["calibrations"][0],
                                                            k_theta=[1.0])]),
                             "k_theta must have one value per joint")):
        (folder / INDEX).write_text(json.dumps(broken))
        code, out, err = run(capsys, "history", folder)
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_two_recalibrate_commands_at_once_on_one_history(tmp_path, drift_logs):
    history = tmp_path / "history"
    command = [sys.executable, "-c", "import sys; from fsw_ident.cli import main; "
               "sys.exit(main())", "recalibrate", "--history", str(history),
               "--previous", str(NOMINAL_STIFFNESS), "--target-frame", "tracker_target"]
    runs = [subprocess.Popen(command + [str(drift_logs[name])], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=ROOT)
            for name in ("first", "same")]
    results = [r.communicate(timeout=120) for r in runs]
    # against the nominal stiffness (not this robot's) both alarm: exit 4, and both are kept
    assert [r.returncode for r in runs] == [4, 4], results
    history_index = read_history(history)
    assert [e["number"] for e in history_index.entries] == [1, 2]
    assert {e["sources"][0]["path"] for e in history_index.entries} == {
        str(drift_logs["first"]), str(drift_logs["same"])}


def test_recalibrate_waits_for_a_held_lock_then_writes(tmp_path, drift_logs):
    history = tmp_path / "history"
    _append_many(history, 0, 1)
    command = [sys.executable, "-c", "import sys; from fsw_ident.cli import main; "
               "sys.exit(main())", "recalibrate", str(drift_logs["same"]), "--history",
               str(history), "--previous", str(NOMINAL_STIFFNESS), "--target-frame",
               "tracker_target", "--lock-timeout", "120"]
    with locked(history, 1.0):
        run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, cwd=ROOT)
        watchdog = threading.Timer(120, run.kill)
        watchdog.start()
        waiting = ""
        while "waiting for another recalibration" not in waiting:
            line = run.stderr.readline()
            assert line, "recalibrate ended without waiting for the held lock"
            waiting += line
        assert [e["number"] for e in read_history(history).entries] == [1]   # nothing yet
    out, _ = run.communicate(timeout=120)
    watchdog.cancel()
    assert run.returncode == 4                     # against the nominal stiffness: drifted
    assert [e["number"] for e in read_history(history).entries] == [1, 2]
    assert "wrote " in out
