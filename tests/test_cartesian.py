"""Cartesian stiffness, the two K_fd readings and the complementary (CCT) stiffness."""

import numpy as np
import pytest
from conftest import NOMINAL_K, random_poses

from fsw_plan.index.cartesian import (cartesian_compliance, cartesian_stiffness,
                                      complementary_stiffness, force_displacement_compliance,
                                      force_displacement_stiffness)


def _full_stiffness(seed=0):
    rng = np.random.default_rng(seed)
    coupling = rng.normal(size=(6, 6))
    spd = coupling @ coupling.T
    scale = np.sqrt(NOMINAL_K)
    return np.diag(NOMINAL_K) + 0.2 * np.outer(scale, scale) * spd / np.abs(spd).max()


@pytest.mark.parametrize("k_theta", [np.diag(NOMINAL_K), _full_stiffness()],
                         ids=["diagonal", "full"])
def test_stiffness_times_compliance_is_identity(robot, k_theta):
    jacobian = robot.jacobian(random_poses(robot, 50, seed=20))
    stiffness = cartesian_stiffness(jacobian, k_theta)
    compliance = cartesian_compliance(jacobian, np.linalg.inv(k_theta))
    np.testing.assert_allclose(stiffness @ compliance, np.broadcast_to(np.eye(6), (50, 6, 6)),
                               atol=1e-9)


def test_readings_of_the_force_displacement_block(robot):
    k_theta = _full_stiffness(1)
    jacobian = robot.jacobian(random_poses(robot, 30, seed=21))
    stiffness = cartesian_stiffness(jacobian, k_theta)
    compliance = cartesian_compliance(jacobian, np.linalg.inv(k_theta))
    block = force_displacement_stiffness(jacobian, np.linalg.inv(k_theta), "block")
    np.testing.assert_allclose(block, stiffness[:, :3, :3], rtol=1e-9)
    np.testing.assert_allclose(
        force_displacement_stiffness(jacobian, np.linalg.inv(k_theta), "compliance"),
        np.linalg.inv(compliance[:, :3, :3]), rtol=1e-9)
    with pytest.raises(ValueError, match="unknown K_fd reading"):
        force_displacement_compliance(compliance, "diagonal")


def test_block_does_not_depend_on_the_tool_length_and_compliance_does(robot):
    compliance = np.diag(1 / NOMINAL_K)
    q = random_poses(robot, 20, seed=22)
    at_flange = {reading: force_displacement_stiffness(robot.jacobian(q, "flange"), compliance,
                                                       reading)
                 for reading in ("block", "compliance")}
    at_tcp = {reading: force_displacement_stiffness(robot.jacobian(q, "tcp"), compliance, reading)
              for reading in ("block", "compliance")}
    np.testing.assert_allclose(at_tcp["block"], at_flange["block"], rtol=1e-9)
    difference = np.abs(at_tcp["compliance"] - at_flange["compliance"]).max(axis=(1, 2))
    assert np.all(difference > 0.01 * np.abs(at_flange["compliance"]).max(axis=(1, 2)))


def test_compliance_reading_is_softer_than_block(robot):
    """Letting the tool rotate can only lower the stiffness against a translation."""
    compliance = np.diag(1 / NOMINAL_K)
    jacobian = robot.jacobian(random_poses(robot, 40, seed=23))
    difference = (force_displacement_stiffness(jacobian, compliance, "block")
                  - force_displacement_stiffness(jacobian, compliance, "compliance"))
    assert np.linalg.eigvalsh(difference).min() > -1e-6 * np.abs(difference).max()


def test_complementary_stiffness_equals_finite_differences_of_joint_load(robot):
    rng = np.random.default_rng(24)
    step = 1e-6
    for q in random_poses(robot, 5, seed=24):
        wrench = np.concatenate([rng.normal(scale=5e3, size=3), rng.normal(scale=500, size=3)])
        k_c = complementary_stiffness(robot.kinematic_hessian(q), wrench)
        numeric = np.zeros((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = step
            numeric[:, i] = (robot.jacobian(q + dq).T @ wrench
                             - robot.jacobian(q - dq).T @ wrench) / (2 * step)
        np.testing.assert_allclose(k_c, numeric, atol=1e-5 * np.abs(numeric).max())


def test_complementary_stiffness_is_batched_and_linear_in_the_wrench(robot):
    q = random_poses(robot, 4, seed=25)
    hessian = robot.kinematic_hessian(q)
    wrench = np.array([0.0, 0.0, 1e4, 0.0, 0.0, 0.0])
    batched = complementary_stiffness(hessian, wrench)
    assert batched.shape == (4, 6, 6)
    np.testing.assert_allclose(batched[2], complementary_stiffness(hessian[2], wrench))
    np.testing.assert_allclose(complementary_stiffness(hessian, 2 * wrench), 2 * batched)
    np.testing.assert_array_equal(complementary_stiffness(hessian, np.zeros(6)), 0)
