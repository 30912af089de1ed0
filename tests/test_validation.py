"""``fsw-ident validate`` and ``fit --cv``: a right stiffness predicts at the noise level, a wrong
one shows its error; bad input gives one line."""

import json
from dataclasses import replace

import numpy as np
import pytest
from synthetic import TINY, TRUE_K, write_synthetic_log

from fsw_ident.cli import main
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.model.stiffness_file import JointStiffness, write_stiffness
from fsw_ident.rig.load_test import simulate_static_test


def run(capsys, *arguments):
    code = main([str(a) for a in arguments])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def logs(tmp_path_factory, robot):
    folder = tmp_path_factory.mktemp("validate")
    return {name: write_synthetic_log(folder / f"{name}.mcap", robot, seed=seed,
                                      test_protocol=TINY)
            for name, seed in (("fit", 31), ("held_out", 32))}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory, logs):
    path = tmp_path_factory.mktemp("fitted") / "k.json"
    assert main(["fit", str(logs["fit"]), "--target-frame", "tracker_target", "-o",
                 str(path)]) == 0
    return path


def _errors(capsys, stiffness, log, *extra):
    code, out, err = run(capsys, "validate", stiffness, log, "--json", *extra)
    assert code == 0, err
    return json.loads(out), err


def test_a_right_stiffness_predicts_held_out_logs_at_the_noise_level(capsys, fitted, logs):
    result, err = _errors(capsys, fitted, logs["held_out"])
    assert result["held_out"] and "warning" not in err
    mine = result["errors"][fitted.name]
    for setup in ("joint_deflection", "tracker"):
        overall = mine[setup]["overall"]
        ratio = overall["rms"] / overall["noise_rms"]
        assert 0.6 < ratio < 1.6, (setup, ratio)
        assert overall["plateaus"] == 18 and overall["max"] >= overall["rms"]
        assert set(mine[setup]["poses"]) == {"1", "2", "3"}
        # the nominal stiffness (Table 1) is not this robot's: far worse than the noise
        nominal = result["errors"]["nominal"][setup]["overall"]
        assert nominal["rms"] > 10 * overall["rms"]
    png = fitted.with_name(f"k.{logs['held_out'].name.removesuffix('.mcap')}.validation.png")
    assert result["plot"] == str(png) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_wrong_stiffness_shows_its_error(capsys, tmp_path, robot, logs):
    wrong = TRUE_K.copy()
    wrong[1] *= 1.3                                   # joint_2 30 % too stiff
    path = write_stiffness(tmp_path / "wrong.json", JointStiffness(robot.joint_names, wrong,
                                                                   {"target_frame":
                                                                    "tracker_target"}))
    result, _ = _errors(capsys, path, logs["held_out"])
    for setup in ("joint_deflection", "tracker"):
        overall = result["errors"]["wrong.json"][setup]["overall"]
        assert overall["rms"] / overall["noise_rms"] > 5
    # an upper bound by hand: the error is joint_2's component only, 1 - 1/1.3 of its
    # deflection, so its RMS over all components is below that share of the measured RMS
    right = write_stiffness(tmp_path / "right.json", JointStiffness(robot.joint_names, TRUE_K))
    code, out, err = run(capsys, "validate", path, logs["held_out"], "--setup", "joint",
                         "--plot", tmp_path / "w.png")
    assert code == 0 and "joint deflection, urad" in out and "RMS/noise" in out
    truth, _ = _errors(capsys, right, logs["held_out"], "--setup", "joint")
    measured = truth["errors"]["right.json"]["joint_deflection"]["overall"]["measured_rms"]
    wrong_rms = result["errors"]["wrong.json"]["joint_deflection"]["overall"]["rms"]
    assert wrong_rms < (1 - 1 / 1.3) * measured


def test_validating_on_the_fits_own_log_is_flagged(capsys, fitted, logs, tmp_path):
    code, out, err = run(capsys, "validate", fitted, logs["fit"], "--plot", tmp_path / "v.png")
    assert code == 0
    assert "not a held-out validation" in err and "NOT held out" in out


def test_cross_validation_by_pose(capsys, tmp_path, logs):
    out_file = tmp_path / "cv.json"
    code, out, err = run(capsys, "fit", logs["fit"], "--target-frame", "tracker_target",
                         "--setup", "tracker", "--cv", "3", "-o", out_file)
    assert code == 0, err
    assert "cross-validation by pose, 3 folds" in out and "jackknife std" in out
    cv = json.loads(out_file.read_text())["cross_validation"]
    assert cv["folds"] == [[1], [2], [3]]
    k = np.array(cv["k_theta"])
    assert k.shape == (3, 6)
    # each fold's well-determined joints agree with the full fit within a few of its std
    document = json.loads(out_file.read_text())
    std = np.array(document["k_theta_std"])
    assert np.all(np.abs(k[:, :3] - np.array(document["k_theta"])[:3]) < 10 * std[:3])
    for held in cv["held_out_rms"]:
        assert held["tracker"] < 1e-4                # m: a held-out pose is predicted
    code, _, err = run(capsys, "fit", logs["fit"], "--target-frame", "tracker_target", "--cv",
                       "5", "-o", tmp_path / "x.json")
    assert code == 2 and "--cv 5: the recording has 3 poses" in err
    assert not (tmp_path / "x.json").exists()


def _renamed(t):
    return t if t.names is None else replace(t, names=tuple(f"axis_{i}" for i in range(1, 7)))


def _wrench_frame(t):
    return replace(t, frame_id="sensor_x") if t.message_type == cdr.WRENCH_STAMPED else t


def test_bad_input_gives_one_line_and_exit_2(capsys, tmp_path, robot, fitted, logs):
    other_robot = tmp_path / "other.json"
    other_robot.write_text(json.dumps({"joint_names": list(robot.joint_names),
                                       "k_theta": TRUE_K.tolist(), "robot": {"name": "kr16"}}))
    topics = simulate_static_test(robot, TINY, TRUE_K, np.random.default_rng(5),
                                  target_frame="tracker_target")
    renamed = write_log(tmp_path / "renamed.mcap", [_renamed(t) for t in topics])
    framed = write_log(tmp_path / "framed.mcap", [_wrench_frame(t) for t in topics])
    cases = [([other_robot, logs["held_out"]], "is for robot kr16, not zk3000_500"),
             ([fitted, renamed], "(joints present: axis_1"),
             ([fitted, framed], "header.frame_id 'sensor_x' is neither a frame"),
             ([fitted, logs["held_out"], "--target-frame", "nozzle"], "no frame named 'nozzle'"),
             ([tmp_path / "none.json", logs["held_out"]], "none.json: no such file")]
    for arguments, message in cases:
        plot = tmp_path / "bad.png"
        code, out, err = run(capsys, "validate", *arguments, "--plot", plot)
        assert code == 2 and err.count("\n") == 1 and message in err, (arguments, err)
        assert not plot.exists()


def test_plateaus_without_a_finite_measurement_are_left_out_and_counted():
    from fsw_ident.fit.validation import SetupComparison, summarize
    measured = np.array([[1.0, 2.0, 3.0], [np.nan, 2.0, 3.0], [1.5, 2.5, 3.5]])
    noise = np.full((3, 3), 0.1)
    comparison = SetupComparison.of_finite("tracker", np.array([0, 0, 1]), measured,
                                           measured + 0.1, noise)
    assert comparison.dropped == 1 and list(comparison.pose) == [0, 1]
    summary = summarize(comparison)
    assert summary.plateaus == 2 and np.isclose(summary.rms, 0.1) and np.isfinite(summary.ratio)


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--seed", "-1", "--out", "x"], "--seed: must be a whole number >= 0"),
    (["design", "--tracker-noise-um", "0"], "--tracker-noise-um: must be a number > 0 and <= 1e+06"),
    (["design", "--poses", "0"], "--poses: must be a whole number in 1 .. 10000"),
    (["recalibrate", "x.mcap", "--history", "h", "--max-change", "nan"],
     "--max-change: must be a number in 0 .. 100"),
])
def test_bad_numbers_on_the_command_line_are_refused(capsys, tmp_path, monkeypatch, argv, message):
    from fsw_ident.cli import main
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
