"""The calibration procedure on a simulated cell: the positioner's sweeps over its search range
and a laser tracker's measurement of targets on the table, written as the interchange CSV that
``fsw-plan calibrate-cell`` reads (:mod:`fsw_plan.cell.calibration_points`).

The sweeps are the README's steps at the cell: the tilt alone (the rotate at 0, or the nearest
angle of its range), the rotate alone (the tilt likewise), and a few poses with both moved. The
tracker measures each target's centre in the robot's base frame with Gaussian noise per
coordinate, by default the virtual rig's tracker's (:class:`fsw_ident.rig.MeasurementNoise`).
Lengths in m, angles in rad; the CSV in its mm and deg.
"""

from __future__ import annotations

import numpy as np

from fsw_plan.cell.calibration_points import REQUIRED

#: The procedure's targets (m, table frame): three SMR nests on a circle of 0.45 m about the
#: rotate axis, 120 deg apart, the ball's centre 20 mm above the table's face.
TARGETS = {"A": (0.45, 0.0, 0.02), "B": (-0.225, 0.39, 0.02), "C": (-0.225, -0.39, 0.02)}
#: Angles per axis swept alone, and poses with both moved.
ANGLES_PER_SWEEP = 7
BOTH_MOVED = ((0.25, 0.2), (0.55, 0.6), (0.85, 0.95))     # fractions of each search range


def _sweep(lower: float, upper: float) -> np.ndarray:
    """:data:`ANGLES_PER_SWEEP` angles over ``[lower, upper]`` (rad); a whole turn's end is its
    start, so it is left out."""
    whole_turn = upper - lower >= 2 * np.pi - 1e-9
    return np.linspace(lower, upper, ANGLES_PER_SWEEP, endpoint=not whole_turn)


def procedure_readings(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The positioner's readings ``(M, 2)`` rad of the procedure over the search range
    ``lower (2,)`` .. ``upper (2,)`` rad: each axis swept alone (the other at 0, clipped into
    its range), then :data:`BOTH_MOVED`."""
    still = np.clip(0.0, lower, upper)
    tilt = [(angle, still[1]) for angle in _sweep(lower[0], upper[0])]
    rotate = [(still[0], angle) for angle in _sweep(lower[1], upper[1])]
    both = [tuple(lower + np.array(fractions) * (upper - lower)) for fractions in BOTH_MOVED]
    return np.array(tilt + rotate + both, dtype=float)


def tracker_points(cell, table_points: np.ndarray, readings: np.ndarray, noise_m: float,
                   rng: np.random.Generator) -> np.ndarray:
    """Each of ``table_points (K, 3)`` (m, table frame) at each of ``readings (M, 2)`` as a
    tracker in the robot's base frame measures it: ``(K, M, 3)`` m, Gaussian noise of
    ``noise_m`` per coordinate. ``cell`` is a :class:`~fsw_plan.cell.cell_file.Cell` (the
    simulated one, as it really is)."""
    rotation, origin = cell.positioner.table_pose(readings)             # (M, 3, 3), (M, 3)
    in_cell = origin[None] + np.einsum("mij,kj->kmi", rotation, table_points)
    in_base = (in_cell - cell.robot_base_translation) @ cell.robot_base_rotation
    return in_base + rng.normal(0.0, noise_m, in_base.shape)


def calibration_csv(names: list[str], table_points: np.ndarray, readings: np.ndarray,
                    measured: np.ndarray, sigma_m: float) -> str:
    """The interchange CSV of ``measured (K, M, 3)`` (m, the robot's base frame) of the points
    ``names (K,)`` at ``table_points (K, 3)`` (m) and ``readings (M, 2)`` (rad), each row with
    its ``sigma_mm``; mm and deg to the nanometre and 1e-9 deg."""
    lines = [",".join(REQUIRED + ("sigma_mm",))]
    for name, point, positions in zip(names, table_points, measured):
        for reading, position in zip(readings, positions):
            values = [*1e3 * point, *np.degrees(reading), *1e3 * position, 1e3 * sigma_m]
            lines.append(",".join([name] + [f"{value:.9f}" for value in values]))
    return "\n".join(lines) + "\n"
