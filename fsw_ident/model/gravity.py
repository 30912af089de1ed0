"""Gravity torques of the robot model (Pinocchio, from the URDF's inertias), batched; and the same
torques in closed form from joint frames a caller already has (numpy, over a leading axis)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fsw_ident.model.kinematics import rows_times, skew_matrix
from fsw_ident.model.robot import RobotModel


def gravity_torque(robot: RobotModel, q: np.ndarray, distinct: bool = False) -> np.ndarray:
    """``(K, n)`` generalized gravity ``g(q)`` (N*m): the torque that holds the arm still.
    Computed once per distinct row of ``q``; ``distinct``: the rows are known to differ (a
    planner's candidates), so they are not sorted to find repeated ones."""
    return gravity_and_slope(robot, q, slope=False, distinct=distinct)[0]


def gravity_and_slope(robot: RobotModel, q: np.ndarray, slope: bool = True,
                      distinct: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """``g(q)`` (K, n) and, with ``slope``, ``dg/dq`` (K, n, n), once per distinct row of ``q``
    (``distinct``: once per row, as :func:`gravity_torque`)."""
    model, data = robot.pin_model, robot.pin_model.createData()
    if distinct:
        unique = np.atleast_2d(q)
        inverse = np.arange(len(unique))
    else:
        unique, inverse = np.unique(np.atleast_2d(q), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    torques = np.array([pin.computeGeneralizedGravity(model, data, row) for row in unique])
    if not slope:
        return torques[inverse], None
    slopes = np.array([pin.computeGeneralizedGravityDerivatives(model, data, row)
                       for row in unique])
    return torques[inverse], slopes[inverse]


def body_centres(robot: RobotModel, frames: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``(..., n, 3)`` the world centre of mass (m) of the body each joint carries (Pinocchio's
    inertias, the URDF's links merged onto their joints), from the joint frames ``(rotation
    (..., n, 3, 3), origin (..., n, 3))`` of :func:`fsw_ident.model.joint_frames`."""
    rotation, origin = frames
    centres = origin.copy()
    for j, inertia in enumerate(robot.pin_model.inertias[1:]):
        centres[..., j, :] += rows_times(rotation[..., j, :, :], np.asarray(inertia.lever))
    return centres


def gravity_of_bodies(robot: RobotModel, axes: np.ndarray, points: np.ndarray,
                      centres: np.ndarray) -> np.ndarray:
    """``(..., n)`` generalized gravity ``g`` (N*m), as :func:`gravity_torque`, from the joints'
    world axes ``axes`` (..., n, 3), a point on each axis ``points`` (..., n, 3; m) and the
    bodies' centres of mass ``centres`` (..., n, 3; m; :func:`body_centres`), batched in numpy:
    joint ``j`` holds the weight ``M_j g0`` of the bodies it carries (masses ``m_i``, ``i >= j``,
    ``M_j`` their sum, ``g0`` the model's gravity, m/s^2) at their centre, so
    ``g_j = -z_j . ((S_j - M_j p_j) x g0) = -(S_j - M_j p_j) . (g0 x z_j)`` with
    ``S_j = sum_(i >= j) m_i c_i``."""
    masses = np.array([inertia.mass for inertia in robot.pin_model.inertias[1:]])
    carried = np.cumsum((masses[:, None] * centres)[..., ::-1, :], axis=-2)[..., ::-1, :]
    lever = carried - np.cumsum(masses[::-1])[::-1, None] * points
    across = rows_times(axes, skew_matrix(robot.pin_model.gravity.linear).T)     # g0 x z_j
    return -np.sum(lever * across, axis=-1)
