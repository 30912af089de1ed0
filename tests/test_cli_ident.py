"""``fsw-ident fit`` and ``fsw-ident inspect`` as a user runs them, including bad input."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import NOMINAL_STIFFNESS
from synthetic import TINY, TRUE_K

from fsw_ident.cli import main
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.rig.load_test import simulate_static_test


@pytest.fixture(scope="module")
def topics(robot):
    return simulate_static_test(robot, TINY, TRUE_K, np.random.default_rng(7),
                                target_frame="tracker_target")


@pytest.fixture(scope="module")
def log(tmp_path_factory, topics):
    return write_log(tmp_path_factory.mktemp("cli") / "test.mcap", topics)


def run(capsys, *arguments):
    code = main([str(a) for a in arguments])
    out, err = capsys.readouterr()
    return code, out, err


def test_fit_writes_the_stiffness_file(capsys, tmp_path, log):
    out_file = tmp_path / "k.json"
    code, out, err = run(capsys, "fit", log, "--target-frame", "tracker_target", "-o", out_file)
    assert code == 0, err
    for text in ("joint_1", "joint_6", "95 % interval", "residual RMS", f"wrote {out_file}",
                 "efforts: agree"):
        assert text in out
    document = json.loads(out_file.read_text())
    k = np.array(document["k_theta"])
    std = np.array(document["k_theta_std"])
    assert np.all(np.abs(k - TRUE_K) < 4.5 * std)
    assert document["identified"] == [True] * 6
    assert document["sources"][0]["sha256"] and document["robot"]["name"] == "zk3000_500"
    assert document["plateaus"]["poses"] == 3 and document["plateaus"]["plateaus"] == 39
    assert document["plateaus"]["loaded"] == 18
    assert set(document["setups"]) == {"joint_deflection", "tracker"}
    # never overwritten
    code, _, err = run(capsys, "fit", log, "-o", out_file)
    assert code == 2 and "exists already" in err
    assert json.loads(out_file.read_text()) == document


def test_fit_default_output_and_json(capsys, tmp_path, log, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "fit", log, "--json", "--setup", "joint")
    assert code == 0, err
    document = json.loads(out)
    assert document["setups"] == ["joint_deflection"]
    assert json.loads((tmp_path / "test.stiffness.json").read_text())["k_theta"] == \
        document["k_theta"]


def test_unidentifiable_joint_exits_3_and_writes_nothing_unless_a_prior_supplies_it(
        capsys, tmp_path, robot):
    # the tracker's target on the axis of joint 6 (the TCP): k_6 cannot be identified
    log = write_log(tmp_path / "tcp.mcap", simulate_static_test(
        robot, TINY, TRUE_K, np.random.default_rng(7), target_frame="tcp"))
    out_file = tmp_path / "k.json"
    code, out, err = run(capsys, "fit", log, "--setup", "tracker", "--target-frame", "tcp",
                         "--max-relative-std", "10", "-o", out_file)
    assert code == 3
    assert err.count("\n") == 1 and "cannot identify joint_6" in err and "--prior" in err
    assert "NOT IDENTIFIED" in out and not out_file.exists()
    code, out, err = run(capsys, "fit", log, "--setup", "tracker", "--target-frame", "tcp",
                         "--max-relative-std", "10", "--prior", NOMINAL_STIFFNESS, "-o", out_file)
    assert code == 0, err
    document = json.loads(out_file.read_text())
    assert document["from_prior"][5] and document["from_prior"][:3] == [False] * 3
    assert document["identified"] == [not p for p in document["from_prior"]]
    assert document["k_theta"][5] == pytest.approx(2.35e6)


def test_inspect_shows_topics_poses_and_plateaus(capsys, log):
    code, out, err = run(capsys, "inspect", log)
    assert code == 0, err
    for text in ("/ft_sensor/wrench", "500.0", "3 poses, 39 plateaus",
                 "pose 1:", "ft_sensor", "base_link"):
        assert text in out
    code, out, _ = run(capsys, "inspect", log, "--json")
    summary = json.loads(out)
    assert len(summary["poses"]) == 3 and summary["wrench_frame"] == "ft_sensor"


def _variant(tmp_path, topics, name, change):
    changed = [change(t) for t in topics]
    return write_log(tmp_path / name, [t for t in changed if t is not None])


def _nan_wrench(t):
    if t.message_type != cdr.WRENCH_STAMPED:
        return t
    wrench = t.arrays["wrench"].copy()
    wrench[::500, 1] = np.nan
    wrench[7, 3] = np.inf
    return replace(t, arrays={"wrench": wrench})


def test_nan_samples_are_dropped_and_counted(capsys, tmp_path, topics):
    log = _variant(tmp_path, topics, "nan.mcap", _nan_wrench)
    code, out, err = run(capsys, "fit", log, "--target-frame", "tracker_target", "-o",
                         tmp_path / "k.json")
    assert code == 0, err
    expected = len(range(0, len(topics[1].stamp_ns), 500)) + 1
    assert f"/ft_sensor/wrench: dropped {expected} samples with NaN or infinite values" in err
    assert json.loads((tmp_path / "k.json").read_text())["dropped_samples"][
        "/ft_sensor/wrench"] == expected


def test_a_cut_off_log_is_still_fitted_with_a_warning(capsys, tmp_path, log):
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.8)])
    code, out, err = run(capsys, "fit", cut, "--target-frame", "tracker_target", "-o",
                         tmp_path / "k.json")
    assert code == 0, err
    assert "cut off" in err and "recovered" in err


def _drop(topic):
    return lambda t: None if t.topic == topic else t


def _values_of(topic, name, value):
    """Every value of a topic's array ``name`` replaced by ``value``."""
    return lambda t: (replace(t, arrays={**t.arrays, name: np.full_like(t.arrays[name], value)})
                      if t.topic == topic else t)


def _rename_joints(t):
    if t.names is None:
        return t
    return replace(t, names=tuple(f"axis_{i}" for i in range(1, 7)))


def _schema(t):
    if t.topic == "/joint_deflection":
        return None
    return replace(t, topic="/joint_deflection") if t.topic == "/tracker/point" else t


def _frame(t):
    return replace(t, frame_id="sensor_x") if t.message_type == cdr.WRENCH_STAMPED else t


def _first_pose_only(t):
    keep = t.stamp_ns < t.stamp_ns[0] + int(4.5e9)     # unloaded hold and one loaded plateau
    return replace(t, stamp_ns=t.stamp_ns[keep], arrays={k: v[keep] for k, v in t.arrays.items()})


BAD_LOGS = {
    "missing topic": (_drop("/joint_states"), [],
                      "no messages on topic /joint_states (topics present: /ft_sensor/wrench"),
    "no deflection": (lambda t: None if t.topic in ("/joint_deflection", "/tracker/point") else t,
                      [], "no messages on topic /joint_deflection"),
    "other joints": (_rename_joints, [], "topic /joint_states: no samples of joint(s) joint_1, joint_2"),
    "schema": (_schema, [], "topic /joint_deflection has type geometry_msgs/msg/PointStamped, "
                            "expected sensor_msgs/msg/JointState"),
    "wrench frame": (_frame, [], "header.frame_id 'sensor_x' is neither a frame of robot"),
    "target frame": (lambda t: t, ["--target-frame", "nozzle"], "no frame named 'nozzle'"),
    "too few plateaus": (_first_pose_only, ["--setup", "tracker"], "too few plateaus"),
    "joint positions all infinite": (_values_of("/joint_states", "position", np.inf), [],
                                     "topic /joint_states: none of its"),
    "wrench of 1e300": (_values_of("/ft_sensor/wrench", "wrench", 1e300), [],
                        "topic /ft_sensor/wrench: none of its"),
}


@pytest.mark.parametrize("command", ["inspect", "validate", "recalibrate"])
@pytest.mark.parametrize("case", ["joint positions all infinite", "wrench of 1e300"])
def test_every_command_refuses_a_topic_without_a_usable_sample(capsys, tmp_path, topics, case,
                                                               command):
    change, _, message = BAD_LOGS[case]
    log = _variant(tmp_path, topics, "bad.mcap", change)
    arguments = {"inspect": ["inspect", log], "validate": ["validate", NOMINAL_STIFFNESS, log],
                 "recalibrate": ["recalibrate", log, "--previous", NOMINAL_STIFFNESS, "--history",
                                 tmp_path / "history"]}[command]
    code, out, err = run(capsys, *arguments)
    assert code == 2 and err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize("case", list(BAD_LOGS))
def test_bad_logs_give_one_line_and_exit_2(capsys, tmp_path, topics, case):
    change, extra, message = BAD_LOGS[case]
    log = _variant(tmp_path, topics, "bad.mcap", change)
    out_file = tmp_path / "k.json"
    code, out, err = run(capsys, "fit", log, "-o", out_file, *extra)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("fsw-ident: error: "), err
    assert message in err
    assert not out_file.exists()


def test_bad_files_give_one_line_and_exit_2(capsys, tmp_path, log):
    text = tmp_path / "notes.txt"
    text.write_text("not a recording")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    cases = [(["fit", text], "notes.txt: not an MCAP file"),
             (["fit", tmp_path / "none.mcap"], "none.mcap: no such file"),
             (["fit", log, "--robot", broken], "broken.urdf does not load"),
             (["fit", log, "--prior", tmp_path / "none.json"], "none.json: no such file"),
             (["inspect", text], "not an MCAP file")]
    for arguments, message in cases:
        code, out, err = run(capsys, *arguments)
        assert code == 2 and err.count("\n") == 1 and message in err, (arguments, err)
