"""The weld of a robot with real gearboxes and a compensator, compensated with the joint laws a
fit chose and with a linear fit of the same recording, over seeded recordings.

For each seed, as a user would with the command lines: ``fsw-ident simulate --truth`` (the
gearbox truth ``data/samples/truth-gearbox.json`` on the shipped ``static-full`` protocol),
``fsw-ident fit --model auto`` and a linear ``fit --accept-residuals`` of that recording, then
``fsw-plan verify PLAN --stiffness TRUTH --compensate AUTO --compare LINEAR`` of one plan (made
once, with the first seed's chosen laws, on the shipped seam and cell). Per seed it prints the
chosen laws, the plan's compensated error (max and RMS, mm) with each fit, and what joint 2's
split between gearbox and compensator alone predicts of it (the link following a motor step by
``k / (k + s_c + dg/dtheta)``, the truth's against the fit's, times joint 2's Jacobian column;
docs/joint-models.md). Nothing is asserted.

    python benchmarks/weld_joint_models.py [--seeds 5] [--plan PLAN_DIR]

About 30 s per seed on an idle core, and 3 to 5 min for the plan unless ``--plan`` gives one.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from fsw_ident.cli import main as ident
from fsw_ident.files.shipped import DEFAULT_CELL
from fsw_ident.model import read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.cli import main as plan
from fsw_plan.output.plan_folder import read_plan_folder
from fsw_plan.weld.simulation import ForceProfile, taught_state, weld_schedule
from fsw_plan.weld.verify import plan_poses, simulate

ROOT = Path(__file__).resolve().parent.parent
TRUTH = ROOT / "data" / "samples" / "truth-gearbox.json"
PROTOCOL = ROOT / "protocols" / "static-full.toml"


def quiet(command, argv) -> int:
    """Run a command line with its output kept back."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return command([str(a) for a in argv])


def split_error(cell, plan_folder: Path, truth, model) -> float:
    """The largest tool error (mm) that joint 2's split alone predicts in the plan's
    compensated weld (see the module docstring)."""
    table, _ = read_plan_folder(plan_folder)
    poses = plan_poses(cell, table, "plan", plan_folder)
    schedule = weld_schedule(table["time_s"].to_numpy(float)[poses.rows], cell.process,
                             ForceProfile())
    weld = simulate(cell, poses, schedule, truth, model, "plan compensated")
    at = schedule.point
    true_laws, laws = deflection_model(truth), deflection_model(model)
    taught = taught_state(cell.robot, poses.q, true_laws).at(at)
    step = weld.command[:, 1] - taught.command[:, 1]
    angle = poses.q[at, 1]
    slope = taught.gravity[1][:, 1, 1]

    def share(joints):
        k = joints.k_theta[1]
        return k / (k + joints.compensators[1].stiffness(angle) + slope)

    link = step * (share(true_laws) - share(laws))
    column = cell.robot.jacobian(poses.q[at], cell.ik.frame)[:, :3, 1]
    return float(1e3 * np.linalg.norm(column * link[:, None], axis=1).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--plan", type=Path, help="a plan folder of the shipped seam and cell")
    args = parser.parse_args()
    cell = load_cell(DEFAULT_CELL)
    truth = read_stiffness(TRUTH)
    print(f"{'seed':>5} {'chosen laws':<60} {'auto max':>9} {'RMS':>7} {'split':>7} "
          f"{'linear max':>10} {'RMS':>7} {'s':>5}")
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        plan_folder = args.plan
        for seed in range(11, 11 + args.seeds):
            start = time.perf_counter()
            recording = folder / f"rec{seed}"
            assert quiet(ident, ["simulate", "--protocol", PROTOCOL, "--truth", TRUTH,
                                 "--out", recording, "--seed", seed]) == 0
            log = recording / "static-full.mcap"
            auto, linear = folder / f"auto{seed}.json", folder / f"linear{seed}.json"
            if quiet(ident, ["fit", log, "--target-frame", "tracker_target", "--model", "auto",
                             "-o", auto]) != 0:
                print(f"{seed:>5} fit --model auto refused")
                continue
            assert quiet(ident, ["fit", log, "--target-frame", "tracker_target",
                                 "--accept-residuals", "-o", linear]) == 0
            if plan_folder is None:
                plan_folder = folder / "plan"
                assert quiet(plan, ["--stiffness", auto, "--out", plan_folder]) == 0
            weld = folder / f"weld{seed}"
            assert quiet(plan, ["verify", plan_folder, "--stiffness", TRUTH, "--compensate",
                                auto, "--compare", linear, "--out", weld]) == 0
            welds = json.loads((weld / "verify.json").read_text())["welds"]
            chosen = json.loads(auto.read_text())["joint_models"]["joints"]
            laws = ", ".join(f"{name}={entry['law']}" + ("+c" if "compensator" in entry else "")
                             for name, entry in chosen.items())
            mine = welds["plan compensated"]["error_mm"]["total"]
            other = welds["plan compared"]["error_mm"]["total"]
            split = split_error(cell, plan_folder, truth, read_stiffness(auto))
            print(f"{seed:>5} {laws:<60} {mine['max']:>9.2e} {mine['rms']:>7.1e} {split:>7.1e} "
                  f"{other['max']:>10.3f} {other['rms']:>7.3f} "
                  f"{time.perf_counter() - start:>5.0f}", flush=True)


if __name__ == "__main__":
    main()
