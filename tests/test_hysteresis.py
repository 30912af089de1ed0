"""Hysteresis, a friction torque beside a joint's gearbox spring: the law's branches and their
derivatives, the branch rule over a torque history, the stiffness file's keys, the rig's robot
following its torque history (against the independent generator), and a known friction torque
recovered by ``--model auto`` from a small noisy recording of that generator."""

import json
from functools import partial

import numpy as np
import pytest
from exact_joint_laws import history_with_friction, lost_motion
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.cli import main
from fsw_ident.errors import InputError
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.model.hysteresis import branch, elastic_torque
from fsw_ident.model.joint_laws import JointLaw, JointModels, joint_models_document
from fsw_ident.model.stiffness_file import parse_stiffness
from fsw_ident.rig.load_test import MeasurementNoise, simulate_static_test

NAMES = tuple(f"joint_{i}" for i in range(1, 7))
FRICTION = 12.0
#: Joint 6 with hysteresis around a linear spring, joint 5 around a soft zone.
LAWS = tuple(JointLaw("linear", k) for k in TRUE_K[:4]) + (
    JointLaw("lost-motion", TRUE_K[4], 1e-4, 50.0, friction_torque=8.0),
    JointLaw("linear", TRUE_K[5], friction_torque=FRICTION))
RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Both signs of each moment, a small step and a large one: loading and unloading plateaus.
MOMENTS = protocol(poses_deg=POSES_DEG[:3], loads=np.concatenate([LOADS[3:], -LOADS[3:]]),
                   increments=(0.3, 1.0), hold_s=1.3, ramp_s=0.3, move_s=1.5, rates_hz=RATES)


def _truth_laws():
    """The independent generator's laws of :data:`LAWS`' springs, and their friction torques."""
    laws = [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]
    laws[4] = partial(lost_motion, k=TRUE_K[4], width=1e-4, torque_scale=50.0)
    return laws, [law.friction_torque for law in LAWS]


def test_each_branch_is_the_gearbox_curve_shifted_by_the_friction_and_its_slope_the_derivative():
    torque = np.linspace(-600.0, 600.0, 121) + 0.37
    soft = LAWS[4]
    for side in (1.0, -1.0, 0.4):
        on_branch = partial(soft.deflection, branch=np.full(torque.shape, side))
        np.testing.assert_allclose(on_branch(torque),
                                   lost_motion(torque - side * 8.0, TRUE_K[4], 1e-4, 50.0),
                                   rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(soft.compliance(torque, np.full(torque.shape, side)),
                                   (on_branch(torque + 1e-3) - on_branch(torque - 1e-3)) / 2e-3,
                                   rtol=1e-6)
    # no branch is the mean curve, the catalogue's; a linear spring's loop is 2 tau_f / k wide
    np.testing.assert_allclose(soft.deflection(torque),
                               lost_motion(torque, TRUE_K[4], 1e-4, 50.0), rtol=1e-10)
    spring = LAWS[5]
    width = spring.deflection(torque, -np.ones_like(torque)) - spring.deflection(
        torque, np.ones_like(torque))
    np.testing.assert_allclose(width, 2 * FRICTION / TRUE_K[5], rtol=1e-9)
    # the robot's laws take a branch per joint; without one, they are the mean curves
    models = JointModels(LAWS)
    torques = np.tile(torque[:, None], (1, 6))
    sides = np.where(np.arange(6) % 2, 1.0, -1.0) * np.ones_like(torques)
    expected = np.stack([law.deflection(torques[:, i], sides[:, i])
                         for i, law in enumerate(LAWS)], axis=-1)
    np.testing.assert_array_equal(models.deflection(torques, sides), expected)
    assert not models.is_linear and models.friction_torque.tolist() == [0, 0, 0, 0, 8.0, 12.0]
    assert LAWS[5].deflection(100.0, 1.0) == pytest.approx((100.0 - FRICTION) / TRUE_K[5])



def test_the_play_operator_is_the_clip_recursion_and_a_nan_leaves_the_state_unknown():
    """The play operator over random torque series against its definition step by step
    (``e_m = clip(e_(m-1), tau_m - tau_f, tau_m + tau_f)``); a NaN torque makes the rest of its
    series NaN; an empty history is empty."""
    rng = np.random.default_rng(3)
    torque = np.cumsum(rng.normal(scale=30.0, size=(50, 3, 2)), axis=0)
    friction = np.array([[5.0, 0.0], [12.0, 40.0], [1.0, 8.0]])
    expected = np.empty_like(torque)
    state = torque[0]
    for m in range(len(torque)):
        state = np.clip(state, torque[m] - friction, torque[m] + friction)
        expected[m] = state
    assert np.array_equal(elastic_torque(torque, friction), expected)
    torque[20, 1, 0] = np.nan
    elastic = elastic_torque(torque, friction)
    assert np.isnan(elastic[20:, 1, 0]).all() and np.isfinite(np.delete(
        elastic.reshape(50, -1), 2, axis=1)).all()
    assert elastic_torque(np.zeros((0, 6)), 3.0).shape == (0, 6)

def test_the_branch_is_the_direction_of_the_last_torque_change_larger_than_the_loop():
    f = 10.0
    history = np.array([0.0, 100.0, 100.0, 95.0, 40.0, 60.0, 61.0, -300.0, 0.0])
    elastic = elastic_torque(history, f)
    # starts on the mean curve; a rise puts it on loading, a fall of more than 2 tau_f on
    # unloading; a reversal smaller than 2 tau_f leaves the spring where it stuck
    np.testing.assert_allclose(elastic, [0.0, 90.0, 90.0, 90.0, 50.0, 50.0, 51.0, -290.0, -10.0])
    np.testing.assert_allclose(branch(history, elastic, f),
                               [0.0, 1.0, 1.0, 0.5, -1.0, 1.0, 1.0, -1.0, 1.0])
    # per joint, each its own friction; no friction is no branch
    both = elastic_torque(np.column_stack([history, history]), np.array([f, 0.0]))
    np.testing.assert_allclose(both[:, 1], history)
    assert np.all(branch(history, history, 0.0) == 0.0)


def test_a_deflection_change_starts_on_the_mean_curve_and_sticks_within_the_friction():
    models = JointModels(LAWS)
    start = np.array([0.0, 0.0, 0.0, 0.0, 30.0, -20.0])
    for change in (5.0, -11.9, 40.0, -300.0):
        moved = models.deflection_change(start, start + change)
        # joint 6, a linear spring: stuck below tau_f, then dragged tau_f behind the torque
        slipped = np.sign(change) * max(abs(change) - FRICTION, 0.0)
        assert moved[5] == pytest.approx(slipped / TRUE_K[5], rel=1e-9, abs=1e-10)
        assert moved[0] == pytest.approx(change / TRUE_K[0], rel=1e-9)
        # joint 5, a soft zone: the same rule on its own curve (friction 8 N*m)
        slip = np.sign(change) * max(abs(change) - 8.0, 0.0)
        expected = (lost_motion(30.0 + slip, TRUE_K[4], 1e-4, 50.0)
                    - lost_motion(30.0, TRUE_K[4], 1e-4, 50.0))
        assert moved[4] == pytest.approx(expected, rel=1e-10, abs=1e-20)


def _document(laws=LAWS):
    return {"joint_names": list(NAMES), "k_theta": TRUE_K.tolist(),
            "joint_models": joint_models_document(JointModels(laws), NAMES)}


def test_the_friction_torque_round_trips_and_a_bad_one_is_refused():
    document = json.loads(json.dumps(_document()))
    assert document["joint_models"]["version"] == 1
    assert document["joint_models"]["joints"]["joint_6"] == {"law": "linear",
                                                             "friction_torque_nm": FRICTION}
    assert parse_stiffness(document, "k").joint_models().laws == LAWS
    document["joint_models"]["joints"]["joint_6"]["friction_torque_nm"] = -1.0
    with pytest.raises(InputError, match="joint_6: 'friction_torque_nm' must be a number > 0"):
        parse_stiffness(document, "stiffness file k.json")


def test_the_rig_robot_follows_its_torque_history_as_the_independent_generator(robot):
    quiet = MeasurementNoise(deflection_rad=0.0, joint_angle_rad=0.0)
    test = protocol(poses_deg=POSES_DEG[:2], loads=np.concatenate([LOADS[3:], -LOADS[3:]]),
                    increments=(0.3, 1.0), rates_hz={"joint_states": 5.0, "wrench": 5.0,
                                                     "joint_deflection": 10.0, "tracker": 0.0})
    topics = simulate_static_test(robot, test, TRUE_K, np.random.default_rng(0), noise=quiet,
                                  joint_models=JointModels(LAWS))
    logged = next(t for t in topics if t.topic == "/joint_deflection")
    t = logged.stamp_ns * 1e-9 - 1.7e9
    times, poses, loads = test.schedule
    laws, friction = _truth_laws()
    exact = history_with_friction(robot, poses, loads, "ft_sensor", laws, friction)
    holds = [k for k in range(1, len(times)) if np.array_equal(loads[k], loads[k - 1])
             and np.array_equal(poses[k], poses[k - 1])]
    middle = [np.argmin(np.abs(t - 0.5 * (times[k - 1] + times[k]))) for k in holds]
    measured = logged.arrays["position"][middle]
    scale = np.max(np.abs(exact[holds]), axis=0)
    # the rig linearises gravity about q: the two agree to second order in the deflection
    error = np.abs(measured - exact[holds])
    assert np.all(error < 2e-3 * scale + 1e-10)
    # and the friction matters at the holds: the mean curves are far off
    mean_curve = history_with_friction(robot, poses, loads, "ft_sensor", laws, np.zeros(6))
    assert np.max(np.abs(mean_curve[holds, 5] - exact[holds, 5])) > 50 * np.max(
        np.abs(measured[:, 5] - exact[holds, 5]))


def test_auto_finds_the_friction_torque_of_a_noisy_recording(tmp_path, capsys, robot):
    laws, _ = _truth_laws()
    laws[4] = partial(lambda torque, k: torque / k, k=TRUE_K[4])
    friction = [0.0] * 5 + [FRICTION]
    topics = exact_statics_topics(
        robot, MOMENTS, TRUE_K, np.random.default_rng(7),
        deflection_of=lambda q, w: history_with_friction(robot, q, w, "ft_sensor", laws,
                                                         friction))
    log, out = write_log(tmp_path / "friction.mcap", topics), tmp_path / "k.json"
    assert main(["fit", str(log), "--target-frame", "tracker_target", "-o", str(out),
                 "--model", "auto"]) == 0
    printed = capsys.readouterr().out
    assert "joint_6=hysteresis" in printed and "chosen" in printed, printed
    document = json.loads(out.read_text())
    entry = document["joint_models"]["joints"]["joint_6"]
    assert entry["law"] == "linear" and list(document["joint_models"]["joints"]) == ["joint_6"]
    low, high = entry["interval95"]["friction_torque_nm"]
    std = entry["std"]["friction_torque_nm"]
    assert low <= FRICTION <= high and std < 0.05 * FRICTION
    k, k_std = np.array(document["k_theta"]), np.array(document["k_theta_std"])
    assert np.all(np.abs(k - TRUE_K) < 4.5 * k_std)
    # validate predicts each plateau on the branch its history gives it, as the fit did: to
    # the noise (from each pose's reference on the mean curve it would be several times it)
    assert main(["validate", str(out), str(log), "--json", "--plot",
                 str(tmp_path / "v.png")]) == 0
    errors = json.loads(capsys.readouterr().out)["errors"]["k.json"]["joint_deflection"]
    assert errors["overall"]["rms"] < 1.5 * errors["overall"]["noise_rms"]
