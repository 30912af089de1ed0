"""``fsw-plan simulate-calibration``: the cell calibration's procedure run on a simulated cell (a
cell file as the cell really is), its tracker points written as the interchange CSV that
``fsw-plan calibrate-cell`` reads."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fsw_ident.cli import non_negative_int, number_in
from fsw_ident.files import check_output_path, check_readable

SUMMARY = "simulate the cell calibration's tracker sweeps on a cell as it really is"
#: The tracker's noise per coordinate (mm): the virtual rig's (``fsw_ident.rig.MeasurementNoise``'s
#: ``tracker_m``; not imported here, so that ``--help`` loads nothing heavy).
TRACKER_NOISE_MM = 0.015


def add_parser(commands) -> None:
    """Add ``simulate-calibration`` to the sub-commands."""
    simulate = commands.add_parser(
        "simulate-calibration", help=SUMMARY,
        description="The procedure of fsw-plan calibrate-cell on a simulated cell: the "
                    "positioner sweeps each axis alone over its search range (7 angles) and "
                    "holds three poses with both moved, and a laser tracker measures three "
                    "targets on the table (nests of known table coordinates, 0.45 m from the "
                    "rotate axis) in the robot's base frame, with Gaussian noise. TRUE.toml is "
                    "the cell as it really is (e.g. a positioner off its drawing); calibrate "
                    "the drawing's cell file with the CSV.",
        epilog="exit codes: 0 written, 2 bad input (one line on stderr, nothing written)")
    simulate.add_argument("true_cell", type=Path, metavar="TRUE.toml",
                          help="the simulated cell, as it really is")
    simulate.add_argument("--out", type=Path, required=True, metavar="POINTS.csv",
                          help="the measurements as the interchange CSV (never overwritten)")
    simulate.add_argument("--noise-mm", type=number_in(float, 0.0, 100.0, low_open=True),
                          metavar="MM",
                          default=TRACKER_NOISE_MM,
                          help="the tracker's noise per coordinate (default: the virtual rig's "
                               "tracker, %(default)g mm)")
    simulate.add_argument("--seed", type=non_negative_int, default=0,
                          help="seed of the noise (default: 0)")
    simulate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Simulate the sweeps and write the CSV; what it wrote on stdout."""
    from fsw_ident.files import write_text_atomic
    from fsw_plan.cell.calibration_sweeps import (BOTH_MOVED, TARGETS, calibration_csv,
                                                  procedure_readings, tracker_points)
    from fsw_plan.cell.cell_file import load_cell
    check_readable([args.true_cell], "cell file")
    check_output_path(args.out)
    cell = load_cell(args.true_cell)
    positioner = cell.positioner
    readings = procedure_readings(positioner.search_lower, positioner.search_upper)
    names, table = list(TARGETS), np.array(list(TARGETS.values()))
    noise = 1e-3 * args.noise_mm
    measured = tracker_points(cell, table, readings, noise, np.random.default_rng(args.seed))
    write_text_atomic(args.out, calibration_csv(names, table, readings, measured, noise))
    joints = positioner.model.joint_names
    print(f"wrote {args.out}: {len(names)} targets ({', '.join(names)}) at {len(readings)} "
          f"positioner poses of {cell.name} ({joints[0]} and {joints[1]} swept alone, "
          f"{len(BOTH_MOVED)} with both moved), tracker noise "
          f"{args.noise_mm:g} mm per coordinate, seed {args.seed}")
    return 0
