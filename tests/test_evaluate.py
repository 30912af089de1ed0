"""The whole chain at robot poses: world-frame invariance, CCT, batching."""

import numpy as np
import pytest
from conftest import NOMINAL_K, random_poses
from scipy.spatial.transform import Rotation

from fsw_ident.model import kinematics
from fsw_plan.index.evaluate import pose_stiffness


@pytest.mark.parametrize("reading", ["block", "compliance"])
def test_chain_is_invariant_when_the_robot_base_and_the_normal_are_rotated(robot, reading):
    rotation = Rotation.from_euler("zyx", [40, -25, 70], degrees=True).as_matrix()
    moved = robot.chain.with_base_placement(rotation, [3.0, -1.0, 0.4])
    tcp = robot.frame()
    q = random_poses(robot, 30, seed=30)
    normals = np.random.default_rng(30).normal(size=(30, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    k_theta = np.diag(NOMINAL_K)
    base = pose_stiffness(kinematics.jacobian(robot.chain, q, tcp.parent, tcp.translation),
                          k_theta, normals, reading)
    world = pose_stiffness(kinematics.jacobian(moved, q, tcp.parent, tcp.translation),
                           k_theta, normals @ rotation.T, reading)
    np.testing.assert_allclose(world.k_fd, rotation @ base.k_fd @ rotation.T, rtol=1e-9,
                               atol=1e-9 * np.abs(base.k_fd).max())
    for name in ("lambda_t1", "lambda_t2", "lambda_t3"):
        np.testing.assert_allclose(getattr(world.section, name), getattr(base.section, name),
                                   rtol=1e-9)
    np.testing.assert_allclose(world.vf, base.vf, rtol=1e-9)


def test_batched_chain_equals_one_pose_at_a_time(robot):
    q = random_poses(robot, 5, seed=31)
    jacobian = robot.jacobian(q)
    normal = np.array([0.0, 0.0, 1.0])
    batched = pose_stiffness(jacobian, np.diag(NOMINAL_K), normal)
    for k in range(5):
        single = pose_stiffness(jacobian[k], np.diag(NOMINAL_K), normal)
        assert single.vf == pytest.approx(batched.vf[k], rel=1e-12)


def test_complementary_stiffness_of_no_load_changes_nothing(robot):
    q = random_poses(robot, 5, seed=32)
    normal = np.array([0.0, 0.0, 1.0])
    plain = pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), normal)
    unloaded = pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), normal,
                              hessian=robot.kinematic_hessian(q), wrench=np.zeros(6))
    np.testing.assert_allclose(unloaded.vf, plain.vf, rtol=1e-12)
    loaded = pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), normal,
                            hessian=robot.kinematic_hessian(q),
                            wrench=np.array([0, 0, 1e4, 0, 0, 0.0]))
    assert np.all(np.abs(loaded.vf / plain.vf - 1) > 1e-6)
    with pytest.raises(ValueError, match="both hessian and wrench"):
        pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), normal, wrench=np.zeros(6))


def test_an_ill_conditioned_pose_keeps_its_lambdas(robot):
    """Near the elbow singularity K_fd spans many decades; the section must not lose them
    (found by review: inverting K_fd by its adjugate there gave lambda_t1 = 3.5e9 N/m)."""
    q = np.array([-0.318, -1.143, -0.054, -3.656, 1.089, -4.958])
    jacobian = robot.jacobian(q)
    assert 1e4 < np.linalg.cond(jacobian) < 1e6
    normal = np.array([0.3, -0.2, 0.93])
    normal /= np.linalg.norm(normal)
    result = pose_stiffness(jacobian, np.diag(NOMINAL_K), normal)
    k_fd = (np.linalg.inv(jacobian).T @ np.diag(NOMINAL_K) @ np.linalg.inv(jacobian))[:3, :3]
    a = np.linalg.solve(k_fd.T, np.eye(3))
    lambda_t3 = 1 / np.linalg.norm(a @ normal)
    assert float(result.section.lambda_t3) == pytest.approx(lambda_t3, rel=1e-5)
    assert float(result.section.lambda_t1) < 1e8
