"""A simulated cell whose positioner is off its drawing, and the calibration measurements taken
on it: the truth the cell calibration's tests and benchmark recover.

Independent of the calibration's code (:mod:`fsw_plan.cell.positioner_chain`,
:mod:`fsw_plan.cell.cell_calibration`): the true positioner is the URDF's Pinocchio model with
its joint origins, its table frame and its base moved by random small placements
(``pin.exp6``), its joints turned by the true zero offsets, and the points placed by Pinocchio's
forward kinematics. Lengths in m, angles in rad; the CSV in the interchange file's mm and deg.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from fsw_ident.files import DEFAULT_CELL
from fsw_plan.cell.cell_file import load_cell

#: Reference points on the table (m, table frame): three SMR nests apart on the face plate.
REFERENCE_POINTS = {"A": (0.45, 0.05, 0.01), "B": (-0.2, 0.4, 0.02), "C": (-0.25, -0.38, 0.0)}
HEADER = ("point", "x_table_mm", "y_table_mm", "z_table_mm", "theta_p1_deg", "theta_p2_deg",
          "x_mm", "y_mm", "z_mm")


def _random_placement(rng, shift: float, turn: float) -> pin.SE3:
    """A placement whose translation is ``shift`` m and rotation ``turn`` rad in size, in
    random directions."""
    def unit():
        vector = rng.normal(size=3)
        return vector / np.linalg.norm(vector)
    return pin.SE3(pin.exp3(turn * unit()), shift * unit())


@dataclass(frozen=True)
class TrueCell:
    """The true positioner: its Pinocchio model (moved joints and table frame), its base in the
    cell frame, its zero offsets (rad, the joint turns by the reading plus it)."""

    model: pin.Model
    base: pin.SE3
    zero_offsets: np.ndarray
    table_frame: int
    robot_base: pin.SE3

    def points(self, readings: np.ndarray, table_points: np.ndarray) -> np.ndarray:
        """Table points ``(N, 3)`` at readings ``(N, 2)``, in the robot's base frame (m)."""
        data = self.model.createData()
        out = []
        for reading, point in zip(readings, table_points):
            pin.framesForwardKinematics(self.model, data, reading + self.zero_offsets)
            in_cell = self.base * data.oMf[self.table_frame]
            out.append(self.robot_base.actInv(in_cell.act(point)))
        return np.array(out)


def true_cell(seed: int, base_shift: float = 4e-3, base_turn: float = np.radians(0.4),
              axis_shift: float = 1.5e-3, axis_turn: float = np.radians(0.25),
              zero: float = np.radians(0.1), table_shift: float = 1e-3,
              table_turn: float = np.radians(0.1), cell_path: Path = DEFAULT_CELL) -> TrueCell:
    """The shipped cell's positioner moved off its drawing by random placements of the given
    sizes (its base, each joint's origin, the table frame) and zero offsets of +-``zero``."""
    rng = np.random.default_rng(seed)
    cell = load_cell(cell_path)
    positioner = cell.positioner
    model = pin.Model(positioner.model.pin_model)
    for joint in (1, 2):
        model.jointPlacements[joint] = (model.jointPlacements[joint]
                                        * _random_placement(rng, axis_shift, axis_turn))
    index = model.getFrameId(positioner.table_frame)
    frame = model.frames[index]
    frame.placement = frame.placement * _random_placement(rng, table_shift, table_turn)
    model.frames[index] = frame
    base = pin.SE3(positioner.base_rotation, positioner.base_translation) \
        * _random_placement(rng, base_shift, base_turn)
    zeros = zero * rng.choice([-1.0, 1.0], 2)
    return TrueCell(model, base, zeros, index,
                    pin.SE3(cell.robot_base_rotation, cell.robot_base_translation))


def sweep_readings(tilt_deg=(0, 15, 30, 45, 60, 75, 90), rotate_deg=(-150, -90, -30, 30, 90, 150),
                   both_deg=((20, -120), (50, 60), (80, 170))) -> np.ndarray:
    """Readings ``(M, 2)`` rad of the procedure: the tilt swept alone (rotate at 0), the rotate
    swept alone (tilt at 0), and a few poses with both moved."""
    rows = [(t, 0.0) for t in tilt_deg] + [(0.0, r) for r in rotate_deg] + list(both_deg)
    return np.radians(np.array(rows, dtype=float))


def measurements(truth: TrueCell, noise: float, seed: int, readings: np.ndarray | None = None,
                 points: dict | None = None) -> list[dict]:
    """The rows of the interchange CSV: each reference point at each reading, measured in the
    robot's base frame with Gaussian noise of ``noise`` m per coordinate."""
    rng = np.random.default_rng(seed)
    readings = sweep_readings() if readings is None else readings
    points = REFERENCE_POINTS if points is None else points
    rows = []
    for name, point in points.items():
        at = np.repeat(np.array(point, dtype=float)[None], len(readings), axis=0)
        measured = truth.points(readings, at) + rng.normal(0.0, noise, (len(readings), 3))
        for reading, position in zip(readings, measured):
            rows.append({"point": name, **dict(zip(HEADER[1:4], (1e3 * np.array(point)))),
                         "theta_p1_deg": np.degrees(reading[0]),
                         "theta_p2_deg": np.degrees(reading[1]),
                         **dict(zip(HEADER[6:], 1e3 * position))})
    return rows


ROBOT_JOINTS = tuple(f"theta_{i}_deg" for i in range(1, 7))


def touch_ups(truth: TrueCell, robot_error: float, seed: int,
              readings: np.ndarray | None = None, points: dict | None = None) -> list[dict]:
    """The rows of TCP touch-ups: the robot's joints that bring its tool tip to each point,
    as the robot's kinematic model has them, on a robot whose tool tip is off that model by
    Gaussian errors of ``robot_error`` m RMS in distance (its absolute accuracy). The tool
    points down, as at the shipped cell's home."""
    rng = np.random.default_rng(seed)
    cell = load_cell(DEFAULT_CELL)
    rows = []
    down = cell.ik.robot.frame_pose(cell.home, cell.ik.frame)[0]
    for row in measurements(truth, 0.0, seed, readings, points):
        true_tip = 1e-3 * np.array([row.pop(c) for c in HEADER[6:]])
        believed = true_tip + rng.normal(0.0, robot_error / np.sqrt(3.0), 3)
        solutions, valid = cell.ik.solve(down, believed)
        if not valid.any():
            continue
        joints = solutions[np.flatnonzero(valid)[0]]
        rows.append({**row, **{c: "" for c in HEADER[6:]},
                     **dict(zip(ROBOT_JOINTS, np.degrees(joints)))})
    return rows


def write_csv(path: Path, rows: list[dict], unknown: tuple[str, ...] = ()) -> Path:
    """Write the rows as the interchange CSV (with the robot's joints when the rows have
    them); the points in ``unknown`` without their table coordinates (blank, so fitted)."""
    header = HEADER + (ROBOT_JOINTS if rows and ROBOT_JOINTS[0] in rows[0] else ())
    with open(path, "w", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, header)
        writer.writeheader()
        for row in rows:
            row = {key: (f"{value:.6f}" if not isinstance(value, str) else value)
                   for key, value in row.items()}
            if row["point"] in unknown:
                row.update({key: "" for key in HEADER[1:4]})
            writer.writerow(row)
    return path


def write_recording(path: Path, truth: TrueCell, point: tuple[float, float, float], noise: float,
                    seed: int, readings: np.ndarray | None = None, hold_s: float = 3.0,
                    move_s: float = 2.0, positioner_joints: tuple[str, str] | None = None,
                    tracker_frame: str = "base_link",
                    registration: tuple[str, pin.SE3] | None = None) -> Path:
    """An MCAP recording of one target on the table: the positioner moves to each reading
    (``move_s``) and holds it (``hold_s``); ``/joint_states`` at 50 Hz names the robot's joints
    (still at home) and the positioner's (or ``positioner_joints``), ``/tracker/point`` at 20 Hz
    the target in the robot's base frame (labelled ``tracker_frame``) with Gaussian noise of
    ``noise`` m, moving or not. With ``registration`` ``(parent, placement)`` the points are in
    the tracker's own frame ``tracker_frame``, placed by ``placement`` in the robot's frame
    ``parent``, which ``/tf_static`` latches once before the first message."""
    from fsw_ident.logs import TopicData, cdr, write_log
    rng = np.random.default_rng(seed)
    cell = load_cell(DEFAULT_CELL)
    readings = sweep_readings() if readings is None else readings
    knots_t, knots_q = [0.0], [readings[0]]
    for reading in readings:
        knots_t += [knots_t[-1] + move_s, knots_t[-1] + move_s + hold_s]
        knots_q += [reading, reading]

    def positioner_at(times):
        return np.column_stack([np.interp(times, knots_t, np.array(knots_q)[:, i])
                                for i in range(2)])

    joint_t = np.arange(0.0, knots_t[-1], 0.02)
    tracker_t = np.arange(0.0, knots_t[-1], 0.05)
    positions = np.hstack([np.tile(cell.home, (len(joint_t), 1)), positioner_at(joint_t)])
    names = cell.robot.joint_names + (positioner_joints or cell.positioner.model.joint_names)
    target = np.repeat(np.array(point, dtype=float)[None], len(tracker_t), axis=0)
    measured = truth.points(positioner_at(tracker_t), target) \
        + rng.normal(0.0, noise, (len(tracker_t), 3))
    ns = 1_000_000_000
    static = []
    if registration is not None:
        parent, placement = registration
        in_parent = cell.robot.frames[parent]       # p_base = R_f p_f + t_f
        measured = np.array([placement.actInv(in_parent.rotation.T @ (p - in_parent.translation))
                             for p in measured])
        x, y, z, w = pin.Quaternion(placement.rotation).coeffs()
        latched = int(0.5e9)
        static = [TopicData("/tf_static", cdr.TF_MESSAGE, np.array([latched]), "", {},
                            encoded=[cdr.encode_tf_message(latched, [(
                                parent, tracker_frame, placement.translation,
                                np.array([x, y, z, w]))])])]
    topics = [TopicData("/joint_states", cdr.JOINT_STATE, (1e9 + joint_t * ns).astype(np.int64),
                        "", {"position": positions, "velocity": np.zeros((len(joint_t), 0)),
                             "effort": np.zeros((len(joint_t), 0))}, names),
              TopicData("/tracker/point", cdr.POINT_STAMPED,
                        (1e9 + tracker_t * ns).astype(np.int64), tracker_frame,
                        {"point": measured})] + static
    return write_log(path, topics)


def write_true_cell(path: Path, truth: TrueCell, cell_path: Path = DEFAULT_CELL) -> Path:
    """The true cell as a cell file: the shipped cell's text with the true positioner's base,
    joint origins, zero offsets and table frame (from its Pinocchio model), its paths seen
    from the new file's folder."""
    def numbers(values):
        return "[" + ", ".join(f"{v:.12g}" for v in values) + "]"

    def rpy(rotation):
        return numbers(np.degrees(pin.rpy.matrixToRpy(rotation)))

    placements = [truth.model.jointPlacements[joint] for joint in (1, 2)]
    table = truth.model.frames[truth.table_frame].placement
    keys = {"base_xyz_m": numbers(truth.base.translation),
            "base_rpy_deg": rpy(truth.base.rotation),
            "joint_xyz_m": "[" + ", ".join(numbers(p.translation) for p in placements) + "]",
            "joint_rpy_deg": "[" + ", ".join(rpy(p.rotation) for p in placements) + "]",
            "zero_offsets_deg": numbers(np.degrees(truth.zero_offsets)),
            "table_xyz_m": numbers(table.translation), "table_rpy_deg": rpy(table.rotation)}
    lines, section = [], None
    for line in cell_path.read_text().splitlines():
        if line.startswith("["):
            section = line.strip()
        key = line.split("=")[0].strip()
        if key in ("urdf", "mesh"):
            relative = line.split('"')[1]
            target = (cell_path.parent / relative).resolve()
            line = f'{key} = "{os.path.relpath(target, path.parent.resolve())}"'
        if section == "[positioner]" and key in keys:
            continue
        lines.append(line)
        if line.strip() == "[positioner]":
            lines += [f"{key} = {value}" for key, value in keys.items()]
    title = ["# A simulated true cell (tests/cell_measurements.py): the cell file below with its",
             "# positioner off its drawing, as the calibration measurements beside it saw it.", ""]
    path.write_text("\n".join(title + lines) + "\n")
    return path
