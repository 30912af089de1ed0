"""``fsw-ident``: identification of joint stiffness from static load tests.

* ``fsw-ident fit LOG...``: joint stiffness with its uncertainty from MCAP logs;
* ``fsw-ident inspect LOG...``: topics, rates, frames, poses and plateaus of a recording;
* ``fsw-ident simulate``: a protocol run on the virtual rig (simulated sensor on a virtual CAN bus);
* ``fsw-ident acquire``: record the F/T sensor over CAN into MCAP;
* ``fsw-ident robot [FILE]``: joints, limits, frames and TCP of a robot description.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import can
import numpy as np

from fsw_ident import __version__, cdr
from fsw_ident.atomic_write import write_text_atomic
from fsw_ident.calibration import SETUPS, calibrate
from fsw_ident.can_bus import BusClock, PacedBus
from fsw_ident.cli_support import Progress, run_command
from fsw_ident.errors import InputError, UnidentifiableError
from fsw_ident.ft_acquisition import SensorClient, stream_wrench
from fsw_ident.ft_calibration import read_calibration
from fsw_ident.ft_sensor import SimulatedSensor
from fsw_ident.mcap_log import LogWriter, TopicData, write_log
from fsw_ident.plateaus import PlateauSettings, segment
from fsw_ident.recording import TopicNames, read_recording
from fsw_ident.reports import fit_table, recording_table
from fsw_ident.robot import RobotModel, load_robot
from fsw_ident.shipped import DEFAULT_PROTOCOL, DEFAULT_ROBOT, DEFAULT_SENSOR
from fsw_ident.stiffness_file import (nominal_stiffness_path, read_stiffness,
                                      stiffness_document, write_stiffness)
from fsw_ident.stiffness_fit import MODELS, FitSettings
from fsw_ident.virtual_rig import load_rig_protocol, run_virtual_rig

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

    simulate = commands.add_parser(
        "simulate", help="run a protocol on the virtual rig",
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
    simulate.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    simulate.set_defaults(handler=simulate_command)

    acquire = commands.add_parser(
        "acquire", help="record the F/T sensor over CAN into MCAP",
        description="Read the sensor's configuration over CAN, tare it, poll it and write "
                    "/ft_sensor/wrench into MCAP as it goes. With --interface virtual (the "
                    "default) a simulated sensor answers on the virtual bus.")
    acquire.add_argument("--interface", default="virtual",
                         help="python-can interface: virtual, socketcan, pcan, kvaser, ...; "
                              "'config' uses python-can's configuration file (default: virtual)")
    acquire.add_argument("--channel", default="fsw-can0", help="bus channel (default: fsw-can0)")
    acquire.add_argument("--bitrate", type=int, default=1_000_000,
                         help="bit/s (default: 1000000)")
    acquire.add_argument("--base-id", type=lambda text: int(text, 0), default=0x7F,
                         help="the sensor's base id (default: 0x7f)")
    acquire.add_argument("--rate", type=float, default=1000.0, help="samples/s (default: 1000)")
    acquire.add_argument("--duration", type=float, default=10.0, help="seconds (default: 10)")
    acquire.add_argument("--frame-id", default="ft_sensor",
                         help="header.frame_id of the wrench (default: ft_sensor)")
    acquire.add_argument("--sensor", type=Path, default=DEFAULT_SENSOR,
                         help="calibration of the simulated sensor (virtual interface only)")
    acquire.add_argument("--out", type=Path, required=True, help="MCAP file to write")
    acquire.set_defaults(handler=acquire_command)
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


def simulate_command(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    truth_path = args.truth or nominal_stiffness_path(robot.source)
    truth = read_stiffness(truth_path)
    truth = truth.for_robot(robot, f"stiffness file {truth_path}")
    rig = load_rig_protocol(args.protocol, robot)
    args.out.mkdir(parents=True, exist_ok=True)
    log_path = args.out / f"{rig.name}.mcap"
    summary_path = args.out / f"{rig.name}.simulation.json"
    for path in (log_path, summary_path):
        if path.exists():
            raise InputError(f"{path} exists already; it is never overwritten, choose another "
                             "--out folder")
    print(f"fsw-ident simulate: {rig.name}, {len(rig.load.poses)} poses, "
          f"{rig.load.duration_s:.0f} s of recording, sensor {rig.sensor.part_number}, "
          f"{rig.bitrate} bit/s", file=sys.stderr)
    run = run_virtual_rig(robot, rig, truth.k_theta, args.seed,
                          progress=Progress("fsw-ident simulate"))
    partial = log_path.with_name(f".{log_path.name}.partial")
    write_log(partial, run.topics, metadata={"robot": robot.name, "protocol": rig.name,
                                             "seed": str(args.seed)})
    partial.replace(log_path)
    summary = {"protocol": str(rig.source), "robot": str(robot.source),
               "truth": stiffness_document(truth), "truth_file": str(truth_path),
               "seed": args.seed, "duration_s": run.duration_s, "sensor": run.sensor_serial,
               "wrench_frame": rig.wrench_frame, "target_frame": rig.target_frame,
               "bus": run.link, "log": str(log_path)}
    write_text_atomic(summary_path, json.dumps(summary, indent=2) + "\n")
    counts = ", ".join(f"{t.topic} {len(t.stamp_ns)}" for t in run.topics)
    print(f"wrote {log_path} ({counts} messages) and {summary_path}")
    print(f"next: fsw-ident fit {log_path} --robot {robot.source} --target-frame "
          f"{rig.target_frame}")
    return 0


def acquire_command(args: argparse.Namespace) -> int:
    if args.out.exists():
        raise InputError(f"{args.out} exists already; it is never overwritten")
    if args.rate <= 0 or args.duration <= 0:
        raise InputError("--rate and --duration must be positive")
    clock = BusClock(args.bitrate, realtime=True)
    sensor = None
    try:
        if args.interface == "config":
            bus = can.Bus()
        else:
            bus = can.Bus(interface=args.interface, channel=args.channel, bitrate=args.bitrate)
    except (can.CanError, ValueError, OSError, ImportError) as error:
        raise InputError(f"CAN: cannot open {args.interface} channel {args.channel}: "
                         f"{' '.join(str(error).split())}") from None
    try:
        if args.interface == "virtual":
            sensor_bus = can.Bus(interface="virtual", channel=args.channel)
            sensor = SimulatedSensor(PacedBus(sensor_bus, clock), read_calibration(args.sensor),
                                     lambda t: np.zeros(6), clock, np.random.default_rng(),
                                     base_id=args.base_id).start()
            bus = PacedBus(bus, clock)
        client = SensorClient(bus, base_id=args.base_id)
        info = client.info()
        print(f"fsw-ident acquire: sensor {info.serial}, firmware "
              f"{'.'.join(map(str, info.firmware))}, units {info.unit_names}, counts per unit "
              f"{info.counts_per_force}/{info.counts_per_torque}; taring", file=sys.stderr)
        bias = client.tare()
        with LogWriter(args.out, metadata={"sensor": info.serial}) as writer:
            def sink(stamps, wrench):
                writer.write(TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED,
                                       np.round(stamps * 1e9).astype(np.int64), args.frame_id,
                                       {"wrench": wrench}))
                writer.flush()
            epoch = time.time() - clock.now()
            try:
                count = stream_wrench(client, info, bias, clock, args.rate, args.duration, sink,
                                      epoch_s=epoch, progress=Progress("fsw-ident acquire"))
            finally:
                print(f"fsw-ident acquire: link {json.dumps(client.stats.summary())}",
                      file=sys.stderr)
        print(f"wrote {args.out}: {count} samples in {args.duration:g} s "
              f"({count / args.duration:.0f} per s)")
    finally:
        if sensor is not None:
            sensor.stop()
            sensor.bus.shutdown()
        bus.shutdown()
    return 0

