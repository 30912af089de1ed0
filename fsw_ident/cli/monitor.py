"""``fsw-ident monitor WELD.mcap... --stiffness CURRENT.json``: compare production welds with the
current stiffness, say what they identify, add them to the history and alarm on drift (exit code
4, as recalibrate)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fsw_ident.cli.arguments import number_in
from fsw_ident.cli.options import (EXIT_CODES, add_drift_options, add_max_relative_std,
                                   add_recording_options, add_sensor_options, add_setup_options,
                                   equipment, topic_names, warn)
from fsw_ident.errors import DriftAlarm, UnidentifiableError
from fsw_ident.files.atomic_write import check_output_path
from fsw_ident.files.provenance import file_sha256, path_seen_from
from fsw_ident.files.readable import check_readable
from fsw_ident.model.stiffness_file import read_stiffness, write_stiffness

SUMMARY = "compare production welds with the current stiffness, alarm on drift"

#: --setup's choices and the weld's deflection set-ups each uses.
SETUP_CHOICES = {"auto": ("joint_deflection", "tracker"), "joint": ("joint_deflection",),
                 "tracker": ("tracker",)}


def add_parser(commands) -> None:
    from fsw_ident.fit.weld_observations import WINDOW_S
    monitor = commands.add_parser(
        "monitor", help=SUMMARY,
        description="For each weld recording (joint states, the process force on the F/T "
                    "sensor, and the joint-side deflection or a tracker), predict the deflection "
                    "under the measured force and the arm's weight with the current "
                    "stiffness and compare it with the measured one, window by window (what "
                    "changes slowly and is not modelled, such as the sensor's bias, taken "
                    "out). Report each joint's implied change with its "
                    "uncertainty, per weld and for all welds together, and which joints the "
                    "welds identify (the information matrix on their own poses and forces) and "
                    "how many more welds would, or for a joint they do not turn, how the process "
                    "force lies to its axis and what seams would. Exit 4 when, over all the "
                    "welds, a joint drifted: |z| above --z-threshold and the change above "
                    "--max-change; exit 3 when no joint drifted but the welds cannot see some "
                    "joint (no verdict on it).", epilog=EXIT_CODES)
    add_recording_options(monitor)
    monitor.add_argument("--stiffness", type=Path, required=True, metavar="CURRENT.json",
                         help="the robot's current stiffness (its latest calibration)")
    monitor.add_argument("--history", type=Path, metavar="DIR",
                         help="calibration history to add the welds to (one entry each, with "
                              "the stiffness it implies); fsw-ident history shows them beside "
                              "the load tests")
    add_setup_options(monitor, "the current stiffness's target_frame, else the wrench frame")
    monitor.add_argument("-o", "--out", type=Path, metavar="STIFFNESS",
                         help="also write the stiffness all the welds together imply (the "
                              "joints they do not identify carried over from --stiffness, "
                              "marked from_prior); an existing file is never overwritten")
    add_drift_options(monitor)
    add_max_relative_std(monitor)
    add_sensor_options(monitor)
    monitor.add_argument("--window", type=number_in(float, 0.05, 600.0), default=WINDOW_S,
                         metavar="S",
                         help="window within which the slow part is a straight line, 0.05 .. "
                              "600 s (default: %(default)g)")
    monitor.set_defaults(handler=run)


def _comparison(label: str, comparison) -> str:
    from fsw_ident.lifecycle.recalibration import change_table
    info = comparison.information
    noise = ", ".join(f"{name} {value:.3g} {'rad' if name == 'joint_deflection' else 'm'}"
                      for name, value in sorted(info.sigma.items()))
    lines = [f"{label} (recorded {comparison.recorded}; {info.samples} samples in "
             f"{info.windows} windows, {info.rejected} left out; noise {noise}):",
             f"{'joint':<10} {'torque RMS':>11} {'its noise':>10} {'predicted':>10}  (within "
             "the windows: N*m, N*m from the wrench's noise, rad)"]
    lines += [f"{name:<10} {t:11.3g} {e:10.3g} {p:10.3g}" for name, t, e, p in
              zip(info.joint_names, info.torque_rms, info.torque_noise_rms, info.predicted_rms)]
    return "\n".join(lines + [change_table(comparison.changes)])


def _visibility(visibility, max_change: float, welds: int) -> str:
    from fsw_ident.lifecycle.monitoring import IDENTIFIED, MAX_WELDS, UNSEEN
    lines = [f"what the {welds} weld(s) identify (their own poses and forces):"]
    for v in visibility:
        if v.status == UNSEEN:
            lines.append(f"  {v.name:<10} not seen: its torque within the windows is "
                         f"{v.torque_rms:.3g} N*m RMS; no number of welds like these identifies "
                         "it" + _what_would(v, max_change, welds))
            continue
        state = "identified" if v.status == IDENTIFIED else "weakly seen, not identified"
        if v.more_welds == 0:
            more = f"resolves --max-change {100 * max_change:g} %"
        elif not v.resolvable:
            more = (f"no number of welds resolves --max-change {100 * max_change:g} % (the F/T "
                    "calibration's and the current stiffness's uncertainty alone exceed it)")
        elif v.more_welds is None:
            more = (f"more than {MAX_WELDS} more welds like these would be needed to resolve "
                    f"--max-change {100 * max_change:g} %")
        else:
            more = (f"{v.more_welds} more weld(s) like these would resolve --max-change "
                    f"{100 * max_change:g} %")
        lines.append(f"  {v.name:<10} {state}: relative std {100 * v.relative_std:.3g} %, "
                     f"resolves a change of {100 * v.resolved_change:.3g} %; {more}"
                     + ("" if v.status == IDENTIFIED else _what_would(v, max_change, welds)))
    return "\n".join(lines)


#: Below this distance (m) between the force's line and a joint's axis, the tool point lies on
#: the axis; below this angle (rad), the force runs along it.
ON_AXIS_M, ALONG_AXIS_RAD = 0.005, 0.17


def _what_would(v, max_change: float, welds: int) -> str:
    """Which seams would identify a joint the welds do not: how the process force lies to its
    axis, what that lacks and the torque about it a seam would need."""
    if not np.isfinite(v.line_distance):
        return ": a load test, or seams whose forces turn it"
    lacks = ("the tool point lies on its axis: seams welded with the tool point off the axis "
             "(a tool offset from it, or the tool tilted so that its axis misses the joint's)"
             if v.line_distance < ON_AXIS_M else
             "the force runs along its axis: seams that put the force across the axis (the "
             "tool tilted against it)" if v.line_angle < ALONG_AXIS_RAD else
             "seams whose force passes further from its axis, or more across it")
    text = (f"; the process force's line passes {1e3 * v.line_distance:.3g} mm from its axis at "
            f"{np.degrees(v.line_angle):.0f} deg to it (the torque about a joint is the force "
            f"times that distance times the angle's sine); {lacks}")
    needed = []
    if np.isfinite(v.torque_to_identify):
        needed.append(f"about {v.torque_to_identify:.2g} N*m RMS would identify it")
    if np.isfinite(v.torque_to_resolve):
        needed.append(f"{v.torque_to_resolve:.2g} N*m resolve --max-change "
                      f"{100 * max_change:g} %")
    if needed:
        text += (f"; a seam whose force turns it within the windows by {', '.join(needed)}, in "
                 f"{welds} weld(s) like these")
    return text + "; or a load test"


def _entry(comparison, current_path: Path, history: Path) -> tuple:
    """The weld's implied stiffness and its history entry, their paths seen from ``history``."""
    from fsw_ident.lifecycle.calibration import json_numbers
    from fsw_ident.lifecycle.history import WELD
    from fsw_ident.lifecycle.recalibration import (DRIFTED, change_entries, diagonal_values,
                                                   identified_joints)
    from fsw_ident.lifecycle.monitoring import paths_seen_from
    implied = paths_seen_from(comparison.implied, history)
    entry = {"kind": WELD, "created": implied.metadata["created"],
             "recorded": comparison.recorded,
             "k_theta": json_numbers(diagonal_values(implied, "k_theta")),
             "k_theta_std": json_numbers(diagonal_values(implied, "k_theta_std")),
             "k_theta_std_type_b": implied.metadata["k_theta_std_type_b"],
             "interval95": implied.metadata["interval95"],
             "identified": identified_joints(implied).tolist(),
             "previous": path_seen_from(history, current_path),
             "previous_sha256": file_sha256(current_path),
             "changes": change_entries(comparison.changes),
             "drifted": [c.name for c in comparison.changes if c.status == DRIFTED],
             "sources": implied.metadata["sources"]}
    return implied, entry


def run(args: argparse.Namespace) -> int:
    from fsw_ident.lifecycle.history import append_entries, history_for_robot
    from fsw_ident.lifecycle.monitoring import monitor_welds, paths_seen_from
    from fsw_ident.lifecycle.recalibration import DRIFTED, NOT_IDENTIFIED, compared_basis
    from fsw_ident.model.robot import load_robot
    check_readable(args.logs, "log")
    if args.out is not None:
        check_output_path(args.out, "-o")
    robot = load_robot(args.robot)
    current = read_stiffness(args.stiffness).for_robot(robot, f"stiffness {args.stiffness}")
    if args.history is not None:
        history_for_robot(args.history, robot.name)
    monitoring = monitor_welds(
        args.logs, robot, current, args.stiffness, equipment(args), args.z_threshold,
        args.max_change, args.max_relative_std, topic_names(args),
        args.target_frame or current.metadata.get("target_frame"), SETUP_CHOICES[args.setup],
        args.time, args.crc_check, args.window)
    warn(monitoring.warnings)
    pooled = monitoring.pooled
    basis = compared_basis(current, pooled.implied)
    print(f"{len(monitoring.welds)} weld(s) against the current stiffness {args.stiffness} "
          f"(drift: |z| > {args.z_threshold:g} and |change| > {100 * args.max_change:g} %; "
          f"{basis})")
    for comparison in monitoring.welds:
        print()
        print(_comparison(Path(comparison.sources[0]["path"]).name, comparison))
    if len(monitoring.welds) > 1:
        print()
        print(_comparison(f"all {len(monitoring.welds)} welds", pooled))
    print()
    print(_visibility(monitoring.visibility, args.max_change, len(monitoring.welds)))
    if args.history is not None:
        items = [_entry(c, args.stiffness, args.history) for c in monitoring.welds]
        paths = append_entries(
            args.history, items, robot.name, args.lock_timeout,
            on_wait=lambda: print(f"fsw-ident monitor: waiting for another writer of "
                                  f"{args.history}", file=sys.stderr))
        print(f"wrote {', '.join(path.name for path in paths)} to the history {args.history}")
    if args.out is not None:
        write_stiffness(args.out, paths_seen_from(pooled.implied, args.out.absolute().parent))
        print(f"wrote {args.out}")
    changes = pooled.changes
    drifted = [c for c in changes if c.status == DRIFTED]
    unseen = [c.name for c in changes if c.status == NOT_IDENTIFIED]
    if drifted:
        details = ", ".join(f"{c.name} {100 * c.change:+.1f} % (z = {c.z:.1f})" for c in drifted)
        raise DriftAlarm(f"stiffness drifted over {len(monitoring.welds)} weld(s): {details}"
                         + (f"; not identified: {', '.join(unseen)}" if unseen else ""))
    if unseen:
        raise UnidentifiableError(
            f"the welds cannot identify {', '.join(unseen)}: no verdict on "
            f"{'it' if len(unseen) == 1 else 'them'} (a load test, fsw-ident recalibrate, "
            "checks them); no other joint drifted")
    return 0
