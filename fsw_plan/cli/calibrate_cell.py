"""``fsw-plan calibrate-cell``: the positioner's geometry fitted to points measured on its table,
written as a new cell file, with the change per parameter and what it buys at the seam."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from fsw_ident.cli import number_in
from fsw_ident.errors import InputError
from fsw_ident.files import DEFAULT_SEAM, check_output_path, check_readable, json_text
from fsw_plan.cli.program import PROGRAM

#: The noise of a measurement per coordinate when its row gives no sigma_mm (mm): a laser
#: tracker's, and a TCP touch-up's (the robot's absolute accuracy, the larger part).
TRACKER_SIGMA_MM = 0.05
TOUCH_UP_SIGMA_MM = 0.5
#: The reloaded file must give the fitted geometry to this (m) at every measured reading.
ROUND_TRIP_M = 1e-7
#: What the file and the report say of touch-ups, and of a table frame the points cannot fix.
TOUCH_UP_NOTE = ("the positions are the robot's kinematics of its tool tip (TCP touch-ups): "
                 "this calibration is no better than the robot's absolute accuracy")
TABLE_KEPT_NOTE = ("table frame and rotate zero kept from the input (fewer than three points of "
                   "known table coordinates, not on a line)")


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
    from fsw_plan.cell.calibration_points import cell_measurements, read_calibration_points
    from fsw_plan.cell.calibration_recording import read_calibration_recording
    from fsw_plan.cell.calibration_report import seam_errors, search_readings
    from fsw_plan.cell.cell_calibration import calibrate
    from fsw_plan.cell.cell_file import load_cell
    from fsw_plan.cell.positioner_chain import chain_geometry
    from fsw_plan.cell.seam import read_seam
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
    cell = load_cell(args.cell_file)
    seam = read_seam(args.seam)
    files = [read_calibration_recording(path, cell, args.tracker_topic, args.joint_states_topic,
                                        args.tf_static_topic)
             if path.suffix.lower() == ".mcap" else read_calibration_points(path)
             for path in args.measurements]
    data = cell_measurements(files, cell, 1e-3 * args.sigma_mm, 1e-3 * args.touch_up_sigma_mm)
    calibration = calibrate(chain_geometry(cell.positioner), cell.positioner.model.joint_names,
                            data)
    notes = ([TOUCH_UP_NOTE] if any(rows.touch_ups.any() for rows in files) else []) + (
        [] if calibration.table_frame_fitted else [TABLE_KEPT_NOTE])
    readings = np.concatenate([cell.positioner.default[None], search_readings(
        cell.positioner.search_lower, cell.positioner.search_upper)])
    error, uncertainty = seam_errors(calibration, readings, seam.points)
    written = _write(args, cell, files, calibration, notes, error, uncertainty)
    print("\n".join(_report_lines(cell, seam, calibration, notes, error, uncertainty)
                    + [f"wrote {', '.join(map(str, written))}"]))
    return 0


def _write(args, cell, files, calibration, notes, error, uncertainty) -> list[Path]:
    """Write the calibrated cell file (checked by reading it back), the JSON report and the
    plot asked for; on any failure none of them stays."""
    from fsw_ident.files import file_sha256, path_seen_from, run_time, write_text_atomic
    from fsw_plan.cell.calibrated_cell_file import calibrated_cell_text
    from fsw_plan.cell.calibration_plot import plot_calibration
    from fsw_plan.cell.calibration_report import report_document, residual_lines
    sources = [(cell.source, file_sha256(cell.source))] + [
        (rows.source, file_sha256(rows.source)) for rows in files]
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(run_time()))

    def seen(path, output):           # as the output's folder records it: never this machine's
        return path_seen_from(Path(output).absolute().parent, path)

    header = [f"Calibrated by {PROGRAM} calibrate-cell on {stamp} from "
              f"{seen(cell.source, args.out)} (sha256 {sources[0][1]})",
              *(f"measurements {seen(path, args.out)} (sha256 {digest})"
                for path, digest in sources[1:]),
              *residual_lines(calibration),
              *notes, *(["table frame fitted"] if calibration.table_frame_fitted else [])]
    text = calibrated_cell_text(cell.source.read_text(encoding="utf-8"), cell.source, args.out,
                                calibration.geometry, header)
    written = []
    try:
        written.append(write_text_atomic(args.out, text))
        _check_round_trip(args.out, calibration.geometry, calibration.measurements.readings)
        if args.report is not None:
            document = {"cell_file": seen(cell.source, args.report),
                        "cell_sha256": sources[0][1],
                        "measurements": [{"file": seen(path, args.report), "sha256": digest}
                                         for path, digest in sources[1:]],
                        "out": seen(args.out, args.report), "notes": notes,
                        **report_document(calibration, error, uncertainty)}
            written.append(write_text_atomic(args.report, json_text(document, indent=1) + "\n",
                                             option="--report"))
        if args.plot is not None:
            written.append(plot_calibration(args.plot, calibration, f"{cell.name}: calibrated "
                                            f"from {', '.join(r.source.name for r in files)}"))
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise
    return written


def _report_lines(cell, seam, calibration, notes, error, uncertainty) -> list[str]:
    """The printed report: the corrections, the residuals, the seam before and after (mm)."""
    from fsw_ident.files import path_seen_from
    from fsw_plan.cell.calibration_report import parameter_lines, residual_lines
    data = calibration.measurements
    default = ", ".join(f"{v:g}" for v in np.degrees(cell.positioner.default))
    return [f"{cell.name}: positioner calibrated from {len(data.point)} measurements of "
            f"{len(data.names)} points",
            "change from the input cell, +- its standard deviation:",
            *parameter_lines(calibration), *residual_lines(calibration),
            f"seam {path_seen_from(Path.cwd(), seam.source)} ({len(seam.points)} points), the "
            "input cell's error against the calibrated one / the calibrated cell's 2-sigma "
            "uncertainty (mm):",
            f"  at the default angles ({default} deg): max {1e3 * error[0].max():.3f} / "
            f"{1e3 * uncertainty[0].max():.3f}",
            f"  over the search range: max {1e3 * error.max():.3f} / "
            f"{1e3 * uncertainty.max():.3f}",
            *(f"note: {note}" for note in notes)]


def _check_round_trip(path: Path, geometry, readings: np.ndarray) -> None:
    """InputError unless the written cell file, read back, puts the table where the fit does
    at ``readings`` (to :data:`ROUND_TRIP_M`)."""
    from fsw_plan.cell.cell_file import load_cell
    from fsw_plan.cell.positioner_chain import table_pose
    rotation, origin = table_pose(geometry, readings)
    again_rotation, again_origin = load_cell(path).positioner.table_pose(readings)
    drift = max(np.abs(again_origin - origin).max(), np.abs(again_rotation - rotation).max())
    if drift > ROUND_TRIP_M:
        raise InputError(f"{path}: the written cell gives the table {drift:.2g} m off the fit "
                         "(not written)")
