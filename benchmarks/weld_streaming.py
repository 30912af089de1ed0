"""How long does a weld of minutes at the controller's rates take to monitor, and in how much
memory, read a batch of chunks at a time against read whole?

The weld is the shipped seam's whole reference plan in the shipped cell at the cell's rates
(``fsw_plan.weld.recording``: joint states and deflections 500 Hz, the wrench 1 kHz), the
plunge, dwell and exit of the default force profile: about 3.7 min. Its information is computed
as ``fsw-ident monitor`` computes it, read a batch of chunks at a time
(``SeriesStream`` and ``streamed_weld_information``), and, as the baseline of the same run,
from the file read whole (``read_series`` and ``weld_information``); and the file's decoding
alone (``read_log``). Each is timed (best of ``--repeat``) and its peak of traced memory taken
(``tracemalloc``, numpy's arrays included) in a run of its own.

    python benchmarks/weld_streaming.py [--weld FILE.mcap] [--repeat 3]

``--weld`` reads that recording (simulated into it first when it does not exist).
"""

import argparse
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd

from fsw_ident.files.shipped import DEFAULT_CELL
from fsw_ident.fit.weld_observations import streamed_weld_information, weld_information
from fsw_ident.logs import SeriesStream, read_log, read_series, write_log
from fsw_ident.logs.recording import TopicNames
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import load_stiffness_for
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.verify import plan_poses

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "data" / "reference_outputs"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--weld", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    cell = load_cell(DEFAULT_CELL)
    nominal, _ = load_stiffness_for(cell.robot)
    robot, names = cell.robot, tuple(cell.robot.joint_names)
    with tempfile.TemporaryDirectory() as temporary:
        path = args.weld or Path(temporary) / "weld.mcap"
        if not path.exists():
            table = pd.read_csv(REFERENCE / "plan.csv")
            poses = plan_poses(cell, table, "plan", REFERENCE)
            traverse = table["time_s"].to_numpy(float)[poses.rows]
            started = time.perf_counter()
            write_log(path, weld_topics(cell, poses, traverse, nominal,
                                        np.random.default_rng(0), sensors=CellSensors()))
            print(f"simulated {path} in {time.perf_counter() - started:.0f} s", file=sys.stderr)
        decoded = read_log(path, TopicNames().types()).decoded
        compliance = nominal.compliance()
        runs = {
            "streamed (monitor's reading)": lambda: streamed_weld_information(
                SeriesStream(path, names, robot.name), robot, compliance),
            "read whole (baseline)": lambda: weld_information(
                read_series(path, names, robot.name), robot, compliance),
            "decoding alone (read_log)": lambda: read_log(path, TopicNames().types()),
        }
        results = {}
        for label, run in runs.items():
            best = np.inf
            for _ in range(args.repeat):
                started = time.perf_counter()
                run()
                best = min(best, time.perf_counter() - started)
            tracemalloc.start()
            run()
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            results[label] = best, peak
        information = streamed_weld_information(SeriesStream(path, names, robot.name), robot,
                                                compliance)
        size = path.stat().st_size
    counts = ", ".join(f"{name} {topic.count}" for name, topic in sorted(decoded.items()))
    print(f"weld {size / 1e6:.1f} MB, {information.windows} windows of 1 s "
          f"({information.windows / 60:.1f} min compared), messages: {counts}")
    for label, (best, peak) in results.items():
        print(f"{label:<30} {best:6.2f} s (best of {args.repeat})  peak traced memory "
              f"{peak / 1e6:7.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
