"""A joint that follows none of the joint laws, refused naming the joint and the shape its data
show, on recordings of the independent generator (``exact_joint_laws``: exact statics with the
effect, not the toolkit's laws); the effects' columns against their definitions. The effects
the laws cover are fitted, not refused (``test_joint_model_fit``, ``test_cell_recordings``;
``benchmarks/joint_misfit_refusal.py`` over 40 seeds per effect)."""

import re
from functools import partial

import numpy as np
import pytest
from exact_joint_laws import equilibrium_with_laws
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.cli import main
from fsw_ident.errors import CheckFailed
from fsw_ident.fit.joint_model_fit import LawData
from fsw_ident.fit.joint_residuals import describe_effect, effect_columns
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.lifecycle.calibration import calibrate_recording
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording

RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Both signs of each load direction at three poses: joint 5's torque on both sides of zero.
BOTH_SIGNS = protocol(poses_deg=POSES_DEG[:3], loads=np.concatenate([LOADS, -LOADS]),
                      increments=(1.0,), hold_s=1.3, ramp_s=0.3, move_s=1.5,
                      rates_hz=RATES)
#: Joint 5 under positive torque is this much stiffer than under negative.
SIGN_RATIO = 1.2
#: The stiffness the message gives may differ from the truth by this share: a tenth of the
#: effect (the fit's statistical std of k_5 is about 0.1 %).
STIFFNESS_TOLERANCE = 0.02


def _signed(torque, k):
    return np.where(torque > 0, torque / (SIGN_RATIO * k), torque / k)


@pytest.fixture(scope="module")
def signed(tmp_path_factory, robot):
    """A recording of joint 5 stiffer under positive torque than negative (the others linear
    springs), and the recording read."""
    laws = [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]
    laws[4] = partial(_signed, k=TRUE_K[4])
    topics = exact_statics_topics(
        robot, BOTH_SIGNS, TRUE_K, np.random.default_rng(3),
        deflection_of=lambda q, w: equilibrium_with_laws(robot, q, w, "ft_sensor", laws))
    path = write_log(tmp_path_factory.mktemp("signed") / "test.mcap", topics)
    return path, read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                                robot_name=robot.name, robot_frames=frozenset(robot.frames))


def test_auto_refuses_a_stiffness_odd_in_the_torque_naming_the_joint(capsys, tmp_path, signed):
    out = tmp_path / "k.json"
    code = main(["fit", str(signed[0]), "--target-frame", "tracker_target", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and err.count("\n") == 1 and not out.exists(), err
    found = re.search(r"joint_5: stiffer under positive torque than negative: (\S+) vs (\S+) "
                      r"N\*m/rad", err)
    assert found, err
    positive, negative = float(found.group(1)), float(found.group(2))
    assert abs(positive / (SIGN_RATIO * TRUE_K[4]) - 1) < STIFFNESS_TOLERANCE, err
    assert abs(negative / TRUE_K[4] - 1) < STIFFNESS_TOLERANCE, err
    assert "--model auto chose" in err and "times the noise" in err and "--accept-residuals" in err
    assert set(re.findall(r"joint_\d", err)) == {"joint_5"}, err        # no other joint


def test_named_laws_that_leave_the_joint_unexplained_are_refused_too(robot, signed):
    settings = FitSettings(joint_laws=(("j5", "lost-motion"),))
    with pytest.raises(CheckFailed) as refusal:
        calibrate_recording(signed[1], robot, "tracker_target", settings)
    message = str(refusal.value)
    assert "joint_5: stiffer under positive torque than negative" in message, message
    assert "the laws asked for (joint_5=lost-motion)" in message, message
    written = calibrate_recording(signed[1], robot, "tracker_target", settings,
                                  accept_residuals=True)
    notes = [w for w in written.warnings if w.startswith("a joint follows none of the joint")]
    assert len(notes) == 1 and "joint_5: stiffer under positive torque" in notes[0], notes


def _law_data(reference, loaded, angle=None):
    reference, loaded = np.asarray(reference, float), np.asarray(loaded, float)
    count = len(reference)
    angle = np.zeros(count) if angle is None else np.asarray(angle, float)
    history = np.column_stack([np.r_[reference, loaded]])
    return LawData((loaded - reference)[:, None], reference[:, None], angle[:, None],
                   angle[:, None], history, np.arange(count) + count, np.arange(count))


def test_the_effects_columns_add_what_their_laws_give():
    """A law's deflection change from the reference to the loaded plateau, written from its
    definition, is the linear column's plus the effect's, and the message's stiffnesses are its
    slopes."""
    reference = np.array([-300.0, -300.0, 200.0, 50.0])
    loaded = np.array([400.0, -900.0, -100.0, 1200.0])
    data = _law_data(reference, loaded)
    c, extra = 2.5e-7, -0.4e-7                      # negative torque: c; positive: c + extra

    def signed_law(tau):
        return np.where(tau > 0, (c + extra) * tau, c * tau)

    column = effect_columns("torque-sign", data, None, 0)[:, 0]
    expected = signed_law(loaded) - signed_law(reference)
    assert np.allclose(c * (loaded - reference) + extra * column, expected, rtol=1e-9)
    shape = describe_effect("torque-sign", c, extra, data, None, 0)
    assert f"stiffer under positive torque than negative: {1 / (c + extra):.3g} vs " \
           f"{1 / c:.3g} N*m/rad" in shape

    cubic = 1e-14                                   # rad/(N*m)^3

    def curved(tau):
        return c * tau + cubic * tau ** 3

    column = effect_columns("torque-curve", data, None, 0)[:, 0]
    assert np.allclose(c * (loaded - reference) + cubic * column,
                       curved(loaded) - curved(reference), rtol=1e-9)
    top, step = 1200.0, 1e-3                        # the largest torque, where the slope is read
    slope = (curved(top + step) - curved(top - step)) / (2 * step)
    shape = describe_effect("torque-curve", c, cubic, data, None, 0)
    assert f"{1 / slope:.3g} at |tau| = 1.2e+03 N*m" in shape, shape


def test_a_drift_in_time_needs_the_plateaus_times():
    data = _law_data([0.0, 10.0], [100.0, 300.0])
    times = (np.array([20.0, 80.0]), np.array([5.0, 60.0]))
    assert effect_columns("zero-drift", data, None, 0) is None
    assert np.allclose(effect_columns("zero-drift", data, times, 0)[:, 0], [15.0, 20.0])
    drift = effect_columns("stiffness-drift", data, times, 0)[:, 0]
    middle = 50.0                                   # the loaded plateaus' median time, s
    assert np.allclose(drift, [(20 - middle) * 100 - (5 - middle) * 0,
                               (80 - middle) * 300 - (60 - middle) * 10])
