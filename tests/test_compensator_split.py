"""A compensator's stiffness split from its gearbox's by the joint-side encoders' absolute
readings, recovered from a noisy recording of an independent generator (``exact_joint_laws``'
statics with a spring on joint 2, each joint's encoder with a zero offset); without joint-side
deflection, and without a compensator, the fit is what it was."""

from dataclasses import replace

import numpy as np
import pytest
from exact_joint_laws import Spring, equilibrium_with_laws
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.fit.compensator_split import BASE_DISTANCE_M, split_compensator
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.lifecycle.calibration import calibrate_recording
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording
from fsw_ident.model.compensator import HarmonicCompensator, SpringCompensator
from fsw_ident.model.stiffness_file import parse_stiffness, stiffness_document

#: |estimate - truth| allowed, in reported standard deviations.
Z_LIMIT = 4.5
RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Five poses over joint 2's range (-100 .. -20 deg), the forces of both signs.
SPREAD = protocol(poses_deg=POSES_DEG + [[-20, -100, 120, 40, -70, -30]],
                  loads=np.concatenate([LOADS[:3], -LOADS[:3]]), increments=(1.0,),
                  hold_s=1.3, ramp_s=0.3, move_s=1.5, rates_hz=RATES)
#: Not the shipped truth's spring: 0.3 m and 0.7 m from the axis, 60 kN, 800 kN/m.
SPRING = Spring(0.3, 0.7, 1.3, 6e4, 8e5)
#: Each joint-side encoder's zero (rad): unknown to the fit.
ENCODER_OFFSET = np.array([2e-4, -8e-4, 5e-4, 0.0, 3e-4, -1e-4])


def spring_recording(folder, robot, joint_side=True, seed=3, generator_robot=None):
    """The recording of :data:`SPREAD` on joint 2's :data:`SPRING` and linear gearboxes of
    ``TRUE_K``, the encoders off by :data:`ENCODER_OFFSET`, statics by ``generator_robot``
    (default ``robot``: another one, for a mass model the fit does not know)."""
    generator_robot = generator_robot or robot
    laws = [lambda torque, k=k: torque / k for k in TRUE_K]
    topics = exact_statics_topics(
        generator_robot, SPREAD, TRUE_K, np.random.default_rng(seed),
        deflection_of=lambda q, w: equilibrium_with_laws(generator_robot, q, w, "ft_sensor",
                                                         laws, SPRING))
    topics = [replace(t, arrays={**t.arrays, "position": t.arrays["position"] + ENCODER_OFFSET})
              if t.topic == "/joint_deflection" else t
              for t in topics if joint_side or t.topic != "/joint_deflection"]
    path = write_log(folder / "test.mcap", topics)
    return read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                          robot_name=robot.name, robot_frames=frozenset(robot.frames))


def fit_compensator(recording, robot):
    return calibrate_recording(recording, robot, "tracker_target",
                               FitSettings(joint_laws=(("j2", "compensator"),)))


@pytest.fixture(scope="module")
def split(tmp_path_factory, robot):
    return fit_compensator(spring_recording(tmp_path_factory.mktemp("split"), robot), robot)


def test_the_gearbox_and_the_spring_are_recovered_within_their_std(split):
    result, fit = split.result, split.joint_models
    assert abs(result.k_theta[1] - TRUE_K[1]) < Z_LIMIT * result.k_std[1]
    assert result.k_std[1] < 2e-4 * TRUE_K[1]
    spring = fit.models.compensators[1]
    assert isinstance(spring, SpringCompensator) and spring.base_distance == BASE_DISTANCE_M
    # the same torque with the base point at BASE_DISTANCE_M: distances scaled by 1/a, the
    # preload by a, the rate by a^2
    scale = SPRING.a / BASE_DISTANCE_M
    truth = {"arm_distance_m": SPRING.r / scale, "angle_offset_rad": SPRING.offset,
             "preload_n": SPRING.preload * scale, "rate_n_per_m": SPRING.rate * scale ** 2,
             "encoder_offset_rad": ENCODER_OFFSET[1]}
    std = fit.uncertainty["joint_2"]["std"]
    interval = fit.uncertainty["joint_2"]["interval95"]
    fitted = {key: value for key, value in zip(("arm_distance_m", "angle_offset_rad",
                                                "preload_n", "rate_n_per_m"),
                                               (spring.arm_distance, spring.angle_offset,
                                                spring.preload, spring.rate))}
    for key, value in fitted.items():
        assert abs(value - truth[key]) < Z_LIMIT * std[key], (key, value, truth[key], std[key])
        assert interval[key][0] < value < interval[key][1]
    assert abs(interval["encoder_offset_rad"][0] + interval["encoder_offset_rad"][1]
               - 2 * truth["encoder_offset_rad"]) < 2 * Z_LIMIT * std["encoder_offset_rad"]
    # the split itself: the compensator's stiffness over joint 2's range, against the truth's
    # (central differences of the generator's torque)
    angles = np.radians(np.linspace(-110.0, -10.0, 21))
    true_stiffness = (SPRING.torque(angles - 1e-6) - SPRING.torque(angles + 1e-6)) / 2e-6
    assert np.ptp(true_stiffness) > 0.01 * TRUE_K[1]
    assert np.max(np.abs(spring.stiffness(angles) - true_stiffness)) < 1e-4 * TRUE_K[1]


def test_the_split_is_written_and_read_back(split):
    document = stiffness_document(split.stiffness())
    entry = document["joint_models"]["joints"]["joint_2"]
    assert entry["compensator"]["form"] == "spring"
    assert set(entry["std"]) == {"arm_distance_m", "angle_offset_rad", "preload_n",
                                 "rate_n_per_m", "encoder_offset_rad"}
    read = parse_stiffness(document, "k.json").joint_models()
    assert read.compensators[1] == split.joint_models.models.compensators[1]
    assert read.k_theta[1] == split.result.k_theta[1]


def test_a_tracker_alone_keeps_the_harmonic_forms_convention(tmp_path, robot):
    calibration = fit_compensator(spring_recording(tmp_path, robot, joint_side=False), robot)
    compensator = calibration.joint_models.models.compensators[1]
    assert isinstance(compensator, HarmonicCompensator)
    assert compensator.stiffness(compensator.reference_angle) == 0.0
    note = [w for w in calibration.warnings if w.startswith("joint_2: without joint-side")]
    assert len(note) == 1 and "split from the gearbox is a convention" in note[0], note


def test_a_fit_without_a_compensator_is_left_as_it_is(split):
    fit = split.joint_models
    without = replace(fit, laws={})
    kept, notes = split_compensator(split.observations, without, split.robot)
    assert kept is without and notes == []
    assert not [w for w in split.warnings if "convention" in w]
