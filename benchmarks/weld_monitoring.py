"""Does monitoring production welds detect drift, stay quiet on an unchanged robot, and does
its identifiability report say what the welds achieve?

Welds of the shipped seam in the shipped cell (the reference plan of
``tests/data/reference_outputs/plan.csv``, every ``--every``-th point), recorded at the cell's
rates (``fsw_plan.weld.recording``), each seed with fresh noise:

* unchanged robot (the nominal stiffness), one weld per seed, monitored against the nominal
  stiffness with ``--max-change 0.03`` and with the default 0.10: the false alarms per weld, and
  those of all the welds monitored together;
* the scatter of each joint's implied compliance scale ``s`` over the unchanged welds against
  the standard deviation the information matrix predicts (``ratio`` 1: the report says what a
  refit of the welds achieves), and the share of welds whose 95 % interval of ``s`` holds 1;
* one joint 5 % softer (joint ``seed mod 6``), monitored with ``--max-change 0.03``: detected
  (DRIFTED, the joint named) wherever the welds identify the joint; a joint they cannot see is
  reported NOT IDENTIFIED, never unchanged.

    python benchmarks/weld_monitoring.py [--welds 20] [--every 1] [--rate-scale 1] [--seed 0]

A weld of the whole seam at the cell's rates takes about 10 s to simulate and 4 s to monitor on
an idle core. Progress on stderr, the table on stdout.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fsw_ident.files.shipped import DEFAULT_CELL
from fsw_ident.fit.weld_observations import weld_information
from fsw_ident.lifecycle.calibration import equipment_uncertainty
from fsw_ident.lifecycle.monitoring import compare_welds
from fsw_ident.lifecycle.recalibration import DRIFTED, NOT_IDENTIFIED
from fsw_ident.logs import read_series, write_log
from fsw_ident.model import JointStiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import load_stiffness_for
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.simulation import DEFAULT_RATES_HZ
from fsw_plan.weld.verify import plan_poses

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "data" / "reference_outputs"


def shipped_welding(every: int, rate_scale: float, speed_up: float = 1.0):
    """The shipped cell, its nominal stiffness and that file's path, the reference plan's poses
    at every ``every``-th seam point, their traverse times (s, ``speed_up`` times faster than
    the plan's) and the cell's rates times ``rate_scale`` (Hz)."""
    cell = load_cell(DEFAULT_CELL)
    nominal, nominal_path = load_stiffness_for(cell.robot)
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::every].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    traverse = table["time_s"].to_numpy(float)[poses.rows] / speed_up
    rates = {name: rate * rate_scale for name, rate in DEFAULT_RATES_HZ.items()}
    return cell, nominal, nominal_path, poses, traverse, rates


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--welds", type=int, default=20)
    parser.add_argument("--every", type=int, default=1, help="every n-th seam point")
    parser.add_argument("--rate-scale", type=float, default=1.0,
                        help="the streams' rates times this")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    cell, nominal, _, poses, traverse, rates = shipped_welding(args.every, args.rate_scale)
    sensors = CellSensors(rates_hz=rates)
    names = cell.robot.joint_names
    equipment = equipment_uncertainty()
    started = time.perf_counter()

    def weld(folder, name, k, seed):
        truth = JointStiffness(tuple(names), np.asarray(k, dtype=float))
        path = folder / name
        write_log(path, weld_topics(cell, poses, traverse, truth, np.random.default_rng(seed),
                                    sensors=sensors))
        return path

    def information(path):
        series = read_series(path, tuple(names), cell.robot.name)
        return weld_information(series, cell.robot, nominal.compliance())

    def compare(infos, max_change, equipment=equipment):
        """The comparison of the welds together (compare_welds, as monitor_welds makes it)."""
        welds = [([{"path": str(k)}], "") for k in range(len(infos))]
        return compare_welds(infos, welds, nominal, cell.robot, equipment, 3.0, max_change,
                             0.3, {})[1]

    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        unchanged, alarms, scales, stds, covered = [], {0.03: 0, 0.10: 0}, [], [], []
        detected, softened = [], []
        for number in range(args.welds):
            seed = args.seed + number
            path = weld(folder, f"unchanged-{number:03d}.mcap", nominal.k_theta, 2 * seed)
            unchanged.append(information(path))
            path.unlink()
            for max_change in alarms:
                result = compare(unchanged[-1:], max_change)
                alarms[max_change] += sum(c.status == DRIFTED for c in result.changes)
            scale, covariance = unchanged[-1].scale()
            std = np.sqrt(np.diag(covariance))
            scales.append(scale)
            stds.append(std)
            covered.append(np.abs(scale - 1.0) <= 1.96 * std)
            joint = number % len(names)
            factor = np.ones(len(names))
            factor[joint] = 0.95
            path = weld(folder, f"softer-{number:03d}.mcap", nominal.k_theta * factor,
                        2 * seed + 1)
            change = compare([information(path)], 0.03).changes[joint]
            path.unlink()
            softened.append(names[joint])
            detected.append(change.status)
            print(f"weld {number + 1}/{args.welds}: {time.perf_counter() - started:.0f} s",
                  file=sys.stderr)
        pooled = {max_change: sum(c.status == DRIFTED for c in compare(unchanged, max_change)
                                  .changes) for max_change in alarms}
    scales, stds, covered = np.array(scales), np.array(stds), np.array(covered)
    print(f"{args.welds} welds of {len(poses.rows)} seam points, rates "
          + ", ".join(f"{k} {v:g} Hz" for k, v in rates.items()))
    print("unchanged robot, false alarms (DRIFTED joints): "
          + "; ".join(f"--max-change {m:g}: {alarms[m]} over {args.welds} single welds, "
                      f"{pooled[m]} for the {args.welds} welds together" for m in alarms))
    print(f"{'joint':<10} {'mean s - 1':>11} {'std of s':>10} {'predicted':>10} {'ratio':>6} "
          f"{'coverage':>9}  5 % softer: statuses")
    for i, name in enumerate(names):
        finite = np.isfinite(scales[:, i]) & np.isfinite(stds[:, i])
        statuses = [s for s, joint in zip(detected, softened) if joint == name]
        summary = ", ".join(f"{status} x{statuses.count(status)}"
                            for status in dict.fromkeys(statuses)) or "-"
        if finite.sum() < 2:
            print(f"{name:<10} {'-':>11} {'-':>10} {'-':>10} {'-':>6} {'-':>9}  {summary}")
            continue
        spread = float(np.std(scales[finite, i], ddof=1))
        predicted = float(np.sqrt(np.mean(stds[finite, i] ** 2)))
        print(f"{name:<10} {np.mean(scales[finite, i]) - 1:11.2e} {spread:10.2e} "
              f"{predicted:10.2e} {spread / predicted:6.2f} "
              f"{100 * covered[finite, i].mean():8.0f}%  {summary}")
    missed = [(joint, status) for status, joint in zip(detected, softened)
              if status not in (DRIFTED, NOT_IDENTIFIED)]
    print(f"5 % softer joints neither detected nor reported unidentified: {len(missed)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
