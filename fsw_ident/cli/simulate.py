"""``fsw-ident simulate``: an identification protocol run on the virtual rig (a simulated sensor
on a virtual CAN bus), written as an MCAP log and a summary of the run."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

from fsw_ident.cli.arguments import add_force_robot, non_negative_int, output_path
from fsw_ident.cli.options import warn
from fsw_ident.cli.running import Progress
from fsw_ident.files.atomic_write import (atomic_output, check_output_folder, check_output_path,
                                          os_error, write_text_atomic)
from fsw_ident.files.json_text import json_text
from fsw_ident.files.provenance import path_seen_from, run_time
from fsw_ident.files.shipped import DEFAULT_PROTOCOL, DEFAULT_ROBOT
from fsw_ident.model.stiffness_file import (nominal_stiffness_path, read_stiffness,
                                            stiffness_document)

SUMMARY = "run a protocol on the virtual rig"


def add_parser(commands) -> None:
    simulate = commands.add_parser(
        "simulate", help=SUMMARY,
        description="Run an identification protocol on the virtual rig: the robot deflects by the "
                    "true stiffness; the wrench is measured by a simulated sensor over a virtual "
                    "CAN bus and the acquisition, as on hardware. Writes NAME.mcap and "
                    "NAME.simulation.json into the output folder.")
    simulate.add_argument("--protocol", type=Path, default=DEFAULT_PROTOCOL,
                          help="protocol TOML (default: the shipped static-full.toml)")
    simulate.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                          help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    simulate.add_argument("--truth", type=Path,
                          help="the true stiffness (default: the robot's nominal stiffness); its "
                               "'joint_models' section, if any, gives the true robot lost motion, "
                               "a stiffness that grows with torque, hysteresis (its robot "
                               "follows its torque history) or a gravity compensator")
    simulate.add_argument("--out", type=output_path, required=True, help="output folder")
    simulate.add_argument("--seed", type=non_negative_int, default=0,
                          help="random seed (default: 0)")
    add_force_robot(simulate)
    simulate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from fsw_ident.model.robot import load_robot
    from fsw_ident.rig.virtual_rig import load_rig_protocol
    robot = load_robot(args.robot)
    truth_path = args.truth or nominal_stiffness_path(robot.source)
    truth = read_stiffness(truth_path)
    truth = truth.for_robot(robot, f"stiffness file {truth_path}", args.force_robot)
    rig = load_rig_protocol(args.protocol, robot)
    check_output_folder(args.out, "--out")
    created = not args.out.exists()
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise os_error(args.out, error) from None
    try:
        return _simulate(args, robot, truth, truth_path, rig)
    except BaseException:
        if created:                  # nothing half-done: the folder this run made goes too
            with contextlib.suppress(OSError):
                args.out.rmdir()
        raise


def _simulate(args: argparse.Namespace, robot, truth, truth_path, rig) -> int:
    """Run the protocol and write the log and its summary into the folder ``--out``."""
    from fsw_ident.logs.mcap_writer import write_log
    from fsw_ident.rig.virtual_rig import run_virtual_rig
    log_path = args.out / f"{rig.name}.mcap"
    summary_path = args.out / f"{rig.name}.simulation.json"
    for path in (log_path, summary_path):
        check_output_path(path, "--out folder")
    print(f"fsw-ident simulate: {rig.name}, {len(rig.load.poses)} poses, "
          f"{rig.load.duration_s:.0f} s of recording, sensor {rig.sensor.part_number}, "
          f"{rig.bitrate} bit/s", file=sys.stderr)
    # the recording starts at the time of the run (whole seconds), as a real one would: the
    # history of its calibration then shows when it ran, not the rig's fixed clock
    started = float(int(run_time()))
    joint_models = (truth.joint_models(f"stiffness file {truth_path}")
                    if truth.metadata.get("joint_models") is not None else None)
    run = run_virtual_rig(robot, rig, truth.k_theta, args.seed, start_s=started,
                          progress=Progress("fsw-ident simulate"), joint_models=joint_models)

    def seen(path):
        return path_seen_from(args.out, path)

    forced = truth.forced_robot_warnings(robot, f"stiffness file {truth_path}")
    warn(forced)

    summary = {"protocol": seen(rig.source), "robot": seen(robot.source),
               "truth": stiffness_document(truth), "truth_file": seen(truth_path),
               "seed": args.seed, "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                             time.gmtime(started)),
               "duration_s": run.duration_s, "sensor": run.sensor_serial,
               "wrench_frame": rig.wrench_frame, "target_frame": rig.target_frame,
               "bus": run.link, "log": log_path.name, "stiffness_warnings": forced}
    with atomic_output(log_path, option="--out folder") as temporary:
        write_log(temporary, run.topics, metadata={"robot": robot.name, "protocol": rig.name,
                                                   "seed": str(args.seed)})
    write_text_atomic(summary_path, json_text(summary, indent=2) + "\n", option="--out folder")
    counts = ", ".join(f"{t.topic} {len(t.stamp_ns)}" for t in run.topics)
    print(f"wrote {log_path} ({counts} messages) and {summary_path}")
    robot_option = ("" if robot.source.resolve() == DEFAULT_ROBOT.resolve()
                    else f" --robot {robot.source}")
    print(f"next: fsw-ident fit {log_path}{robot_option} --target-frame {rig.target_frame}")
    return 0
