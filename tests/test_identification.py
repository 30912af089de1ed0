"""Recovering a known joint stiffness from synthetic logs with noise, bias and outliers."""

import numpy as np
import pytest
from synthetic import LOADS, TRUE_K, protocol, write_synthetic_log

from fsw_ident.errors import CheckFailed
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.lifecycle.calibration import calibrate
from fsw_ident.model.stiffness_file import JointStiffness

#: |estimate - truth| allowed, in reported standard deviations.
Z_LIMIT = 4.5


@pytest.fixture(scope="session")
def standard_log(tmp_path_factory, robot):
    return write_synthetic_log(tmp_path_factory.mktemp("logs") / "test.mcap", robot, seed=1)


@pytest.fixture(scope="session")
def tcp_log(tmp_path_factory, robot):
    """The tracker watches a target at the TCP, on the axis of joint 6."""
    return write_synthetic_log(tmp_path_factory.mktemp("logs") / "tcp.mcap", robot, seed=5,
                               target_frame="tcp")


@pytest.mark.parametrize("setup", ["joint", "tracker", "auto"])
def test_diagonal_stiffness_is_recovered_within_its_uncertainty(robot, standard_log, setup):
    calibration = calibrate([standard_log], robot, target_frame="tracker_target", setup=setup)
    result = calibration.result
    assert result.reasons == {}
    assert result.identified.all()
    z = (result.k_theta - TRUE_K) / result.k_std
    assert np.all(np.abs(z) < Z_LIMIT), z
    assert np.all(result.relative_std < 0.1)
    for (low, high), truth in zip(result.interval95, TRUE_K):
        assert low < high
    expected = {"joint": ["joint_deflection"], "tracker": ["tracker"],
                "auto": ["joint_deflection", "tracker"]}[setup]
    assert list(result.equations) == expected
    # the result predicts what was measured (validation calls predict, never re-derives)
    o = calibration.observations
    if o.point is not None:
        error = result.predict_point(o.target_jacobian, o.torque) - o.point.value
        assert np.sqrt(np.mean(error ** 2)) == pytest.approx(result.residual_rms["tracker_m"])
    if o.joint_deflection is not None:
        error = result.predict_joint_deflection(o.torque) - o.joint_deflection.value
        assert np.sqrt(np.mean(error ** 2)) == pytest.approx(
            result.residual_rms["joint_deflection_rad"])
    # spikes from the simulated loose cable were seen and rejected
    assert calibration.observations.samples_rejected > 0
    assert calibration.effort_check["consistent"]


@pytest.mark.parametrize("setup", ["joint", "tracker"])
def test_full_stiffness_is_recovered_within_its_uncertainty(robot, tmp_path, setup):
    coupling = np.zeros((6, 6))
    coupling[1, 2] = coupling[2, 1] = -0.3 * np.sqrt(TRUE_K[1] * TRUE_K[2])
    coupling[3, 5] = coupling[5, 3] = 0.2 * np.sqrt(TRUE_K[3] * TRUE_K[5])
    true_k = np.diag(TRUE_K) + coupling
    log = write_synthetic_log(tmp_path / "full.mcap", robot, k_theta=true_k, seed=2)
    result = calibrate([log], robot, target_frame="tracker_target", setup=setup,
                       fit_settings=FitSettings(model="full")).result
    assert result.reasons == {}
    np.testing.assert_allclose(result.k_theta, result.k_theta.T)
    assert np.linalg.eigvalsh(result.k_theta).min() > 0
    z = (result.k_theta - true_k) / result.k_std
    assert np.all(np.abs(z) < Z_LIMIT), z
    # the diagonal model cannot represent the coupling: its residuals are far larger
    diagonal = calibrate([log], robot, target_frame="tracker_target", setup=setup,
                         accept_residuals=True).result
    key = "joint_deflection_rad" if setup == "joint" else "tracker_m"
    assert diagonal.residual_rms[key] > 5 * result.residual_rms[key]


def test_reported_uncertainty_matches_the_scatter_over_seeds(robot, tmp_path):
    """Across independent recordings the errors scatter as the reported std says."""
    short = protocol(poses_deg=[[0, -60, 90, 0, 45, 0], [30, -40, 70, 20, -50, 40]])
    z = []
    for seed in range(6):
        log = write_synthetic_log(tmp_path / f"s{seed}.mcap", robot, seed=10 + seed,
                                  test_protocol=short)
        result = calibrate([log], robot, target_frame="tracker_target", setup="tracker").result
        z.append((result.k_theta - TRUE_K) / result.k_std)
    z = np.array(z)
    assert 0.4 < np.sqrt(np.mean(z ** 2)) < 2.0, z


def test_tracker_target_on_the_axis_of_joint_6_is_named(robot, tcp_log):
    result = calibrate([tcp_log], robot, target_frame="tcp", setup="tracker").result
    assert "joint_6" in result.reasons
    assert "lies on its axis" in result.reasons["joint_6"]
    assert not result.identified[5]
    assert result.identified[:3].all()


def test_prior_supplies_the_joints_the_data_cannot_identify(robot, tcp_log):
    prior = JointStiffness(robot.joint_names, TRUE_K * 1.05)
    calibration = calibrate([tcp_log], robot, target_frame="tcp", setup="tracker",
                            fit_settings=FitSettings(max_relative_std=0.5), prior=prior)
    result = calibration.result
    assert result.reasons == {}
    assert result.from_prior.tolist() == [False] * 5 + [True]
    assert result.k_theta[5] == pytest.approx(TRUE_K[5] * 1.05)
    assert np.isnan(result.k_std[5])
    z = (result.k_theta[:3] - TRUE_K[:3]) / result.k_std[:3]
    assert np.all(np.abs(z) < Z_LIMIT)
    document = calibration.stiffness().metadata
    assert document["from_prior"][5] and document["k_theta_std"][5] is None


def _expected_diagnosis(robot, test_protocol, target_frame):
    """From the model directly, noise-free: the joints no load turns, and the joints in the null
    space of the tracker design of the others."""
    torques, blocks = [], []
    for q in test_protocol.poses:
        rotation, _ = robot.frame_pose(q, "ft_sensor")
        jacobian = robot.jacobian(q, "ft_sensor")
        target = robot.jacobian(q, target_frame)[:3]
        for load in test_protocol.loads:
            torque = jacobian.T @ np.concatenate([rotation @ load[:3], rotation @ load[3:]])
            torques.append(torque)
            blocks.append(target * torque)        # d p = sum_i c_i J_t[:, i] tau_i
    largest = np.abs(np.array(torques)).max(axis=0)
    unturned = set(np.flatnonzero(largest < 1e-9 * largest.max()))
    turned = [i for i in range(6) if i not in unturned]
    design = np.concatenate(blocks)[:, turned]
    design = design / np.linalg.norm(design, axis=0)
    _, singular, right = np.linalg.svd(design)
    null = right[np.count_nonzero(singular > 1e-7 * singular[0]):]
    inseparable = {turned[k] for vector in null for k in np.flatnonzero(np.abs(vector) > 0.2)}
    return ({robot.joint_names[i] for i in unturned},
            {robot.joint_names[i] for i in inseparable})


@pytest.mark.parametrize("load", [[2000.0, 0, 0, 0, 0, 0], [1500.0, 1000, 2000, 0, 0, 0]],
                         ids=["along x", "oblique"])
def test_one_pose_and_one_load_direction_name_the_right_joints(robot, tmp_path, load):
    one_push = protocol(poses_deg=[[0, -60, 90, 0, 45, 0]], loads=np.array([load]))
    unturned, inseparable = _expected_diagnosis(robot, one_push, "tracker_target")
    assert len(unturned) + len(inseparable) >= 3, "the design should be rank deficient"
    log = write_synthetic_log(tmp_path / "one.mcap", robot, seed=3, test_protocol=one_push)
    result = calibrate([log], robot, target_frame="tracker_target", setup="tracker").result
    named = {kind: {name for name, reason in result.reasons.items() if text in reason}
             for kind, text in (("unturned", "no load turned it"),
                                ("inseparable", "cannot be told apart"))}
    assert named["unturned"] == unturned
    assert named["inseparable"] == inseparable
    assert set(result.reasons) == unturned | inseparable


def test_a_wrong_target_frame_is_refused_by_the_registration(robot, standard_log):
    # the tracker measures tracker_target; the TCP, 0.2 m away, does not follow its points
    with pytest.raises(CheckFailed, match="do not follow the target's kinematics.*--target-frame"):
        calibrate([standard_log], robot, target_frame="tcp", setup="tracker",
                  fit_settings=FitSettings(max_relative_std=10))
    right = calibrate([standard_log], robot, target_frame="tracker_target", setup="tracker")
    assert right.result.scatter_ratio["tracker"] < 2
    assert right.result.warnings() == []


def test_a_joint_no_load_turns_is_named(robot, tmp_path):
    # a moment about the sensor's z axis (the axis of joint 6) never turns joint 5 (z5 is
    # perpendicular to z6 at every pose)
    twist_only = protocol(loads=LOADS[5:6])
    log = write_synthetic_log(tmp_path / "twist.mcap", robot, seed=4, test_protocol=twist_only)
    result = calibrate([log], robot, setup="joint").result
    assert list(result.reasons) == ["joint_5"]
    assert "no load turned it" in result.reasons["joint_5"]
