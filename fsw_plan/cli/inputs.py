"""What several ``fsw-plan`` commands read alike: the program's name in their messages, and a
stiffness file for the robot of the cell (by default the robot's nominal one)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from fsw_ident.errors import InputError
from fsw_ident.model import JointStiffness, nominal_stiffness_path, read_stiffness

if TYPE_CHECKING:                # annotations only: --help need not load Pinocchio
    from fsw_ident.model import RobotModel

PROGRAM = "fsw-plan"


def load_stiffness_for(robot: RobotModel, path: Path | None) -> tuple[JointStiffness, Path]:
    """The stiffness file ``path`` (default: the robot's nominal one), in the robot's joint order."""
    if path is None:
        path = nominal_stiffness_path(robot.source)
        if not path.is_file():
            raise InputError(f"robot {robot.source} ships no nominal stiffness ({path}); "
                             "give --stiffness FILE")
    stiffness = read_stiffness(path)
    order = robot.joint_order(stiffness.joint_names, f"stiffness file {path}")
    return stiffness.reordered(order), path
