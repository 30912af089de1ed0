"""A closed-form branch's wrist twin, and the Jacobian and gravity torques of both from one pass of
the forward kinematics.

The closed form (:mod:`.opw`) gives its branches in pairs: a branch and its wrist-flipped twin,
joint 5 negated and joints 4 and 6 turned by pi, the same tool pose. In the twin the body of
joint 4 is the branch's turned by pi about joint 4's axis, the body of joint 5 the branch's turned
by pi about joint 6's axis (the flange's pose is the same), the body of joint 6 the branch's; so
joint 5's axis is turned about joint 4's (the Jacobian's column of joint 5 is negated: the axes of
a spherical wrist meet at right angles) and the others stay. A planner that needs both twins'
gravity torques (joint laws that depend on the torque a joint carries) takes them from the
branch's frames without a second forward kinematics. SI units; joints 4 to 6 are indices 3 to 5.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                # an annotation only: fsw-plan --help need not load Pinocchio
    from fsw_ident.model import RobotModel


def half_turn(axis: np.ndarray, point: np.ndarray, position: np.ndarray) -> np.ndarray:
    """``(..., 3)`` ``position`` turned by pi about the line through ``point`` along the unit
    ``axis`` (m, ``(..., 3)`` each)."""
    offset = position - point
    return point + 2.0 * np.sum(offset * axis, axis=-1, keepdims=True) * axis - offset


def twin_bodies(axes: np.ndarray, points: np.ndarray,
                centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The twin's joint axes, points on them and bodies' centres of mass (``(..., 6, 3)`` each,
    world, m) from the branch's (see the module docstring)."""
    axes, points, centres = axes.copy(), points.copy(), centres.copy()
    wrist, flange = (axes[..., 3, :], points[..., 3, :]), (axes[..., 5, :], points[..., 5, :])
    centres[..., 3, :] = half_turn(*wrist, centres[..., 3, :])
    centres[..., 4, :] = half_turn(*flange, centres[..., 4, :])
    points[..., 4, :] = half_turn(*wrist, points[..., 4, :])
    axes[..., 4, :] = half_turn(wrist[0], np.zeros_like(wrist[0]), axes[..., 4, :])
    return axes, points, centres


def twins_statics(robot: RobotModel, frame: str, q: np.ndarray, rows: np.ndarray,
                  twin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobian ``(k, 6, 6)`` of ``frame`` and the gravity torques ``(k, 6)`` N*m of ``k``
    branches given by closed-form branches ``q (u, 6)`` rad: branch ``i`` is row ``rows[i]`` of
    ``q``, or its wrist twin where ``twin[i]``."""
    from fsw_ident.model import (body_centres, gravity_of_bodies, jacobian_of_frames,
                                 joint_frames, world_axes)
    at = robot.frame(frame)
    frames = joint_frames(robot.chain, q)
    jacobian = jacobian_of_frames(robot.chain, frames, q, at.parent, at.translation)
    # every joint carries a frame of the last body: the Jacobian's angular rows are the axes
    axes = (np.swapaxes(jacobian[:, 3:], -1, -2) if at.parent == robot.n_joints - 1
            else world_axes(robot.chain, frames))
    bodies = (axes, frames[1], body_centres(robot, frames))
    jacobian = jacobian[rows]
    jacobian[twin, :, 4] *= -1.0
    gravity = gravity_of_bodies(robot, *bodies)[rows]
    gravity[twin] = gravity_of_bodies(robot, *twin_bodies(*(part[rows[twin]] for part in bodies)))
    return jacobian, gravity
