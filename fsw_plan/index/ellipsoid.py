"""The stiffness ellipsoid of K_fd and its section by the weld surface's tangent plane.

The ellipsoid is ``x^T (K_fd^T K_fd)^-1 x = 1`` (stiffness in N/m along each direction). Its
semi-axes are the singular values of K_fd; their directions are the eigenvectors of
``K_fd^T K_fd``. With ``M = (K_fd^T K_fd)^-1`` and ``n`` the unit normal of the weld surface:

* ``lambda_t1 >= lambda_t2``: semi-axes of the ellipse cut from the ellipsoid by the plane through
  its centre normal to ``n``: ``1/sqrt(eig(P^T M P))`` with ``P`` an orthonormal basis of the plane;
* ``lambda_t3``: the radius of the ellipsoid along ``n``: ``1/sqrt(n^T M n)``.

All are in N/m (SI); functions take ``(..., 3, 3)`` K_fd and ``(..., 3)`` normals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_plan.index.small_linalg import symmetric_2x2_eigen


@dataclass(frozen=True)
class TangentSection:
    """Section of the stiffness ellipsoid by the tangent plane (lambdas in N/m).

    ``direction_t1`` and ``direction_t2`` are unit vectors in the plane along the section ellipse's
    axes (their signs are arbitrary).
    """

    lambda_t1: np.ndarray
    lambda_t2: np.ndarray
    lambda_t3: np.ndarray
    direction_t1: np.ndarray
    direction_t2: np.ndarray


def ellipsoid_axes(k_fd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes ``(..., 3)`` (N/m, descending) and their unit directions ``(..., 3, 3)`` (columns)."""
    _, singular_values, right = np.linalg.svd(k_fd)
    return singular_values, np.swapaxes(right, -1, -2)


def unit_normal(normal: np.ndarray) -> np.ndarray:
    """``normal`` scaled to unit length; a zero or non-finite normal raises ValueError."""
    normal = np.asarray(normal, dtype=float)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    if not np.all(np.isfinite(length)) or np.any(length == 0.0):
        raise ValueError("the surface normal must be a finite non-zero vector")
    return normal / length


def tangent_plane_basis(normal: np.ndarray) -> np.ndarray:
    """``(..., 3, 2)`` orthonormal basis of the plane normal to the unit vectors ``normal``."""
    helper = np.eye(3)[np.argmin(np.abs(normal), axis=-1)]
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first, axis=-1, keepdims=True)
    return np.stack([first, np.cross(normal, first)], axis=-1)


def radius_of_compliance(c_fd: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Radius (N/m) of the stiffness ellipsoid along the unit vectors ``direction (..., 3)``,
    from the compliance ``c_fd = K_fd^-1``: ``1/sqrt(u^T M u) = 1/|c_fd^T u|``."""
    mapped = np.swapaxes(c_fd, -1, -2) @ direction[..., None]
    return 1.0 / np.linalg.norm(mapped, axis=(-2, -1))


def tangent_section(k_fd: np.ndarray, normal: np.ndarray) -> TangentSection:
    """Section of the stiffness ellipsoid of ``k_fd`` (N/m) by the plane normal to ``normal``."""
    return tangent_section_of_compliance(np.linalg.inv(k_fd), normal)


def tangent_section_of_compliance(c_fd: np.ndarray, normal: np.ndarray) -> TangentSection:
    """The same section from the compliance ``c_fd = K_fd^-1`` (m/N), without inverting it:
    near singular poses K_fd is ill-conditioned and the lambdas would not survive a round trip.
    """
    normal = unit_normal(normal)
    # M = A A^T with A = K_fd^-1, so n^T M n = |A^T n|^2 and P^T M P = (A^T P)^T (A^T P).
    compliance_t = np.swapaxes(c_fd, -1, -2)
    basis = tangent_plane_basis(normal)
    mapped = compliance_t @ basis
    smaller, larger, angle = symmetric_2x2_eigen(np.swapaxes(mapped, -1, -2) @ mapped)
    cos, sin = np.cos(angle), np.sin(angle)
    direction_t1 = basis @ np.stack([-sin, cos], axis=-1)[..., None]
    direction_t2 = basis @ np.stack([cos, sin], axis=-1)[..., None]
    return TangentSection(
        lambda_t1=1.0 / np.sqrt(smaller),
        lambda_t2=1.0 / np.sqrt(larger),
        lambda_t3=radius_of_compliance(c_fd, normal),
        direction_t1=direction_t1[..., 0],
        direction_t2=direction_t2[..., 0])
