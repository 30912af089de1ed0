"""Hysteresis beside a nonlinear gearbox on one joint (``lost-motion+hysteresis``,
``multilinear+hysteresis``): both recovered from a small noisy recording of the independent
generator (``exact_joint_laws.history_with_friction``: the catalogue's curves with Coulomb
friction followed in time, not the toolkit's laws) within their reported intervals, written,
read back and validated by the file's laws; ``--model auto`` reaching the combination in two
steps; the weld verified on such a robot."""

import json
from functools import partial

import numpy as np
import pytest
from conftest import CELL, random_poses
from exact_joint_laws import history_with_friction, lost_motion, multilinear
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.cli import main
from fsw_ident.cli.options import joint_model_spec
from fsw_ident.fit.joint_model_choice import candidate_laws, describe_fit
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.lifecycle.calibration import calibrate_recording
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording
from fsw_ident.model.joint_laws import JointLaw, JointModels, joint_models_document
from fsw_ident.model.stiffness_file import parse_stiffness, stiffness_document
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.index.deflection import seam_axes
from fsw_plan.weld.simulation import weld_schedule
from fsw_plan.weld.verify import PlanPoses, simulate

#: |estimate - truth| allowed, in reported standard deviations.
Z_LIMIT = 4.5
RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Both signs of the three moments at two steps, three poses: joints 4 and 5's torques through
#: zero and beyond the breakpoint, loading and unloading.
MOMENTS = protocol(poses_deg=POSES_DEG[:3], loads=np.concatenate([LOADS[3:], -LOADS[3:]]),
                   increments=(0.3, 1.0), hold_s=1.3, ramp_s=0.3, move_s=1.5, rates_hz=RATES)
WIDTH, TORQUE_SCALE, SOFT_FRICTION = 1e-4, 50.0, 8.0
LOW_SLOPE, BREAKPOINT, SLOPES_FRICTION = TRUE_K[3] / 3, 200.0, 12.0
NAMES = tuple(f"joint_{i}" for i in range(1, 7))


def _recording(folder, robot, laws, friction, seed):
    topics = exact_statics_topics(
        robot, MOMENTS, TRUE_K, np.random.default_rng(seed),
        deflection_of=lambda q, w: history_with_friction(robot, q, w, "ft_sensor", laws,
                                                         friction))
    path = write_log(folder / "test.mcap", topics)
    return path, read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                                robot_name=robot.name, robot_frames=frozenset(robot.frames))


def _springs():
    return [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]


@pytest.fixture(scope="module")
def both(tmp_path_factory, robot):
    """Joint 4: two slopes with friction beside them; joint 5: a soft zone with friction."""
    laws = _springs()
    laws[3] = partial(multilinear, slopes=[LOW_SLOPE, TRUE_K[3]], breakpoints=[BREAKPOINT])
    laws[4] = partial(lost_motion, k=TRUE_K[4], width=WIDTH, torque_scale=TORQUE_SCALE)
    friction = [0.0, 0.0, 0.0, SLOPES_FRICTION, SOFT_FRICTION, 0.0]
    return _recording(tmp_path_factory.mktemp("both"), robot, laws, friction, seed=3)


def _inside(value, truth, std):
    return abs(value - truth) < Z_LIMIT * std


def test_both_combinations_are_recovered_within_their_intervals_and_validated(both, robot,
                                                                               tmp_path, capsys):
    path, recording = both
    named = joint_model_spec("j4=multilinear+hysteresis,j5=lost-motion+hysteresis")
    calibration = calibrate_recording(recording, robot, "tracker_target",
                                      FitSettings(joint_laws=named))
    result = calibration.result
    assert np.all(np.abs(result.k_theta - TRUE_K) < Z_LIMIT * result.k_std)
    document = stiffness_document(calibration.stiffness())
    joints = document["joint_models"]["joints"]
    soft, slopes = joints["joint_5"], joints["joint_4"]
    assert soft["law"] == "lost-motion" and slopes["law"] == "multilinear"
    for entry, truths in ((soft, {"width_rad": WIDTH, "torque_scale_nm": TORQUE_SCALE,
                                  "friction_torque_nm": SOFT_FRICTION}),
                          (slopes, {"friction_torque_nm": SLOPES_FRICTION})):
        for key, truth in truths.items():
            assert _inside(entry[key], truth, entry["std"][key]), (key, entry)
            low, high = entry["interval95"][key]
            assert low < entry[key] < high and high - low < 0.2 * truth
    assert _inside(slopes["breakpoints_nm"][0], BREAKPOINT, slopes["std"]["breakpoints_nm"][0])
    assert _inside(slopes["stiffness_nm_per_rad"][0], LOW_SLOPE,
                   slopes["std"]["stiffness_nm_per_rad"][0])
    # read back: the same laws, the friction beside each gearbox law
    out = tmp_path / "k.json"
    out.write_text(json.dumps(document))
    models = parse_stiffness(json.loads(out.read_text()), "k.json").joint_models()
    assert models.laws == calibration.joint_models.models.laws
    assert models.laws[4] == JointLaw("lost-motion", result.k_theta[4], soft["width_rad"],
                                      soft["torque_scale_nm"],
                                      friction_torque=soft["friction_torque_nm"])
    # validate predicts each plateau on its branch by the file's combined laws: to the noise
    assert main(["validate", str(out), str(path), "--json"]) == 0
    errors = json.loads(capsys.readouterr().out)["errors"]["k.json"]["joint_deflection"]
    assert errors["overall"]["rms"] < 1.5 * errors["overall"]["noise_rms"]
    # the gearbox laws alone leave the friction in the residuals: many times worse
    alone = calibrate_recording(recording, robot, "tracker_target", FitSettings(
        joint_laws=(("j4", "multilinear"), ("j5", "lost-motion"))), accept_residuals=True)
    ratio = result.scatter_ratio["joint_deflection"]
    assert ratio < 1.5 < 3 * ratio < alone.result.scatter_ratio["joint_deflection"]


def test_auto_adds_the_friction_to_a_soft_zone_and_names_the_combined_law(tmp_path, robot):
    laws = _springs()
    laws[4] = partial(lost_motion, k=TRUE_K[4], width=WIDTH, torque_scale=TORQUE_SCALE)
    _, recording = _recording(tmp_path, robot, laws, [0.0] * 4 + [SOFT_FRICTION, 0.0], seed=5)
    calibration = calibrate_recording(recording, robot, "tracker_target",
                                      FitSettings(choose_laws=True))
    assert calibration.choice.laws == {4: "lost-motion+hysteresis"}
    table = {row["model"]: row for row in calibration.choice.table(robot.joint_names)}
    # two steps: the soft zone alone first, then the friction beside it
    assert table["joint_5=lost-motion"]["held_out_rms_over_noise"] > 1.5
    assert table["joint_5=lost-motion+hysteresis"]["held_out_rms_over_noise"] < 1.2
    law = calibration.joint_models.models.laws[4]
    std = calibration.joint_models.uncertainty["joint_5"]["std"]
    assert _inside(law.friction_torque, SOFT_FRICTION, std["friction_torque_nm"])
    assert _inside(law.width, WIDTH, std["width_rad"])
    phrase = describe_fit(calibration.joint_models, robot.joint_names)
    assert phrase.startswith("joint_5: deflection bends at |tau| < ")
    assert ", and loading and unloading differ, by a friction torque of about " in phrase
    assert phrase.endswith("try --joint-model j5=lost-motion+hysteresis"), phrase


def test_the_combinations_are_tried_only_beside_a_law_already_taken():
    assert "lost-motion+hysteresis" not in candidate_laws(4)
    assert candidate_laws(4, "lost-motion") == ("lost-motion+hysteresis",)
    assert candidate_laws(3, "multilinear") == ("multilinear+hysteresis",)
    assert candidate_laws(5, "hysteresis") == ("lost-motion+hysteresis", "multilinear+hysteresis")
    assert candidate_laws(1, "compensator") == candidate_laws(4, "lost-motion+hysteresis") == ()


def test_the_weld_is_verified_with_a_combined_law():
    """A robot whose joints 4 and 5 carry friction beside their gearbox laws: compensated with
    its own file it welds to the solver's tolerance; with the friction left out of the file it
    misses by what the friction holds back."""
    cell = load_cell(CELL)
    laws = tuple(JointLaw("linear", k) for k in TRUE_K[:3]) + (
        JointLaw("multilinear", TRUE_K[3], slopes=(LOW_SLOPE,), breakpoints=(BREAKPOINT,),
                 friction_torque=30.0),
        JointLaw("lost-motion", TRUE_K[4], 2e-4, 45.0, friction_torque=30.0),
        JointLaw("linear", TRUE_K[5]))

    def stiffness(models):
        return parse_stiffness({"joint_names": list(NAMES), "k_theta": TRUE_K.tolist(),
                                "joint_models": json.loads(json.dumps(
                                    joint_models_document(models, NAMES)))}, "k.json")

    truth = stiffness(JointModels(laws))
    assert truth.joint_models().laws == laws
    without = stiffness(JointModels(tuple(JointLaw(law.kind, law.stiffness, law.width,
                                                   law.torque_scale, law.slopes,
                                                   law.breakpoints) for law in laws)))
    q = random_poses(cell.robot, 4, seed=6)
    rotation, point = cell.robot.frame_pose(q, "tcp")
    poses = PlanPoses(np.arange(4), np.zeros((4, 2)), q, point,
                      seam_axes(-rotation[..., 2], rotation[..., 0]),
                      np.broadcast_to(np.eye(3), (4, 3, 3)), np.zeros((4, 3)))
    schedule = weld_schedule(np.linspace(0.0, 5.0, 4), cell.process)
    errors = {name: 1e3 * np.linalg.norm(simulate(cell, poses, schedule, truth, model,
                                                  name).error, axis=1).max()
              for name, model in (("compensated", truth), ("no friction", without))}
    assert errors["compensated"] < 1e-6 and errors["no friction"] > 1e-3
