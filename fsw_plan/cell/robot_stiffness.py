"""The stiffness the planner plans and welds with: a stiffness file for the cell's robot, in the
robot's joint order (by default the robot's nominal one, ``NAME.stiffness.json`` beside its
URDF)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from fsw_ident.errors import InputError
from fsw_ident.model import JointStiffness, nominal_stiffness_path, read_stiffness

if TYPE_CHECKING:                # annotations only: --help need not load Pinocchio
    from fsw_ident.model import RobotModel


def load_stiffness_for(robot: RobotModel, path: str | Path | None = None
                       ) -> tuple[JointStiffness, Path]:
    """The stiffness file ``path`` (default: the robot's nominal one), in the robot's joint
    order, and its path."""
    if path is None:
        path = nominal_stiffness_path(robot.source)
        if not path.is_file():
            raise InputError(f"robot {robot.source} ships no nominal stiffness ({path}); "
                             "give --stiffness FILE")
    path = Path(path)
    stiffness = read_stiffness(path)
    order = robot.joint_order(stiffness.joint_names, f"stiffness file {path}")
    return stiffness.reordered(order), path
