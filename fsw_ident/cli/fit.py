"""``fsw-ident fit LOG...``: the joint stiffness K_theta with its uncertainty from the MCAP logs
of a static load test, optionally cross-validated by pose, written as a stiffness file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fsw_ident.cli.arguments import number_in
from fsw_ident.cli.options import (EXIT_CODES, add_fit_options, add_lock_timeout,
                                   add_log_options, equipment, fit_settings, log_stem, nominal_k,
                                   plateau_settings, topic_names, warn)
from fsw_ident.files.atomic_write import check_output_path
from fsw_ident.files.json_text import json_text
from fsw_ident.files.readable import check_readable
from fsw_ident.model.stiffness_file import read_stiffness, stiffness_document, write_stiffness

SUMMARY = "identify joint stiffness from static load test logs (or production welds)"


def add_parser(commands) -> None:
    fit = commands.add_parser("fit", help=SUMMARY,
                              description="Identify the joint stiffness K_theta, with its "
                                          "uncertainty, from MCAP logs of a static load test. "
                                          "Recordings without load plateaus are read as "
                                          "production welds (as fsw-ident monitor reads them): "
                                          "the traverse's samples, window by window, with the "
                                          "process force's fluctuation as the load, about the "
                                          "--prior's stiffness (default: the robot's nominal "
                                          "one).",
                              epilog=EXIT_CODES)
    add_log_options(fit)
    fit.add_argument("-o", "--out", type=Path,
                     help="stiffness file to write (default: the first log's name with "
                          ".stiffness.json for .mcap, in the current folder); an existing file "
                          "is never overwritten")
    add_fit_options(fit, "the wrench frame")
    fit.add_argument("--prior", type=Path,
                     help="stiffness file that supplies the joints the data cannot identify")
    fit.add_argument("--cv", type=number_in(int, 2, 1000), metavar="K",
                     help="also K-fold cross-validation by pose: each fold's poses predicted by "
                          "a fit of the others, and the spread of each k_i over the folds")
    fit.add_argument("--plot", type=Path, metavar="FILE.png",
                     help="per joint, the joint-side deflection beyond its high-load slope "
                          "against the gearbox torque, with what each fitted law predicts")
    fit.add_argument("--json", action="store_true", help="the stiffness document on stdout")
    fit.add_argument("--history", type=Path, metavar="DIR",
                     help="also add the stiffness file to this calibration history (created "
                          "for the first calibration) as a load test compared with nothing; "
                          "recalibrate and monitor then compare with it")
    add_lock_timeout(fit)
    fit.set_defaults(handler=run)


def default_stiffness_name(log: Path) -> Path:
    """The fit's default output, in the current folder: the first log's whole stem, then
    ``.stiffness.json`` (``run.2026-12.mcap`` -> ``run.2026-12.stiffness.json``)."""
    return Path(f"{log_stem(log)}.stiffness.json")


def run(args: argparse.Namespace) -> int:
    from fsw_ident.cli.reports import cross_validation_table, fit_table, joint_model_table
    from fsw_ident.fit.validation import cross_validate
    from fsw_ident.lifecycle.calibration import (calibrate_recording, json_numbers,
                                                 read_test_recording, without_load_plateaus)
    from fsw_ident.model.robot import load_robot
    robot = load_robot(args.robot)
    prior, forced = None, []
    if args.prior is not None:
        prior = read_stiffness(args.prior).for_robot(robot, f"prior {args.prior}",
                                                     args.force_robot)
        forced = prior.forced_robot_warnings(robot, f"prior {args.prior}")
    check_readable(args.logs, "log")
    out = args.out or default_stiffness_name(args.logs[0])
    check_output_path(out, "-o")
    if args.history is not None:
        from fsw_ident.lifecycle.history import history_for_robot
        history_for_robot(args.history, robot.name)       # before anything is fitted
    if args.plot is not None:
        check_output_path(args.plot, "--plot")
    recording = read_test_recording(args.logs, robot, topic_names(args), args.setup,
                                    plateau_settings(args), args.time, args.crc_check)
    if without_load_plateaus(recording):
        return _fit_welds(args, robot, prior, forced, out)
    calibration = calibrate_recording(recording, robot, args.target_frame, fit_settings(args),
                                      prior, args.prior, equipment(args), args.accept_residuals,
                                      force_robot=args.force_robot)
    stiffness = calibration.stiffness(out.absolute().parent)
    stiffness.metadata["warnings"] += forced
    warn(calibration.warnings + forced)
    cv = None
    if args.cv is not None:
        print(f"fsw-ident fit: {args.cv}-fold cross-validation by pose", file=sys.stderr)
        cv = cross_validate(calibration.linear_observations, calibration.robot,
                            fit_settings(args), args.cv)
        stiffness.metadata["cross_validation"] = {
            "folds": [[p + 1 for p in fold] for fold in cv.folds],
            "k_theta": json_numbers(cv.k_theta), "identified": cv.identified.tolist(),
            "jackknife_std": json_numbers(cv.jackknife_std),
            "held_out_rms": [{setup: s.rms for setup, s in held.items()}
                             for held in cv.held_out]}
    if args.json:
        print(json_text(stiffness_document(stiffness)))
    else:
        print(fit_table(calibration, nominal_k(robot)))
        models = joint_model_table(calibration)
        if models:
            print("\n" + models)
        if cv is not None:
            k_std = calibration.result.k_std
            print("\n" + cross_validation_table(
                cv, robot.joint_names, k_std if k_std.ndim == 1 else np.diag(k_std)))
    if args.plot is not None:
        from fsw_ident.cli.plots import joint_model_plot
        joint_model_plot(args.plot, calibration)
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    _written(args, out, stiffness, calibration)
    if args.history is not None:
        _add_to_history(args, calibration, robot.name, out, forced)
    return 0


def _written(args: argparse.Namespace, out: Path, stiffness, calibration,
             identified_only: bool = True) -> int:
    """Write the stiffness file (refused, with ``identified_only``, when the fit leaves a
    joint unidentified) and say where."""
    if identified_only:
        calibration.require_identified("no stiffness file written (--prior FILE takes such "
                                       "joints from a previous calibration)")
    write_stiffness(out, stiffness, option="-o")
    if not args.json:
        print(f"wrote {out}" + ("" if args.out else
                                f" in the current folder ({Path.cwd()}); -o FILE to choose"))
    return 0


#: Options of a load test's fit that a fit of welds does not take, and why.
_LOAD_TEST_ONLY = {"cv": "--cv (folds by pose)", "plot": "--plot (the joint laws)",
                   "joint_model": "--joint-model",
                   "history": "--history (its entries are load tests; monitor --history adds "
                              "welds)"}


def _fit_welds(args: argparse.Namespace, robot, prior, forced: list[str], out: Path) -> int:
    """``fit`` of weld recordings (no load plateaus): the stiffness the welds identify, about
    the prior's stiffness or the robot's nominal one."""
    from fsw_ident.cli.monitor import SETUP_CHOICES
    from fsw_ident.cli.reports import weld_fit_table
    from fsw_ident.errors import InputError
    from fsw_ident.lifecycle.weld_calibration import calibrate_welds
    from fsw_ident.model.stiffness_file import nominal_stiffness_path
    given = [option for key, option in _LOAD_TEST_ONLY.items() if getattr(args, key)]
    if args.model == "full":               # auto, the default, is the linear one for welds
        given.append("--model full")
    if given:
        raise InputError(f"{args.logs[0]}: no load plateaus, so read as weld recordings, which "
                         f"are fitted with the diagonal linear model only: leave out "
                         f"{', '.join(given)}")
    reference_path = args.prior or nominal_stiffness_path(robot.source)
    if prior is None:
        if not reference_path.is_file():
            raise InputError(f"{args.logs[0]}: weld recordings are fitted about a reference "
                             f"stiffness, and robot {robot.name} has no nominal stiffness file "
                             f"({reference_path}): give one with --prior FILE")
        prior_k = read_stiffness(reference_path).for_robot(robot, f"stiffness {reference_path}")
    else:
        prior_k = prior
    if not prior_k.is_diagonal:
        raise InputError(f"stiffness {reference_path}: weld recordings are fitted about a "
                         "diagonal stiffness, not a full K_theta")
    calibration = calibrate_welds(args.logs, robot, prior_k, reference_path, equipment(args),
                                  fit_settings(args), topic_names(args), args.target_frame,
                                  SETUP_CHOICES[args.setup], args.time, args.crc_check,
                                  folder=out.absolute().parent)
    stiffness = calibration.stiffness
    stiffness.metadata["warnings"] += forced
    warn(calibration.warnings + forced)
    if args.json:
        print(json_text(stiffness_document(stiffness)))
    else:
        print(weld_fit_table(calibration, nominal_k(robot), from_prior=prior is not None))
    return _written(args, out, stiffness, calibration, identified_only=prior is None)


def _add_to_history(args: argparse.Namespace, calibration, robot_name: str, out: Path,
                    forced: list[str]) -> None:
    """Append the fit to ``args.history`` (its sources seen from the history's folder; with the
    ``forced`` robot's warnings); if that fails, the stiffness file just written is removed
    again (nothing half-done)."""
    from fsw_ident.lifecycle.history import append_calibration
    from fsw_ident.lifecycle.recalibration import load_test_entry
    stiffness = calibration.stiffness(args.history)
    stiffness.metadata["warnings"] += forced
    entry = {**load_test_entry(calibration, stiffness), "previous": None, "changes": [],
             "drifted": [], "stiffness_warnings": stiffness.metadata["warnings"]}
    try:
        path = append_calibration(
            args.history, stiffness, robot_name, entry, args.lock_timeout,
            on_wait=lambda: print(f"fsw-ident fit: waiting for another writer of "
                                  f"{args.history}", file=sys.stderr))
    except BaseException:
        out.unlink(missing_ok=True)
        raise
    print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
