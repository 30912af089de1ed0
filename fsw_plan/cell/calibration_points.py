"""The cell calibration's interchange file: reference points measured at positioner angles (CSV).

Header (columns read by name, in any order)::

    point,x_table_mm,y_table_mm,z_table_mm,theta_p1_deg,theta_p2_deg,x_mm,y_mm,z_mm

One row per measurement of a reference point: its name, its nominal position in the table
frame (all three blank where unknown, so fitted; a point's rows give the same or leave them
blank), the positioner's encoder readings (deg) and the measured position in the robot's base
frame (mm). Optional columns: ``theta_1_deg`` .. ``theta_6_deg``, the robot's joints of a TCP
touch-up (the position is then the robot's kinematics of its tool tip, and ``x_mm, y_mm, z_mm``
are left blank), and ``sigma_mm``, the measurement's noise per coordinate.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.files import read_input

if TYPE_CHECKING:            # the fit (scipy) is imported where it is used: --help needs neither
    from fsw_plan.cell.cell_calibration import Measurements

REQUIRED = ("point", "x_table_mm", "y_table_mm", "z_table_mm", "theta_p1_deg", "theta_p2_deg",
            "x_mm", "y_mm", "z_mm")
ROBOT_JOINTS = tuple(f"theta_{i}_deg" for i in range(1, 7))
#: The largest magnitude of a coordinate (mm) or an angle (deg) in the file.
LARGEST = 1e6
#: Table coordinates of one point given on two rows may differ by this much (mm).
SAME_POINT_MM = 1e-6
#: The noise of a measurement per coordinate when its row gives no sigma_mm (mm): a laser
#: tracker's, and a TCP touch-up's (the robot's absolute accuracy, the larger part).
TRACKER_SIGMA_MM = 0.05
TOUCH_UP_SIGMA_MM = 0.5


@dataclass(frozen=True, eq=False)
class PointRows:
    """One file's rows, SI: ``names (N,)``; ``table (N, 3)`` m (NaN where blank);
    ``readings (N, 2)`` rad; ``measured (N, 3)`` m in the robot's base frame (NaN on a
    touch-up); ``robot_joints (N, 6)`` rad (NaN where not a touch-up); ``sigma (N,)`` m (NaN
    where not given); ``where (N,)`` the file and line of each row."""

    source: Path
    names: tuple[str, ...]
    table: np.ndarray
    readings: np.ndarray
    measured: np.ndarray
    robot_joints: np.ndarray
    sigma: np.ndarray
    where: tuple[str, ...]

    @property
    def touch_ups(self) -> np.ndarray:
        """``(N,)`` whether each row is a TCP touch-up."""
        return ~np.isnan(self.robot_joints).any(axis=1)


def _value(text: str | None, where: str, column: str, blank_ok: bool) -> float:
    """One cell of the file as a number (NaN when blank and allowed)."""
    text = (text or "").strip()
    if not text:
        if blank_ok:
            return math.nan
        raise InputError(f"{where}, column {column}: no value")
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{where}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(value) or abs(value) > LARGEST:
        raise InputError(f"{where}, column {column}: {text} is not a finite number of at "
                         f"most {LARGEST:g} (mm or deg, as the column says)")
    return value


def read_calibration_points(path: str | Path) -> PointRows:
    """Read and check one interchange file; every problem is one InputError naming the file,
    the line and the column."""
    path = Path(path)
    try:
        text = read_input(path, "calibration measurements").decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"calibration measurements {path}: not a UTF-8 text file") from None
    reader = csv.DictReader(text.splitlines())
    header = [name.strip() for name in reader.fieldnames or []]
    twice = sorted({name for name in header if header.count(name) > 1})
    if twice:
        raise InputError(f"calibration measurements {path}: column {', '.join(twice)} given "
                         "twice in the header")
    missing = [name for name in REQUIRED if name not in header]
    if missing:
        seen = ",".join(header)[:80] or "nothing"
        raise InputError(f"calibration measurements {path}: no column {', '.join(missing)} "
                         f"(its first line: {seen}; expected {','.join(REQUIRED)}, optional "
                         f"{','.join(ROBOT_JOINTS)},sigma_mm; comma-separated)")
    given_joints = [name for name in ROBOT_JOINTS if name in header]
    if given_joints and len(given_joints) != len(ROBOT_JOINTS):
        raise InputError(f"calibration measurements {path}: touch-ups need every column "
                         f"{', '.join(ROBOT_JOINTS)}")
    reader.fieldnames = header
    names, table, readings, measured, joints, sigma, where = [], [], [], [], [], [], []
    for row in reader:
        at = f"calibration measurements {path} line {reader.line_num}"
        if None in row:
            raise InputError(f"{at}: more values than the header has columns")
        name = (row["point"] or "").strip()
        if not name:
            raise InputError(f"{at}, column point: no name")
        coordinates = [_value(row[c], at, c, True) for c in REQUIRED[1:4]]
        if 0 < sum(map(math.isnan, coordinates)) < 3:
            raise InputError(f"{at}: give all of x_table_mm, y_table_mm, z_table_mm or none "
                             "(blank: the point's table coordinates are fitted)")
        robot = [_value(row.get(c), at, c, True) for c in ROBOT_JOINTS]
        touch_up = bool(given_joints) and not all(map(math.isnan, robot))
        if touch_up and any(map(math.isnan, robot)):
            raise InputError(f"{at}: a touch-up gives every one of {', '.join(ROBOT_JOINTS)}")
        position = [_value(row[c], at, c, touch_up) for c in REQUIRED[6:]]
        if touch_up and not all(map(math.isnan, position)):
            raise InputError(f"{at}: a touch-up's position is the robot's kinematics; leave "
                             "x_mm, y_mm, z_mm blank or leave its theta_1_deg .. theta_6_deg "
                             "blank")
        noise = _value(row.get("sigma_mm"), at, "sigma_mm", True)
        if noise <= 0:
            raise InputError(f"{at}, column sigma_mm: {noise:g} must be positive (mm)")
        names.append(name)
        table.append(coordinates)
        readings.append([_value(row[c], at, c, False) for c in REQUIRED[4:6]])
        measured.append(position)
        joints.append(robot)
        sigma.append(noise)
        where.append(at)
    if not names:
        raise InputError(f"calibration measurements {path}: no rows")
    return PointRows(path, tuple(names), 1e-3 * np.array(table), np.radians(readings),
                     1e-3 * np.array(measured), np.radians(joints), 1e-3 * np.array(sigma),
                     tuple(where))


def cell_measurements(files: list[PointRows], cell, tracker_sigma: float,
                      touch_up_sigma: float) -> Measurements:
    """The files' rows as the fit's :class:`~fsw_plan.cell.cell_calibration.Measurements` in
    ``cell``'s frame (a :class:`~fsw_plan.cell.cell_file.Cell`): a touch-up's position from the
    robot's kinematics of its tool frame, each row's noise its ``sigma_mm`` or the default of
    its kind (m). Rows of one point name (in any file) are one point; its table coordinates
    must agree where they are given."""
    from fsw_plan.cell.cell_calibration import Measurements
    names, first = [], {}
    table, point, readings, measured, sigma, where = [], [], [], [], [], []
    for rows in files:
        positions = rows.measured.copy()
        touch = rows.touch_ups
        if touch.any():
            for index in np.flatnonzero(touch):
                outside = cell.robot.limit_violations(rows.robot_joints[index])
                if outside:
                    joint, angle = outside[0]
                    raise InputError(f"{rows.where[index]}, column theta_{joint + 1}_deg: "
                                     f"{np.degrees(angle):g} deg is outside the joint's limits")
            positions[touch] = cell.robot.frame_pose(rows.robot_joints[touch], cell.ik.frame)[1]
        for index, name in enumerate(rows.names):
            if name not in first:
                first[name] = len(names)
                names.append(name)
                table.append(rows.table[index])
            known = table[first[name]]
            given = rows.table[index]
            if not np.isnan(given).any():
                if np.isnan(known).any():
                    table[first[name]] = given
                elif np.abs(given - known).max() > 1e-3 * SAME_POINT_MM:
                    raise InputError(f"{rows.where[index]}: point {name!r} is given at "
                                     f"({', '.join(f'{1e3 * v:g}' for v in given)}) mm on the "
                                     "table, another row of it elsewhere")
            point.append(first[name])
        for index, reading in enumerate(rows.readings):
            outside = cell.positioner.model.limit_violations(reading)
            if outside:
                joint, angle = outside[0]
                raise InputError(f"{rows.where[index]}, column theta_p{joint + 1}_deg: "
                                 f"{np.degrees(angle):g} deg is outside the limits of "
                                 f"{cell.positioner.model.joint_names[joint]}")
        readings.append(rows.readings)
        measured.append(positions @ cell.robot_base_rotation.T + cell.robot_base_translation)
        sigma.append(np.where(np.isnan(rows.sigma),
                              np.where(touch, touch_up_sigma, tracker_sigma), rows.sigma))
        where.extend(rows.where)
    return Measurements(tuple(names), np.array(point), np.array(table),
                        np.concatenate(readings), np.concatenate(measured),
                        np.concatenate(sigma), tuple(where))
