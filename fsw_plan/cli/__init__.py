"""``fsw-plan``: plan robot and positioner poses along a weld seam, those of the smallest
predicted tool deviation under the process forces (or, ``--objective vf``, of the largest
stiffness index V_f), every joint step between neighbouring points within ``--max-step``
wherever a path allows it (a warning says where none does).

``fsw-plan --cell CELL.toml --stiffness FILE --seam SEAM.csv --out DIR`` plans a seam;
``fsw-plan verify PLAN_DIR --stiffness TRUE.json`` welds a plan on the simulated robot;
``fsw-plan record PLAN_DIR --stiffness TRUE.json`` writes its welds as a cell records them;
``fsw-plan evaluate`` evaluates the stiffness chain at one robot pose;
``fsw-plan check-cell CELL.toml`` shows the cell's collision bodies and clearances;
``fsw-plan calibrate-cell CELL.toml MEASUREMENTS.csv --out NEW.toml`` fits the positioner;
``fsw-plan simulate-calibration TRUE.toml --out POINTS.csv`` measures a simulated cell for it.
``fsw-plan report DIR`` makes the HTML report of a demo or plan folder again.
``fsw-plan export PLAN_DIR --format krl|rapid|ros2|csv`` writes a plan's weld as a robot program.
"""

from __future__ import annotations

import argparse
import os
import sys

# numpy's BLAS on one thread, unless the user chose (read when numpy is first loaded, so only
# where this module is, as for fsw-plan and the plans fsw-demo starts): the planner's matrix
# products are small, OpenBLAS's threads took longer to wake than to compute them (the path's
# 424 x 8 x 424 products 4x) and waited for the collision checks' threads; the products are the
# same numbers on any number of threads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fsw_ident import __version__
from fsw_ident.cli import help_text, join_number_lists, run_command
from fsw_plan.cli import (calibrate_cell, check_cell, evaluate, export, plan, record, report,
                          simulate_calibration, verify)
from fsw_plan.cli.program import PROGRAM

__all__ = ["COMMANDS", "build_parser", "main"]

#: The sub-commands, in the order of --help.
COMMANDS = (evaluate, verify, record, check_cell, simulate_calibration, calibrate_cell, export,
            report)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description=help_text(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit codes: 0 planned, 2 bad input (one line on stderr, nothing written)")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    plan.add_options(parser)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(join_number_lists(argv))
    if args.command is None:
        if args.out is None:
            parser.error("give --out DIR to plan a seam, or a COMMAND")
        return run_command(PROGRAM, lambda: plan.run(args))
    return run_command(PROGRAM, lambda: args.handler(args))
