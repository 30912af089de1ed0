"""``fsw-ident validate STIFFNESS LOG...``: how well a stiffness file predicts the deflections
measured in held-out logs, against the noise and the robot's nominal stiffness, with a plot."""

from __future__ import annotations

import argparse
from pathlib import Path

from fsw_ident.cli.arguments import add_force_robot
from fsw_ident.cli.options import (EXIT_CODES, add_log_options, add_setup_options, log_stem,
                                   plateau_settings, read_logs, topic_names, warn)
from fsw_ident.errors import InputError
from fsw_ident.files.atomic_write import check_output_path
from fsw_ident.files.json_text import json_text
from fsw_ident.files.readable import check_readable
from fsw_ident.model.stiffness_file import nominal_stiffness_path, read_stiffness

SUMMARY = "how well a stiffness file predicts measured deflections"


def add_parser(commands) -> None:
    validate = commands.add_parser(
        "validate", help=SUMMARY,
        description="Predict every loaded plateau's deflection with the file's K_theta (or "
                    "its joint laws, where it has them) and "
                    "compare with the measurement: RMS and max error per pose and overall, "
                    "against the noise of the measurement and the robot's nominal stiffness. "
                    "Use logs the fit did not use (held out).", epilog=EXIT_CODES)
    validate.add_argument("stiffness", type=Path, metavar="STIFFNESS", help="stiffness file")
    add_log_options(validate)
    add_setup_options(validate, "the file's target_frame, else the wrench frame")
    validate.add_argument("--plot", type=Path,
                          help="PNG of predicted against measured (default: "
                               "STIFFNESS.LOG.validation.png beside the stiffness file, LOG the "
                               "first log's name); an existing file is never overwritten")
    validate.add_argument("--json", action="store_true", help="one JSON object on stdout")
    add_force_robot(validate)
    validate.set_defaults(handler=run)


def default_validation_plot(stiffness: Path, log: Path) -> Path:
    """validate's default plot, beside the stiffness file, named by the stiffness file and the
    first held-out log, so that one stiffness validated on several logs gets a plot per log
    (``k.json``, ``held.mcap`` -> ``k.held.validation.png``)."""
    return stiffness.with_name(f"{stiffness.name.removesuffix('.json')}.{log_stem(log)}"
                               ".validation.png")


def run(args: argparse.Namespace) -> int:
    from fsw_ident.cli.plots import validation_plot
    from fsw_ident.cli.reports import validation_table
    from fsw_ident.fit.observations import build_observations
    from fsw_ident.fit.validation import compare_predictions, per_pose, summarize
    from fsw_ident.lifecycle.calibration import select_setup
    from fsw_ident.logs.frames import recording_frames
    from fsw_ident.model.robot import load_robot
    robot = load_robot(args.robot)
    stiffness = read_stiffness(args.stiffness).for_robot(robot, f"stiffness file {args.stiffness}",
                                                         args.force_robot)
    robot_warnings = stiffness.forced_robot_warnings(robot, f"stiffness file {args.stiffness}")
    warn(robot_warnings)
    topics = topic_names(args)
    check_readable(args.logs, "log")
    plot = args.plot or default_validation_plot(args.stiffness, args.logs[0])
    check_output_path(plot, "--plot")
    recording = select_setup(read_logs(args, robot_joints=robot.joint_names,
                                   robot_name=robot.name, settings=plateau_settings(args),
                                   robot_frames=frozenset(robot.frames)),
                             args.setup, topics)
    warn(recording.warnings)
    fitted = {source.get("sha256") for source in stiffness.metadata.get("sources", [])
              if isinstance(source, dict)}
    reused = [str(s.path) for s in recording.sources if s.sha256 in fitted]
    if reused:
        warn([f"{', '.join(reused)} was used by the fit that made {args.stiffness}: this is "
               "not a held-out validation"])
    target_frame = args.target_frame or stiffness.metadata.get("target_frame")
    robot, frame_notes = recording_frames(robot, recording, target_frame)
    observations = build_observations(recording, robot, target_frame,
                                      sag_compliance=stiffness.compliance())
    warn(frame_notes + observations.notes)
    if observations.loaded == 0:
        raise InputError(f"{args.logs[0]}: no loaded plateau to validate against")
    models = {f"{args.stiffness.name}": stiffness}
    nominal_path = nominal_stiffness_path(robot.source)
    if nominal_path.is_file():
        models["nominal"] = read_stiffness(nominal_path).for_robot(
            robot, f"stiffness file {nominal_path}")
    comparisons = {label: compare_predictions(observations, robot, model.compliance(),
                                              model.nonlinear_joint_models())
                   for label, model in models.items()}
    warn([f"{c.setup}: {c.dropped} loaded plateaus have no finite measurement (e.g. the "
           "tracker lost its target) and are left out" for c in next(iter(comparisons.values()))
           if c.dropped])
    summaries = {label: {c.setup: (per_pose(c), summarize(c)) for c in items}
                 for label, items in comparisons.items()}
    validation_plot(plot, comparisons)
    if args.json:
        print(json_text({
            "stiffness": str(args.stiffness), "logs": [str(s.path) for s in recording.sources],
            "held_out": not reused, "plot": str(plot), "stiffness_warnings": robot_warnings,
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
