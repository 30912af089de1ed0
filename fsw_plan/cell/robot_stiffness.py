"""The stiffness the planner plans and welds with: a stiffness file for the cell's robot, in the
robot's joint order (by default the robot's nominal one, ``NAME.stiffness.json`` beside its
URDF), checked against the robot by the rule of every command that reads one
(:meth:`fsw_ident.model.JointStiffness.for_robot`: the joints, and the robot's name and the
SHA-256 of its file where the stiffness file records them)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from fsw_ident.errors import InputError
from fsw_ident.model import JointStiffness, nominal_stiffness_path, read_stiffness

if TYPE_CHECKING:                # annotations only: --help need not load Pinocchio
    from fsw_ident.model import RobotModel


def load_stiffness_for(robot: RobotModel, path: str | Path | None = None,
                       force_robot: bool = False) -> tuple[JointStiffness, Path]:
    """The stiffness file ``path`` (default: the robot's nominal one), in the robot's joint
    order, and its path; InputError when it is for another robot, unless ``force_robot``
    (:func:`robot_warnings` then says so, for the outputs)."""
    if path is None:
        path = nominal_stiffness_path(robot.source)
        if not path.is_file():
            raise InputError(f"robot {robot.source} ships no nominal stiffness ({path}); "
                             "give --stiffness FILE")
    path = Path(path)
    stiffness = read_stiffness(path).for_robot(robot, f"stiffness file {path}", force_robot)
    return stiffness, path


def robot_warnings(robot: RobotModel, stiffnesses: dict[Path, JointStiffness]) -> list[str]:
    """The warnings an output records of the stiffness files (path -> its stiffness) used for
    ``robot`` although they are for another (``--force-robot``): one per such file."""
    return [warning for path, stiffness in stiffnesses.items()
            for warning in stiffness.forced_robot_warnings(robot, f"stiffness file {path.name}")]


def deflection_model(stiffness: JointStiffness, where: str = "stiffness file"):
    """How the robot of ``stiffness`` deflects: its joint laws
    (:class:`fsw_ident.model.JointModels`) when the file's ``joint_models`` section has any
    beyond the linear spring, else its compliance ``K_theta^-1`` ``(n, n)`` rad/(N*m) (the
    paper's linear model, and a full ``k_theta``'s)."""
    models = stiffness.nonlinear_joint_models(where)
    return stiffness.compliance() if models is None else models
