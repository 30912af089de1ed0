"""``fsw-ident history DIR``: the calibrations of a history folder as a table, and a plot of each
k_i over them with its 95 % interval."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fsw_ident.cli.options import EXIT_CODES, warn
from fsw_ident.errors import InputError
from fsw_ident.files.atomic_write import check_output_path
from fsw_ident.lifecycle.history import read_history, recorded_utc

SUMMARY = "list the calibrations of a history and plot each k_i over time"


def add_parser(commands) -> None:
    history = commands.add_parser(
        "history", help=SUMMARY,
        description="List the calibrations of a history folder, load tests and monitored "
                    "welds on one time axis (by the time their logs were recorded, not the "
                    "order they were added in), and plot each k_i over them with its 95 % "
                    "interval.", epilog=EXIT_CODES)
    history.add_argument("folder", type=Path, metavar="DIR", help="history folder")
    history.add_argument("--plot", type=Path,
                         help="PNG to write (default: DIR/history-N.png, N the latest "
                              "calibration's number: a new calibration gets a new plot, a "
                              "rerun finds its plot there); an existing file is never "
                              "overwritten")
    history.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from fsw_ident.cli.plots import history_plot
    from fsw_ident.cli.reports import history_table
    history = read_history(args.folder)
    if not history.entries:
        raise InputError(f"history {args.folder}: the index lists no calibrations")
    warn([f"history {args.folder}: {name} is not in the index (an interrupted "
           "recalibration?)" for name in history.orphans()])
    n = len(history.joint_names)
    latest = history.entries[-1]["number"]
    entries = history.in_recorded_order()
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
                          for e in entries], dtype=float).reshape(-1, n, 2)
    flagged = np.array([[name in (e.get("drifted") or []) for name in history.joint_names]
                        for e in entries])
    history_plot(plot, history.joint_names,
                 [f"{e['number']}: {recorded_utc(e)[:10]}"
                  + (" weld" if e.get("kind") == "weld" else "") for e in entries],
                 np.array([e["k_theta"] for e in entries], dtype=float), intervals,
                 flagged)
    print(f"wrote {plot}")
    return 0
