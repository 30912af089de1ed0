"""``fsw-plan verify``: a plan folder welded on the simulated robot, uncompensated and
compensated, and the tool's error against the seam."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fsw_ident.cli import Progress, add_force_robot, number_in
from fsw_ident.files import check_new_folder, run_time, time_text
from fsw_plan.cell.robot_stiffness import load_stiffness_for, robot_warnings
from fsw_plan.cli.program import PROGRAM
from fsw_plan.weld.simulation import ForceProfile


def add_parser(commands) -> None:
    """Add ``verify`` to the sub-commands."""
    verify = commands.add_parser(
        "verify", help="weld a plan on the simulated robot: the tool's error against the seam",
        description="A simulated weld of a plan folder: at each seam point the arm under the "
                    "process force profile (plunge, dwell, traverse with the forging force "
                    "fluctuating at the spindle frequency, exit) reaches its exact static "
                    "equilibrium with the true stiffness, from the planned joint commands and "
                    "from the compensated ones, for the plan and the default poses.",
        epilog="exit codes: 0 done, 2 bad input (one line on stderr, nothing written)")
    verify.add_argument("plan_dir", type=Path, metavar="PLAN_DIR",
                        help="a folder written by fsw-plan --out")
    verify.add_argument("--stiffness", type=Path, required=True, metavar="TRUE.json",
                        help="the robot's true stiffness (what the simulated robot deflects by)")
    verify.add_argument("--compensate", type=Path, metavar="MODEL.json",
                        help="the stiffness the compensation believes (e.g. a fitted one; "
                             "default: the true stiffness)")
    verify.add_argument("--compare", type=Path, metavar="OTHER.json",
                        help="another stiffness to compensate with, beside --compensate (e.g. "
                             "a linear fit of the same recording): adds the welds 'default "
                             "compared' and 'plan compared'")
    verify.add_argument("--cell", type=Path,
                        help="the cell the plan was made for (default: the plan's own cell "
                             "file, summary.json's cell_file)")
    verify.add_argument("--true-cell", type=Path, metavar="TRUE.toml",
                        help="the cell as it really is, when it differs from the plan's (e.g. "
                             "a positioner off its drawing): the weld's error against the seam "
                             "where this cell has it")
    verify.add_argument("--out", type=Path,
                        help="new folder for the results (default: PLAN_DIR/verify)")
    add_profile_options(verify)
    add_force_robot(verify)
    verify.set_defaults(handler=run)


def add_profile_options(parser: argparse.ArgumentParser) -> None:
    """The options of the process force's fluctuation (verify's and record's)."""
    parser.add_argument("--fluctuation", type=number_in(float, 0.0, 0.99),
                        default=ForceProfile.fluctuation,
                        help="relative amplitude of the forging force's oscillation "
                             "(default: %(default)g)")
    parser.add_argument("--spindle-rpm", type=number_in(float, 0.0, 1e5),
                        default=60 * ForceProfile.spindle_hz,
                        help="spindle speed, the oscillation's frequency (default: %(default)g)")


def force_profile(args: argparse.Namespace) -> ForceProfile:
    """The force profile of :func:`add_profile_options`' options."""
    return ForceProfile(fluctuation=args.fluctuation, spindle_hz=args.spindle_rpm / 60)


def plan_and_truth(args: argparse.Namespace):
    """The plan table of ``args.plan_dir``, its cell (``args.cell`` or the plan's own), and the
    true stiffness ``args.stiffness`` for the cell's robot with its path (``--force-robot``:
    even when the file is for another robot)."""
    from fsw_plan.output.plan_folder import plan_folder_cell, read_plan_folder
    table, summary = read_plan_folder(args.plan_dir)
    cell = plan_folder_cell(args.plan_dir, summary, args.cell)
    truth, truth_path = load_stiffness_for(cell.robot, args.stiffness, args.force_robot)
    return table, cell, truth, truth_path


def run(args: argparse.Namespace) -> int:
    """Simulate the welds of a plan folder and write the results; a summary on stdout."""
    from fsw_plan.output.verification import verification_sources, write_verification
    from fsw_plan.weld.verify import verify_plan
    folder = args.plan_dir
    out = args.out if args.out is not None else folder / "verify"
    table, cell, truth, truth_path = plan_and_truth(args)
    model, model_path = ((truth, truth_path) if args.compensate is None
                         else load_stiffness_for(cell.robot, args.compensate, args.force_robot))
    compared, compared_path = ((None, None) if args.compare is None
                               else load_stiffness_for(cell.robot, args.compare,
                                                       args.force_robot))
    used = {truth_path: truth, model_path: model}
    if compared is not None:
        used[compared_path] = compared
    warnings = tuple(robot_warnings(cell.robot, used))
    true_cell = None
    if args.true_cell is not None:
        from fsw_plan.cell.cell_file import load_cell
        true_cell = load_cell(args.true_cell)
    check_new_folder(out)
    profile = force_profile(args)
    started, when = time.perf_counter(), run_time()
    welds, agreement = verify_plan(cell, table, folder, truth, model, profile,
                                   Progress(f"{PROGRAM} verify: welding", every_s=2.0),
                                   true_cell, compared)
    sources = verification_sources(out, folder, cell.source, truth_path, model_path,
                                   time.perf_counter() - started,
                                   time_text(when), warnings, args.true_cell, compared_path)
    result = write_verification(out, welds, agreement, table, sources, profile, cell,
                                round(when * 1e9))
    print(format_verification(result, out))
    for warning in warnings:
        print(f"{PROGRAM} verify: warning: {warning}", file=sys.stderr)
    return 0


def format_verification(summary: dict, out: Path) -> str:
    """The short report ``fsw-plan verify`` prints."""
    compensation = ("the true stiffness" if summary["compensation_stiffness_sha256"]
                    == summary["stiffness_sha256"] else summary["compensation_stiffness_file"])
    profile = summary["profile"]
    lines = [f"simulated weld of {summary['plan_folder']} on a robot of stiffness "
             f"{summary['stiffness_file']} (forging force +-{100 * profile['fluctuation']:g} % "
             f"at {60 * profile['spindle_hz']:g} rpm); compensation with {compensation}; "
             f"{summary['seconds']:.1f} s"
             + (f"; in the true cell {summary['true_cell_file']}" if "true_cell_file" in summary
                else "")
             + (f"; 'compared': compensation with {summary['compared_stiffness_file']}"
                if "compared_stiffness_file" in summary else ""),
             "error of the tool tip against the seam over the weld (mm):",
             f"  {'weld':<20} {'across the seam':>17} {'along the seam':>17} {'total':>17}",
             f"  {'':<20} {'max':>8} {'RMS':>8} {'max':>8} {'RMS':>8} {'max':>8} {'RMS':>8}"]
    for name, weld in summary["welds"].items():
        error = weld["error_mm"]
        lines.append(f"  {name:<20} " + " ".join(
            f"{error[part]['max']:8.3g} {error[part]['rms']:8.3g}"
            for part in ("across_seam", "travel", "total")))
    nominal = summary["nominal_forces"]
    lines += [f"at the nominal forces the exact equilibrium's deviation (mean "
              f"{nominal['exact_mean_deviation_mm']:.3f} mm) differs from the first-order one by "
              f"at most {100 * nominal['first_order']['max_relative_difference']:.2f} %, from "
              f"the plan's prediction by at most "
              f"{100 * nominal['plan_prediction']['max_relative_difference']:.2f} %",
              f"wrote {out}/: weld.csv weld.mcap weld.png verify.json"]
    return "\n".join(lines)
