"""How far the tool's deviation across the seam and in total can be lowered together.

At every seam point the feasible poses are sampled densely: the positioner's two angles on a
grid over the search ranges (and, with ``--spindle-range``, the tool's rotation about its axis),
every IK branch inside the planner's joint margins and away from the wrist singularity, the
chosen poses checked for collisions at the planner's clearance. For each pose the predicted
deviation under the process forces is split into across the seam (lateral and normal) and the
total. Around the best poses of each point a finer local grid refines the samples.

What any per-point scalarization of the two can reach in aggregate (the seam's mean across and
mean total) is bounded by the lower convex hull of the averaged front, and reached on it by the
family ``min(total + mu * across)`` per point, swept over ``mu``. The script prints that front,
the weighted-norm family ``sqrt((w d_t)^2 + d_l^2 + d_n^2)`` the planner uses, the default poses
(one smooth path, the fair baseline) and the default ``fsw-plan``'s plan, and draws them with
the box of the targets (across at most 25 % of the default poses', total at most 50 %).
These per-point optima ignore the path's smoothness: a plan can only do worse.

Usage: python benchmarks/weld_objective_front.py [--every 1] [--step 1] [--spindle-range DEG]
                                                 [--png FILE] [--no-plan]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from fsw_ident.files.shipped import data_path
from fsw_ident.model.stiffness_file import read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.seam import read_seam
from fsw_plan.search.planning import default_path, plan_seam
from fsw_plan.search.weld_problem import DEFAULT_WEIGHTS, ProblemSettings, WeldProblem

#: mu of the scalarization ``total + mu * across`` (0: total only; large: across only).
MUS = np.concatenate([[0.0], np.geomspace(0.02, 50.0, 40)])
#: Travel weights of the weighted-norm family (lateral and normal weigh 1).
TRAVEL_WEIGHTS = np.array([1.0, 0.75, 0.6, 0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1, 0.05, 0.0])
#: Candidates per call of the problem's evaluation (memory).
CHUNK = 20000


def across_and_total(deviation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Across-seam (lateral, normal) and total length (mm) of deviations (m) in seam axes."""
    mm = 1e3 * deviation
    return np.hypot(mm[..., 1], mm[..., 2]), np.linalg.norm(mm, axis=-1)


def scalarizations(deviation: np.ndarray) -> np.ndarray:
    """``(K, S)`` costs of ``S`` samples under every scalarization: the ``mu`` family, then the
    weighted norms (mm)."""
    across, total = across_and_total(deviation)
    mm = 1e3 * deviation
    by_mu = total[None] + MUS[:, None] * across[None]
    by_weight = np.sqrt((TRAVEL_WEIGHTS[:, None] * mm[None, :, 0]) ** 2 + across[None] ** 2)
    return np.concatenate([by_mu, by_weight])


def point_samples(problem: WeldProblem, x: np.ndarray):
    """Every feasible (candidate, branch) of candidates ``x (P, d)`` at the problem's single
    point, without collision checks: candidates ``(S, d)``, joints ``(S, 6)``, deviation
    ``(S, 3)`` m."""
    xs, qs, devs = [], [], []
    for start in range(0, len(x), CHUNK):
        chunk = x[start:start + CHUNK]
        evaluation = problem.evaluate(chunk[None])
        candidate, branch = np.nonzero(evaluation.valid[0])
        xs.append(chunk[candidate])
        qs.append(evaluation.q[0, candidate, branch])
        devs.append(evaluation.deviation[0, candidate, branch])
    return np.concatenate(xs), np.concatenate(qs), np.concatenate(devs)


def best_clear(checked: WeldProblem, x, q, deviation) -> np.ndarray:
    """Index of each scalarization's best sample whose pose keeps the clearance: colliding
    argmins are dropped and the argmins taken again until all are clear."""
    cost = scalarizations(deviation)
    clear = np.ones(len(x), dtype=bool)
    known = np.zeros(len(x), dtype=bool)
    while True:
        chosen = np.argmin(np.where(clear, cost, np.inf), axis=1)
        todo = np.unique(chosen[~known[chosen]])
        if not todo.size:
            return chosen
        clear[todo] = checked.clear(x[todo], q[todo], np.ones(todo.size, dtype=bool))
        known[todo] = True


def front_per_point(problem: WeldProblem, checked: WeldProblem, step: float,
                    spindle_step: float) -> np.ndarray:
    """``(N, K, 3)`` deviation (m, seam axes) of each point's best clear pose under every
    scalarization (:func:`scalarizations`): grid of ``step`` (rad), then a local grid."""
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in zip(problem.lower[:2],
                                                            problem.upper[:2])]
    if problem.dimension == 3:
        axes.append(np.arange(problem.lower[2], problem.upper[2] + 1e-9, spindle_step))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, problem.dimension)
    result = []
    for i in range(problem.seam.count):
        single, single_checked = problem.at_points([i]), checked.at_points([i])
        x, q, deviation = point_samples(single, grid)
        chosen = best_clear(single_checked, x, q, deviation)
        centres = np.unique(x[chosen], axis=0)
        half = np.append(np.full(2, step), spindle_step)[:problem.dimension]
        fine = _refined(centres, problem, half)
        x2, q2, deviation2 = point_samples(single, fine)
        x, q, deviation = (np.concatenate([a, b]) for a, b in ((x[chosen], x2),
                                                               (q[chosen], q2),
                                                               (deviation[chosen], deviation2)))
        chosen = best_clear(single_checked, x, q, deviation)
        result.append(deviation[chosen])
        if i % 25 == 0:
            print(f"  point {i} of {problem.seam.count}", flush=True)
    return np.stack(result)


def _refined(centres: np.ndarray, problem: WeldProblem, half: np.ndarray) -> np.ndarray:
    """Local grids of 11 steps per variable over ``+-half`` around each centre."""
    unit = np.stack(np.meshgrid(*[np.linspace(-1.0, 1.0, 11)] * problem.dimension,
                                indexing="ij"), -1).reshape(-1, problem.dimension)
    fine = centres[:, None, :] + unit[None] * half
    return np.clip(fine.reshape(-1, problem.dimension), problem.lower, problem.upper)


def lower_hull(points: np.ndarray) -> np.ndarray:
    """The lower-left convex hull of ``(n, 2)`` points (across, total), sorted by across."""
    points = points[np.lexsort((points[:, 1], points[:, 0]))]
    hull: list[np.ndarray] = []
    def turn(o, a, b):          # z of (a - o) x (b - o): > 0 for a left turn
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    for p in points:
        while len(hull) >= 2 and turn(hull[-2], hull[-1], p) <= 0:
            hull.pop()
        hull.append(p)
    hull = np.array(hull)
    # keep the decreasing part: less across costs more total
    keep = np.concatenate([[True], np.diff(hull[:, 1]) < 0])
    return hull[np.cumsum(~keep) == 0] if not keep.all() else hull


def hull_total_at(hull: np.ndarray, across: float) -> float:
    """The hull's total (mm) at a mean across-seam deviation (NaN outside its range)."""
    order = np.argsort(hull[:, 0])
    a, t = hull[order, 0], hull[order, 1]
    if across < a[0] or across > a[-1]:
        return float("nan")
    return float(np.interp(across, a, t))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=1, help="use every n-th seam point")
    parser.add_argument("--step", type=float, default=1.0, help="grid step, deg")
    parser.add_argument("--spindle-range", type=float, default=0.0,
                        help="half-width of a free spindle rotation, deg (0: tied to travel)")
    parser.add_argument("--spindle-step", type=float, default=10.0, help="deg")
    parser.add_argument("--png", default="weld_objective_front.png")
    parser.add_argument("--no-plan", action="store_true",
                        help="skip the default fsw-plan plan (about a minute)")
    args = parser.parse_args()
    cell = load_cell(data_path("cells/zk3000_500_positioner.toml"))
    seam = read_seam(data_path("seams/saddle_s_curve.csv"))
    stiffness = read_stiffness(data_path("robots/zk3000_500.stiffness.json"))
    full = WeldProblem(cell, stiffness, seam, ProblemSettings(
        spindle_range=np.radians(args.spindle_range)))
    rows = np.arange(0, seam.count, args.every)
    checked = full.at_points(rows)
    blind = replace(checked, settings=replace(checked.settings, clearance=None))
    print(f"seam {seam.source.name}: {rows.size} of {seam.count} points; grid {args.step:g} deg"
          + (f", spindle +-{args.spindle_range:g} deg by {args.spindle_step:g}"
             if args.spindle_range else "") + f"; clearance {1e3 * checked.settings.clearance:g}"
          f" mm, joint margins {np.degrees(checked.settings.limit_margin):g} deg, wrist "
          f"{np.degrees(checked.settings.min_wrist_angle):g} deg")

    start = np.concatenate([cell.positioner.default, cell.home])
    default, reached, _, _ = default_path(full.at_points(rows), start)
    assert reached.all(), "the default poses miss seam points"
    base_across, base_total = (v.mean() for v in across_and_total(default.deviation))
    target = (0.25 * base_across, 0.5 * base_total)
    print(f"default poses (one smooth path): across {base_across:.3f} mm, total "
          f"{base_total:.3f} mm; targets: across <= {target[0]:.3f}, total <= {target[1]:.3f}")

    plan_point = None
    if not args.no_plan and args.every == 1 and not args.spindle_range:
        started = time.perf_counter()
        plan = plan_seam(full)
        plan_point = np.array([v.mean() for v in across_and_total(plan.planned.deviation)])
        print(f"fsw-plan default (weights {','.join(f'{w:g}' for w in DEFAULT_WEIGHTS)}): "
              f"across {plan_point[0]:.3f}, total {plan_point[1]:.3f} mm "
              f"({time.perf_counter() - started:.0f} s)")

    started = time.perf_counter()
    best = front_per_point(blind, checked, np.radians(args.step), np.radians(args.spindle_step))
    across, total = across_and_total(best)          # (N, K)
    mean = np.stack([across.mean(axis=0), total.mean(axis=0)], -1)     # (K, 2)
    by_mu, by_weight = mean[:len(MUS)], mean[len(MUS):]
    print(f"per-point optima: {time.perf_counter() - started:.0f} s")
    hull = lower_hull(by_mu)

    print("\nmin(total + mu * across) per point; seam means, mm (share of the default poses'):")
    for mu, (a, t) in zip(MUS, by_mu):
        print(f"  mu {mu:7.3f}: across {a:.3f} ({100 * a / base_across:4.1f} %), total {t:.3f}"
              f" ({100 * t / base_total:4.1f} %)")
    print("\nweighted norm sqrt((w d_t)^2 + d_l^2 + d_n^2) per point:")
    for w, (a, t) in zip(TRAVEL_WEIGHTS, by_weight):
        print(f"  w {w:4.2f}: across {a:.3f} ({100 * a / base_across:4.1f} %), total {t:.3f}"
              f" ({100 * t / base_total:4.1f} %)")
    at_target = hull_total_at(hull, target[0])
    inside = np.any((mean[:, 0] <= target[0]) & (mean[:, 1] <= target[1]))
    print(f"\nfront at across = {target[0]:.3f} mm: total {at_target:.3f} mm "
          f"({100 * at_target / base_total:.1f} % of the default poses'); at total = "
          f"{target[1]:.3f} mm: across "
          f"{np.interp(target[1], hull[::-1, 1], hull[::-1, 0]):.3f} mm; "
          f"target box {'reached' if inside or at_target <= target[1] else 'NOT reachable'}")
    draw(args.png, by_mu, by_weight, hull, target, (base_across, base_total), plan_point,
         args)


def draw(png, by_mu, by_weight, hull, target, base, plan_point, args) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(figsize=(7.5, 5.5))
    axes.add_patch(plt.Rectangle((0, 0), target[0], target[1], color="tab:green", alpha=0.15,
                                 label=f"targets (across <= {target[0]:.2f}, total <= "
                                       f"{target[1]:.2f} mm)"))
    axes.plot(hull[:, 0], hull[:, 1], "-", color="black", lw=1.5,
              label="front: min(total + mu across) per point")
    axes.plot(by_mu[:, 0], by_mu[:, 1], ".", color="black", ms=4)
    axes.plot(by_weight[:, 0], by_weight[:, 1], "o-", color="tab:blue", ms=4, lw=1,
              label="weighted norm, travel weight w (lateral, normal 1)")
    for w, (a, t) in zip(TRAVEL_WEIGHTS, by_weight):
        if w in (1.0, 0.5, 0.25, 0.1, 0.0):
            axes.annotate(f"w {w:g}", (a, t), textcoords="offset points", xytext=(6, 4),
                          fontsize=8, color="tab:blue")
    if plan_point is not None:
        axes.plot(*plan_point, "*", color="tab:red", ms=12,
                  label=f"fsw-plan default (path): {plan_point[0]:.2f} / {plan_point[1]:.2f}")
    axes.set_xlim(0, max(1.05 * by_mu[:, 0].max(), 1.1 * target[0]))
    axes.set_ylim(min(1.3, 0.9 * by_mu[:, 1].min()), 1.05 * by_mu[:, 1].max())
    axes.set_xlabel("mean deviation across the seam (lateral, normal), mm")
    axes.set_ylabel("mean total deviation, mm")
    axes.set_title("Per-point optima on the shipped seam, default poses "
                   f"{base[0]:.2f} / {base[1]:.2f} mm"
                   + (f"; spindle +-{args.spindle_range:g} deg" if args.spindle_range else ""),
                   fontsize=10)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8, loc="upper right")
    figure.tight_layout()
    figure.savefig(png, dpi=110)
    print(f"plot: {png}")


if __name__ == "__main__":
    main()
