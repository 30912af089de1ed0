"""Batched kinematics against Pinocchio and against finite differences of forward kinematics."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses

from fsw_ident.model import kinematics

FRAMES = ["link_3", "flange", "ft_sensor", "tcp"]


@pytest.mark.parametrize("frame", FRAMES)
def test_forward_kinematics_and_jacobian_match_pinocchio(robot, frame):
    model = robot.pin_model
    data = model.createData()
    frame_id = model.getFrameId(frame)
    q = random_poses(robot, 20, seed=1)
    rotations, positions = robot.frame_pose(q, frame)
    jacobians = robot.jacobian(q, frame)
    for k in range(len(q)):
        pin.framesForwardKinematics(model, data, q[k])
        np.testing.assert_allclose(rotations[k], data.oMf[frame_id].rotation, atol=1e-12)
        np.testing.assert_allclose(positions[k], data.oMf[frame_id].translation, atol=1e-12)
        expected = pin.computeFrameJacobian(model, data, q[k], frame_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jacobians[k], expected, atol=1e-12)


def _rotation_rate(r_plus, r_minus, r, step):
    """World angular velocity from central differences of a rotation matrix."""
    w = (r_plus - r_minus) / (2 * step) @ r.T
    return np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]]) / 2


def test_jacobian_equals_finite_differences_of_forward_kinematics(robot):
    step = 1e-6
    for q in random_poses(robot, 10, seed=2):
        rotation, position = robot.frame_pose(q)
        numeric = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = step
            r_plus, p_plus = robot.frame_pose(q + dq)
            r_minus, p_minus = robot.frame_pose(q - dq)
            numeric[:3, j] = (p_plus - p_minus) / (2 * step)
            numeric[3:, j] = _rotation_rate(r_plus, r_minus, rotation, step)
        np.testing.assert_allclose(robot.jacobian(q), numeric, atol=1e-7)


def test_batched_equals_one_pose_at_a_time(robot):
    q = random_poses(robot, 7, seed=3)
    batched = robot.jacobian(q)
    for k in range(len(q)):
        np.testing.assert_array_equal(robot.jacobian(q[k]), batched[k])
    grid = q.reshape(7, 1, 6).repeat(2, axis=1)
    assert robot.jacobian(grid).shape == (7, 2, 6, 6)
    np.testing.assert_allclose(robot.jacobian(grid)[:, 1], batched, atol=0)


def test_kinematic_hessian_equals_finite_differences_of_jacobian(robot):
    step = 1e-6
    for frame in ("tcp", "link_3"):
        frame_info = robot.frame(frame)
        for q in random_poses(robot, 5, seed=4):
            hessian = robot.kinematic_hessian(q, frame)
            for i in range(6):
                dq = np.zeros(6)
                dq[i] = step
                numeric = (robot.jacobian(q + dq, frame) - robot.jacobian(q - dq, frame)) / (2 * step)
                np.testing.assert_allclose(hessian[i], numeric, atol=1e-7,
                                           err_msg=f"frame {frame} parent {frame_info.parent}")


def test_base_placement_moves_the_whole_arm(robot):
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]]) @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    offset = np.array([1.0, -2.0, 0.5])
    moved = robot.chain.with_base_placement(rotation, offset)
    tcp = robot.frame()
    q = random_poses(robot, 5, seed=5)
    r0, p0 = kinematics.frame_pose(robot.chain, q, tcp.parent, tcp.rotation, tcp.translation)
    r1, p1 = kinematics.frame_pose(moved, q, tcp.parent, tcp.rotation, tcp.translation)
    np.testing.assert_allclose(p1, p0 @ rotation.T + offset, atol=1e-12)
    np.testing.assert_allclose(r1, rotation @ r0, atol=1e-12)
    j0 = kinematics.jacobian(robot.chain, q, tcp.parent, tcp.translation)
    j1 = kinematics.jacobian(moved, q, tcp.parent, tcp.translation)
    np.testing.assert_allclose(j1[:, :3], rotation @ j0[:, :3], atol=1e-12)
    np.testing.assert_allclose(j1[:, 3:], rotation @ j0[:, 3:], atol=1e-12)


def test_wrong_number_of_joint_angles_is_refused(robot):
    with pytest.raises(ValueError, match="expected 6 joint angles"):
        robot.jacobian(np.zeros(5))


def test_wrench_torque_map_is_j_transpose_of_the_world_wrench(robot):
    q = random_poses(robot, 6, seed=6)
    wrench = np.random.default_rng(6).normal(size=(6, 6))
    rotation, _ = robot.frame_pose(q, "ft_sensor")
    world = np.concatenate([np.einsum("kij,kj->ki", rotation, wrench[:, :3]),
                            np.einsum("kij,kj->ki", rotation, wrench[:, 3:])], axis=1)
    expected = np.einsum("kji,kj->ki", robot.jacobian(q, "ft_sensor"), world)
    got = np.einsum("kir,kr->ki", robot.wrench_torque_map(q, "ft_sensor"), wrench)
    np.testing.assert_allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize("batch", [(), (0,), (1,), (5,), (4, 7), (3000,)])
def test_rows_times_is_the_product_of_each_matrix(batch):
    """One product over the stack's rows gives the product of each matrix, for a constant
    matrix (also a transposed view), a constant vector and a stack that is not contiguous, to
    the rounding of a 3-term dot product (on the machines measured, bit for bit: the plans'
    files are compared byte for byte across versions; which BLAS kernel runs may differ)."""
    rng = np.random.default_rng(len(batch) + sum(batch))
    matrices = rng.standard_normal(batch + (3, 3)) * 10.0 ** rng.integers(-3, 4, batch + (3, 3))
    constant = rng.standard_normal((3, 3))
    for stack in (matrices, matrices[..., ::-1, :]):
        for right in (constant, constant.T, constant[:, 1], np.eye(3)):
            expected = np.einsum("...ik,k->...i" if right.ndim == 1 else "...ik,km->...im",
                                 stack, right)
            rounding = 8 * np.finfo(float).eps * np.abs(stack) @ np.abs(right)
            result = kinematics.rows_times(stack, right)
            assert result.shape == expected.shape
            assert np.all(np.abs(result - expected) <= rounding)
