"""``fsw-ident recalibrate LOG... --history DIR``: fit the new logs, compare each joint with the
previous calibration, add the new file to the history and alarm on drift (exit code 4)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fsw_ident.cli.options import (EXIT_CODES, add_drift_options, add_fit_options,
                                   add_log_options, equipment, fit_settings, nominal_k,
                                   plateau_settings, topic_names, warn)
from fsw_ident.errors import DriftAlarm, InputError, UnidentifiableError
from fsw_ident.files.provenance import file_sha256, path_seen_from
from fsw_ident.lifecycle.history import append_calibration, history_for_robot
from fsw_ident.lifecycle.recalibration import (DRIFTED, NOT_IDENTIFIED, change_entries,
                                               change_table, compare_calibrations,
                                               compared_basis, load_test_entry)
from fsw_ident.model.stiffness_file import read_stiffness

SUMMARY = "fit new logs, compare with the previous calibration, alarm on drift"


def add_parser(commands) -> None:
    recalibrate = commands.add_parser(
        "recalibrate", help=SUMMARY,
        description="Fit the new logs (typically the short recalibration protocol), compare "
                    "each joint with the previous calibration (z = change over the combined "
                    "standard deviation), add the new file to the history (never overwriting) "
                    "and exit 4 when a joint drifted: |z| above --z-threshold and the change "
                    "above --max-change.", epilog=EXIT_CODES)
    add_log_options(recalibrate)
    recalibrate.add_argument("--history", type=Path, required=True, metavar="DIR",
                             help="history folder (created for the first calibration)")
    recalibrate.add_argument("--previous", type=Path, metavar="STIFFNESS",
                             help="the calibration to compare with (default: the history's "
                                  "latest; needed for the first)")
    add_fit_options(recalibrate, "the previous calibration's target_frame")
    add_drift_options(recalibrate)
    recalibrate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from fsw_ident.cli.reports import fit_table
    from fsw_ident.lifecycle.calibration import calibrate
    from fsw_ident.model.robot import load_robot
    robot = load_robot(args.robot)
    history = history_for_robot(args.history, robot.name)
    compared_with_latest = None
    if args.previous is not None:
        previous_path = args.previous
        previous = read_stiffness(previous_path)
    elif (latest := history.latest()) is not None:
        previous_path, previous = latest
        compared_with_latest = previous_path.name
    else:
        raise InputError(f"history {args.history}: no calibrations yet; give --previous "
                         "STIFFNESS (e.g. the robot's nominal stiffness) for the first")
    previous = previous.for_robot(robot, f"previous calibration {previous_path}",
                                  args.force_robot)
    robot_warnings = previous.forced_robot_warnings(robot,
                                                    f"previous calibration {previous_path}")
    warn(robot_warnings)
    target_frame = args.target_frame or previous.metadata.get("target_frame")
    calibration = calibrate(args.logs, robot, topic_names(args), target_frame, args.setup,
                            fit_settings(args), plateau_settings(args), previous,
                            previous_path, equipment(args), args.time, args.accept_residuals,
                            args.crc_check, args.force_robot)
    warn(calibration.warnings)
    stiffness = calibration.stiffness(args.history)
    changes = compare_calibrations(previous, stiffness, args.z_threshold, args.max_change)
    print(fit_table(calibration, nominal_k(robot)))
    basis = compared_basis(previous, stiffness)
    print(f"\nagainst the previous calibration {previous_path} (drift: |z| > "
          f"{args.z_threshold:g} and |change| > {100 * args.max_change:g} %; {basis}):")
    print(change_table(changes))
    drifted = [c.name for c in changes if c.status == DRIFTED]
    unidentified = [c.name for c in changes if c.status == NOT_IDENTIFIED]
    entry = {**load_test_entry(calibration, stiffness),
             "previous": (compared_with_latest if compared_with_latest is not None
                          else path_seen_from(args.history, previous_path)),
             "previous_sha256": file_sha256(previous_path),
             "changes": change_entries(changes),
             "drifted": drifted, "stiffness_warnings": robot_warnings}
    path = append_calibration(
        args.history, stiffness, robot.name, entry, args.lock_timeout,
        on_wait=lambda: print(f"fsw-ident recalibrate: waiting for another recalibration of "
                              f"{args.history}", file=sys.stderr),
        compared_with_latest=compared_with_latest)
    print(f"wrote {path}")
    if drifted:
        details = ", ".join(f"{c.name} {100 * c.change:+.1f} % (z = {c.z:.1f})"
                            for c in changes if c.status == DRIFTED)
        raise DriftAlarm(f"stiffness drifted: {details}"
                         + (f"; not identified: {', '.join(unidentified)}" if unidentified
                            else ""))
    if unidentified:
        raise UnidentifiableError(
            f"the new logs cannot identify {', '.join(unidentified)}: carried over from "
            f"{previous_path} (marked from_prior), no verdict on them")
    return 0
