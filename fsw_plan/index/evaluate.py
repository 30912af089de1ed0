"""The whole stiffness chain at many poses: Jacobian -> K_fd -> tangent section -> V_f."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_plan.index.cartesian import (cartesian_compliance, complementary_stiffness,
                                      force_displacement_compliance)
from fsw_plan.index.ellipsoid import (TangentSection, radius_of_compliance,
                                      tangent_section_of_compliance)
from fsw_plan.index.stiffness_index import (ALONG_TRAVEL_VARIANTS, FORWARD_TO_NORMAL_RATIO,
                                            stiffness_index)


@dataclass(frozen=True)
class PoseStiffness:
    """Stiffness of the tool point at a batch of poses.

    ``k_fd`` is ``(..., 3, 3)`` in N/m, the section's lambdas are in N/m, ``vf`` is in N/mm.
    """

    k_fd: np.ndarray
    section: TangentSection
    vf: np.ndarray


def pose_stiffness(jacobian: np.ndarray, joint_stiffness: np.ndarray, normal: np.ndarray,
                   reading: str = "block", variant: str = "paper",
                   ratio: float = FORWARD_TO_NORMAL_RATIO, hessian: np.ndarray | None = None,
                   wrench: np.ndarray | None = None,
                   travel: np.ndarray | None = None) -> PoseStiffness:
    """Evaluate the chain for ``(..., 6, 6)`` Jacobians and ``(..., 3)`` unit surface normals.

    Args:
        joint_stiffness: ``(n, n)`` K_theta (N*m/rad).
        reading: K_fd reading, see :data:`fsw_plan.index.cartesian.KFD_READINGS`.
        variant: V_f form, see :data:`fsw_plan.index.stiffness_index.VF_VARIANTS`.
        hessian, wrench: both or neither; with them the complementary stiffness of the wrench
            (:func:`fsw_plan.index.cartesian.complementary_stiffness`) is subtracted from K_theta.
        travel: ``(..., 3)`` travel directions in the tangent plane; needed by the ``travel``
            variant of V_f only.
    """
    if (hessian is None) != (wrench is None):
        raise ValueError("give both hessian and wrench for the complementary stiffness, or neither")
    if wrench is None:
        joint_compliance = np.linalg.inv(joint_stiffness)
    else:
        joint_compliance = np.linalg.inv(joint_stiffness
                                         - complementary_stiffness(hessian, wrench))
    return stiffness_of_compliance(cartesian_compliance(jacobian, joint_compliance), normal,
                                   reading, variant, ratio, travel)


def stiffness_of_compliance(compliance: np.ndarray, normal: np.ndarray, reading: str = "block",
                            variant: str = "paper", ratio: float = FORWARD_TO_NORMAL_RATIO,
                            travel: np.ndarray | None = None) -> PoseStiffness:
    """The chain from a ``(..., 6, 6)`` Cartesian compliance ``J C J^T`` (see :func:`pose_stiffness`)."""
    c_fd = force_displacement_compliance(compliance, reading)
    k_fd = np.linalg.inv(c_fd)
    section = tangent_section_of_compliance(c_fd, normal)
    lambda_t1 = section.lambda_t1
    if variant in ALONG_TRAVEL_VARIANTS:
        if travel is None:
            raise ValueError(f"the {variant!r} variant of V_f needs the travel direction")
        travel = np.asarray(travel, dtype=float)
        lambda_t1 = radius_of_compliance(c_fd, travel / np.linalg.norm(travel, axis=-1,
                                                                        keepdims=True))
    vf = stiffness_index(lambda_t1, section.lambda_t3, variant, ratio)
    return PoseStiffness(k_fd, section, vf)
