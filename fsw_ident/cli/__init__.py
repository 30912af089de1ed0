"""``fsw-ident``: identification of joint stiffness from static load tests.

* ``fsw-ident fit LOG...``: joint stiffness with its uncertainty from MCAP logs;
* ``fsw-ident inspect LOG...``: topics, rates, frames, poses and plateaus of a recording;
* ``fsw-ident validate STIFFNESS LOG...``: how well a stiffness predicts measured deflections;
* ``fsw-ident design``: how well a protocol will identify the stiffness, before it runs;
* ``fsw-ident recalibrate LOG... --history DIR``: fit, compare with the previous calibration,
  alarm on drift (exit code 4);
* ``fsw-ident history DIR``: the calibrations of a history, and each k_i over time;
* ``fsw-ident simulate``: a protocol run on the virtual rig (simulated sensor on a virtual CAN bus);
* ``fsw-ident acquire``: record the F/T sensor over CAN into MCAP;
* ``fsw-ident robot [FILE]``: joints, limits, frames and TCP of a robot description.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident import __version__
from fsw_ident.logs import cdr
from fsw_ident.rig import netcan
from fsw_ident.files.atomic_write import atomic_output, check_output_path, os_error, write_text_atomic
from fsw_ident.cli.arguments import check_readable, non_negative_int, number_in
from fsw_ident.cli.running import Progress, quiet_library_logs, run_command
from fsw_ident.errors import DriftAlarm, InputError, UnidentifiableError
from fsw_ident.files.digest import file_sha256
from fsw_ident.rig.ft_calibration import SensorCalibration, read_calibration
from fsw_ident.lifecycle.history import append_calibration, read_history
from fsw_ident.lifecycle.recalibration import (DRIFTED, NOT_IDENTIFIED, change_table, compare_calibrations,
                                     diagonal_values, identified_joints, same_sensor)
from fsw_ident.files.shipped import DEFAULT_PROTOCOL, DEFAULT_ROBOT, DEFAULT_SENSOR, data_path
from fsw_ident.model.stiffness_file import (nominal_stiffness_path, read_stiffness,
                                      stiffness_document, write_stiffness)

if TYPE_CHECKING:                # the heavy modules are imported where a command uses them
    from fsw_ident.fit.experiment_design import Design, NoiseModel
    from fsw_ident.rig.load_test import LoadProtocol
    from fsw_ident.logs.plateaus import PlateauSettings
    from fsw_ident.logs.recording import Recording, TopicNames
    from fsw_ident.model.robot import RobotModel
    from fsw_ident.fit.stiffness_fit import FitSettings
    from fsw_ident.fit.systematic_uncertainty import Equipment

PROGRAM = "fsw-ident"

#: Limits of the options (stated in --help): the longest plateau, the most candidate poses, the
#: longest acquisition and the fastest sample rate asked of the sensor.
MAX_HOLD_S = 3600.0
MAX_CANDIDATES = 10_000
MAX_DURATION_S = 86_400.0
MAX_RATE_HZ = 100_000.0
MIN_BITRATE, MAX_BITRATE = 5_000, 1_000_000
#: python-can interfaces on which a simulated sensor can share the bus with the host.
SOFTWARE_BUSES = ("virtual", "udp_multicast")
#: Below this share of the requested rate, acquire says that the rate was not achieved.
RATE_SHORTFALL = 0.98

EXIT_CODES = ("exit codes: 0 done; 2 bad input (one line on stderr); 3 the data or the protocol "
              "cannot identify a joint; 4 recalibrate: a joint drifted")


#: The commands and their one-line summaries (what `fsw-ident --help` lists).
SUMMARIES = {
    "robot": "show the joints, limits and frames of a robot",
    "fit": "identify joint stiffness from static load test logs",
    "validate": "how well a stiffness file predicts measured deflections",
    "design": "predict how well a protocol identifies the stiffness, or choose poses",
    "recalibrate": "fit new logs, compare with the previous calibration, alarm on drift",
    "history": "list the calibrations of a history and plot each k_i over time",
    "inspect": "topics, rates, frames, poses and plateaus",
    "simulate": "run a protocol on the virtual rig",
    "acquire": "record the F/T sensor over CAN into MCAP",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command (``command`` None), or of one: the others are then listed
    with their summary only, so that ``--help`` and ``--version`` import none of the heavy
    modules the options name (cvxpy, Pinocchio, matplotlib, python-can)."""
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0],
                                     epilog=EXIT_CODES)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, add_command in _COMMAND_PARSERS.items():
        if command is None or command == name:
            add_command(commands)
        else:
            commands.add_parser(name, help=SUMMARIES[name])
    return parser


def _robot_parser(commands) -> None:
    robot = commands.add_parser("robot", help=SUMMARIES["robot"],
                                description="Show the joints, limits, frames and TCP of a robot "
                                            "as the toolkit reads them.")
    robot.add_argument("file", nargs="?", type=Path, default=DEFAULT_ROBOT,
                       help="URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    robot.add_argument("--json", action="store_true", help="one JSON object on stdout")
    robot.set_defaults(handler=robot_command)


def _fit_parser(commands) -> None:
    fit = commands.add_parser("fit", help=SUMMARIES["fit"],
                              description="Identify the joint stiffness K_theta, with its "
                                          "uncertainty, from MCAP logs of a static load test.",
                              epilog=EXIT_CODES)
    _add_log_options(fit)
    fit.add_argument("-o", "--out", type=Path,
                     help="stiffness file to write (default: the first log's name with "
                          ".stiffness.json for .mcap, in the current folder); an existing file "
                          "is never overwritten")
    _add_fit_options(fit, "the wrench frame")
    fit.add_argument("--prior", type=Path,
                     help="stiffness file that supplies the joints the data cannot identify")
    fit.add_argument("--cv", type=number_in(int, 2, 1000), metavar="K",
                     help="also K-fold cross-validation by pose: each fold's poses predicted by "
                          "a fit of the others, and the spread of each k_i over the folds")
    fit.add_argument("--json", action="store_true", help="the stiffness document on stdout")
    fit.set_defaults(handler=fit_command)


def _validate_parser(commands) -> None:
    validate = commands.add_parser(
        "validate", help=SUMMARIES["validate"],
        description="Predict every loaded plateau's deflection with the file's K_theta and "
                    "compare with the measurement: RMS and max error per pose and overall, "
                    "against the noise of the measurement and the robot's nominal stiffness. "
                    "Use logs the fit did not use (held out).", epilog=EXIT_CODES)
    validate.add_argument("stiffness", type=Path, metavar="STIFFNESS", help="stiffness file")
    _add_log_options(validate)
    _add_setup_options(validate, "the file's target_frame, else the wrench frame")
    validate.add_argument("--plot", type=Path,
                          help="PNG of predicted against measured (default: "
                               "STIFFNESS.LOG.validation.png beside the stiffness file, LOG the "
                               "first log's name); an existing file is never overwritten")
    validate.add_argument("--json", action="store_true", help="one JSON object on stdout")
    validate.set_defaults(handler=validate_command)


def _design_parser(commands) -> None:
    from fsw_ident.fit.experiment_design import CRITERIA
    from fsw_ident.rig.ft_sensor import GaugeModel
    from fsw_ident.rig.load_test import MeasurementNoise
    design = commands.add_parser(
        "design", help=SUMMARIES["design"],
        description="Before anything runs: the predicted standard deviation of each k_i of a "
                    "protocol (information matrix of the fit's own rows and weights, with the "
                    "sensor's and the deflection measurement's noise), the expected deflection "
                    "against that noise, and the joints it cannot identify. With --poses N, "
                    "choose N poses inside the joint limits and write a protocol.",
        epilog=EXIT_CODES)
    design.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                        help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    design.add_argument("--protocol", type=Path, default=DEFAULT_PROTOCOL,
                        help="protocol TOML: poses, loads, timing, rates (default: the shipped "
                             "static-full.toml)")
    design.add_argument("--sensor", type=Path,
                        help="F/T sensor calibration (.cal; default: the protocol's); loads "
                             "beyond its range are scaled down to it")
    design.add_argument("--stiffness", type=Path,
                        help="the stiffness assumed (default: the robot's nominal stiffness)")
    _add_setup_options(design, "the protocol's target_frame")
    _add_max_relative_std(design)
    noise = MeasurementNoise()
    design.add_argument("--gauge-noise-counts", type=number_in(float, 0.0, 1e4), default=GaugeModel.noise_counts,
                        help="white noise of each strain gauge, ADC counts, mapped to N and N*m "
                             f"by the sensor's matrix (default: {GaugeModel.noise_counts:g})")
    design.add_argument("--force-noise-n", type=number_in(float, 0.0, 1e5, low_open=True),
                        help="per-sample force noise, N (instead of the gauge model)")
    design.add_argument("--torque-noise-nm", type=number_in(float, 0.0, 1e4, low_open=True),
                        help="per-sample moment noise, N*m (instead of the gauge model)")
    design.add_argument("--deflection-noise-urad", type=number_in(float, 0.0, 1e6, low_open=True),
                        default=1e6 * noise.deflection_rad,
                        help="per-sample noise of the joint-side deflection, urad "
                             f"(default: {1e6 * noise.deflection_rad:g})")
    design.add_argument("--tracker-noise-um", type=number_in(float, 0.0, 1e6, low_open=True),
                        default=1e6 * noise.tracker_m,
                        help="per-sample noise of the tracker per axis, um "
                             f"(default: {1e6 * noise.tracker_m:g})")
    design.add_argument("--poses", type=number_in(int, 1, MAX_CANDIDATES), metavar="N",
                        help="choose N poses from random candidates inside the joint limits and "
                             f"write them as a protocol (--out); at most {MAX_CANDIDATES}")
    design.add_argument("--candidates", type=number_in(int, 1, MAX_CANDIDATES), default=300,
                        help=f"candidate poses to choose from (default: 300, at most "
                             f"{MAX_CANDIDATES})")
    design.add_argument("--criterion", choices=CRITERIA, default="d-optimal",
                        help="d-optimal (largest determinant of the information) or worst "
                             "(smallest worst relative std) (default: d-optimal)")
    design.add_argument("--seed", type=non_negative_int, default=0, help="seed of the candidates (default: 0)")
    design.add_argument("-o", "--out", type=Path,
                        help="protocol TOML to write with --poses (never overwritten)")
    design.add_argument("--json", action="store_true", help="one JSON object on stdout")
    design.set_defaults(handler=design_command)


def _recalibrate_parser(commands) -> None:
    recalibrate = commands.add_parser(
        "recalibrate", help=SUMMARIES["recalibrate"],
        description="Fit the new logs (typically the short recalibration protocol), compare "
                    "each joint with the previous calibration (z = change over the combined "
                    "standard deviation), add the new file to the history (never overwriting) "
                    "and exit 4 when a joint drifted: |z| above --z-threshold and the change "
                    "above --max-change.", epilog=EXIT_CODES)
    _add_log_options(recalibrate)
    recalibrate.add_argument("--history", type=Path, required=True, metavar="DIR",
                             help="history folder (created for the first calibration)")
    recalibrate.add_argument("--previous", type=Path, metavar="STIFFNESS",
                             help="the calibration to compare with (default: the history's "
                                  "latest; needed for the first)")
    _add_fit_options(recalibrate, "the previous calibration's target_frame")
    recalibrate.add_argument("--max-change", type=number_in(float, 0.0, 100.0), default=0.10,
                             help="relative change of a k that matters (default: 0.10; 0: "
                                  "every significant change is an alarm)")
    recalibrate.add_argument("--z-threshold", type=number_in(float, 0.0, 1e6, low_open=True),
                             default=3.0,
                             help="|z| beyond which a change is significant (default: 3)")
    recalibrate.add_argument("--lock-timeout", type=number_in(float, 0.0, 86400.0),
                             default=60.0, metavar="S",
                             help="how long to wait for another recalibration of the same "
                                  "history, 0 .. 86400 s (default: 60 s)")
    recalibrate.set_defaults(handler=recalibrate_command)


def _history_parser(commands) -> None:
    history = commands.add_parser(
        "history", help=SUMMARIES["history"],
        description="List the calibrations of a history folder and plot each k_i over them "
                    "with its 95 % interval.", epilog=EXIT_CODES)
    history.add_argument("folder", type=Path, metavar="DIR", help="history folder")
    history.add_argument("--plot", type=Path,
                         help="PNG to write (default: DIR/history-N.png, N the latest "
                              "calibration's number: a new calibration gets a new plot, a "
                              "rerun finds its plot there); an existing file is never "
                              "overwritten")
    history.set_defaults(handler=history_command)


def _inspect_parser(commands) -> None:
    inspect = commands.add_parser("inspect", help=SUMMARIES["inspect"],
                                  description="Show what a recording holds: topics, rates, "
                                              "frames, and the poses and load plateaus found.")
    _add_log_options(inspect)
    inspect.add_argument("--target-frame",
                         help="frame whose origin the tracker target is (default: the wrench "
                              "frame); with it the frame and residual checks of fit run")
    inspect.add_argument("--json", action="store_true", help="one JSON object on stdout")
    inspect.set_defaults(handler=inspect_command)


def _simulate_parser(commands) -> None:
    simulate = commands.add_parser(
        "simulate", help=SUMMARIES["simulate"],
        description="Run an identification protocol on the virtual rig: the robot deflects by the "
                    "true stiffness; the wrench is measured by a simulated sensor over a virtual "
                    "CAN bus and the acquisition, as on hardware. Writes NAME.mcap and "
                    "NAME.simulation.json into the output folder.")
    simulate.add_argument("--protocol", type=Path, default=DEFAULT_PROTOCOL,
                          help="protocol TOML (default: the shipped static-full.toml)")
    simulate.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                          help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    simulate.add_argument("--truth", type=Path,
                          help="the true stiffness (default: the robot's nominal stiffness)")
    simulate.add_argument("--out", type=Path, required=True, help="output folder")
    simulate.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default: 0)")
    simulate.set_defaults(handler=simulate_command)


def _acquire_parser(commands) -> None:
    acquire = commands.add_parser(
        "acquire", help=SUMMARIES["acquire"],
        description="Read the sensor's configuration over CAN, tare it, poll it and write "
                    "/ft_sensor/wrench into MCAP. With --interface virtual (the default) a "
                    "simulated sensor answers on the virtual bus unless --no-simulated-sensor. "
                    "The file appears when the recording ends (Ctrl-C ends it early and keeps "
                    "what was recorded).")
    acquire.add_argument("--interface", default="virtual",
                         help="python-can interface: virtual, socketcan, pcan, kvaser, ...; "
                              "'config' uses python-can's configuration file (default: virtual)")
    acquire.add_argument("--channel", default="fsw-can0", help="bus channel (default: fsw-can0)")
    acquire.add_argument("--bitrate", type=number_in(int, MIN_BITRATE, MAX_BITRATE),
                         default=1_000_000,
                         help=f"bit/s, classical CAN: {MIN_BITRATE} .. {MAX_BITRATE} "
                              "(default: 1000000)")
    acquire.add_argument("--base-id", type=number_in(int, 0, netcan.MAX_BASE_ID), default=0x7F,
                         help=f"the sensor's base id, 0 .. {netcan.MAX_BASE_ID:#x} "
                              "(default: 0x7f)")
    acquire.add_argument("--rate", type=number_in(float, 0.0, MAX_RATE_HZ, low_open=True),
                         default=1000.0,
                         help=f"samples/s asked for, > 0 and <= {MAX_RATE_HZ:g}; the bus or the "
                              "sensor may allow fewer, which is then said (default: 1000)")
    acquire.add_argument("--duration", type=number_in(float, 0.0, MAX_DURATION_S, low_open=True),
                         default=10.0,
                         help=f"seconds, > 0 and <= {MAX_DURATION_S:g} (default: 10)")
    acquire.add_argument("--simulated-sensor", action=argparse.BooleanOptionalAction,
                         help="start a simulated sensor on the bus (default: only with "
                              "--interface virtual); --no-simulated-sensor talks to whatever "
                              "answers there; possible on virtual and udp_multicast")
    acquire.add_argument("--frame-id", default="ft_sensor",
                         help="header.frame_id of the wrench (default: ft_sensor)")
    acquire.add_argument("--sensor", type=Path,
                         help="calibration of the simulated sensor (only with a simulated "
                              "sensor; a real one reports its own counts per unit; default: "
                              "the shipped sensor)")
    acquire.add_argument("--out", type=Path, required=True,
                         help="MCAP file to write; an existing file is never overwritten")
    acquire.set_defaults(handler=acquire_command)


_COMMAND_PARSERS = {"robot": _robot_parser, "fit": _fit_parser, "validate": _validate_parser,
                    "design": _design_parser, "recalibrate": _recalibrate_parser,
                    "history": _history_parser, "inspect": _inspect_parser,
                    "simulate": _simulate_parser, "acquire": _acquire_parser}


def _add_log_options(parser: argparse.ArgumentParser) -> None:
    from fsw_ident.logs.recording import TIME_SOURCES, TopicNames
    defaults = TopicNames()
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="MCAP files")
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                        help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    for name in ("joint_states", "wrench", "joint_deflection", "tracker"):
        parser.add_argument(f"--{name.replace('_', '-')}-topic", dest=f"{name}_topic",
                            default=getattr(defaults, name), metavar="TOPIC",
                            help=f"(default: {getattr(defaults, name)})")
    parser.add_argument("--min-hold", type=number_in(float, 0.0, MAX_HOLD_S, low_open=True),
                        metavar="S",
                        help=f"shortest load plateau, > 0 and <= {MAX_HOLD_S:g} s (default: 1, "
                             "or shorter when every hold of the recording is)")
    parser.add_argument("--time", choices=TIME_SOURCES, default="auto",
                        help="the messages' time: header stamps, the recorder's log time, or "
                             "auto (header stamps unless zero or on another clock; default)")
    parser.add_argument("--crc-check", action=argparse.BooleanOptionalAction, default=True,
                        help="refuse a file whose chunk, summary or data CRC does not match "
                             "(default); --no-crc-check reads it with a warning, which goes into "
                             "the stiffness file")


def _add_setup_options(parser: argparse.ArgumentParser, target_default: str) -> None:
    from fsw_ident.lifecycle.calibration import SETUPS
    parser.add_argument("--target-frame",
                        help="frame whose origin the tracker target is (default: "
                             f"{target_default})")
    parser.add_argument("--setup", choices=SETUPS, default="auto",
                        help="deflection data to use: auto (all present), joint or tracker")


def _add_max_relative_std(parser: argparse.ArgumentParser) -> None:
    from fsw_ident.fit.stiffness_fit import FitSettings
    parser.add_argument("--max-relative-std", type=number_in(float, 0.0, 1e3, low_open=True),
                        default=FitSettings.max_relative_std,
                        help="largest relative std of an identified k (default: 0.3)")


def _add_fit_options(parser: argparse.ArgumentParser, target_default: str) -> None:
    from fsw_ident.lifecycle.calibration import EQUIPMENT_DEFAULTS
    from fsw_ident.fit.stiffness_fit import MODELS
    _add_setup_options(parser, target_default)
    parser.add_argument("--accept-residuals", action="store_true",
                        help="write the stiffness even when the residuals are many times the "
                             "plateaus' scatter (the warning goes into the file)")
    parser.add_argument("--model", choices=MODELS, default="diagonal",
                        help="diagonal K_theta, or full (symmetric positive definite)")
    _add_max_relative_std(parser)
    parser.add_argument("--sensor", type=Path, metavar="FILE.cal",
                        help="the F/T sensor's calibration file: its serial and sha256 go into "
                             "the stiffness file's sources, its AccuracyPercent into the Type B "
                             "uncertainty")
    parser.add_argument("--ft-accuracy-percent", type=number_in(float, 0.0, 1e6), metavar="U95",
                        help="expanded (95 %%) relative uncertainty of the F/T calibration, "
                             "percent (default: the --sensor file's AccuracyPercent, else "
                             f"{EQUIPMENT_DEFAULTS['ft_accuracy_percent']:g})")
    parser.add_argument("--tracker-mpe-ppm", type=number_in(float, 0.0, 1e6),
                        default=EQUIPMENT_DEFAULTS["tracker_mpe_ppm"], metavar="PPM",
                        help="maximum permissible length error of the tracker per metre, um/m "
                             "(default: %(default)g)")
    parser.add_argument("--encoder-resolution-urad", type=number_in(float, 0.0, 1e6),
                        default=EQUIPMENT_DEFAULTS["encoder_resolution_urad"], metavar="URAD",
                        help="resolution of the link-side encoders, urad (default: %(default)g, "
                             "26 bit)")
    parser.add_argument("--gravity-uncertainty", type=number_in(float, 0.0, 1e6),
                        default=EQUIPMENT_DEFAULTS["gravity_uncertainty"], metavar="FRACTION",
                        help="relative standard uncertainty of the robot model's gravity torque "
                             "(default: %(default)g)")


def _equipment(args: argparse.Namespace) -> Equipment:
    """The Type B inputs of fit and recalibrate from their options."""
    from fsw_ident.lifecycle.calibration import equipment_uncertainty
    calibration = read_calibration(args.sensor) if args.sensor is not None else None
    return equipment_uncertainty(calibration, args.ft_accuracy_percent, args.tracker_mpe_ppm,
                                 args.encoder_resolution_urad, args.gravity_uncertainty)


def _topics(args: argparse.Namespace) -> TopicNames:
    from fsw_ident.logs.recording import TopicNames
    return TopicNames(args.joint_states_topic, args.wrench_topic, args.joint_deflection_topic,
                      args.tracker_topic)


def _nominal(robot: RobotModel) -> dict[str, float]:
    path = nominal_stiffness_path(robot.source)
    if not path.is_file():
        return {}
    nominal = read_stiffness(path)
    return dict(zip(nominal.joint_names, nominal.k_theta.tolist())) if nominal.is_diagonal else {}


def _plateau_settings(args: argparse.Namespace) -> PlateauSettings:
    """--min-hold given: that hold exactly; else the default, adapted to the recording's holds."""
    from fsw_ident.logs.plateaus import PlateauSettings
    if args.min_hold is None:
        return PlateauSettings()
    return PlateauSettings(min_hold_s=args.min_hold, adapt_hold=False)


def _read(args: argparse.Namespace, **requirements) -> Recording:
    from fsw_ident.logs.recording_stream import read_recording
    return read_recording(args.logs, _topics(args), time_source=args.time,
                          check_crc=args.crc_check, **requirements)


def _fit_settings(args: argparse.Namespace) -> FitSettings:
    from fsw_ident.fit.stiffness_fit import FitSettings
    return FitSettings(model=args.model, max_relative_std=args.max_relative_std)


def _warn(warnings: list[str]) -> None:
    for warning in warnings:
        print(f"fsw-ident: warning: {warning}", file=sys.stderr)


def _log_stem(log: Path) -> str:
    """A log's whole name without ``.mcap`` (``run.2026-12.mcap`` -> ``run.2026-12``)."""
    name = log.name
    return name[:-len(".mcap")] if name.lower().endswith(".mcap") else name


def default_stiffness_name(log: Path) -> Path:
    """The fit's default output, in the current folder: the first log's whole stem, then
    ``.stiffness.json`` (``run.2026-12.mcap`` -> ``run.2026-12.stiffness.json``)."""
    return Path(f"{_log_stem(log)}.stiffness.json")


def default_validation_plot(stiffness: Path, log: Path) -> Path:
    """validate's default plot, beside the stiffness file, named by the stiffness file and the
    first held-out log, so that one stiffness validated on several logs gets a plot per log
    (``k.json``, ``held.mcap`` -> ``k.held.validation.png``)."""
    return stiffness.with_name(f"{stiffness.name.removesuffix('.json')}.{_log_stem(log)}"
                               ".validation.png")


def fit_command(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.calibration import calibrate, json_numbers
    from fsw_ident.cli.reports import cross_validation_table, fit_table
    from fsw_ident.model.robot import load_robot
    from fsw_ident.fit.validation import cross_validate
    robot = load_robot(args.robot)
    prior = read_stiffness(args.prior) if args.prior is not None else None
    check_readable(args.logs, "log")
    out = args.out or default_stiffness_name(args.logs[0])
    check_output_path(out, "-o")
    calibration = calibrate(args.logs, robot, _topics(args), args.target_frame, args.setup,
                            _fit_settings(args), _plateau_settings(args), prior, args.prior,
                            _equipment(args), args.time, args.accept_residuals, args.crc_check)
    stiffness = calibration.stiffness()
    _warn(calibration.warnings)
    cv = None
    if args.cv is not None:
        print(f"fsw-ident fit: {args.cv}-fold cross-validation by pose", file=sys.stderr)
        cv = cross_validate(calibration.linear_observations, calibration.robot,
                            _fit_settings(args), args.cv)
        stiffness.metadata["cross_validation"] = {
            "folds": [[p + 1 for p in fold] for fold in cv.folds],
            "k_theta": json_numbers(cv.k_theta), "identified": cv.identified.tolist(),
            "jackknife_std": json_numbers(cv.jackknife_std),
            "held_out_rms": [{setup: s.rms for setup, s in held.items()}
                             for held in cv.held_out]}
    if args.json:
        print(json.dumps(stiffness_document(stiffness)))
    else:
        print(fit_table(calibration, _nominal(robot)))
        if cv is not None:
            k_std = calibration.result.k_std
            print("\n" + cross_validation_table(
                cv, robot.joint_names, k_std if k_std.ndim == 1 else np.diag(k_std)))
    reasons = calibration.result.reasons
    if reasons:
        joints = ", ".join(reasons)
        raise UnidentifiableError(
            f"the data cannot identify {joints} ({next(iter(reasons.values()))}); no stiffness "
            "file written (--prior FILE takes such joints from a previous calibration)")
    write_stiffness(out, stiffness, option="-o")
    if not args.json:
        print(f"wrote {out}" + ("" if args.out else
                                f" in the current folder ({Path.cwd()}); -o FILE to choose"))
    return 0


def validate_command(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.calibration import select_setup
    from fsw_ident.fit.observations import build_observations
    from fsw_ident.logs.frames import recording_frames
    from fsw_ident.cli.plots import validation_plot
    from fsw_ident.cli.reports import validation_table
    from fsw_ident.model.robot import load_robot
    from fsw_ident.fit.validation import compare_predictions, per_pose, summarize
    robot = load_robot(args.robot)
    stiffness = read_stiffness(args.stiffness).for_robot(robot, f"stiffness file {args.stiffness}")
    topics = _topics(args)
    check_readable(args.logs, "log")
    plot = args.plot or default_validation_plot(args.stiffness, args.logs[0])
    check_output_path(plot, "--plot")
    recording = select_setup(_read(args, robot_joints=robot.joint_names,
                                   robot_name=robot.name, settings=_plateau_settings(args),
                                   robot_frames=frozenset(robot.frames)),
                             args.setup, topics)
    _warn(recording.warnings)
    fitted = {source.get("sha256") for source in stiffness.metadata.get("sources", [])
              if isinstance(source, dict)}
    reused = [str(s.path) for s in recording.sources if s.sha256 in fitted]
    if reused:
        _warn([f"{', '.join(reused)} was used by the fit that made {args.stiffness}: this is "
               "not a held-out validation"])
    target_frame = args.target_frame or stiffness.metadata.get("target_frame")
    robot, frame_notes = recording_frames(robot, recording, target_frame)
    observations = build_observations(recording, robot, target_frame,
                                      sag_compliance=stiffness.compliance())
    _warn(frame_notes + observations.notes)
    if observations.loaded == 0:
        raise InputError(f"{args.logs[0]}: no loaded plateau to validate against")
    models = {f"{args.stiffness.name}": stiffness.compliance()}
    nominal_path = nominal_stiffness_path(robot.source)
    if nominal_path.is_file():
        nominal = read_stiffness(nominal_path).for_robot(robot, f"stiffness file {nominal_path}")
        models["nominal"] = nominal.compliance()
    comparisons = {label: compare_predictions(observations, robot, compliance)
                   for label, compliance in models.items()}
    _warn([f"{c.setup}: {c.dropped} loaded plateaus have no finite measurement (e.g. the "
           "tracker lost its target) and are left out" for c in next(iter(comparisons.values()))
           if c.dropped])
    summaries = {label: {c.setup: (per_pose(c), summarize(c)) for c in items}
                 for label, items in comparisons.items()}
    validation_plot(plot, comparisons)
    if args.json:
        print(json.dumps({
            "stiffness": str(args.stiffness), "logs": [str(s.path) for s in recording.sources],
            "held_out": not reused, "plot": str(plot),
            "errors": {label: {setup: {"overall": vars(overall),
                                       "poses": {str(pose + 1): vars(summary)
                                                 for pose, summary in by_pose.items()}}
                               for setup, (by_pose, overall) in by_setup.items()}
                       for label, by_setup in summaries.items()}}))
        return 0
    print(f"{args.stiffness} against {len(recording.sources)} log file(s): "
          f"{len(observations.poses)} poses, {observations.loaded} loaded plateaus"
          + ("" if not reused else " (NOT held out: the fit used these logs)"))
    print(validation_table(summaries))
    print(f"wrote {plot}")
    return 0


def _sensor_noise(args: argparse.Namespace, sensor: SensorCalibration) -> NoiseModel:
    from fsw_ident.fit.experiment_design import NoiseModel, sensor_noise
    wrench = sensor_noise(sensor, args.gauge_noise_counts)
    if args.force_noise_n is not None:
        wrench[:3] = args.force_noise_n
    if args.torque_noise_nm is not None:
        wrench[3:] = args.torque_noise_nm
    return NoiseModel(wrench, 1e-6 * args.deflection_noise_urad, 1e-6 * args.tracker_noise_um)


def _design(args, robot, rig, protocol, sensor, k_theta, setup, target_frame) -> Design:
    from fsw_ident.fit.experiment_design import evaluate_design, expected_observations
    from fsw_ident.fit.stiffness_fit import FitSettings
    observations = expected_observations(robot, protocol, k_theta, _sensor_noise(args, sensor),
                                         rig.wrench_frame, target_frame, setup)
    return evaluate_design(observations, k_theta, _sensor_noise(args, sensor),
                           FitSettings(max_relative_std=args.max_relative_std))


def _scaled_loads(protocol: LoadProtocol, sensor: SensorCalibration) -> LoadProtocol:
    from fsw_ident.fit.experiment_design import loads_within_range
    factors = loads_within_range(protocol.loads, protocol.increments, sensor.rated_si)
    return replace(protocol, loads=protocol.loads * factors[:, None])


def _design_summary(design: Design, protocol: LoadProtocol, sensor: SensorCalibration) -> str:
    worst, relative = design.worst
    peak = max(protocol.increments) * np.abs(protocol.loads).max(axis=0)
    return (f"{sensor.body_style} {sensor.part_number} (loads up to {peak[:3].max():.4g} N, "
            f"{peak[3:].max():.4g} N*m), {', '.join(design.equations)}: worst relative std "
            f"{_percent(relative)} ({worst}); "
            + (f"cannot identify {', '.join(design.reasons)}" if design.reasons
               else "identifies every joint"))


def _percent(value: float) -> str:
    return f"{100 * value:.3g} %" if np.isfinite(value) and value < 1e3 else "unbounded"


def design_command(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.calibration import SETUPS, json_numbers
    from fsw_ident.fit.experiment_design import (candidate_poses, choose_poses, expected_observations,
                                             loads_within_range, pose_informations)
    from fsw_ident.cli.reports import design_table
    from fsw_ident.model.robot import load_robot
    from fsw_ident.rig.virtual_rig import load_rig_protocol, protocol_toml
    robot = load_robot(args.robot)
    rig = load_rig_protocol(args.protocol, robot)
    sensor = read_calibration(args.sensor) if args.sensor is not None else rig.sensor
    assumed_path = args.stiffness or nominal_stiffness_path(robot.source)
    assumed = read_stiffness(assumed_path).for_robot(robot, f"stiffness file {assumed_path}")
    if not assumed.is_diagonal:
        raise InputError(f"stiffness file {assumed_path}: design assumes a diagonal K_theta")
    k_theta = assumed.k_theta
    target_frame = args.target_frame or rig.target_frame
    robot.frame(target_frame)
    protocol = _scaled_loads(rig.load, sensor)
    if args.poses is not None:
        if args.out is None:
            raise InputError("--poses needs --out FILE.toml for the protocol it chooses")
        check_output_path(args.out, "--out")
        if args.candidates < args.poses:
            raise InputError(f"--candidates {args.candidates} must be at least --poses "
                             f"{args.poses}")
        candidates = candidate_poses(robot, args.candidates, np.random.default_rng(args.seed),
                                     rig.wrench_frame)
        print(f"fsw-ident design: choosing {args.poses} of {len(candidates)} candidate poses "
              f"({args.criterion})", file=sys.stderr)
        pool = expected_observations(robot, replace(protocol, poses=candidates), k_theta,
                                     _sensor_noise(args, sensor), rig.wrench_frame,
                                     target_frame, args.setup)
        chosen = choose_poses(pose_informations(pool), k_theta, args.poses, args.criterion)
        poses = np.radians(np.round(np.degrees(candidates[chosen]), 2))
        protocol = replace(protocol, poses=poses)
    design = _design(args, robot, rig, protocol, sensor, k_theta, args.setup, target_frame)
    factors = loads_within_range(rig.load.loads, rig.load.increments, sensor.rated_si)
    alternatives = []
    if design.reasons:
        shipped = sorted(data_path("sensors").glob("*.cal"))
        for path in shipped:
            other = read_calibration(path)
            other_protocol = replace(_scaled_loads(rig.load, other), poses=protocol.poses)
            for setup in SETUPS[::-1]:
                try:
                    alternative = _design(args, robot, rig, other_protocol, other, k_theta, setup,
                                          target_frame)
                except InputError:
                    continue          # the protocol does not record that deflection
                alternatives.append((path.name, setup, alternative,
                                     _design_summary(alternative, other_protocol, other)))
    if args.json:
        print(json.dumps({
            "protocol": str(rig.source), "sensor": str(sensor.source),
            "load_scale": factors.tolist(), "setups": list(design.equations),
            "target_frame": target_frame, "joint_names": list(robot.joint_names),
            "k_theta_assumed": k_theta.tolist(), "k_theta_std": json_numbers(design.k_std),
            "relative_std": json_numbers(design.relative_std),
            "interval95": json_numbers(design.interval95),
            "max_joint_deflection_rad": design.joint_motion.tolist(),
            "max_target_motion_m": (None if design.target_motion is None
                                    else design.target_motion.tolist()),
            "noise": {k: {"per_sample": v[0], "per_plateau_change": v[1]}
                      for k, v in design.noise.items()},
            "not_identifiable": design.reasons,
            "alternatives": [{"sensor": name, "setup": setup, "summary": text,
                              "relative_std": json_numbers(alt.relative_std),
                              "not_identifiable": list(alt.reasons)}
                             for name, setup, alt, text in alternatives]}))
    else:
        scale = (f"loads scaled by {factors.min():.4g} to the sensor's range"
                 if factors.min() < 1 else "loads within the sensor's range")
        print(f"protocol {rig.name}: {len(protocol.poses)} poses x {len(protocol.loads)} load "
              f"directions x {len(protocol.increments)} increments, hold {protocol.hold_s:g} s, "
              f"{protocol.duration_s:.0f} s of recording")
        print(f"sensor {sensor.body_style} {sensor.part_number} ({sensor.source}): {scale}; "
              "per-sample wrench noise "
              + ", ".join(f"{v:.3g}" for v in _sensor_noise(args, sensor).wrench) + " (N, N*m)")
        print(f"set-ups: {', '.join(design.equations)}"
              + (f", tracker target {target_frame}" if "tracker" in design.equations else "")
              + f"; assumed stiffness {assumed_path}")
        print(design_table(design, "assumed k"))
        print("summary: " + _design_summary(design, protocol, sensor))
        if alternatives:
            print("\nwhat can identify it (same poses and load directions, loads at each "
                  "sensor's range):")
            for _, _, _, text in alternatives:
                print("  " + text)
    if design.reasons:
        name, reason = next(iter(design.reasons.items()))
        raise UnidentifiableError(
            f"this protocol cannot identify {', '.join(design.reasons)} ({name}: {reason})"
            + ("; no protocol written" if args.poses is not None else ""))
    if args.poses is not None:
        text = protocol_toml(rig, f"{rig.name}-designed-{args.poses}",
                             f"{args.poses} poses chosen by fsw-ident design ({args.criterion}, "
                             f"seed {args.seed}) from {rig.name}", protocol.poses,
                             protocol.loads)
        write_text_atomic(args.out, text)
        load_rig_protocol(args.out, robot)            # what was written loads back
        if not args.json:
            print(f"wrote {args.out}")
    return 0


def _recorded(recording: Recording) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(recording.wrench.first))


def recalibrate_command(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.calibration import calibrate, json_numbers
    from fsw_ident.cli.reports import fit_table
    from fsw_ident.model.robot import load_robot
    robot = load_robot(args.robot)
    history = read_history(args.history, must_exist=False)
    if history.robot is not None and history.robot != robot.name:
        raise InputError(f"history {args.history}: is the history of robot {history.robot}, "
                         f"not {robot.name}")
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
    previous = previous.for_robot(robot, f"previous calibration {previous_path}")
    target_frame = args.target_frame or previous.metadata.get("target_frame")
    calibration = calibrate(args.logs, robot, _topics(args), target_frame, args.setup,
                            _fit_settings(args), _plateau_settings(args), previous,
                            previous_path, _equipment(args), args.time, args.accept_residuals,
                            args.crc_check)
    _warn(calibration.warnings)
    stiffness = calibration.stiffness()
    changes = compare_calibrations(previous, stiffness, args.z_threshold, args.max_change)
    print(fit_table(calibration, _nominal(robot)))
    basis = ("statistical std: the same F/T sensor" if same_sensor(previous, stiffness)
             else "statistical and Type B std: not known to be the same F/T sensor")
    print(f"\nagainst the previous calibration {previous_path} (drift: |z| > "
          f"{args.z_threshold:g} and |change| > {100 * args.max_change:g} %; {basis}):")
    print(change_table(changes))
    drifted = [c.name for c in changes if c.status == DRIFTED]
    unidentified = [c.name for c in changes if c.status == NOT_IDENTIFIED]
    entry = {"created": stiffness.metadata["created"], "recorded": _recorded(calibration.recording),
             "k_theta": json_numbers(diagonal_values(stiffness, "k_theta")),
             "k_theta_std": json_numbers(diagonal_values(stiffness, "k_theta_std")),
             "k_theta_std_type_b": stiffness.metadata["k_theta_std_type_b"],
             "interval95": json_numbers(calibration.combined()[1]),
             "identified": identified_joints(stiffness).tolist(),
             "previous": (compared_with_latest if compared_with_latest is not None
                          else str(Path(previous_path).resolve())),
             "previous_sha256": file_sha256(previous_path),
             "changes": [{"joint": c.name, "change": json_numbers([c.change])[0],
                          "z": json_numbers([c.z])[0], "status": c.status} for c in changes],
             "drifted": drifted,
             "sources": stiffness.metadata["sources"]}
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


def history_command(args: argparse.Namespace) -> int:
    from fsw_ident.cli.plots import history_plot
    from fsw_ident.cli.reports import history_table
    history = read_history(args.folder)
    if not history.entries:
        raise InputError(f"history {args.folder}: the index lists no calibrations")
    _warn([f"history {args.folder}: {name} is not in the index (an interrupted "
           "recalibration?)" for name in history.orphans()])
    n = len(history.joint_names)
    latest = history.entries[-1]["number"]
    print(history_table(history))
    plot = args.plot or args.folder / f"history-{latest}.png"
    if args.plot is None and plot.is_file() and not plot.is_symlink():
        # the default plot of calibrations 1..latest: the index only ever appends, so it is
        # the same picture; a new calibration gets a new file
        print(f"{plot} (calibrations 1..{latest}) is there already")
        return 0
    check_output_path(plot, "--plot")
    intervals = np.array([[[np.nan, np.nan] if v is None else
                           [np.nan if x is None else x for x in v] for v in e["interval95"]]
                          for e in history.entries], dtype=float).reshape(-1, n, 2)
    flagged = np.array([[name in (e.get("drifted") or []) for name in history.joint_names]
                        for e in history.entries])
    history_plot(plot, history.joint_names,
                 [f"{e['number']}: {str(e.get('recorded', ''))[:10]}" for e in history.entries],
                 np.array([e["k_theta"] for e in history.entries], dtype=float), intervals,
                 flagged)
    print(f"wrote {plot}")
    return 0


def inspect_command(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.calibration import calibrate_recording, check_residuals, first_observations
    from fsw_ident.logs.effort_check import effort_summary
    from fsw_ident.logs.frames import recording_frames
    from fsw_ident.cli.reports import recording_table
    from fsw_ident.model.robot import load_robot
    settings = _plateau_settings(args)
    robot = load_robot(args.robot)
    recording = _read(args, require_deflection=False, require_joints=False,
                      robot_joints=robot.joint_names, robot_name=robot.name, settings=settings,
                      other_joints=True, robot_frames=frozenset(robot.frames))
    states = recording.joint_states
    segmentation = recording.plateaus.segmentation
    ignored: list[str] = []
    checks, calibration, notes = None, None, []
    if states is None:
        # a wrench-only recording (fsw-ident acquire): the whole of it is one "pose"
        notes += [f"no messages on {args.joint_states_topic}: a wrench-only recording (as "
                  "fsw-ident acquire writes), its steady segments shown as one pose"]
        notes += segmentation.notes
    else:
        complete = tuple(recording.pose_joints) == tuple(robot.joint_names)
        if complete:
            ignored = [name for name in states.names if name not in robot.joint_names]
        if complete and args.target_frame is not None:
            robot, frame_notes = recording_frames(robot, recording, args.target_frame)
            notes += frame_notes
            observations = first_observations(recording, robot, args.target_frame)
            notes += observations.notes
            if observations.count and (recording.tracker or recording.joint_deflection):
                calibration = calibrate_recording(recording, robot, args.target_frame,
                                                  accept_residuals=True,
                                                  observations=observations)
                checks = {"scatter_ratio": calibration.result.scatter_ratio,
                          "effort_check": calibration.effort_check}
        else:
            if not complete:
                missing = [name for name in robot.joint_names if name not in states.names]
                notes.append(f"{states.topic} has no joint(s) {', '.join(missing)} of robot "
                             f"{robot.name}: poses found on all its joints, frame and residual "
                             "checks skipped (--robot)")
            notes += segmentation.notes
    if args.json:
        print(json.dumps({
            "files": [str(s.path) for s in recording.sources],
            "topics": {topic: {"type": kind, "messages": count}
                       for topic, (kind, count) in recording.topics.items()},
            "wrench_frame": recording.wrench.frame_id,
            "joint_names": [] if states is None else list(states.names),
            "ignored_joints": ignored,
            "time_source": recording.time_source,
            "poses": [{"start": p.start, "end": p.end, "q_rad": p.q.tolist(),
                       "plateaus": [list(span) for span in p.plateaus]}
                      for p in segmentation.poses],
            "steady_segments_s": segmentation.steady,
            "min_hold_s": segmentation.min_hold_s,
            "wrench_noise": segmentation.wrench_noise.tolist(),
            "checks": checks,
            "warnings": recording.warnings + notes}))
    else:
        print(recording_table(recording, segmentation))
        if ignored:
            print(f"joints not in robot {robot.name} (ignored): {', '.join(ignored)}")
        for note in notes:
            print(f"note: {note}")
        if checks is not None:
            print("checks: residuals "
                  + ", ".join(f"{setup} {ratio:.2g}" for setup, ratio
                              in checks["scatter_ratio"].items())
                  + " times the plateaus' scatter; " + effort_summary(checks["effort_check"]))
    if calibration is not None:
        check_residuals(calibration)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quiet_library_logs()
    command = next((token for token in argv if not token.startswith("-")), None)
    args = build_parser(command if command in SUMMARIES else "").parse_args(argv)
    return run_command(PROGRAM, lambda: args.handler(args))


def robot_command(args: argparse.Namespace) -> int:
    from fsw_ident.model.robot import load_robot
    robot = load_robot(args.file)
    nominal_path = nominal_stiffness_path(robot.source)
    nominal = read_stiffness(nominal_path) if nominal_path.is_file() else None
    nominal_k = {}
    if nominal is not None and nominal.is_diagonal:
        nominal_k = dict(zip(nominal.joint_names, nominal.k_theta.tolist()))
    _, tcp_position = robot.frame_pose(np.zeros(robot.n_joints))
    summary = {
        "robot": robot.name, "file": str(robot.source),
        "joints": [{"name": name, "lower_rad": float(low), "upper_rad": float(high),
                    "nominal_k_theta": nominal_k.get(name)}
                   for name, low, high in zip(robot.joint_names, robot.lower_limits,
                                              robot.upper_limits)],
        "frames": list(robot.frames), "tcp_frame": robot.tcp_frame,
        "tcp_at_zero_m": tcp_position.tolist(),
        "nominal_stiffness_file": str(nominal_path) if nominal is not None else None,
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"robot {robot.name} ({robot.source}), {robot.n_joints} revolute joints")
    print(f"  {'joint':<12} {'lower deg':>10} {'upper deg':>10} {'nominal k N*m/rad':>18}")
    for joint in summary["joints"]:
        k = joint["nominal_k_theta"]
        print(f"  {joint['name']:<12} {np.degrees(joint['lower_rad']):10.1f} "
              f"{np.degrees(joint['upper_rad']):10.1f} {'-' if k is None else f'{k:.4g}':>18}")
    print(f"frames: {', '.join(robot.frames)}")
    print(f"TCP frame {robot.tcp_frame}, at q = 0: "
          + "[" + ", ".join(f"{v:.4f}" for v in tcp_position) + "] m")
    if nominal is not None:
        print(f"nominal stiffness: {nominal_path}")
    return 0


def simulate_command(args: argparse.Namespace) -> int:
    from fsw_ident.logs.mcap_writer import write_log
    from fsw_ident.model.robot import load_robot
    from fsw_ident.rig.virtual_rig import load_rig_protocol, run_virtual_rig
    robot = load_robot(args.robot)
    truth_path = args.truth or nominal_stiffness_path(robot.source)
    truth = read_stiffness(truth_path)
    truth = truth.for_robot(robot, f"stiffness file {truth_path}")
    rig = load_rig_protocol(args.protocol, robot)
    if args.out.is_symlink() and not args.out.is_dir():
        raise InputError(f"--out {args.out} is a symbolic link to no folder; links are never "
                         "followed for an output")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise os_error(args.out, error) from None
    log_path = args.out / f"{rig.name}.mcap"
    summary_path = args.out / f"{rig.name}.simulation.json"
    for path in (log_path, summary_path):
        check_output_path(path, "--out folder")
    print(f"fsw-ident simulate: {rig.name}, {len(rig.load.poses)} poses, "
          f"{rig.load.duration_s:.0f} s of recording, sensor {rig.sensor.part_number}, "
          f"{rig.bitrate} bit/s", file=sys.stderr)
    run = run_virtual_rig(robot, rig, truth.k_theta, args.seed,
                          progress=Progress("fsw-ident simulate"))
    summary = {"protocol": str(rig.source), "robot": str(robot.source),
               "truth": stiffness_document(truth), "truth_file": str(truth_path),
               "seed": args.seed, "duration_s": run.duration_s, "sensor": run.sensor_serial,
               "wrench_frame": rig.wrench_frame, "target_frame": rig.target_frame,
               "bus": run.link, "log": log_path.name}
    with atomic_output(log_path, option="--out folder") as temporary:
        write_log(temporary, run.topics, metadata={"robot": robot.name, "protocol": rig.name,
                                                   "seed": str(args.seed)})
    write_text_atomic(summary_path, json.dumps(summary, indent=2) + "\n", option="--out folder")
    counts = ", ".join(f"{t.topic} {len(t.stamp_ns)}" for t in run.topics)
    print(f"wrote {log_path} ({counts} messages) and {summary_path}")
    print(f"next: fsw-ident fit {log_path} --robot {robot.source} --target-frame "
          f"{rig.target_frame}")
    return 0


def acquire_command(args: argparse.Namespace) -> int:
    from fsw_ident.rig.can_bus import BusClock, PacedBus
    from fsw_ident.rig.ft_acquisition import SensorClient, stream_wrench
    from fsw_ident.rig.ft_sensor import SimulatedSensor
    from fsw_ident.logs.mcap_writer import LogWriter, TopicData
    check_output_path(args.out, "--out")
    simulated = (args.interface == "virtual" if args.simulated_sensor is None
                 else args.simulated_sensor)
    if simulated and args.interface not in SOFTWARE_BUSES:
        raise InputError(f"--simulated-sensor: a simulated sensor can only share a software bus "
                         f"({', '.join(SOFTWARE_BUSES)}), not {args.interface}")
    if not simulated and args.sensor is not None:
        raise InputError(f"--sensor {args.sensor}: only the simulated sensor uses a calibration "
                         "file; the sensor on the bus reports its own counts per unit (drop "
                         "--sensor, or run with --simulated-sensor)")
    if simulated:
        calibration = read_calibration(args.sensor or DEFAULT_SENSOR)
    clock = BusClock(args.bitrate, realtime=True)
    sensor = None
    bus = _open_bus(args.interface, args.channel, args.bitrate)
    try:
        if simulated:
            sensor_bus = _open_bus(args.interface, args.channel, args.bitrate)
            sensor = SimulatedSensor(PacedBus(sensor_bus, clock), calibration,
                                     lambda t: np.zeros(6), clock, np.random.default_rng(),
                                     base_id=args.base_id).start()
            bus = PacedBus(bus, clock)
        client = SensorClient(bus, base_id=args.base_id)
        info = client.info()
        print(f"fsw-ident acquire: sensor {info.serial}, firmware "
              f"{'.'.join(map(str, info.firmware))}, units {info.unit_names}, counts per unit "
              f"{info.counts_per_force}/{info.counts_per_torque}; taring", file=sys.stderr)
        bias = client.tare()
        count, interrupted, began = 0, False, clock.now()
        with atomic_output(args.out) as temporary:
            with LogWriter(temporary, metadata={"sensor": info.serial}) as writer:
                def sink(stamps, wrench):
                    nonlocal count
                    writer.write(TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED,
                                           np.round(stamps * 1e9).astype(np.int64),
                                           args.frame_id, {"wrench": wrench}))
                    writer.flush()
                    count += len(stamps)
                epoch = time.time() - clock.now()
                try:
                    stream_wrench(client, info, bias, clock, args.rate, args.duration, sink,
                                  epoch_s=epoch, progress=Progress("fsw-ident acquire"))
                except KeyboardInterrupt:
                    interrupted = True
                finally:
                    print(f"fsw-ident acquire: link {json.dumps(client.stats.summary())}",
                          file=sys.stderr)
        seconds = min(clock.now() - began, args.duration) if interrupted else args.duration
        achieved = count / seconds if seconds > 0 else 0.0
        if achieved < RATE_SHORTFALL * args.rate:
            _warn([f"achieved {achieved:.0f} samples/s, below the {args.rate:g}/s asked for "
                   f"(the bus at {args.bitrate} bit/s or the sensor cannot go faster; the link "
                   "statistics above show missing replies)"])
        print(f"wrote {args.out}: {count} samples in {seconds:.3g} s ({achieved:.0f} per s, "
              f"{args.rate:g} per s asked for)" + (", interrupted" if interrupted else ""))
    finally:
        if sensor is not None:
            sensor.stop()
            sensor.bus.shutdown()
        bus.shutdown()
    return 130 if interrupted else 0


def _open_bus(interface: str, channel: str, bitrate: int):
    """A python-can bus (``config``: python-can's configuration file); one line if it fails."""
    import can
    try:
        if interface == "config":
            return can.Bus()
        return can.Bus(interface=interface, channel=channel, bitrate=bitrate)
    except (can.CanError, ValueError, OSError, ImportError, TypeError) as error:
        raise InputError(f"CAN: cannot open {interface} channel {channel}: "
                         f"{' '.join(str(error).split())}") from None
