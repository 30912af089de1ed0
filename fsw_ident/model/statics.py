"""Exact statics of compliant joints: the link-side angles at which the joint springs balance the
loads (rigid links, compliant joints). The virtual rig deflects the robot by it, and the planner's
weld simulation welds by it; neither owns it.

The equilibrium is ``dtheta = C tau(q + dtheta)`` with ``C = K_theta^-1`` (rad/(N*m)) and
``tau`` the joint torques (N*m) the loads exert at the deflected angles, solved by fixed-point
iteration from zero.
"""

from __future__ import annotations

import numpy as np

from fsw_ident.model.robot import RobotModel


def equilibrium_deflection(torque_of, compliance: np.ndarray, shape: tuple[int, ...],
                           iterations: int = 4, tolerance: float | None = None) -> np.ndarray:
    """Link minus motor angles ``(..., n)`` (rad) at the static equilibrium
    ``dtheta = C tau(dtheta)`` of compliant joints, by fixed-point iteration from zero.

    ``torque_of(dtheta)`` gives the ``(..., n)`` joint torques (N*m) the loads exert at the
    deflected angles; ``compliance`` is ``C = K_theta^-1`` (``(n, n)``, rad/(N*m)). Runs
    ``iterations`` steps, or with ``tolerance`` (rad) stops earlier once no angle changes by
    more than it. The map contracts by about ``|C d tau/d theta|``, small for a stiff arm.
    """
    deflection = np.zeros(shape)
    for _ in range(iterations):
        updated = torque_of(deflection) @ compliance.T
        change = np.max(np.abs(updated - deflection), initial=0.0)
        deflection = updated
        if tolerance is not None and change <= tolerance:
            break
    return deflection


def link_deflection(robot: RobotModel, q: np.ndarray, load: np.ndarray, compliance: np.ndarray,
                    wrench_frame: str, gravity: tuple[np.ndarray, np.ndarray] | None = None,
                    iterations: int = 4) -> np.ndarray:
    """``(N, n)`` link minus motor angles at the equilibrium under the load wrench (N, 6, in the
    wrench frame) and gravity, given as ``(g(q), dg/dq(q))`` ((N, n), (N, n, n); left out when
    None)."""
    def torque_of(deflection):
        torque = load_torque(robot, q + deflection, load, wrench_frame)
        if gravity is not None:
            torque = torque - gravity[0] - np.einsum("nij,nj->ni", gravity[1], deflection)
        return torque

    return equilibrium_deflection(torque_of, compliance, q.shape, iterations)


def load_torque(robot: RobotModel, theta: np.ndarray, load: np.ndarray,
                wrench_frame: str) -> np.ndarray:
    """``(N, n)`` joint torques ``J^T W`` of wrenches (N, 6) fixed in the wrench frame."""
    return np.einsum("nir,nr->ni", robot.wrench_torque_map(theta, wrench_frame), load)
