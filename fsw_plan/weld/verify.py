"""A plan welded on a simulated robot: the welds ``fsw-plan verify`` makes of a plan table.

The plan's joint commands (and the default poses' of the same folder) are run through the weld
of :mod:`fsw_plan.weld.simulation` with a given (true) stiffness, as they are and compensated
with a model stiffness (the true one unless another is given), in the plan's cell or in a true
cell whose positioner differs from it (the seam where that cell has it): four welds, ``default``,
``default compensated``, ``plan``, ``plan compensated``. For each, the tool tip's error against
the seam in seam axes over the whole weld, max and RMS; and, as a check of the planner's
first-order prediction, the exact equilibrium at the nominal forces against the plan's
``dev_*_mm`` columns. :mod:`fsw_plan.output.verification` writes what comes out of it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from fsw_ident.errors import InputError
from fsw_ident.model import JointStiffness
from fsw_plan.cell.cell_file import Cell
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.index.cartesian import cartesian_compliance
from fsw_plan.index.deflection import AXES, seam_axes, tool_deflection
from fsw_plan.index.joint_deflection import is_laws, joint_deflection
from fsw_plan.weld.simulation import (ForceProfile, WeldSchedule, compensated_command,
                                      loaded_joints, taught_state, weld_schedule)

#: The welds simulated, in order: (name, which poses, compensated).
CASES = (("default", "default", False), ("default compensated", "default", True),
         ("plan", "plan", False), ("plan compensated", "plan", True))
#: The welds ``verify --compare MODEL.json`` adds: the same poses compensated with that model.
COMPARED_CASES = (("default compared", "default"), ("plan compared", "plan"))
#: How far (m) the plan's joints may put the tool from its seam point in the given cell.
PLAN_CELL_TOLERANCE = 1e-5


@dataclass(frozen=True)
class PlanPoses:
    """One set of poses along the seam points it reaches: ``rows`` into the plan table,
    positioner ``(N, 2)`` and robot ``(N, 6)`` angles (rad), and in the robot's base frame the
    seam points ``(N, 3)`` m, seam axes ``(N, 3, 3)`` (rows travel, lateral, normal) and the
    table's pose (``(N, 3, 3)``, ``(N, 3)``)."""

    rows: np.ndarray
    positioner: np.ndarray
    q: np.ndarray
    point: np.ndarray
    axes: np.ndarray
    table_rotation: np.ndarray
    table_translation: np.ndarray


@dataclass(frozen=True)
class Weld:
    """One simulated weld: its samples, the commands, the tool tip in the table frame (m) and
    its error against the seam point in seam axes (m), per sample; compensation iterations."""

    name: str
    poses: PlanPoses
    schedule: WeldSchedule
    command: np.ndarray
    tool_table: np.ndarray
    error: np.ndarray
    iterations: int


def plan_poses(cell: Cell, table: pd.DataFrame, which: str, folder: Path) -> PlanPoses:
    """The planned (``which="plan"``) or default poses of a plan table in ``cell``; InputError
    when the joints do not put the tool on the seam there (a plan of another cell)."""
    prefix = "theta_" if which == "plan" else "default_theta_"
    q = np.radians(table[[f"{prefix}{j}_deg" for j in range(1, 7)]].to_numpy(float))
    rows = np.flatnonzero(np.all(np.isfinite(q), axis=1))
    if which == "plan" and len(rows) == 0:
        raise InputError(f"plan folder {folder}: plan.csv has no seam point with finite planned "
                         "joints: nothing to weld")
    q = q[rows]
    if which == "plan":
        positioner = np.radians(table[["theta_p1_deg", "theta_p2_deg"]].to_numpy(float))[rows]
    else:
        positioner = np.broadcast_to(cell.positioner.default, (len(rows), 2)).copy()
    seam = table.iloc[rows]
    point, axes, rotation, translation = _seam_in(cell, seam, positioner)
    if len(rows):
        _, tool = cell.robot.frame_pose(q, cell.ik.frame)
        off = np.linalg.norm(tool - point, axis=1)
        worst = int(np.argmax(off))
        if not off[worst] <= PLAN_CELL_TOLERANCE:
            raise InputError(
                f"plan folder {folder}: in cell {cell.name} ({cell.source}) the {which} joints "
                f"put the tool {1e3 * off[worst]:.1f} mm from seam index "
                f"{int(seam['index'].iloc[worst])}: it was planned for another cell (--cell)")
    return PlanPoses(rows, positioner, q, point, axes, rotation, translation)


def _seam_in(cell: Cell, seam: pd.DataFrame, positioner: np.ndarray):
    """The seam rows' points ``(N, 3)`` and axes ``(N, 3, 3)`` in the robot's base frame, and
    the table's pose, with the positioner at ``(N, 2)`` rad in ``cell``."""
    rotation, translation = cell.table_in_robot_base(positioner)
    point = translation + np.einsum("kij,kj->ki", rotation,
                                    1e-3 * seam[["x_mm", "y_mm", "z_mm"]].to_numpy(float))
    normal = np.einsum("kij,kj->ki", rotation, seam[["nx", "ny", "nz"]].to_numpy(float))
    tangent = np.einsum("kij,kj->ki", rotation, seam[["tx", "ty", "tz"]].to_numpy(float))
    return point, seam_axes(normal, tangent), rotation, translation


def poses_in_true_cell(true_cell: Cell, poses: PlanPoses, table: pd.DataFrame) -> PlanPoses:
    """The same commands in the cell as it really is (one that differs from the plan's): the
    seam where that cell's positioner puts it at the same readings."""
    point, axes, rotation, translation = _seam_in(true_cell, table.iloc[poses.rows],
                                                  poses.positioner)
    return replace(poses, point=point, axes=axes, table_rotation=rotation,
                   table_translation=translation)


def schedule_commands(cell: Cell, poses: PlanPoses, schedule: WeldSchedule,
                      model: JointStiffness | None, name: str, actual: PlanPoses | None = None,
                      taught: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, int]:
    """The joint commands ``(K, 6)`` rad of the samples of ``schedule`` along ``poses``: the
    taught commands, or compensated with ``model`` for the samples' forces (unless it is None);
    the forces ``(K, 3)`` N in the robot's base axes and the compensation's iterations.
    ``taught``: the commands ``(N, 6)`` rad that hold the poses' joints under the arm's weight
    alone (what the robot was taught; default the planned joints, the program's points); the
    compensation moves them by what ``model`` predicts from the taught state to the loaded one
    (:func:`fsw_plan.weld.simulation.taught_state`). ``actual``: the same poses where the seam
    really is (a true cell's), whose axes the process forces follow; the compensation knows
    only ``poses``."""
    robot, frame = cell.robot, cell.ik.frame
    actual = poses if actual is None else actual
    taught = poses.q if taught is None else taught
    at = schedule.point
    force = np.einsum("kj,kji->ki", schedule.force_seam, actual.axes[at])
    command, iterations = taught[at], 0
    if model is not None:
        joints = deflection_model(model, f"weld {name}: the compensation's stiffness file")
        reference = taught_state(robot, poses.q, joints).with_command(taught).at(at)
        rotation, _ = robot.frame_pose(poses.q[at], frame)
        believed = np.einsum("kj,kji->ki", schedule.force_seam, poses.axes[at])
        try:
            command, iterations = compensated_command(robot, frame, command, rotation,
                                                      poses.point[at], believed, joints,
                                                      reference=reference)
        except ValueError as error:            # a model far from this robot
            raise InputError(f"weld {name}: {error}; is the compensation's stiffness file "
                             "(--compensate, --compare) this robot's?") from None
    return command, force, iterations


def simulate(cell: Cell, poses: PlanPoses, schedule: WeldSchedule, truth: JointStiffness,
             model: JointStiffness | None, name: str, actual: PlanPoses | None = None) -> Weld:
    """The weld of ``poses`` on the robot of stiffness ``truth`` (taught at the poses' joints
    under its weight alone, :func:`fsw_plan.weld.simulation.taught_state`); compensated with
    ``model`` unless it is None. ``actual``: the same poses where the seam really is (a true
    cell's), which the process forces follow and the error is measured against; the
    compensation knows only ``poses``."""
    robot, frame = cell.robot, cell.ik.frame
    actual = poses if actual is None else actual
    at = schedule.point
    joints = deflection_model(truth, f"weld {name}: the true stiffness file")
    taught = taught_state(robot, poses.q, joints)
    command, force, iterations = schedule_commands(cell, poses, schedule, model, name, actual,
                                                   taught.command)
    try:
        theta = loaded_joints(robot, frame, command, force, joints, reference=taught.at(at))
    except ValueError as error:
        raise InputError(f"weld {name}: the true stiffness file's (--stiffness) joint laws: "
                         f"{error}") from None
    _, tool = robot.frame_pose(theta, frame)
    error = np.einsum("kij,kj->ki", actual.axes[at], tool - actual.point[at])
    tool_table = np.einsum("kji,kj->ki", actual.table_rotation[at],
                           tool - actual.table_translation[at])
    return Weld(name, actual, schedule, command, tool_table, error, iterations)


def first_order_agreement(cell: Cell, poses: PlanPoses, table: pd.DataFrame,
                          truth: JointStiffness) -> dict:
    """The exact equilibrium at the nominal process forces against the first-order deviation
    (the Jacobian held: ``(J C J^T)[:3, :3] F``, or with joint laws ``J dtheta`` by
    :func:`fsw_plan.index.joint_deflection.joint_deflection`) with the same (true) stiffness,
    and against the plan's own prediction (``dev_*_mm``, made with the stiffness the plan was
    given), each counted from the taught state: the largest and mean difference relative to
    the exact deviation's length, and per axis the largest in mm."""
    process = cell.process
    nominal = np.array([-process.forward_to_normal * process.forging_force,
                        process.lateral_force, process.forging_force])
    force = np.einsum("j,kji->ki", nominal, poses.axes)
    joints = deflection_model(truth, "the true stiffness file")
    taught = taught_state(cell.robot, poses.q, joints)
    theta = loaded_joints(cell.robot, cell.ik.frame, taught.command, force, joints,
                          reference=taught)
    _, tool = cell.robot.frame_pose(theta, cell.ik.frame)
    exact = np.einsum("kij,kj->ki", poses.axes, tool - poses.point)
    jacobian = cell.robot.jacobian(poses.q, cell.ik.frame)
    if is_laws(joints):
        load = np.einsum("kri,kr->ki", jacobian[:, :3], force)
        turn, _ = joint_deflection(joints, taught.torque, load, poses.q)
        linear = np.einsum("kri,ki->kr", jacobian[:, :3], turn)
    else:
        linear = tool_deflection(cartesian_compliance(jacobian, joints), force)
    first_order = np.einsum("kij,kj->ki", poses.axes, linear)
    planned = 1e-3 * table[[f"dev_{axis}_mm" for axis in AXES]].to_numpy(float)[poses.rows]
    length = np.linalg.norm(exact, axis=1)

    def compare(other):
        relative = np.linalg.norm(other - exact, axis=1) / length
        return {"max_relative_difference": float(relative.max()),
                "mean_relative_difference": float(relative.mean()),
                "max_abs_difference_mm": dict(zip(AXES, (1e3 * np.abs(other - exact)).max(0)
                                                  .tolist())),
                "mean_deviation_mm": float(1e3 * np.linalg.norm(other, axis=1).mean())}

    return {"exact_mean_deviation_mm": float(1e3 * length.mean()),
            "first_order": compare(first_order), "plan_prediction": compare(planned)}


def error_stats(error: np.ndarray) -> dict:
    """Max of the absolute value and RMS (mm) of each axis, across the seam and the length."""
    parts = {axis: error[:, k] for k, axis in enumerate(AXES)}
    parts["across_seam"] = np.hypot(error[:, 1], error[:, 2])
    parts["total"] = np.linalg.norm(error, axis=1)
    return {name: {"max": float(1e3 * np.abs(values).max()),
                   "rms": float(1e3 * np.sqrt(np.mean(values ** 2)))}
            for name, values in parts.items()}


def verify_plan(cell: Cell, table: pd.DataFrame, folder: Path, truth: JointStiffness,
                model: JointStiffness, profile: ForceProfile = ForceProfile(),
                progress=lambda fraction: None,
                true_cell: Cell | None = None,
                compared: JointStiffness | None = None) -> tuple[list[Weld], dict]:
    """The four welds of :data:`CASES` and the first-order check of the plan; with
    ``true_cell``, welded in that cell (the cell as it is, the plan's cell as it was believed
    to be: :func:`simulate`'s ``actual``); with ``compared``, the welds of
    :data:`COMPARED_CASES` beside them, compensated with that stiffness."""
    if true_cell is not None and true_cell.robot.joint_names != cell.robot.joint_names:
        raise InputError(f"true cell {true_cell.source}: its robot's joints "
                         f"({', '.join(true_cell.robot.joint_names)}) are not the plan's "
                         f"({', '.join(cell.robot.joint_names)})")
    cases = [(name, which, model if compensated else None)
             for name, which, compensated in CASES]
    if compared is not None:
        cases += [(name, which, compared) for name, which in COMPARED_CASES]
    welds, poses = [], {}
    for number, (name, which, compensation) in enumerate(cases):
        if which not in poses:
            chosen = plan_poses(cell, table, which, folder)
            poses[which] = (chosen, weld_schedule(
                table["time_s"].to_numpy(float)[chosen.rows], cell.process, profile),
                None if true_cell is None else poses_in_true_cell(true_cell, chosen, table))
        chosen, schedule, actual = poses[which]
        if len(chosen.rows) == 0:
            continue
        welds.append(simulate(cell, chosen, schedule, truth, compensation, name, actual))
        progress((number + 1) / (len(cases) + 1))
    agreement = first_order_agreement(cell, poses["plan"][0], table, truth)
    progress(1.0)
    return welds, agreement
