"""Start-up time of the command-line tools: ``--help`` and ``--version``, against a bare Python
and against importing, eagerly, the modules the commands use (what every start cost before the
heavy modules were imported where they are used: cvxpy, Pinocchio, matplotlib, python-can).

Each command runs ``--runs`` times in a fresh interpreter; the table shows the median wall time
and its ratio to ``python -c pass`` measured in the same run. The goal: ``fsw-ident --help`` and
``--version`` under 0.5 s on an idle machine.

    python benchmarks/bench_startup.py [--runs N]
"""

import argparse
import statistics
import subprocess
import sys
import time

EAGER = ("import fsw_ident.lifecycle.calibration, fsw_ident.fit.experiment_design, "
         "fsw_ident.cli.plots, fsw_ident.cli.reports, fsw_ident.rig.virtual_rig, "
         "fsw_ident.rig.ft_acquisition, fsw_plan.cell.cell_file, fsw_plan.output.plan_folder, "
         "fsw_plan.search.planning")
COMMANDS = {
    "python -c pass (baseline)": [sys.executable, "-c", "pass"],
    "python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
    "fsw-ident --help": [sys.executable, "-c", "from fsw_ident.cli import main; main()",
                         "--help"],
    "fsw-ident --version": [sys.executable, "-c", "from fsw_ident.cli import main; main()",
                            "--version"],
    "fsw-plan --help": [sys.executable, "-c", "from fsw_plan.cli import main; main()", "--help"],
    "fsw-demo --help": [sys.executable, "-c", "from fsw_plan.demo import main; main()",
                        "--help"],
    "eager import of the commands' modules (before)": [sys.executable, "-c", EAGER],
}


def median_seconds(command: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    results = {}
    for label, command in COMMANDS.items():
        print(f"{label} ...", file=sys.stderr, flush=True)
        results[label] = median_seconds(command, args.runs)
    baseline = results["python -c pass (baseline)"]
    print(f"{'command':<48} {'median s':>9} {'x baseline':>11}")
    for label, seconds in results.items():
        print(f"{label:<48} {seconds:9.3f} {seconds / baseline:11.1f}")


if __name__ == "__main__":
    main()
