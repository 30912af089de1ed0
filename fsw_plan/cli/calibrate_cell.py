"""``fsw-plan calibrate-cell``: the positioner's geometry fitted to points measured on its table,
written as a new cell file, with the change per parameter and what it buys at the seam (the
work is :func:`fsw_plan.api.calibrate_cell`'s)."""

from __future__ import annotations

import argparse
from pathlib import Path

from fsw_ident.cli import number_in
from fsw_ident.errors import InputError
from fsw_ident.files import DEFAULT_SEAM, check_output_path, check_readable
from fsw_plan.cell.calibration_points import TOUCH_UP_SIGMA_MM, TRACKER_SIGMA_MM


def add_parser(commands) -> None:
    """Add ``calibrate-cell`` to the sub-commands."""
    calibrate = commands.add_parser(
        "calibrate-cell", help="fit the positioner's geometry to measured table points",
        description="Fit the positioner's base pose, its axes' directions and places, their "
                    "encoder zero offsets and the table frame to reference points measured on "
                    "the table at several positioner angles (a laser tracker's, or the robot's "
                    "TCP touch-ups), and write the calibrated cell as a new file.",
        epilog="exit codes: 0 calibrated, 2 bad input or measurements that cannot calibrate "
               "the cell (one line on stderr, nothing written)")
    calibrate.add_argument("cell_file", type=Path, metavar="CELL.toml")
    calibrate.add_argument("measurements", type=Path, nargs="+", metavar="MEASUREMENTS",
                           help="CSV: point,x_table_mm,y_table_mm,z_table_mm,theta_p1_deg,"
                                "theta_p2_deg,x_mm,y_mm,z_mm (optional theta_1_deg .. "
                                "theta_6_deg for touch-ups, sigma_mm); or .mcap: one tracker "
                                "target's /tracker/point while the positioner (/joint_states) "
                                "holds still at each angle, the tracker's registration to the "
                                "robot's base in /tf_static where its frame is its own")
    calibrate.add_argument("--out", type=Path, required=True, metavar="CALIBRATED.toml",
                           help="the new cell file (never overwritten)")
    calibrate.add_argument("--sigma-mm", type=number_in(float, 0.0, 100.0, low_open=True),
                           default=TRACKER_SIGMA_MM, metavar="MM",
                           help="noise of a measured position per coordinate where a row "
                                "gives none (default: %(default)g mm)")
    calibrate.add_argument("--touch-up-sigma-mm", type=number_in(float, 0.0, 100.0,
                                                                 low_open=True),
                           default=TOUCH_UP_SIGMA_MM, metavar="MM",
                           help="the same for a TCP touch-up, mostly the robot's absolute "
                                "accuracy (default: %(default)g mm)")
    calibrate.add_argument("--report", type=Path, metavar="REPORT.json",
                           help="the corrections, points, residuals and the seam's error as "
                                "JSON (mm, deg)")
    calibrate.add_argument("--plot", type=Path, metavar="PLOT.png",
                           help="the measured points on their predicted sweeps and the "
                                "residuals")
    for name, default in (("joint_states", "/joint_states"), ("tracker", "/tracker/point"),
                          ("tf_static", "/tf_static")):
        calibrate.add_argument(f"--{name.replace('_', '-')}-topic", dest=f"{name}_topic",
                               default=default, metavar="TOPIC",
                               help=f"of a .mcap recording (default: {default})")
    calibrate.add_argument("--seam", type=Path, default=DEFAULT_SEAM, metavar="SEAM.csv",
                           help="the seam the report compares the cells at (default: the "
                                "shipped seam)")
    calibrate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Calibrate the cell, write the new cell file (and the report and plot), print the
    report."""
    from fsw_plan.api import calibrate_cell
    check_readable([args.cell_file], "cell file")
    check_readable(args.measurements, "calibration measurements")     # each file once
    check_readable([args.seam], "seam")
    outputs = [check_output_path(args.out)] + [
        check_output_path(path, option) for path, option in
        ((args.report, "--report"), (args.plot, "--plot")) if path is not None]
    if len({path.absolute() for path in outputs}) != len(outputs):
        raise InputError("--out, --report and --plot must be different files")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        raise InputError(f"--plot {args.plot}: expected a .png file name")
    calibrated = calibrate_cell(args.cell_file, args.measurements, sigma_mm=args.sigma_mm,
                                touch_up_sigma_mm=args.touch_up_sigma_mm, seam=args.seam,
                                tracker_topic=args.tracker_topic,
                                joint_states_topic=args.joint_states_topic,
                                tf_static_topic=args.tf_static_topic)
    written = calibrated.write(args.out, args.report, args.plot)
    print("\n".join(calibrated.report_lines() + [f"wrote {', '.join(map(str, written))}"]))
    return 0
