"""Planner benchmark on the shipped seam: solvers side by side, convergence, deviation.

Prints, in one run:
- the reference optimum of every seam point: a 1 deg grid over the positioner's search ranges,
  refined by a 0.05 deg grid of +-1 deg around its best;
- for the paper's GA, the improved GA, differential evolution and a grid at the same budget
  (5000 evaluations per point): the share of points at >= 99 % of the reference V_f (median over
  seeds), the median ratio, and the solver time per point (IK and V_f included);
- generations the GAs need to reach 99 % of the reference (the paper claims 40 % less
  computation for the improved GA);
- batched evaluation of a population against one candidate at a time (the baseline);
- the whole plan (path, defaults) for each objective: the paper's V_f (the baseline of the
  time: the planner's default objective before the deflection objective), V_f with lambda_t1
  along the travel direction, and the deflection objective with several weights (the default
  among them): the predicted tool deviation across the seam, along it and in total against the
  default poses (one smooth path), the largest joint step, and the time against the baseline's;
- the default plan with its collision checks against the same plan without them (time);
- ``fsw-plan verify``'s simulated weld of the default plan: time, error with and without
  compensation, and the first-order check.

Against a previous version of the toolkit (``--baseline DIR``, a checkout of it, e.g. a second
git worktree of ``main``), instead of the above: the whole ``fsw-plan --out DIR`` (default
options: the collision checks, the collision-blind comparison, the files) run with DIR's code
and with this one, interleaved ``--repeats`` times (each a fresh process, its own PYTHONPATH),
the medians and their ratio, the two plans' figures side by side and at how many points their
joints differ; unless ``--plans-only``, the solver comparison above for both codes
(``--solvers``, by default the two GAs), each run by this script under that code.

With ``--joint-laws FILE`` (a stiffness file with joint laws, e.g.
``data/samples/truth-gearbox.json``), instead of the above: the default plan (collision checks,
path, defaults) by the file's laws against the same plan by its linear approximation (its
``k_theta`` alone), interleaved ``--repeats`` times, the medians of the wall-clock and the CPU
time of each (the CPU time of this process counts less of what other processes on the machine
take) and their ratios, and how far the two plans' predicted deviations are apart.

Usage: python benchmarks/bench_planner.py [--seeds 3] [--every 1] [--cell CELL.toml]
                                          [--seam SEAM.csv] [--plans-only] [--repeats 3]
                                          [--solvers ga,ga-improved,de,grid]
                                          [--baseline DIR] [--solvers-only]
                                          [--joint-laws FILE]

``--plans-only`` skips the solver comparison; ``--repeats`` times the default plan with its
collision checks (20 mm clearance) against the same plan without them that many times,
interleaved, and prints the median of each (the machine's load changes during a run; a single
pair of times can mislead).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from checkout import check_imports_from, environment

from fsw_ident.files.shipped import data_path
from fsw_ident.model.stiffness_file import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.cell.seam import read_seam
from fsw_plan.index.joint_deflection import is_laws
from fsw_plan.output.plan_folder import plan_table, read_plan_folder
from fsw_plan.search.planning import PlanSettings, plan_seam
from fsw_plan.search.solvers import GaSettings, differential_evolution, genetic, grid_search
from fsw_plan.search.weld_problem import DEFAULT_WEIGHTS, ProblemSettings, WeldProblem
from fsw_plan.weld.verify import error_stats, verify_plan

SOLVER_NAMES = ("ga", "ga-improved", "de", "grid")


def reference_optimum(problem: WeldProblem) -> np.ndarray:
    """Best fitness per point: 1 deg grid, then a 0.05 deg grid of +-1 deg around its best."""
    span = np.degrees(problem.upper - problem.lower)
    coarse = grid_search(problem, int(np.prod(np.floor(span) + 1)), archive=False)
    local = np.radians(np.linspace(-1.0, 1.0, 41))
    offsets = np.stack(np.meshgrid(local, local, indexing="ij"), -1).reshape(-1, 2)
    best = coarse.fitness.copy()
    for start in range(0, problem.seam.count, 64):
        rows = np.arange(start, min(problem.seam.count, start + 64))
        trial = np.clip(coarse.x[rows][:, None, :] + offsets, problem.lower, problem.upper)
        fitness = problem.at_points(rows).evaluate(trial).fitness.max(axis=1)
        best[rows] = np.maximum(best[rows], fitness)
    return best


def first_generation_reaching(history: np.ndarray, target: np.ndarray) -> np.ndarray:
    """1-based generation at which each point's best reaches its target (NaN: never)."""
    reached = history >= target[:, None]
    return np.where(reached.any(axis=1), np.argmax(reached, axis=1) + 1.0, np.nan)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--every", type=int, default=1, help="use every n-th seam point")
    parser.add_argument("--cell", default=data_path("cells/zk3000_500_positioner.toml"))
    parser.add_argument("--seam", default=data_path("seams/saddle_s_curve.csv"))
    parser.add_argument("--plans-only", action="store_true",
                        help="skip the solver comparison")
    parser.add_argument("--repeats", type=int, default=3,
                        help="interleaved timings (with and without collision checks; with "
                             "--baseline: the baseline's fsw-plan and this one's)")
    parser.add_argument("--solvers", default=",".join(SOLVER_NAMES),
                        help="solvers of the comparison (comma separated)")
    parser.add_argument("--baseline", type=Path, metavar="DIR",
                        help="a checkout of a previous version to compare fsw-plan with")
    parser.add_argument("--solvers-only", action="store_true",
                        help="only the solver comparison (used under --baseline)")
    parser.add_argument("--joint-laws", type=Path, metavar="FILE",
                        help="time the plan by this stiffness file's joint laws against its "
                             "linear springs (k_theta alone)")
    args = parser.parse_args()
    solvers = [name for name in args.solvers.split(",") if name]
    if args.baseline is not None:
        compare_with_baseline(args, solvers)
        return
    cell = load_cell(args.cell)
    seam = read_seam(args.seam)
    if args.joint_laws is not None:
        compare_joint_laws(cell, seam.subset(np.arange(0, seam.count, args.every)),
                           args.joint_laws, args.repeats)
        return
    stiffness = read_stiffness(data_path("robots/zk3000_500.stiffness.json"))
    problem = WeldProblem(cell, stiffness, seam, ProblemSettings(objective="vf")).at_points(
        np.arange(0, seam.count, args.every))
    count = problem.seam.count
    print(f"seam {seam.source.name}: {count} points; cell {cell.name}; K_fd compliance, "
          f"V_f paper; budget {GaSettings().budget} evaluations per point")

    if not args.plans_only:
        compare_solvers(problem, args.seeds, solvers)
    if not args.solvers_only:
        compare_objectives(cell, stiffness, problem.seam, args.repeats)


def compare_solvers(problem: WeldProblem, seeds: int, solvers=SOLVER_NAMES) -> None:
    """The solvers against the reference optimum, convergence, batched evaluation."""
    count = problem.seam.count
    started = time.perf_counter()
    reference = reference_optimum(problem)
    feasible = reference > 0
    print(f"reference optimum (1 deg grid + 0.05 deg refinement): {time.perf_counter() - started:.0f} s, "
          f"{feasible.sum()} of {count} points feasible")
    ref = reference[feasible]

    print(f"\n{'solver':<12} {'>=99% of ref':>13} {'median ratio':>13} {'worst ratio':>12} "
          f"{'ms/point':>9}   (median over {seeds} seeds; time: median run)")
    histories = {}
    for name in solvers:
        shares, medians, worst, times = [], [], [], []
        for seed in range(seeds if name != "grid" else 1):
            rng = np.random.default_rng(seed)
            started = time.perf_counter()
            if name in ("ga", "ga-improved"):
                result = genetic(problem, rng, improved=name == "ga-improved", archive=False)
                histories.setdefault(name, []).append(result.history[feasible])
            elif name == "de":
                result = differential_evolution(problem, GaSettings().budget, rng, archive=False)
            else:
                result = grid_search(problem, GaSettings().budget, archive=False)
            times.append(time.perf_counter() - started)
            ratio = result.fitness[feasible] / ref
            shares.append(np.mean(ratio >= 0.99))
            medians.append(np.median(ratio))
            worst.append(ratio.min())
        print(f"{name:<12} {100 * np.median(shares):12.1f}% {np.median(medians):13.4f} "
              f"{np.median(worst):12.3f} {1e3 * np.median(times) / count:9.1f}"
              + (f"   shares per seed {', '.join(f'{100 * s:.1f}%' for s in shares)}"
                 if len(shares) > 1 else ""))

    if not {"ga", "ga-improved"} <= set(solvers):
        return
    print("\ngenerations to reach 99 % of the reference (points both GAs reach, all seeds):")
    target = 0.99 * ref
    plain = np.concatenate([first_generation_reaching(h, target) for h in histories["ga"]])
    improved = np.concatenate([first_generation_reaching(h, target)
                               for h in histories["ga-improved"]])
    both = np.isfinite(plain) & np.isfinite(improved)
    print(f"  plain GA    mean {np.mean(plain[both]):5.1f}  median {np.median(plain[both]):5.1f}"
          f"  (never within 100: {np.mean(~np.isfinite(plain)) * 100:.1f} % of points)")
    print(f"  improved GA mean {np.mean(improved[both]):5.1f}  median "
          f"{np.median(improved[both]):5.1f}  (never within 100: "
          f"{np.mean(~np.isfinite(improved)) * 100:.1f} % of points)")
    print(f"  improved / plain, total generations: "
          f"{improved[both].sum() / plain[both].sum():.2f} (paper: 0.60)")

    rows = np.arange(0, count, max(1, count // 20))
    sub = problem.at_points(rows)
    x = np.random.default_rng(0).uniform(sub.lower, sub.upper, (len(rows), 50, 2))
    started = time.perf_counter()
    for _ in range(5):
        sub.evaluate(x)
    batched = (time.perf_counter() - started) / 5
    started = time.perf_counter()
    for i in range(len(rows)):
        single = sub.at_points([i])
        for j in range(50):
            single.evaluate(x[i:i + 1, j:j + 1])
    one_by_one = time.perf_counter() - started
    print(f"\nevaluation of {len(rows)} x 50 candidates: batched {1e3 * batched:.1f} ms, one at a "
          f"time {1e3 * one_by_one:.0f} ms: {one_by_one / batched:.0f}x")



def compare_objectives(cell, stiffness, seam, repeats: int) -> None:
    """The whole plan for each objective, the interleaved timings and verify."""
    print("\nwhole plan (ga-improved, path, defaults at the cell's default positioner angles "
          "as one smooth path); deviation means in mm, planned vs default:")
    objectives = [("vf", "paper", (1.0, 1.0, 1.0)), ("vf", "travel", (1.0, 1.0, 1.0))] + [
        ("deflection", "paper", weights) for weights in
        ((1.0, 1.0, 1.0), DEFAULT_WEIGHTS, (0.25, 1.0, 1.0), (0.0, 1.0, 1.0))]
    baseline, default_plan = None, None
    print(f"  {'objective':<28} {'across':>13} {'along':>13} {'total':>13} {'max total':>10} "
          f"{'step':>6} {'time':>6} {'vs V_f':>7}")
    for objective, variant, weights in objectives:
        objective_problem = WeldProblem(cell, stiffness, seam, ProblemSettings(
            objective=objective, vf_variant=variant, weights=weights))
        started = time.perf_counter()
        plan = plan_seam(objective_problem, PlanSettings(skip_unreachable=True))
        seconds = time.perf_counter() - started
        baseline = seconds if baseline is None else baseline
        planned, default = 1e3 * plan.planned.deviation, 1e3 * plan.default.deviation
        parts = [(np.hypot(d[:, 1], d[:, 2]), np.abs(d[:, 0]), np.linalg.norm(d, axis=1))
                 for d in (planned, default)]
        label = (f"vf {variant}" if objective == "vf"
                 else "deflection " + ",".join(f"{w:g}" for w in weights))
        if objective == "deflection" and weights == DEFAULT_WEIGHTS:
            label += " (default)"
            default_plan = plan
        print(f"  {label:<28} " + " ".join(f"{p.mean():5.2f} / {d.mean():5.2f}"
                                            for p, d in zip(*parts))
              + f" {parts[0][2].max():10.2f} {np.degrees(plan.planned.steps).max():6.1f} "
                f"{seconds:5.1f}s {seconds / baseline:6.2f}x")
    print("  (across: lateral and normal; along: travel; step: largest joint step, deg; the "
          "default poses leave the planner's margins at "
          f"{len(default_plan.default_outside_margins)} points to stay on one branch)")

    # the time of collision checking: the default plan with the 20 mm clearance against the
    # same plan without collision checks, interleaved (the machine's load changes)
    variants = {"without collision checks": None, "clearance 20 mm": 0.02}
    times = {name: [] for name in variants}
    for _ in range(repeats):
        for name, clearance in variants.items():
            timed = WeldProblem(cell, stiffness, seam, ProblemSettings(clearance=clearance))
            started = time.perf_counter()
            plan_seam(timed, PlanSettings(skip_unreachable=True))
            times[name].append(time.perf_counter() - started)
    if repeats:
        blind, checked = (np.median(times[name]) for name in variants)
        print(f"\ntime of the whole plan (default objective), median of {repeats} interleaved "
              f"runs: with the collision checks {checked:.1f} s, without {blind:.1f} s: "
              f"{checked / blind:.2f}x (all: "
              + "; ".join(f"{k} " + " ".join(f"{t:.1f}" for t in v) for k, v in times.items())
              + ")")

    table = plan_table(default_plan)
    started = time.perf_counter()
    welds, agreement = verify_plan(cell, table, None, stiffness, stiffness)
    seconds = time.perf_counter() - started
    print(f"\nverify of the default plan ({len(table)} points, the plan's stiffness as the truth): "
          f"{seconds:.2f} s; first order vs exact: at most "
          f"{100 * agreement['plan_prediction']['max_relative_difference']:.2f} % apart")
    for weld in welds:
        errors = error_stats(weld.error)
        print(f"  {weld.name:<20} across max {errors['across_seam']['max']:.3g} mm, total max "
              f"{errors['total']['max']:.3g} mm, RMS {errors['total']['rms']:.3g} mm")


def compare_joint_laws(cell, seam, path: Path, repeats: int) -> None:
    """The default plan by the joint laws of the stiffness file ``path`` against the same plan
    by its linear springs, interleaved ``repeats`` times (see the module docstring)."""
    laws = read_stiffness(path).for_robot(cell.robot, f"stiffness file {path}")
    if not is_laws(deflection_model(laws, f"stiffness file {path}")):
        raise SystemExit(f"{path}: no joint laws beyond the linear spring")
    stiffnesses = {"linear springs (k_theta)": JointStiffness(laws.joint_names, laws.k_theta),
                   "joint laws": laws}
    wall = {name: [] for name in stiffnesses}
    cpu = {name: [] for name in stiffnesses}
    deviations = {}
    for _ in range(repeats):
        for name, stiffness in stiffnesses.items():
            problem = WeldProblem(cell, stiffness, seam, ProblemSettings())
            started, started_cpu = time.perf_counter(), time.process_time()
            plan = plan_seam(problem, PlanSettings(skip_unreachable=True))
            wall[name].append(time.perf_counter() - started)
            cpu[name].append(time.process_time() - started_cpu)
            deviations[name] = 1e3 * np.linalg.norm(plan.planned.deviation, axis=1)
    print(f"the default plan of {seam.source.name} ({seam.count} points) by {path.name}, "
          f"median of {repeats} interleaved runs:")
    baseline = next(iter(stiffnesses))
    for name in stiffnesses:
        print(f"  {name:<26} wall {np.median(wall[name]):6.1f} s "
              f"({np.median(wall[name]) / np.median(wall[baseline]):.2f}x), "
              f"CPU {np.median(cpu[name]):6.1f} s "
              f"({np.median(cpu[name]) / np.median(cpu[baseline]):.2f}x); predicted deviation "
              f"mean {deviations[name].mean():.3f} mm (all wall: "
              + " ".join(f"{t:.1f}" for t in wall[name]) + ")")


def run_with(root: Path, argv: list[str], folder: Path) -> subprocess.CompletedProcess:
    """Run ``python argv`` in ``folder`` with the toolkit of ``root`` first on the path."""
    return subprocess.run([sys.executable, *argv], cwd=folder, env=environment(root), check=True,
                          capture_output=True, text=True)


def plan_figures(folder: Path) -> dict:
    """The figures of a plan folder: deviation means (mm), largest step (deg), joints."""
    table, summary = read_plan_folder(folder)
    joints = [f"theta_p{i}_deg" for i in (1, 2)] + [f"theta_{i}_deg" for i in range(1, 7)]
    return {"across": table["dev_across_mm"].mean(), "along": table["dev_travel_mm"].abs().mean(),
            "total": table["dev_mm"].mean(),
            "step": summary["largest_joint_step_deg"]["value"],
            "blind_other_joints": summary["collision_blind_plan"]["points_with_other_joints"],
            "joints": table[joints].to_numpy()}


def compare_with_baseline(args, solvers) -> None:
    """``fsw-plan`` of the baseline's code against this one's (see the module docstring)."""
    here = Path(__file__).resolve().parents[1]
    roots = {"baseline": args.baseline.resolve(), "this version": here}
    check_imports_from(roots["baseline"], "fsw_plan")
    plan = ["-c", "import sys; from fsw_plan.cli import main; sys.exit(main())",
            "--cell", str(args.cell), "--seam", str(args.seam)]
    times = {name: [] for name in roots}
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        for repeat in range(args.repeats):
            for name, root in roots.items():
                out = scratch / f"{name.replace(' ', '-')}-{repeat}"
                started = time.perf_counter()
                run_with(root, plan + ["--out", str(out)], scratch)
                times[name].append(time.perf_counter() - started)
        figures = {name: plan_figures(scratch / f"{name.replace(' ', '-')}-0")
                   for name in roots}
    old, new = (np.median(times[name]) for name in roots)
    print(f"fsw-plan --out DIR (default options, {args.seam}), median of {args.repeats} "
          f"interleaved runs: baseline {old:.1f} s, this version {new:.1f} s: {old / new:.2f}x "
          "faster (all: " + "; ".join(f"{k} " + " ".join(f"{t:.1f}" for t in v)
                                      for k, v in times.items()) + ")")
    print(f"  {'':<14} {'across':>7} {'along':>7} {'total':>7} {'step':>6}  (means, mm; "
          "largest joint step, deg)")
    for name, f in figures.items():
        print(f"  {name:<14} {f['across']:7.3f} {f['along']:7.3f} {f['total']:7.3f} "
              f"{f['step']:6.2f}  collision-blind plan: other joints at "
              f"{f['blind_other_joints']} points")
    moved = np.abs(figures["baseline"]["joints"] - figures["this version"]["joints"]).max(axis=1)
    print(f"  joints differ by more than 1e-6 deg at {int(np.sum(moved > 1e-6))} of "
          f"{len(moved)} points (largest difference {moved.max():.2g} deg)")
    if args.plans_only:
        return
    quality = [str(Path(__file__).resolve()), "--solvers-only", "--seeds", str(args.seeds),
               "--every", str(args.every), "--solvers", ",".join(solvers),
               "--cell", str(args.cell), "--seam", str(args.seam)]
    for name, root in roots.items():
        print(f"\nsolver comparison, {name} ({root}):")
        print(run_with(root, quality, Path(tempfile.gettempdir())).stdout.rstrip())


if __name__ == "__main__":
    main()
