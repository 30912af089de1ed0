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
are taken from the joints' tangent stiffness at the loaded state, ``1 / f'(e_L) + s_c``
(:func:`loaded_compliance`): the law's slope at its spring's torque ``e_L``, on the branch of
the change (``tau_L`` itself without friction).

``joints`` is either a compliance ``C = K_theta^-1`` ``(n, n)`` rad/(N*m) (linear springs) or
the laws (:class:`fsw_ident.model.JointModels`). Arrays are batched over leading axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                # annotations only: fsw-plan --help need not load Pinocchio
    from fsw_ident.model import JointLaw, JointModels

#: Joint angle change (rad) at which the compensator's share of the load is taken as found.
SHARE_TOLERANCE = 1e-15
#: Newton steps of it at most (each squares the relative error, about ``s_c f'`` = 1e-2 at first).
SHARE_ITERATIONS = 8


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
    start = taught + load
    turn = joints.deflection_change(taught, start)
    if not joints.compensators:
        return turn, start
    share = np.zeros(np.shape(load))
    for joint, compensator in joints.compensators.items():
        share[..., joint] = compensator.stiffness(np.asarray(theta)[..., joint])
        turn[..., joint] = _shared_turn(joints.laws[joint], taught[..., joint],
                                        start[..., joint], share[..., joint], turn[..., joint])
    return turn, start - share * turn


def _shared_turn(law: JointLaw, taught: np.ndarray, start: np.ndarray, share: np.ndarray,
                 turn: np.ndarray) -> np.ndarray:
    """One joint's turn ``d`` (rad) with a compensator of stiffness ``share`` (N*m/rad) beside
    its gearbox (law ``f``, ``law``), from the gearbox torque ``taught`` under the torque
    ``start`` (N*m) less the compensator's share: the root of
    ``d - [f(e(start - share d)) - f(taught)]`` (``e`` the gearbox spring's torque after the
    change, :meth:`fsw_ident.model.JointModels.elastic_torque`) by Newton's method with the law's
    compliance (the friction's sticking zone of slope 0), from ``turn``, the turn without the
    share. The map ``d -> f(..)`` the fixed point would follow contracts by ``share f'`` (about
    1e-2), so Newton's steps reach the tolerance in two or three steps where it takes seven."""
    friction = law.friction_torque
    taught_deflection = law.deflection(taught)
    for _ in range(SHARE_ITERATIONS):
        torque = start - share * turn
        elastic = np.clip(taught, torque - friction, torque + friction)
        residual = turn - (law.deflection(elastic) - taught_deflection)
        moving = np.abs(torque - taught) >= friction
        step = residual / (1.0 + share * np.where(moving, law.compliance(elastic), 0.0))
        turn = turn - step
        if np.max(np.abs(step), initial=0.0) <= SHARE_TOLERANCE:
            break
    return turn


def loaded_stiffness(joints: JointModels, taught: np.ndarray, loaded: np.ndarray,
                     theta: np.ndarray) -> np.ndarray:
    """``(..., n)`` each joint's tangent stiffness (N*m/rad) loaded from the gearbox torques
    ``taught`` to ``loaded`` (N*m) at the link-side angles ``theta`` (rad): the law's slope at
    its spring's torque after the change (the hysteresis branch of the change, the friction's
    share taken off) and the compensator's stiffness in parallel."""
    return joints.tangent_stiffness(joints.elastic_torque(taught, loaded), theta)


def loaded_compliance(joints: np.ndarray | JointModels, taught: np.ndarray, loaded: np.ndarray,
                      theta: np.ndarray) -> np.ndarray:
    """``(..., n, n)`` the joints' tangent compliance (rad/(N*m)) loaded from the gearbox
    torques ``taught`` to ``loaded`` (N*m) at the link-side angles ``theta`` (rad)
    (:func:`loaded_stiffness`); a compliance matrix as it is."""
    if not is_laws(joints):
        return joints
    stiffness = loaded_stiffness(joints, taught, loaded, theta)
    return np.eye(stiffness.shape[-1]) / stiffness[..., None, :]
