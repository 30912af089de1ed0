"""How the process force lies to each joint's axis: what turns a joint, and what a seam lacks
when it does not.

A wrench ``(F, M)`` (world axes, the moment about the point ``p`` where it is given) acts along
its central axis, the line ``p + F x M / |F|^2 + t F`` (the screw axis; the part of ``M`` along
``F`` is a pure moment about it). A revolute joint's axis passes through ``o`` along the unit
``z``. The torque about the joint of the force on that line is ``|F| d sin(alpha)`` (signed),
with ``d`` the distance between the two lines (along their common perpendicular) and ``alpha``
the angle between them: a force on a line that meets the axis (``d = 0``) or runs parallel to it
(``alpha = 0``) does not turn the joint, however large. A seam that turns a joint its welds do
not see has a force passing further from the axis, or more across it.

The Jacobian of the frame at ``p`` (world-aligned, linear part first) gives each axis: its
angular column is ``z``, its linear column ``v = z x (p - o)``, so ``v x z`` is the part of
``p - o`` across the axis.
"""

from __future__ import annotations

import numpy as np


def force_lines(jacobian: np.ndarray, rotation: np.ndarray, wrench: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per sample and joint, the distance ``d (K, n)`` m between the wrench's central axis and
    the joint's axis, and the angle ``alpha (K, n)`` rad (0 .. pi/2) between them.

    ``jacobian (K, 6, n)`` of the frame the wrench is given in, at its origin (world-aligned,
    linear part first); ``rotation (K, 3, 3)`` that frame's axes in the world; ``wrench (K, 6)``
    force (N) and moment (N*m) in the frame's axes about its origin. A sample without force
    gives NaN."""
    force = np.einsum("kij,kj->ki", rotation, wrench[:, :3])
    moment = np.einsum("kij,kj->ki", rotation, wrench[:, 3:])
    square = np.einsum("ki,ki->k", force, force)
    with np.errstate(invalid="ignore", divide="ignore"):
        to_line = np.cross(force, moment) / square[:, None]         # p to the central axis
        direction = force / np.sqrt(square)[:, None]
    linear, axis = jacobian[:, :3, :], jacobian[:, 3:, :]
    across = np.cross(np.swapaxes(linear, 1, 2), np.swapaxes(axis, 1, 2))   # (K, n, 3): p - o
    normal = np.cross(direction[:, None, :], np.swapaxes(axis, 1, 2))       # (K, n, 3)
    sine = np.linalg.norm(normal, axis=2)
    offset = across + to_line[:, None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        crossing = np.abs(np.einsum("kni,kni->kn", offset, normal)) / sine
        # parallel lines: the distance is the offset's part across the axis
        along = np.einsum("kni,kni->kn", offset, np.swapaxes(axis, 1, 2))
        parallel = np.sqrt(np.maximum(np.einsum("kni,kni->kn", offset, offset) - along ** 2,
                                      0.0))
    distance = np.where(sine > 1e-9, crossing, parallel)
    return distance, np.arcsin(np.clip(sine, 0.0, 1.0))
