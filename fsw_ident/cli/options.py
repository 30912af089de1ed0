"""What several ``fsw-ident`` commands share: the log, set-up and fit options and the settings
read from them, reading the logs, the exit codes of the epilogs and warnings on stderr."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from fsw_ident.cli.arguments import add_force_robot, number_in
from fsw_ident.errors import InputError
from fsw_ident.files.shipped import DEFAULT_ROBOT
from fsw_ident.model.stiffness_file import nominal_stiffness_path, read_stiffness
from fsw_ident.rig.ft_calibration import read_calibration

if TYPE_CHECKING:                # the heavy modules are imported where a command uses them
    from fsw_ident.fit.stiffness_fit import FitSettings
    from fsw_ident.fit.systematic_uncertainty import Equipment
    from fsw_ident.logs.plateaus import PlateauSettings
    from fsw_ident.logs.recording import Recording, TopicNames
    from fsw_ident.model.robot import RobotModel

#: The longest load plateau that --min-hold accepts (stated in --help).
MAX_HOLD_S = 3600.0

EXIT_CODES = ("exit codes: 0 done; 2 bad input (one line on stderr); 3 the data or the protocol "
              "cannot identify a joint; 4 recalibrate, monitor: a joint drifted")


def add_log_options(parser: argparse.ArgumentParser) -> None:
    add_recording_options(parser)
    parser.add_argument("--min-hold", type=number_in(float, 0.0, MAX_HOLD_S, low_open=True),
                        metavar="S",
                        help=f"shortest load plateau, > 0 and <= {MAX_HOLD_S:g} s (default: 1, "
                             "or shorter when every hold of the recording is)")


def add_recording_options(parser: argparse.ArgumentParser) -> None:
    """The recordings, the robot, the topics, the clock and the CRC check."""
    from fsw_ident.logs.recording import TIME_SOURCES, TopicNames
    defaults = TopicNames()
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="MCAP files")
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                        help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    for name in ("joint_states", "wrench", "joint_deflection", "tracker"):
        parser.add_argument(f"--{name.replace('_', '-')}-topic", dest=f"{name}_topic",
                            default=getattr(defaults, name), metavar="TOPIC",
                            help=f"(default: {getattr(defaults, name)})")
    parser.add_argument("--time", choices=TIME_SOURCES, default="auto",
                        help="the messages' time: header stamps, the recorder's log time, or "
                             "auto (header stamps unless zero or on another clock; default)")
    parser.add_argument("--crc-check", action=argparse.BooleanOptionalAction, default=True,
                        help="refuse a file whose chunk, summary or data CRC does not match "
                             "(default); --no-crc-check reads it with a warning, which goes into "
                             "the stiffness file")


def add_drift_options(parser: argparse.ArgumentParser) -> None:
    """The drift alarm's thresholds (recalibrate's and monitor's)."""
    parser.add_argument("--max-change", type=number_in(float, 0.0, 100.0), default=0.10,
                        help="relative change of a k that matters (default: 0.10; 0: "
                             "every significant change is an alarm)")
    parser.add_argument("--z-threshold", type=number_in(float, 0.0, 1e6, low_open=True),
                        default=3.0,
                        help="|z| beyond which a change is significant (default: 3)")
    add_lock_timeout(parser)


def add_lock_timeout(parser: argparse.ArgumentParser) -> None:
    """How long a writer of a calibration history waits for another (recalibrate's, monitor's
    and fit --history's)."""
    parser.add_argument("--lock-timeout", type=number_in(float, 0.0, 86400.0),
                        default=60.0, metavar="S",
                        help="how long to wait for another writer of the same history, "
                             "0 .. 86400 s (default: 60 s)")


def add_setup_options(parser: argparse.ArgumentParser, target_default: str) -> None:
    from fsw_ident.lifecycle.calibration import SETUPS
    parser.add_argument("--target-frame",
                        help="frame whose origin the tracker target is (default: "
                             f"{target_default})")
    parser.add_argument("--setup", choices=SETUPS, default="auto",
                        help="deflection data to use: auto (all present), joint or tracker")


def add_max_relative_std(parser: argparse.ArgumentParser) -> None:
    from fsw_ident.fit.stiffness_fit import FitSettings
    parser.add_argument("--max-relative-std", type=number_in(float, 0.0, 1e3, low_open=True),
                        default=FitSettings.max_relative_std,
                        help="largest relative std of an identified k (default: 0.3)")


def add_fit_options(parser: argparse.ArgumentParser, target_default: str) -> None:
    from fsw_ident.fit.stiffness_fit import MODELS
    from fsw_ident.lifecycle.calibration import EQUIPMENT_DEFAULTS
    add_setup_options(parser, target_default)
    parser.add_argument("--accept-residuals", action="store_true",
                        help="write the stiffness even when the residuals are many times the "
                             "plateaus' scatter (the warning goes into the file)")
    parser.add_argument("--model", choices=MODELS + ("auto",), default="auto",
                        help="auto (default): diagonal K_theta with each joint's law (linear, "
                             "lost-motion, multilinear, hysteresis, compensator on joint 2, "
                             "hysteresis beside lost-motion or multilinear) chosen by held-out "
                             "prediction (over poses and load steps), the simplest that "
                             "predicts to the noise, with a table of the candidates; diagonal: "
                             "linear springs only; full: a symmetric positive definite K_theta")
    parser.add_argument("--joint-model", type=joint_model_spec, default=(), metavar="SPEC",
                        help="joint laws beyond the linear spring, e.g. "
                             "j2=compensator,j5=lost-motion (jN the N-th joint, or its name; "
                             "laws: linear, lost-motion, multilinear, hysteresis, compensator, "
                             "lost-motion+hysteresis, multilinear+hysteresis); "
                             "with --model auto they are kept and the other joints chosen")
    add_max_relative_std(parser)
    add_force_robot(parser)
    add_sensor_options(parser)
    parser.add_argument("--encoder-resolution-urad", type=number_in(float, 0.0, 1e6),
                        default=EQUIPMENT_DEFAULTS["encoder_resolution_urad"], metavar="URAD",
                        help="resolution of the link-side encoders, urad (default: %(default)g, "
                             "26 bit)")
    parser.add_argument("--gravity-uncertainty", type=number_in(float, 0.0, 1e6),
                        default=EQUIPMENT_DEFAULTS["gravity_uncertainty"], metavar="FRACTION",
                        help="relative standard uncertainty of the robot model's gravity torque "
                             "(default: %(default)g)")


def add_sensor_options(parser: argparse.ArgumentParser) -> None:
    """The F/T sensor's calibration file and the Type B inputs of the F/T sensor and the
    tracker (fit's, recalibrate's and monitor's)."""
    from fsw_ident.lifecycle.calibration import EQUIPMENT_DEFAULTS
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


def equipment(args: argparse.Namespace) -> Equipment:
    """The Type B inputs of fit and recalibrate from their options."""
    from fsw_ident.lifecycle.calibration import equipment_uncertainty
    calibration = read_calibration(args.sensor) if args.sensor is not None else None
    if not hasattr(args, "encoder_resolution_urad"):          # monitor: add_sensor_options only
        return equipment_uncertainty(calibration, args.ft_accuracy_percent,
                                     args.tracker_mpe_ppm)
    return equipment_uncertainty(calibration, args.ft_accuracy_percent, args.tracker_mpe_ppm,
                                 args.encoder_resolution_urad, args.gravity_uncertainty)


def topic_names(args: argparse.Namespace) -> TopicNames:
    from fsw_ident.logs.recording import TopicNames
    return TopicNames(args.joint_states_topic, args.wrench_topic, args.joint_deflection_topic,
                      args.tracker_topic)


def nominal_k(robot: RobotModel) -> dict[str, float]:
    """The robot's nominal k of each joint, empty without a diagonal nominal stiffness file."""
    path = nominal_stiffness_path(robot.source)
    if not path.is_file():
        return {}
    nominal = read_stiffness(path)
    return dict(zip(nominal.joint_names, nominal.k_theta.tolist())) if nominal.is_diagonal else {}


def plateau_settings(args: argparse.Namespace) -> PlateauSettings:
    """--min-hold given: that hold exactly; else the default, adapted to the recording's holds."""
    from fsw_ident.logs.plateaus import PlateauSettings
    if args.min_hold is None:
        return PlateauSettings()
    return PlateauSettings(min_hold_s=args.min_hold, adapt_hold=False)


def read_logs(args: argparse.Namespace, **requirements) -> Recording:
    from fsw_ident.logs.recording_stream import read_recording
    return read_recording(args.logs, topic_names(args), time_source=args.time,
                          check_crc=args.crc_check, **requirements)


def joint_model_spec(text: str) -> tuple[tuple[str, str], ...]:
    """``--joint-model``'s ``"j2=compensator,j5=lost-motion"`` as (joint, law) pairs (the joint
    as given: ``jN`` or a name, checked against the robot by the fit)."""
    from fsw_ident.fit.joint_model_fit import FITTED_LAWS
    pairs = []
    for part in (p.strip() for p in text.split(",")):
        joint, equals, law = part.partition("=")
        if not equals or not joint.strip() or law.strip() not in FITTED_LAWS:
            raise argparse.ArgumentTypeError(
                f"'{part}' is not JOINT=LAW (JOINT jN or a joint's name; LAW one of "
                f"{', '.join(FITTED_LAWS)})")
        if joint.strip() in (j for j, _ in pairs):
            raise argparse.ArgumentTypeError(f"joint '{joint.strip()}' is given twice")
        pairs.append((joint.strip(), law.strip()))
    return tuple(pairs)


def fit_settings(args: argparse.Namespace) -> FitSettings:
    from fsw_ident.fit.stiffness_fit import FitSettings
    if args.joint_model and args.model == "full":
        raise InputError("--joint-model: joint laws need the diagonal model (--model diagonal "
                         "or auto), not --model full")
    return FitSettings(model="diagonal" if args.model == "auto" else args.model,
                       max_relative_std=args.max_relative_std, joint_laws=args.joint_model,
                       choose_laws=args.model == "auto")


def warn(warnings: list[str]) -> None:
    for warning in warnings:
        print(f"fsw-ident: warning: {warning}", file=sys.stderr)


def log_stem(log: Path) -> str:
    """A log's whole name without ``.mcap`` (``run.2026-12.mcap`` -> ``run.2026-12``)."""
    name = log.name
    return name[:-len(".mcap")] if name.lower().endswith(".mcap") else name
