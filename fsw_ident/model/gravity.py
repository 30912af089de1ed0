"""Gravity torques of the robot model (Pinocchio, from the URDF's inertias), batched."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fsw_ident.model.robot import RobotModel


def gravity_torque(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """``(K, n)`` generalized gravity ``g(q)`` (N*m): the torque that holds the arm still.
    Computed once per distinct row of ``q``."""
    return gravity_and_slope(robot, q, slope=False)[0]


def gravity_and_slope(robot: RobotModel, q: np.ndarray,
                      slope: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """``g(q)`` (K, n) and, with ``slope``, ``dg/dq`` (K, n, n), once per distinct row of ``q``."""
    model, data = robot.pin_model, robot.pin_model.createData()
    unique, inverse = np.unique(np.atleast_2d(q), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    torques = np.array([pin.computeGeneralizedGravity(model, data, row) for row in unique])
    if not slope:
        return torques[inverse], None
    slopes = np.array([pin.computeGeneralizedGravityDerivatives(model, data, row)
                       for row in unique])
    return torques[inverse], slopes[inverse]
