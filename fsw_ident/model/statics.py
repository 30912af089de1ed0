"""Exact statics of compliant joints: the link-side angles at which the joint springs balance the
loads (rigid links, compliant joints). The virtual rig deflects the robot by it, and the planner's
weld simulation welds by it; neither owns it.

The equilibrium is ``dtheta = C tau(q + dtheta)`` with ``C = K_theta^-1`` (rad/(N*m)) and
``tau`` the joint torques (N*m) the loads exert at the deflected angles, solved by fixed-point
iteration from zero. With nonlinear joint laws (:class:`fsw_ident.model.joint_laws.JointModels`)
it is ``dtheta = f(tau(q + dtheta) + tau_c(q + dtheta))``: each joint's law ``f`` of the torque
its gearbox carries, and the compensators' link-side torques ``tau_c``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from fsw_ident.model.joint_laws import JointModels
from fsw_ident.model.robot import RobotModel


def equilibrium_deflection(torque_of, compliance: np.ndarray | JointModels | Callable,
                           shape: tuple[int, ...],
                           iterations: int = 4, tolerance: float | None = None,
                           branch: np.ndarray | None = None) -> np.ndarray:
    """Link minus motor angles ``(..., n)`` (rad) at the static equilibrium
    ``dtheta = C tau(dtheta)`` of compliant joints, by fixed-point iteration from zero.

    ``torque_of(dtheta)`` gives the ``(..., n)`` joint torques (N*m) the loads exert at the
    deflected angles; ``compliance`` is ``C = K_theta^-1`` (``(n, n)``, rad/(N*m)), or the
    joint laws that give the deflections from the torques, or a function of the torques that
    gives them (a deflection counted from another state than zero torque). Runs ``iterations``
    steps, or with ``tolerance`` (rad) stops earlier once no angle changes by more than it. The
    map contracts by about ``|C d tau/d theta|`` (``C`` the laws' largest slope), small for a
    stiff arm. ``branch`` ``(..., n)`` is each joint's hysteresis branch for the laws (None:
    their mean curves; :mod:`fsw_ident.model.hysteresis`).
    """
    if isinstance(compliance, JointModels):
        def deflection_of(torque):
            return compliance.deflection(torque, branch)
    elif callable(compliance):
        deflection_of = compliance
    else:
        def deflection_of(torque):
            return torque @ compliance.T
    deflection = np.zeros(shape)
    for _ in range(iterations):
        updated = deflection_of(torque_of(deflection))
        change = np.max(np.abs(updated - deflection), initial=0.0)
        deflection = updated
        if tolerance is not None and change <= tolerance:
            break
    return deflection


def link_deflection(robot: RobotModel, q: np.ndarray, load: np.ndarray,
                    compliance: np.ndarray | JointModels, wrench_frame: str,
                    gravity: tuple[np.ndarray, np.ndarray] | None = None,
                    iterations: int = 4, tolerance: float | None = None,
                    branch: np.ndarray | None = None) -> np.ndarray:
    """``(N, n)`` link minus motor angles at the equilibrium under the load wrench (N, 6, in the
    wrench frame) and gravity, given as ``(g(q), dg/dq(q))`` ((N, n), (N, n, n); left out when
    None), of joints of compliance ``(n, n)`` or laws (with their compensators' torques), on
    the laws' hysteresis branches ``branch`` ((N, n); None: their mean curves)."""
    compensated = isinstance(compliance, JointModels) and bool(compliance.compensators)

    def torque_of(deflection):
        torque = load_torque(robot, q + deflection, load, wrench_frame)
        if gravity is not None:
            torque = torque - gravity[0] - np.einsum("nij,nj->ni", gravity[1], deflection)
        if compensated:
            torque = torque + compliance.link_torque(q + deflection)
        return torque

    return equilibrium_deflection(torque_of, compliance, q.shape, iterations, tolerance, branch)


def load_torque(robot: RobotModel, theta: np.ndarray, load: np.ndarray,
                wrench_frame: str) -> np.ndarray:
    """``(N, n)`` joint torques ``J^T W`` of wrenches (N, 6) fixed in the wrench frame."""
    return np.einsum("nir,nr->ni", robot.wrench_torque_map(theta, wrench_frame), load)
