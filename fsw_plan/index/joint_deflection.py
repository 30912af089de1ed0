"""The joints' deflection under the process force counted from the taught state, by their laws.

A pose is taught (programmed) under the arm's weight alone: at the link-side angles ``theta``
(rad) the gearbox of each joint carries ``tau_t = -g(theta) + tau_c(theta)`` (N*m, gravity's
torque ``g`` and a compensator's link-side torque ``tau_c``). The process force adds the joint
torques ``w = J^T [F; 0]``. With the Jacobian held (first order in the geometry, as the linear
prediction ``J C J^T F``), the loaded gearboxes carry ``tau_L = tau_t + w - s_c dtheta`` (a
compensator's stiffness ``s_c = -d tau_c / d theta`` in parallel takes a share of the load) and
the joints turn by

    dtheta = f(tau_L) - f(tau_t)

from the taught state: each joint's law ``f`` between the two torques, so a soft zone counts
where the load takes a joint's torque through zero. Linear springs give ``dtheta = C w``
whatever ``tau_t``. The paper's linear quantities (the Cartesian stiffness, its ellipsoid, V_f)
are taken from the joints' tangent stiffness at the loaded state, ``1 / f'(tau_L) + s_c``
(:func:`loaded_compliance`).

``joints`` is either a compliance ``C = K_theta^-1`` ``(n, n)`` rad/(N*m) (linear springs) or
the laws (:class:`fsw_ident.model.JointModels`). Arrays are batched over leading axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                # an annotation only: fsw-plan --help need not load Pinocchio
    from fsw_ident.model import JointModels

#: Joint angle change (rad) at which the compensator's share of the load is taken as found.
SHARE_TOLERANCE = 1e-15
#: Iterations of it at most (each shrinks the change by ``s_c f'``, about 1e-2).
SHARE_ITERATIONS = 30


def is_laws(joints) -> bool:
    """Whether ``joints`` are joint laws rather than a compliance matrix."""
    return not isinstance(joints, np.ndarray)


def deflection_change(joints: np.ndarray | JointModels, torque_from: np.ndarray,
                      torque_to: np.ndarray) -> np.ndarray:
    """``(..., n)`` the joints' turn (rad) when their gearbox torques go from ``torque_from`` to
    ``torque_to`` (N*m, ``(..., n)`` each)."""
    if is_laws(joints):
        return joints.deflection_change(torque_from, torque_to)
    return (torque_to - torque_from) @ joints.T


def taught_torque(gravity: np.ndarray, joints: np.ndarray | JointModels,
                  theta: np.ndarray) -> np.ndarray:
    """``(..., n)`` the gearbox torques (N*m) of the arm held at ``theta`` (rad) under its weight
    alone: ``-g(theta)`` (``gravity``, N*m) and the compensators' torques."""
    torque = -np.asarray(gravity, dtype=float)
    return torque + joints.link_torque(theta) if is_laws(joints) else torque


def joint_deflection(joints: np.ndarray | JointModels, taught: np.ndarray, load: np.ndarray,
                     theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dtheta (..., n)`` rad from the taught state (gearbox torques ``taught``, N*m, at
    ``theta`` rad) under the joint torques ``load`` (N*m) of the process force, the Jacobian
    held, and the loaded gearbox torques ``(..., n)`` N*m (see the module docstring)."""
    if not is_laws(joints):
        return load @ joints.T, taught + load
    from fsw_ident.model import equilibrium_deflection
    share = np.zeros(np.shape(load))
    for joint, compensator in joints.compensators.items():
        share[..., joint] = compensator.stiffness(np.asarray(theta)[..., joint])
    start = taught + load

    def torque_of(deflection):
        return start - share * deflection

    deflection = equilibrium_deflection(
        torque_of, lambda torque: joints.deflection_change(taught, torque), np.shape(load),
        SHARE_ITERATIONS if joints.compensators else 1, SHARE_TOLERANCE)
    return deflection, torque_of(deflection)


def loaded_compliance(joints: np.ndarray | JointModels, loaded: np.ndarray,
                      theta: np.ndarray) -> np.ndarray:
    """``(..., n, n)`` the joints' tangent compliance (rad/(N*m)) at the loaded gearbox torques
    ``loaded`` (N*m) and link-side angles ``theta`` (rad); a compliance matrix as it is."""
    if not is_laws(joints):
        return joints
    stiffness = joints.tangent_stiffness(loaded, theta)
    return np.eye(stiffness.shape[-1]) / stiffness[..., None, :]
