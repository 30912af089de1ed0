"""Every input path option of both command lines, found in their parsers, and the arguments
that run each command on the shipped inputs with one of those paths replaced (the path options'
test and the bad-input corpus use them)."""

import argparse
from pathlib import Path

from fsw_ident.cli import build_parser as ident_parser
from fsw_plan.cli import build_parser as plan_parser

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = str(ROOT / "data" / "samples" / "sample.mcap")
NOMINAL = str(ROOT / "data" / "robots" / "zk3000_500.stiffness.json")
#: Each command's arguments that run it on the shipped inputs (``OUT`` stands for a new path).
BASE = {
    ("fsw-ident", "robot"): ["robot"],
    ("fsw-ident", "fit"): ["fit", SAMPLE, "--target-frame", "tracker_target", "-o", "OUT"],
    ("fsw-ident", "validate"): ["validate", NOMINAL, SAMPLE, "--plot", "OUT"],
    ("fsw-ident", "design"): ["design"],
    ("fsw-ident", "recalibrate"): ["recalibrate", SAMPLE, "--history", "OUT", "--previous",
                                   NOMINAL],
    ("fsw-ident", "monitor"): ["monitor", SAMPLE, "--stiffness", NOMINAL],
    ("fsw-ident", "inspect"): ["inspect", SAMPLE],
    ("fsw-ident", "simulate"): ["simulate", "--out", "OUT"],
    ("fsw-ident", "acquire"): ["acquire", "--duration", "0.05", "--out", "OUT"],
    ("fsw-plan", "plan"): ["--out", "OUT"],
    ("fsw-plan", "evaluate"): ["evaluate", "--q", "0,-90,90,0,45,0", "--deg", "--normal",
                               "0,0,1"],
    ("fsw-plan", "check-cell"): ["check-cell",
                                 str(ROOT / "data" / "cells" / "zk3000_500_positioner.toml"),
                                 "--png", "OUT.png"],
    ("fsw-plan", "calibrate-cell"): ["calibrate-cell",
                                     str(ROOT / "data" / "cells" / "zk3000_500_positioner.toml"),
                                     str(ROOT / "data" / "samples" / "cell_calibration.csv"),
                                     "--out", "OUT.toml"],
    ("fsw-plan", "simulate-calibration"): ["simulate-calibration",
                                           str(ROOT / "data" / "samples"
                                               / "cell_calibration.truth.toml"),
                                           "--out", "OUT.csv"],
}
#: Path options that are outputs or folders, not input files (their own tests check them).
NOT_INPUT_FILES = {"-o", "--out", "--plot", "--png", "--report", "--history", "folder",
                   "plan_dir"}
#: ``fsw-plan verify``'s, ``export``'s and ``record``'s inputs are checked after their plan
#: folder's (test_verify.py, test_export.py, test_monitor.py).
SKIPPED = {("fsw-plan", "verify"), ("fsw-plan", "export"), ("fsw-plan", "record")}


def subparsers(parser):
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def input_paths():
    commands = [("fsw-ident", name, sub) for name, sub in subparsers(ident_parser()).items()]
    top = plan_parser()
    commands += [("fsw-plan", "plan", top)]
    commands += [("fsw-plan", name, sub) for name, sub in subparsers(top).items()]
    for program, name, parser in commands:
        for action in parser._actions:
            option = action.option_strings[0] if action.option_strings else action.dest
            if action.type is Path and option not in NOT_INPUT_FILES:
                yield program, name, option, bool(action.option_strings)


INPUT_PATHS = [case for case in input_paths() if case[:2] not in SKIPPED]


def argv_with(program, name, option, is_option, bad, tmp_path):
    argv = [str(tmp_path / "out-new") + a[3:] if a.startswith("OUT") else a
            for a in BASE[(program, name)]]
    if is_option:
        return argv + [option, bad]
    # a positional: the first path-like argument of the base stands in for it
    positional = {"file": 1, "logs": 1, "stiffness": 1, "cell_file": 1, "true_cell": 1,
                  "measurements": 2}[option]
    if option == "logs" and name == "validate":
        positional = 2
    if name == "robot":
        return argv + [bad]
    return argv[:positional] + [bad] + argv[positional + 1:]
