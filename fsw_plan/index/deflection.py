"""Tool deflection under the FSW process forces, in the seam frame, and its compensation.

The seam frame at a point is (travel t, lateral l = n x t, normal n). The workpiece pushes on the
tool with the forging force along +n, the traverse resistance along -t (``forward_to_normal``
times the forging force) and the lateral force along +l. The arm is the compliant part: its
tool point moves by ``dp = (J C J^T)[:3, :3] F`` (links and positioner rigid, first order, no
change of the Jacobian under the load). All arrays are batched over leading axes; SI units.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                # an annotation only: fsw-plan --help need not load Pinocchio
    from fsw_plan.cell.cell_file import Process

#: The seam axes, in the order of :func:`seam_axes`'s rows.
AXES = ("travel", "lateral", "normal")


def seam_axes(normals: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` whose rows are the travel, lateral and normal unit vectors."""
    return np.stack([tangents, np.cross(normals, tangents), normals], -2)


def process_force(normals: np.ndarray, tangents: np.ndarray, process: Process) -> np.ndarray:
    """``(..., 3)`` force (N) of the workpiece on the tool, in the axes of the given vectors."""
    in_seam_axes = np.array([-process.forward_to_normal * process.forging_force,
                             process.lateral_force, process.forging_force])
    return in_seam_axes @ seam_axes(normals, tangents)


def tool_deflection(compliance: np.ndarray, force: np.ndarray) -> np.ndarray:
    """``(..., 3)`` displacement (m) of the tool point under a force alone at it.

    ``compliance`` is the ``(..., 6, 6)`` Cartesian compliance ``J C J^T`` at the tool point.
    """
    return (compliance[..., :3, :3] @ force[..., None])[..., 0]


def in_seam_axes(vectors: np.ndarray, normals: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """``(..., 3)`` components (travel, lateral, normal) of vectors given in the normals' axes."""
    return (seam_axes(normals, tangents) @ vectors[..., None])[..., 0]
