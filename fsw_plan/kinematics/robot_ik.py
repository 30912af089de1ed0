"""Inverse kinematics of a robot model's tool frame, batched, inside the joint limits.

Two solvers behind one interface (:class:`RobotIk`):

- closed form (:mod:`fsw_plan.kinematics.opw`) for ortho-parallel arms with a spherical wrist: all
  eight branches. When it is built, the tool frame's constant offset from the OPW flange is taken
  from the model, and the formulas are checked against the model's own forward kinematics at random
  configurations; parameters that do not describe the model are refused.
- numerical (damped least squares from a fixed set of starting configurations) for any other
  6-joint arm: slower, and it may miss branches that none of its starts leads to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.model import RobotModel, rows_times
from fsw_plan.kinematics.opw import OpwParameters, opw_forward, opw_inverse

#: Largest disagreement (m, and rad of rotation) tolerated between the OPW formulas and the model.
MODEL_CHECK_TOLERANCE = 1e-6
#: Starting configurations of the numerical solver.
NUMERICAL_STARTS = 16


@dataclass(frozen=True, eq=False)
class RobotIk:
    """Tool-frame inverse kinematics of ``robot`` (angles in rad, lengths in m, robot base frame).

    ``opw`` is None for the numerical solver. ``tool_rotation``/``tool_translation`` are the
    tool frame in the OPW flange frame.
    """

    robot: RobotModel
    frame: str
    opw: OpwParameters | None
    tool_rotation: np.ndarray
    tool_translation: np.ndarray

    @property
    def closed_form(self) -> bool:
        return self.opw is not None

    def solve(self, rotation: np.ndarray, position: np.ndarray, lower: np.ndarray | None = None,
              upper: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Joint solutions ``(..., S, 6)`` for tool poses ``(..., 3, 3)``, ``(..., 3)``.

        Returns the angles and a mask ``(..., S)`` of the solutions that reach the pose inside
        every joint limit, or inside ``lower .. upper`` (rad) when given (each angle is moved by a
        whole turn when that brings it inside).
        """
        if self.closed_form:
            flange_rotation = rows_times(rotation, self.tool_rotation.T)
            flange_position = position - rows_times(flange_rotation, self.tool_translation)
            q, valid = opw_inverse(self.opw, flange_rotation, flange_position)
        else:
            q, valid = self._numerical(rotation, position)
        lower = self.robot.lower_limits if lower is None else lower
        upper = self.robot.upper_limits if upper is None else upper
        return inside_limits(q, valid, lower, upper)

    def _numerical(self, rotation, position):
        batch = position.shape[:-1]
        starts = _starting_configurations(self.robot)
        q = np.broadcast_to(starts, batch + starts.shape).copy()
        target_r = rotation[..., None, :, :]
        target_p = position[..., None, :]
        for _ in range(60):
            current_r, current_p = self.robot.frame_pose(q, self.frame)
            error = np.concatenate([target_p - current_p,
                                    rotation_error(current_r, target_r)], -1)
            jac = self.robot.jacobian(q, self.frame)
            damping = 1e-6 * np.eye(6)
            step = np.linalg.solve(jac @ np.swapaxes(jac, -1, -2) + damping, error[..., None])
            q = q + (np.swapaxes(jac, -1, -2) @ step)[..., 0]
        current_r, current_p = self.robot.frame_pose(q, self.frame)
        residual = (np.linalg.norm(target_p - current_p, axis=-1)
                    + np.linalg.norm(rotation_error(current_r, target_r), axis=-1))
        q = np.angle(np.exp(1j * q))
        return q, residual < 1e-9


def _starting_configurations(robot: RobotModel) -> np.ndarray:
    """Fixed, spread starting configurations inside the limits (a Halton-like lattice)."""
    fractions = (np.arange(NUMERICAL_STARTS)[:, None] * np.array(
        [0.618034, 0.754878, 0.569840, 0.438, 0.3247, 0.8541]) + 0.5) % 1.0
    return robot.lower_limits + fractions * (robot.upper_limits - robot.lower_limits)


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector (rad, base axes) from ``current`` to ``target``."""
    delta = target @ np.swapaxes(current, -1, -2)
    return 0.5 * np.stack([delta[..., 2, 1] - delta[..., 1, 2], delta[..., 0, 2] - delta[..., 2, 0],
                           delta[..., 1, 0] - delta[..., 0, 1]], -1)


def inside_limits(q: np.ndarray, valid: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``q`` with each angle moved by a whole turn where that brings it inside ``lower..upper``.

    Returns the moved angles and ``valid`` and-ed with "every joint inside its limits".
    """
    q = np.where(valid[..., None], q, 0.0)
    turn = 2 * np.pi
    q = q + turn * (np.maximum(np.ceil((lower - q) / turn), 0.0)
                    - np.maximum(np.ceil((q - upper) / turn), 0.0))
    inside = np.all((q >= lower) & (q <= upper), axis=-1)
    return q, valid & inside


def build_ik(robot: RobotModel, frame: str, opw: OpwParameters | None, where: str,
             seed: int = 0) -> RobotIk:
    """The IK of ``robot``'s ``frame``; with ``opw`` checked against the model (InputError)."""
    if robot.n_joints != 6:
        raise InputError(f"{where}: robot {robot.source} has {robot.n_joints} joints; the "
                         "planner needs a 6-joint arm")
    if opw is None:
        return RobotIk(robot, frame, None, np.eye(3), np.zeros(3))
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower_limits, robot.upper_limits, (32, 6))
    flange_r, flange_p = opw_forward(opw, q)
    model_r, model_p = robot.frame_pose(q, frame)
    tool_r = flange_r[0].T @ model_r[0]
    tool_p = flange_r[0].T @ (model_p[0] - flange_p[0])
    predicted_p = flange_p + flange_r @ tool_p
    position_error = np.linalg.norm(predicted_p - model_p, axis=-1)
    attitude_error = np.linalg.norm(rotation_error(flange_r @ tool_r, model_r), axis=-1)
    worst = int(np.argmax(position_error + attitude_error))
    if not (position_error[worst] <= MODEL_CHECK_TOLERANCE
            and attitude_error[worst] <= MODEL_CHECK_TOLERANCE):
        raise InputError(
            f"{where}: the OPW parameters do not describe robot {robot.source}: at q = "
            f"{np.round(np.degrees(q[worst]), 1).tolist()} deg their {frame} is "
            f"{1e3 * position_error[worst]:.1f} mm and {np.degrees(attitude_error[worst]):.2f} deg "
            "from the model's")
    return RobotIk(robot, frame, opw, tool_r, tool_p)
