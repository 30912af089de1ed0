"""Cartesian stiffness and compliance at a point of the tool from the joint stiffness.

Conventions: Jacobians are ``(..., 6, n)`` with world-aligned axes at the point, linear part first
(:mod:`fsw_ident.model.kinematics`), so a Cartesian stiffness maps ``[dx (m); drot (rad)]`` to
``[F (N); M (N*m)]`` in those axes. Joint stiffness is in N*m/rad, joint compliance in rad/(N*m),
both ``(n, n)`` or batched ``(..., n, n)``.

The force-displacement block K_fd has two readings (docs/paper-readings.md, ``K_fd``):

* ``block``: ``K[:3, :3]``, the paper's words. The stiffness against a translation when the tool's
  rotation is held; it does not change when the point moves along the tool.
* ``compliance``: ``inv((J C J^T)[:3, :3])``, the stiffness against a force alone at the point,
  which is what an FSW tool sees; it depends on the tool length.
"""

from __future__ import annotations

import numpy as np

#: Readings of the force-displacement block, see the module docstring.
KFD_READINGS = ("block", "compliance")


def cartesian_compliance(jacobian: np.ndarray, joint_compliance: np.ndarray) -> np.ndarray:
    """``(..., 6, 6)`` Cartesian compliance ``J C J^T`` (m/N, rad/(N*m), mixed blocks)."""
    return jacobian @ joint_compliance @ np.swapaxes(jacobian, -1, -2)


def cartesian_stiffness(jacobian: np.ndarray, joint_stiffness: np.ndarray) -> np.ndarray:
    """``(..., 6, 6)`` Cartesian stiffness ``J^-T K_theta J^-1`` of a square Jacobian."""
    jacobian_inverse = np.linalg.inv(jacobian)
    return np.swapaxes(jacobian_inverse, -1, -2) @ joint_stiffness @ jacobian_inverse


def force_displacement_compliance(compliance: np.ndarray, reading: str = "block") -> np.ndarray:
    """``(..., 3, 3)`` inverse of K_fd (m/N) from a ``(..., 6, 6)`` Cartesian compliance.

    ``block``: ``(S^-1)[:3, :3]`` is the inverse of the Schur complement
    ``S_vv - S_vw S_ww^-1 S_wv``, so only 3 x 3 inverses are needed. ``compliance``: ``S_vv``.
    The result is symmetrised: even with the complementary stiffness of a wrench with moments
    (an asymmetric K_C), the asymmetric part of K sits in its rotation block only, so the
    translational block is symmetric in exact arithmetic.
    """
    translational = compliance[..., :3, :3]
    if reading == "compliance":
        return translational
    if reading != "block":
        raise ValueError(f"unknown K_fd reading '{reading}' (choose from {', '.join(KFD_READINGS)})")
    coupling = compliance[..., :3, 3:]
    schur = translational - coupling @ np.linalg.solve(compliance[..., 3:, 3:],
                                                        np.swapaxes(coupling, -1, -2))
    return 0.5 * (schur + np.swapaxes(schur, -1, -2))


def force_displacement_stiffness(jacobian: np.ndarray, joint_compliance: np.ndarray,
                                 reading: str = "block") -> np.ndarray:
    """``(..., 3, 3)`` force-displacement stiffness K_fd (N/m) in the chosen reading."""
    compliance = cartesian_compliance(jacobian, joint_compliance)
    return np.linalg.inv(force_displacement_compliance(compliance, reading))


def complementary_stiffness(hessian: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """``(..., n, n)`` complementary (CCT) joint stiffness ``K_C = [dJ^T/dq_i W]`` (N*m/rad).

    Args:
        hessian: ``(..., n, 6, n)`` with ``hessian[..., i, :, j] = dJ[:, j]/dq_i``
            (:func:`fsw_ident.model.kinematics.kinematic_hessian`).
        wrench: ``(..., 6)`` external wrench acting on the tool at the point, ``[F (N); M (N*m)]``
            in world axes, so that the joints carry ``tau = J^T W``.

    Under that load the conservative congruence transformation (Chen & Kao 2000) gives
    ``K = J^-T (K_theta - K_C) J^-1``: pass ``K_theta - K_C`` where a joint stiffness is asked for.
    Column ``i`` of ``K_C`` is ``d(J^T W)/dq_i`` at constant ``W``.
    """
    return np.einsum("...irk,...r->...ki", hessian, wrench)
