"""``fsw-ident design``: how well a protocol will identify the stiffness, before it runs (the
predicted std of each k_i, and what could identify the joints it cannot; which joint laws it
tells apart, and the steps it lacks), or N poses chosen."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident.cli.arguments import add_force_robot, non_negative_int, number_in
from fsw_ident.cli.options import EXIT_CODES, add_max_relative_std, add_setup_options, warn
from fsw_ident.errors import InputError, UnidentifiableError
from fsw_ident.files.atomic_write import check_output_path, write_text_atomic
from fsw_ident.files.json_text import json_text
from fsw_ident.files.provenance import path_seen_from
from fsw_ident.files.shipped import DEFAULT_PROTOCOL, DEFAULT_ROBOT, data_path
from fsw_ident.model.stiffness_file import nominal_stiffness_path, read_stiffness
from fsw_ident.rig.ft_calibration import SensorCalibration, read_calibration

if TYPE_CHECKING:                # the heavy modules are imported where the command uses them
    from fsw_ident.fit.experiment_design import Design, NoiseModel
    from fsw_ident.model.robot import RobotModel
    from fsw_ident.rig.load_test import LoadProtocol
    from fsw_ident.rig.virtual_rig import RigProtocol

SUMMARY = "predict how well a protocol identifies the stiffness, or choose poses"

#: The most candidate poses (stated in --help).
MAX_CANDIDATES = 10_000


def add_parser(commands) -> None:
    from fsw_ident.fit.experiment_design import CRITERIA
    from fsw_ident.rig.ft_sensor import GaugeModel
    from fsw_ident.rig.load_test import MeasurementNoise
    design = commands.add_parser(
        "design", help=SUMMARY,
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
    add_setup_options(design, "the protocol's target_frame")
    add_max_relative_std(design)
    noise = MeasurementNoise()
    design.add_argument("--gauge-noise-counts", type=number_in(float, 0.0, 1e4),
                        default=GaugeModel.noise_counts,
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
    design.add_argument("--seed", type=non_negative_int, default=0,
                        help="seed of the candidates (default: 0)")
    design.add_argument("-o", "--out", type=Path,
                        help="protocol TOML to write with --poses (never overwritten)")
    design.add_argument("--json", action="store_true", help="one JSON object on stdout")
    add_force_robot(design)
    design.set_defaults(handler=run)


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


def run(args: argparse.Namespace) -> int:
    from fsw_ident.cli.reports import joint_law_table
    from fsw_ident.fit.experiment_design import loads_within_range
    from fsw_ident.fit.joint_law_design import joint_law_verdicts
    from fsw_ident.model.robot import load_robot
    from fsw_ident.rig.virtual_rig import load_rig_protocol
    robot = load_robot(args.robot)
    rig = load_rig_protocol(args.protocol, robot)
    sensor = read_calibration(args.sensor) if args.sensor is not None else rig.sensor
    assumed_path = args.stiffness or nominal_stiffness_path(robot.source)
    where = f"stiffness file {assumed_path}"
    assumed = read_stiffness(assumed_path).for_robot(robot, where, args.force_robot)
    forced = assumed.forced_robot_warnings(robot, where)
    warn(forced)
    if not assumed.is_diagonal:
        raise InputError(f"stiffness file {assumed_path}: design assumes a diagonal K_theta")
    k_theta = assumed.k_theta
    target_frame = args.target_frame or rig.target_frame
    robot.frame(target_frame)
    protocol = _scaled_loads(rig.load, sensor)
    if args.poses is not None:
        protocol = _chosen_poses(args, robot, rig, protocol, sensor, k_theta, target_frame)
    design = _design(args, robot, rig, protocol, sensor, k_theta, args.setup, target_frame)
    verdicts = joint_law_verdicts(robot, protocol, rig.wrench_frame)
    factors = loads_within_range(rig.load.loads, rig.load.increments, sensor.rated_si)
    alternatives = (_alternatives(args, robot, rig, protocol.poses, k_theta, target_frame)
                    if design.reasons else [])
    if args.json:
        print(json_text({**_design_document(design, rig, sensor, factors, robot.joint_names,
                                             k_theta, target_frame, alternatives),
                          "joint_laws": [_verdict_document(v) for v in verdicts],
                          "stiffness_warnings": forced}))
    else:
        _print_design(args, design, rig, protocol, sensor, factors, target_frame,
                      assumed_path, alternatives)
        print(joint_law_table(verdicts))
    if design.reasons:
        name, reason = next(iter(design.reasons.items()))
        raise UnidentifiableError(
            f"this protocol cannot identify {', '.join(design.reasons)} ({name}: {reason})"
            + ("; no protocol written" if args.poses is not None else ""))
    if args.poses is not None:
        _write_protocol(args, robot, rig, protocol)
    return 0


def _chosen_poses(args: argparse.Namespace, robot: RobotModel, rig: RigProtocol,
                  protocol: LoadProtocol, sensor: SensorCalibration, k_theta: np.ndarray,
                  target_frame: str) -> LoadProtocol:
    """The protocol with --poses N poses chosen from --candidates random ones (--criterion)."""
    from fsw_ident.fit.experiment_design import (candidate_poses, choose_poses,
                                                 expected_observations, pose_informations)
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
    return replace(protocol, poses=poses)


def _alternatives(args: argparse.Namespace, robot: RobotModel, rig: RigProtocol,
                  poses: np.ndarray, k_theta: np.ndarray,
                  target_frame: str) -> list[tuple[str, str, Design, str]]:
    """The design of the same poses and load directions with each shipped sensor (loads at its
    range) and each set-up the protocol records: (sensor file, set-up, design, summary)."""
    from fsw_ident.lifecycle.calibration import SETUPS
    alternatives = []
    for path in sorted(data_path("sensors").glob("*.cal")):
        other = read_calibration(path)
        other_protocol = replace(_scaled_loads(rig.load, other), poses=poses)
        for setup in SETUPS[::-1]:
            try:
                alternative = _design(args, robot, rig, other_protocol, other, k_theta, setup,
                                      target_frame)
            except InputError:
                continue          # the protocol does not record that deflection
            alternatives.append((path.name, setup, alternative,
                                 _design_summary(alternative, other_protocol, other)))
    return alternatives


def _design_document(design: Design, rig: RigProtocol, sensor: SensorCalibration,
                     factors: np.ndarray, joint_names: tuple[str, ...], k_theta: np.ndarray,
                     target_frame: str, alternatives: list) -> dict:
    """What --json prints."""
    from fsw_ident.lifecycle.calibration import json_numbers
    return {
        "protocol": path_seen_from(Path("."), rig.source),      # relative to the current folder
        "sensor": path_seen_from(Path("."), sensor.source),
        "load_scale": factors.tolist(), "setups": list(design.equations),
        "target_frame": target_frame, "joint_names": list(joint_names),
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
                         for name, setup, alt, text in alternatives]}


def _verdict_document(verdict) -> dict:
    """A joint's :class:`fsw_ident.fit.joint_law_design.JointLawVerdict` as --json prints it."""
    return {"joint": verdict.joint, "zone_nm": verdict.zone_nm,
            "plateaus_near_zero": verdict.near_zero, "both_signs": verdict.both_signs,
            "torque_levels": verdict.levels,
            "loading_and_unloading": verdict.loading_and_unloading,
            "near_zero_torque": verdict.reaches_zone, "tells_apart": verdict.distinguishes,
            "proposed_steps": verdict.proposals}


def _print_design(args: argparse.Namespace, design: Design, rig: RigProtocol,
                  protocol: LoadProtocol, sensor: SensorCalibration, factors: np.ndarray,
                  target_frame: str, assumed_path: Path, alternatives: list) -> None:
    """The protocol, the sensor and its noise, the set-ups, the table and the summary, then what
    can identify the joints this protocol cannot."""
    from fsw_ident.cli.reports import design_table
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


def _write_protocol(args: argparse.Namespace, robot: RobotModel, rig: RigProtocol,
                    protocol: LoadProtocol) -> None:
    """The protocol with the chosen poses written to --out, and read back."""
    from fsw_ident.rig.virtual_rig import load_rig_protocol, protocol_toml
    text = protocol_toml(rig, f"{rig.name}-designed-{args.poses}",
                         f"{args.poses} poses chosen by fsw-ident design ({args.criterion}, "
                         f"seed {args.seed}) from {rig.name}", protocol.poses,
                         protocol.loads)
    write_text_atomic(args.out, text)
    load_rig_protocol(args.out, robot)            # what was written loads back
    if not args.json:
        print(f"wrote {args.out}")
