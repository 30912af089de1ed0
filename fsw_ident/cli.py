"""``fsw-ident``: identification of joint stiffness from static load tests.

* ``fsw-ident fit LOG...``: joint stiffness with its uncertainty from MCAP logs;
* ``fsw-ident inspect LOG...``: topics, rates, frames, poses and plateaus of a recording;
* ``fsw-ident robot [FILE]``: joints, limits, frames and TCP of a robot description.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from fsw_ident import __version__
from fsw_ident.calibration import SETUPS, calibrate
from fsw_ident.cli_support import run_command
from fsw_ident.errors import InputError, UnidentifiableError
from fsw_ident.plateaus import PlateauSettings, segment
from fsw_ident.recording import TopicNames, read_recording
from fsw_ident.reports import fit_table, recording_table
from fsw_ident.robot import RobotModel, load_robot
from fsw_ident.shipped import DEFAULT_ROBOT
from fsw_ident.stiffness_file import (nominal_stiffness_path, read_stiffness,
                                      stiffness_document, write_stiffness)
from fsw_ident.stiffness_fit import MODELS, FitSettings

PROGRAM = "fsw-ident"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    robot = commands.add_parser("robot", help="show the joints, limits and frames of a robot",
                                description="Show the joints, limits, frames and TCP of a robot "
                                            "as the toolkit reads them.")
    robot.add_argument("file", nargs="?", type=Path, default=DEFAULT_ROBOT,
                       help="URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    robot.add_argument("--json", action="store_true", help="one JSON object on stdout")
    robot.set_defaults(handler=robot_command)

    fit = commands.add_parser("fit", help="identify joint stiffness from static load test logs",
                              description="Identify the joint stiffness K_theta, with its "
                                          "uncertainty, from MCAP logs of a static load test.")
    _add_log_options(fit)
    fit.add_argument("-o", "--out", type=Path,
                     help="stiffness file to write (default: FIRST_LOG.stiffness.json here); "
                          "an existing file is never overwritten")
    fit.add_argument("--target-frame",
                     help="frame whose origin the tracker target is (default: the wrench frame)")
    fit.add_argument("--setup", choices=SETUPS, default="auto",
                     help="deflection data to use: auto (all present), joint or tracker")
    fit.add_argument("--model", choices=MODELS, default="diagonal",
                     help="diagonal K_theta, or full (symmetric positive definite)")
    fit.add_argument("--prior", type=Path,
                     help="stiffness file that supplies the joints the data cannot identify")
    fit.add_argument("--max-relative-std", type=float, default=FitSettings.max_relative_std,
                     help="largest relative std of an identified k (default: 0.3)")
    fit.add_argument("--json", action="store_true", help="the stiffness document on stdout")
    fit.set_defaults(handler=fit_command)

    inspect = commands.add_parser("inspect", help="topics, rates, frames, poses and plateaus",
                                  description="Show what a recording holds: topics, rates, "
                                              "frames, and the poses and load plateaus found.")
    _add_log_options(inspect)
    inspect.add_argument("--json", action="store_true", help="one JSON object on stdout")
    inspect.set_defaults(handler=inspect_command)
    return parser


def _add_log_options(parser: argparse.ArgumentParser) -> None:
    defaults = TopicNames()
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="MCAP files")
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                        help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    for name in ("joint_states", "wrench", "joint_deflection", "tracker"):
        parser.add_argument(f"--{name.replace('_', '-')}-topic", dest=f"{name}_topic",
                            default=getattr(defaults, name), metavar="TOPIC",
                            help=f"(default: {getattr(defaults, name)})")
    parser.add_argument("--min-hold", type=float, default=PlateauSettings.min_hold_s,
                        metavar="S", help="shortest load plateau, s (default: 1)")


def _topics(args: argparse.Namespace) -> TopicNames:
    return TopicNames(args.joint_states_topic, args.wrench_topic, args.joint_deflection_topic,
                      args.tracker_topic)


def _nominal(robot: RobotModel) -> dict[str, float]:
    path = nominal_stiffness_path(robot.source)
    if not path.is_file():
        return {}
    nominal = read_stiffness(path)
    return dict(zip(nominal.joint_names, nominal.k_theta.tolist())) if nominal.is_diagonal else {}


def fit_command(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    prior = read_stiffness(args.prior) if args.prior is not None else None
    out = args.out or Path(f"{args.logs[0].name.split('.')[0]}.stiffness.json")
    if out.exists():
        raise InputError(f"{out} exists already; it is never overwritten, choose another name "
                         "with -o")
    calibration = calibrate(
        args.logs, robot, _topics(args), args.target_frame, args.setup,
        FitSettings(model=args.model, max_relative_std=args.max_relative_std),
        PlateauSettings(min_hold_s=args.min_hold), prior, args.prior)
    stiffness = calibration.stiffness()
    for warning in calibration.recording.warnings:
        print(f"fsw-ident: warning: {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(stiffness_document(stiffness)))
    else:
        print(fit_table(calibration, _nominal(robot)))
    reasons = calibration.result.reasons
    if reasons:
        joints = ", ".join(reasons)
        raise UnidentifiableError(
            f"the data cannot identify {joints} ({next(iter(reasons.values()))}); no stiffness "
            "file written (--prior FILE takes such joints from a previous calibration)")
    write_stiffness(out, stiffness)
    if not args.json:
        print(f"wrote {out}")
    return 0


def inspect_command(args: argparse.Namespace) -> int:
    recording = read_recording(args.logs, _topics(args), require_deflection=False)
    settings = PlateauSettings(min_hold_s=args.min_hold)
    segmentation = segment(recording.joint_states.stamp, recording.joint_states.position,
                           recording.wrench.stamp, recording.wrench.values, settings)
    if args.json:
        print(json.dumps({
            "files": [str(s.path) for s in recording.sources],
            "topics": {topic: {"type": kind, "messages": count}
                       for topic, (kind, count) in recording.topics.items()},
            "wrench_frame": recording.wrench.frame_id,
            "joint_names": list(recording.joint_states.names),
            "poses": [{"start": p.start, "end": p.end, "q_rad": p.q.tolist(),
                       "plateaus": [list(span) for span in p.plateaus]}
                      for p in segmentation.poses],
            "wrench_noise": segmentation.wrench_noise.tolist(),
            "warnings": recording.warnings}))
    else:
        print(recording_table(recording, segmentation))
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    return run_command(PROGRAM, lambda: args.handler(args))


def robot_command(args: argparse.Namespace) -> int:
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
