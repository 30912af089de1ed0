"""Joint laws beyond the linear spring recovered from noisy recordings of an independent
generator (``exact_joint_laws``: exact statics with the effect, not the rig's code): the refusal
that names the gearbox, ``--model auto``'s choice, the parameters against the truth, the
compensator's stiffness at poses, a linear robot left linear, and the command-line options."""

import json
from dataclasses import replace
import re
from functools import partial

import numpy as np
import pytest
from exact_joint_laws import Spring, equilibrium_with_laws, lost_motion
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TINY, TRUE_K, protocol

from fsw_ident.cli import main
from fsw_ident.errors import CheckFailed
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.lifecycle.calibration import calibrate_recording
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording
from fsw_ident.model.stiffness_file import parse_stiffness, stiffness_document

#: |estimate - truth| allowed, in reported standard deviations.
Z_LIMIT = 4.5
#: Low rates: the plateaus' means need few samples, and the tests run fast.
RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Both signs of each load direction, small steps first: torques through the soft zone.
BOTH_SIGNS = protocol(poses_deg=POSES_DEG[:3], loads=np.concatenate([LOADS, -LOADS]),
                      increments=(0.3, 1.0), hold_s=1.3, ramp_s=0.3, move_s=1.5,
                      rates_hz=RATES)
#: Five poses spread over joint 2's range, the forces only: what a compensator needs.
SPREAD = protocol(poses_deg=POSES_DEG + [[-20, -100, 120, 40, -70, -30]],
                  loads=np.concatenate([LOADS[:3], -LOADS[:3]]), increments=(1.0,),
                  hold_s=1.3, ramp_s=0.3, move_s=1.5, rates_hz=RATES)
WIDTH, TORQUE_SCALE = 1e-4, 50.0
SPRING = Spring(0.25, 0.6, 1.0, 1e5, 1e6)


def _linear(torque, k):
    return torque / k


def _recording(folder, robot, test_protocol, laws, spring=None, seed=0):
    topics = exact_statics_topics(
        robot, test_protocol, TRUE_K, np.random.default_rng(seed),
        deflection_of=lambda q, w: equilibrium_with_laws(robot, q, w, "ft_sensor", laws, spring))
    path = write_log(folder / "test.mcap", topics)
    return path, read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                                robot_name=robot.name, robot_frames=frozenset(robot.frames))


def _springs():
    return [partial(_linear, k=k) for k in TRUE_K]


@pytest.fixture(scope="module")
def soft_zone(tmp_path_factory, robot):
    """Joint 5 with a soft zone of 1e-4 rad over 50 N*m, the others linear."""
    laws = _springs()
    laws[4] = partial(lost_motion, k=TRUE_K[4], width=WIDTH, torque_scale=TORQUE_SCALE)
    return _recording(tmp_path_factory.mktemp("soft"), robot, BOTH_SIGNS, laws, seed=4)


def test_a_soft_zone_is_refused_naming_the_joint_and_the_option(robot, soft_zone):
    with pytest.raises(CheckFailed) as refusal:
        calibrate_recording(soft_zone[1], robot, "tracker_target")
    message = str(refusal.value)
    assert "joint_5: deflection bends at |tau| < " in message, message
    assert "soft zone of about 0.0001 rad; try --joint-model j5=lost-motion" in message, message
    assert message.count("try --joint-model") == 1 and message.count("rad;") == 1


def test_auto_chooses_lost_motion_and_recovers_the_truth(robot, soft_zone):
    calibration = calibrate_recording(soft_zone[1], robot, "tracker_target",
                                      FitSettings(choose_laws=True))
    assert calibration.choice.laws == {4: "lost-motion"}
    chosen = [row for row in calibration.choice.table(robot.joint_names) if row["chosen"]]
    assert chosen[0]["held_out_rms_over_noise"] < 1.2          # predicts held-out poses
    result = calibration.result
    assert np.all(np.abs(result.k_theta - TRUE_K) < Z_LIMIT * result.k_std)
    law = calibration.joint_models.models.laws[4]
    std = calibration.joint_models.uncertainty["joint_5"]["std"]
    assert abs(law.width - WIDTH) < Z_LIMIT * std["width_rad"]
    assert abs(law.torque_scale - TORQUE_SCALE) < Z_LIMIT * std["torque_scale_nm"]
    assert std["width_rad"] < 0.01 * WIDTH
    # the stiffness file carries the law; a reader of k_theta alone gets the high-load slope
    document = stiffness_document(calibration.stiffness())
    assert document["joint_models"]["joints"]["joint_5"]["law"] == "lost-motion"
    read = parse_stiffness(document, "k.json")
    assert read.joint_models().laws[4] == law and np.allclose(read.k_theta, result.k_theta)


def test_a_compensator_gives_joint_2_its_stiffness_at_each_pose(tmp_path, robot):
    _, recording = _recording(tmp_path, robot, SPREAD, _springs(), SPRING, seed=6)
    angles = SPREAD.poses[:, 1]
    truth = TRUE_K[1] + (SPRING.torque(angles - 1e-6) - SPRING.torque(angles + 1e-6)) / 2e-6
    linear = calibrate_recording(recording, robot, "tracker_target").result.k_theta[1]
    calibration = calibrate_recording(recording, robot, "tracker_target",
                                      FitSettings(joint_laws=(("j2", "compensator"),)))
    compensator = calibration.joint_models.models.compensators[1]
    fitted = calibration.result.k_theta[1] + compensator.stiffness(angles)
    # the spring changes joint 2's stiffness by 1.4 % over these poses, and a constant k misses
    # it by 0.8 %; the first harmonic follows it to a quarter of that (the rest is the form's:
    # the statistical std of k is 0.02 %)
    error, constant = np.abs(fitted / truth - 1), np.abs(linear / truth - 1)
    assert np.ptp(truth) / truth.mean() > 0.01 and constant.max() > 0.005
    assert error.max() < 0.003 and error.max() < 0.5 * constant.max()


def test_a_linear_robot_stays_linear_with_auto(tmp_path, robot):
    _, recording = _recording(tmp_path, robot, replace(TINY, rates_hz=RATES), _springs(), seed=8)
    auto = calibrate_recording(recording, robot, "tracker_target", FitSettings(choose_laws=True))
    assert auto.choice.laws == {} and auto.joint_models is None
    assert np.all(np.abs(auto.result.k_theta - TRUE_K) < Z_LIMIT * auto.result.k_std)
    assert "joint_models" not in stiffness_document(auto.stiffness())


@pytest.mark.parametrize("arguments, message", [
    (["--joint-model", "j5=backlash"], "is not JOINT=LAW"),
    (["--joint-model", "j5"], "is not JOINT=LAW"),
    (["--joint-model", "j5=linear,j5=lost-motion"], "given twice"),
])
def test_bad_joint_model_options_are_refused_by_the_parser(capsys, soft_zone, arguments,
                                                           message):
    with pytest.raises(SystemExit) as stop:
        main(["fit", str(soft_zone[0]), *arguments])
    assert stop.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.parametrize("arguments, message", [
    (["--joint-model", "j9=lost-motion"], "--joint-model: 'j9' is not a joint of the robot"),
    (["--joint-model", "j5=lost-motion", "--model", "full"], "need the diagonal model"),
])
def test_joint_model_options_the_robot_cannot_take_are_one_line(capsys, tmp_path, soft_zone,
                                                                arguments, message):
    out = tmp_path / "k.json"
    code = main(["fit", str(soft_zone[0]), "--target-frame", "tracker_target", "-o", str(out),
                 *arguments])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_a_named_law_is_fitted_written_and_plotted(capsys, tmp_path, soft_zone):
    out, plot = tmp_path / "k.json", tmp_path / "laws.png"
    assert main(["fit", str(soft_zone[0]), "--target-frame", "tracker_target", "-o", str(out),
                 "--joint-model", "joint_5=lost-motion", "--plot", str(plot)]) == 0
    printed = capsys.readouterr().out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {plot}" in printed
    width = r"joint_5: lost-motion, width_rad (9\.9\d*e-05|0\.0001) \+- "
    assert re.search(width, printed), printed
    models = parse_stiffness(json.loads(out.read_text()), "k").joint_models()
    assert models.laws[4].kind == "lost-motion"


def test_a_soft_zone_written_linear_anyway_says_so_in_its_warnings(robot, soft_zone):
    """With --accept-residuals the linear stiffness is written, and its warnings name the
    joint and the law the refusal would have named."""
    calibration = calibrate_recording(soft_zone[1], robot, "tracker_target",
                                      accept_residuals=True)
    assert calibration.joint_models is None
    notes = [w for w in calibration.warnings if w.startswith("the gearboxes are not linear")]
    assert len(notes) == 1 and "try --joint-model j5=lost-motion" in notes[0], notes


def test_a_soft_zone_the_tracker_alone_sees_is_refused_too(robot, soft_zone):
    """Seen by the tracker alone, the soft zone leaves residuals of only a few times the
    scatter, below the frames' refusal: the linear stiffness would be biased, so it is refused
    all the same, naming the joint."""
    tracker_only = replace(soft_zone[1], joint_deflection=None)
    with pytest.raises(CheckFailed) as refusal:
        calibrate_recording(tracker_only, robot, "tracker_target")
    message = str(refusal.value)
    assert "residuals are above the plateaus' own scatter (tracker" in message, message
    assert "try --joint-model j5=lost-motion" in message, message
