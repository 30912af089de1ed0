"""``fsw-plan``: plan robot and positioner poses along a weld seam for the stiffness index.

``fsw-plan --cell CELL.toml --stiffness FILE --seam SEAM.csv --out DIR`` plans a seam;
``fsw-plan verify PLAN_DIR --stiffness TRUE.json`` welds a plan on the simulated robot;
``fsw-plan evaluate`` evaluates the stiffness chain at one robot pose;
``fsw-plan check-cell CELL.toml`` shows the cell's collision bodies and clearances.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

# numpy's BLAS on one thread, unless the user chose (read when numpy is first loaded, so only
# where this module is, as for fsw-plan and the plans fsw-demo starts): the planner's matrix
# products are small, OpenBLAS's threads took longer to wake than to compute them (the path's
# 424 x 8 x 424 products 4x) and waited for the collision checks' threads; the products are the
# same numbers on any number of threads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from fsw_ident.files.atomic_write import check_new_folder, check_output_path
from fsw_ident.cli.arguments import (join_number_lists, non_negative_int, number_in,
                                     parse_numbers, path_seen_from)
from fsw_ident.cli.running import Progress, run_command
from fsw_ident.errors import InputError
from fsw_ident.files.digest import file_sha256
from fsw_ident.files.shipped import DEFAULT_ROBOT, data_path
from fsw_ident.model.stiffness_file import JointStiffness, nominal_stiffness_path, read_stiffness
from fsw_plan.index.cartesian import KFD_READINGS, complementary_stiffness
from fsw_plan.cell.seam import MAX_SEAM_POINTS
from fsw_plan.search.solvers import SOLVERS, GaSettings
from fsw_plan.index.stiffness_index import FORWARD_TO_NORMAL_RATIO, VF_VARIANTS
from fsw_plan.search.weld_problem import DEFAULT_WEIGHTS, OBJECTIVES, ProblemSettings, WeldProblem
from fsw_plan.weld.simulation import ForceProfile

if TYPE_CHECKING:                # annotations only: --help need not load Pinocchio
    from fsw_ident.model.robot import RobotModel

PROGRAM = "fsw-plan"

#: Jacobian condition number above which a pose counts as singular (K is not defined there).
SINGULAR_CONDITION = 1e6
#: Limits of the options (stated in --help): the GA's size, its evaluations per seam point, the
#: largest magnitude of a wrench component (N, N*m), of a joint angle (rad or deg) and of a
#: normal's component on the command line.
MAX_GENERATIONS = 10_000
MAX_POPULATION = 5_000
MAX_EVALUATIONS = 1_000_000
LARGEST_WRENCH = 1e9
LARGEST_ANGLE = 1e4
LARGEST_NORMAL = 1e6


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit codes: 0 planned, 2 bad input (one line on stderr, nothing written)")
    _add_plan_options(parser)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    evaluate = commands.add_parser(
        "evaluate", help="Cartesian stiffness, ellipsoid, tangent section and V_f at one pose",
        description="Cartesian stiffness K_fd, its ellipsoid, the section by the weld surface's "
                    "tangent plane and the stiffness index V_f at one robot pose.")
    evaluate.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                          help="robot URDF or modified-DH TOML (default: the shipped ZK3000-500)")
    evaluate.add_argument("--stiffness", type=Path,
                          help="stiffness file (JSON with joint_names and k_theta, N*m/rad; "
                               "default: the robot's nominal NAME.stiffness.json)")
    evaluate.add_argument("--q", required=True, metavar="Q1,...,Q6",
                          help="joint angles, rad (deg with --deg)")
    evaluate.add_argument("--deg", action="store_true", help="joint angles are in degrees")
    evaluate.add_argument("--normal", required=True, metavar="NX,NY,NZ",
                          help="weld surface normal in the robot's base frame")
    evaluate.add_argument("--travel", metavar="TX,TY,TZ",
                          help="travel direction in the robot's base frame (needed by --vf "
                               "travel; its part in the tangent plane is used)")
    evaluate.add_argument("--frame", help="frame of the tool point (default: the robot's TCP)")
    evaluate.add_argument("--kfd", choices=KFD_READINGS, default="block",
                          help="reading of the force-displacement block (default: block)")
    evaluate.add_argument("--vf", choices=VF_VARIANTS, default="paper",
                          help="form of the stiffness index (default: paper; travel, ours: "
                               "lambda_t1 along --travel)")
    evaluate.add_argument("--ratio", type=number_in(float, 0.0, 100.0),
                          default=FORWARD_TO_NORMAL_RATIO,
                          help="forward over normal force in V_f, 0 .. 100 (default: 0.75)")
    evaluate.add_argument("--wrench", metavar="FX,FY,FZ,MX,MY,MZ",
                          help="external wrench on the tool at the frame, N and N*m in base axes, "
                               f"each at most {LARGEST_WRENCH:g}: adds the complementary (CCT) "
                               "stiffness of this load")
    evaluate.add_argument("--json", action="store_true", help="one JSON object on stdout")
    evaluate.set_defaults(handler=evaluate_command)
    verify = commands.add_parser(
        "verify", help="weld a plan on the simulated robot: the tool's error against the seam",
        description="A simulated weld of a plan folder: at each seam point the arm under the "
                    "process force profile (plunge, dwell, traverse with the forging force "
                    "fluctuating at the spindle frequency, exit) reaches its exact static "
                    "equilibrium with the true stiffness, from the planned joint commands and "
                    "from the compensated ones, for the plan and the default poses.",
        epilog="exit codes: 0 done, 2 bad input (one line on stderr, nothing written)")
    verify.add_argument("plan_dir", type=Path, metavar="PLAN_DIR",
                        help="a folder written by fsw-plan --out")
    verify.add_argument("--stiffness", type=Path, required=True, metavar="TRUE.json",
                        help="the robot's true stiffness (what the simulated robot deflects by)")
    verify.add_argument("--compensate", type=Path, metavar="MODEL.json",
                        help="the stiffness the compensation believes (e.g. a fitted one; "
                             "default: the true stiffness)")
    verify.add_argument("--cell", type=Path,
                        help="the cell the plan was made for (default: the plan's own cell "
                             "file, summary.json's cell_file)")
    verify.add_argument("--out", type=Path,
                        help="new folder for the results (default: PLAN_DIR/verify)")
    verify.add_argument("--fluctuation", type=number_in(float, 0.0, 0.99),
                        default=ForceProfile.fluctuation,
                        help="relative amplitude of the forging force's oscillation "
                             "(default: %(default)g)")
    verify.add_argument("--spindle-rpm", type=number_in(float, 0.0, 1e5),
                        default=60 * ForceProfile.spindle_hz,
                        help="spindle speed, the oscillation's frequency (default: %(default)g)")
    verify.set_defaults(handler=verify_command)
    check = commands.add_parser(
        "check-cell", help="the cell's collision bodies and clearances at given joints",
        description="Collisions and clearances of the cell's bodies (robot, positioner, "
                    "workpiece, fixtures, floor) at the given joints, or at the robot's home "
                    "with the positioner's default angles, and a PNG of the bodies.",
        epilog="exit codes: 0 no pair closer than the clearance, 1 some pair closer, "
               "2 bad input")
    check.add_argument("cell_file", type=Path, metavar="CELL.toml")
    check.add_argument("--deg", metavar="Q1,...,Q6,P1,P2",
                       help="robot then positioner joints, deg (default: home and the "
                            "positioner's default angles)")
    check.add_argument("--clearance", type=number_in(float, 0.0, 500.0), default=20.0,
                       metavar="MM", help="smallest distance allowed, 0 .. 500 mm (default 20)")
    check.add_argument("--png", type=Path,
                       help="picture of the bodies (default: cell_check.png, not overwritten)")
    check.set_defaults(handler=check_cell_command)
    return parser


def _add_plan_options(parser: argparse.ArgumentParser) -> None:
    plan = parser.add_argument_group("planning a seam (without a COMMAND)")
    plan.add_argument("--cell", type=Path, default=DEFAULT_CELL,
                      help="cell file (TOML; default: the shipped ZK3000-500 + 2-axis positioner)")
    plan.add_argument("--stiffness", type=Path,
                      help="fitted stiffness file (default: the cell robot's nominal stiffness)")
    plan.add_argument("--seam", type=Path, default=DEFAULT_SEAM,
                      help="seam CSV x_mm,y_mm,z_mm,nx,ny,nz,tx,ty,tz in the table frame, at "
                           f"most {MAX_SEAM_POINTS} points (default: the shipped saddle "
                           "S-curve)")
    plan.add_argument("--out", type=Path, help="new folder for the plan")
    plan.add_argument("--solver", choices=SOLVERS, default="ga-improved",
                      help="per-point optimiser (default: ga-improved, the paper's)")
    plan.add_argument("--seed", type=non_negative_int, default=0,
                      help="random seed (default: 0)")
    plan.add_argument("--objective", choices=OBJECTIVES, default="deflection",
                      help="minimise the weighted predicted tool deviation under the process "
                           "forces (default) or maximise V_f (the paper's index)")
    plan.add_argument("--weights", default=",".join(f"{w:g}" for w in DEFAULT_WEIGHTS),
                      metavar="TRAVEL,LATERAL,NORMAL",
                      help="weights of the deviation along the seam axes in the deflection "
                           "objective (default: %(default)s; 0 leaves an axis free)")
    plan.add_argument("--spindle-range", type=number_in(float, 0.0, 180.0), default=0.0,
                      metavar="DEG",
                      help="also optimise the tool's rotation about its axis within +-DEG, "
                           "0 .. 180 (default 0: tool x along the travel direction, as the "
                           "paper)")
    plan.add_argument("--kfd", dest="plan_kfd", choices=KFD_READINGS, default="compliance",
                      help="K_fd reading for V_f (default: compliance, what the tool sees; "
                           "block rewards wrist singularities, docs/planner.md)")
    plan.add_argument("--vf", dest="plan_vf", choices=VF_VARIANTS, default="paper",
                      help="form of the stiffness index with --objective vf (default: paper; "
                           "travel, ours: lambda_t1 along the travel direction)")
    plan.add_argument("--min-wrist", type=number_in(float, 0.0, 89.0), default=10.0,
                      metavar="DEG",
                      help="smallest |joint 5| allowed, away from the wrist singularity, "
                           "0 .. 89 (default 10)")
    plan.add_argument("--limit-margin", type=number_in(float, 0.0, 45.0), default=5.0,
                      metavar="DEG",
                      help="margin kept from every robot joint limit, 0 .. 45 (default 5)")
    plan.add_argument("--generations", type=number_in(int, 2, MAX_GENERATIONS),
                      default=GaSettings.generations,
                      help="GA generations; also sets the budget of de and grid, 2 .. "
                           f"{MAX_GENERATIONS} (default 100)")
    plan.add_argument("--population", type=number_in(int, 4, MAX_POPULATION),
                      default=GaSettings.population,
                      help=f"GA population, 4 .. {MAX_POPULATION} (default 50); population x "
                           f"generations at most {MAX_EVALUATIONS:g} evaluations per point")
    plan.add_argument("--clearance", type=number_in(float, 0.0, 500.0), default=20.0,
                      metavar="MM",
                      help="smallest distance between the cell's checked collision bodies, "
                           "0 .. 500 mm (default 20; docs/planner.md)")
    plan.add_argument("--no-blind-comparison", action="store_true",
                      help="do not plan the seam a second time without collision checks to "
                           "compare with (saves about a third of the time)")
    plan.add_argument("--skip-unreachable", action="store_true",
                      help="plan the points the cell reaches and list the others")


DEFAULT_CELL = data_path("cells/zk3000_500_positioner.toml")
DEFAULT_SEAM = data_path("seams/saddle_s_curve.csv")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(join_number_lists(argv))
    if args.command is None:
        if args.out is None:
            parser.error("give --out DIR to plan a seam, or a COMMAND")
        return run_command(PROGRAM, lambda: plan_command(args))
    return run_command(PROGRAM, lambda: args.handler(args))


def plan_command(args: argparse.Namespace) -> int:
    """Plan the seam and write the plan folder; a summary on stdout, progress on stderr."""
    from fsw_plan.cell.cell_file import load_cell
    from fsw_plan.output.plan_folder import write_plan
    from fsw_plan.search.planning import SMOOTH_STEP_DEG, PlanSettings, plan_seam
    from fsw_plan.cell.seam import read_seam, seam_warnings
    check_new_folder(args.out)
    if args.population * args.generations > MAX_EVALUATIONS:
        raise InputError(f"--population {args.population} x --generations {args.generations} "
                         f"is more than the {MAX_EVALUATIONS:g} evaluations per seam point "
                         "accepted")
    weights = parse_numbers(args.weights, 3, "--weights")
    cell = load_cell(args.cell)
    stiffness, stiffness_path = load_stiffness_for(cell.robot, args.stiffness)
    seam = read_seam(args.seam)
    for warning in seam_warnings(seam):
        print(f"{PROGRAM}: warning: {warning}", file=sys.stderr)
    try:
        problem_settings = ProblemSettings(
            objective=args.objective, weights=tuple(weights.tolist()), kfd=args.plan_kfd,
            vf_variant=args.plan_vf, spindle_range=np.radians(args.spindle_range),
            min_wrist_angle=np.radians(args.min_wrist),
            limit_margin=np.radians(args.limit_margin), clearance=1e-3 * args.clearance)
    except ValueError as error:     # the weights: argparse has checked the other choices
        raise InputError(f"--weights {args.weights}: {error}") from None
    problem = WeldProblem(cell, stiffness, seam, problem_settings)
    for warning in cell.warnings:
        print(f"{PROGRAM}: warning: {warning}", file=sys.stderr)
    settings = PlanSettings(solver=args.solver, seed=args.seed,
                            ga=GaSettings(population=args.population,
                                          generations=args.generations),
                            skip_unreachable=args.skip_unreachable)
    if not cell.ik.closed_form:
        print(f"{PROGRAM}: warning: no closed-form IK in {cell.source}; numerical IK from "
              "fixed starts (slower, may miss branches)", file=sys.stderr)
    print(f"{PROGRAM}: planning {seam.count} points with {args.solver} "
          f"({settings.ga.budget} evaluations per point)", file=sys.stderr)
    plan = plan_seam(problem, settings, Progress(f"{PROGRAM}: planning", every_s=2.0))
    blind = None
    if problem.checks_collisions and not args.no_blind_comparison:
        # where no pose came too close, planning without the checks takes the same steps
        blind = plan if plan.colliding_poses == 0 else plan_seam(
            dataclasses.replace(problem, settings=dataclasses.replace(problem.settings,
                                                                      clearance=None)),
            dataclasses.replace(settings, skip_unreachable=True),
            Progress(f"{PROGRAM}: planning without collision checks, to compare", every_s=2.0))
    summary = write_plan(args.out, plan, {
        "cell_file": path_seen_from(args.out, cell.source),
        "cell_sha256": file_sha256(cell.source),
        "seam_file": path_seen_from(args.out, seam.source),
        "stiffness_file": path_seen_from(args.out, stiffness_path),
        "stiffness_sha256": file_sha256(stiffness_path),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}, blind)
    print(format_summary(summary, args.out))
    step = summary["largest_joint_step_deg"]
    if step["value"] > SMOOTH_STEP_DEG:
        print(f"{PROGRAM}: warning: {step['joint']} moves {step['value']:.1f} deg between seam "
              f"points {step['between_indices'][0]} and {step['between_indices'][1]}: no smooth "
              "path was found there (look at joints.png; a larger --generations, --spindle-range "
              "or another cell layout may help)", file=sys.stderr)
    return 0


def format_summary(summary: dict, out: Path) -> str:
    """The short report ``fsw-plan`` prints when a plan is written."""
    vf, dev = summary["vf_n_per_mm"], summary["deviation_mm"]
    step = summary["largest_joint_step_deg"]

    def row(label, stats, unit):
        if stats is None:
            return f"  {label:<16} (no default pose reaches the seam)"
        return (f"  {label:<16} mean {stats['mean']:8.1f}  min {stats['min']:8.1f}  "
                f"max {stats['max']:8.1f} {unit}")

    def deviation_row(label, stats):
        planned, default = stats["planned"], stats["default"]
        text = f"  {label:<16} planned mean {planned['mean']:5.2f}  max {planned['max']:5.2f}"
        if default is None:
            return text + "   (no default pose reaches the seam)"
        return text + f"   default mean {default['mean']:5.2f}  max {default['max']:5.2f}" + (
            f"   ({100 * planned['mean'] / default['mean']:.0f} % of the default's mean)"
            if default["mean"] > 0 else "")

    objective = summary["objective"]
    if objective == "deflection":
        weights = summary["weights"]
        objective += " (weights " + ", ".join(f"{a} {w:g}" for a, w in weights.items()) + ")"
    else:
        objective += f" ({summary['vf_variant']}, K_fd {summary['kfd']})"
    lines = [f"planned {summary['planned']} of {summary['points']} seam points "
             f"({summary['solver']}, objective {objective}) in {summary['seconds']:.1f} s"]
    if summary["unreachable"]:
        lines.append(f"  skipped {len(summary['unreachable'])} unreachable points")
    if summary["default_unreachable"]:
        lines.append(f"  the default poses cannot reach {summary['default_unreachable']} of them")
    outside = summary["default_outside_margins"]
    if outside["points"]:
        lines.append(
            f"  the default poses cannot stay on one IK branch within the planner's margins "
            f"(a step of {outside['largest_joint_step_within_margins_deg']:.1f} deg): they "
            f"use the joints' full range at {outside['points']} points (indices "
            f"{outside['indices'][0]} .. {outside['indices'][-1]})")
    clearance = summary["clearance"]
    if clearance is not None:
        planned, default = clearance["planned"], clearance["default"]
        lines.append(f"clearance (required {clearance['required_mm']:g} mm): planned min "
                     f"{planned['min_mm']:.0f} mm ({planned['pair']}, index {planned['index']})")
        if default is not None:
            closer = default["points_closer_than_required"]
            lines.append(
                f"  default poses min {default['min_mm']:.0f} mm ({default['pair']}, index "
                f"{default['index']})" + (
                    f"; {closer} points closer than required (indices "
                    f"{default['indices_closer_than_required'][0]} .. "
                    f"{default['indices_closer_than_required'][-1]}), "
                    f"{default['points_colliding']} colliding" if closer else ""))
        blind = summary["collision_blind_plan"]
        if blind is not None:
            blind_dev = blind["deviation_mm"]
            lines.append(
                f"  without collision checks: deviation mean {blind_dev['total_mean']:.2f} mm "
                f"(across {blind_dev['across_seam_mean']:.2f}), clearance min "
                f"{blind['clearance_min_mm']:.0f} mm ({blind['clearance_pair']}, index "
                f"{blind['clearance_index']}), {blind['points_closer_than_required']} points "
                f"closer than required; other joints at {blind['points_with_other_joints']} "
                f"points (up to {blind['largest_joint_difference_deg']:.1f} deg)")
    else:
        lines.append("clearance: not checked (no collision bodies in the robot's URDF)")
    lines += ["tool deviation under the process forces (mm):",
              deviation_row("across the seam", dev["across_seam"]),
              deviation_row("along the seam", dev["along_seam"]),
              deviation_row("total", {"planned": dev["planned"], "default": dev["default"]}),
              "V_f (N/mm):", row("planned", vf["planned"], ""), row("default", vf["default"], "")]
    if vf["mean_gain_where_both"] is not None:
        lines.append(f"  mean gain where both reach: {100 * vf['mean_gain_where_both']:+.1f} %")
    lines += [f"largest joint step between neighbouring points: {step['value']:.2f} deg "
              f"({step['joint']}; default poses {summary['default_largest_joint_step_deg']:.2f}"
              " deg)",
              f"wrote {out}/: plan.csv plan.mcap vf.png deviation.png joints.png "
              + ("clearance.png " if clearance is not None else "") + "summary.json"]
    return "\n".join(lines)


def check_cell_command(args: argparse.Namespace) -> int:
    """Report the clearances of a cell at given joints (or home and default) and draw it."""
    from fsw_plan.cell.cell_file import load_cell
    from fsw_plan.cell.check_cell import close_pairs, plot_bodies
    from fsw_plan.cell.collision import smallest_pair
    png = args.png if args.png is not None else Path("cell_check.png")
    check_output_path(png, "--png")
    if png.suffix.lower() != ".png":
        raise InputError(f"--png {png}: expected a .png file name")
    cell = load_cell(args.cell_file)
    for warning in cell.warnings:
        print(f"{PROGRAM}: warning: {warning}", file=sys.stderr)
    if cell.geometry is None:
        raise InputError(f"cell file {cell.source}: no collision bodies to check")
    n = cell.robot.n_joints + cell.positioner.model.n_joints
    if args.deg is None:
        joints = np.concatenate([cell.home, cell.positioner.default])
        where = "home, positioner at its default angles"
    else:
        joints = np.radians(parse_numbers(args.deg, n, "--deg"))
        where = "--deg " + args.deg
        names = cell.robot.joint_names + cell.positioner.model.joint_names
        lower = np.concatenate([cell.robot.lower_limits, cell.positioner.model.lower_limits])
        upper = np.concatenate([cell.robot.upper_limits, cell.positioner.model.upper_limits])
        for name, value, low, high in zip(names, joints, lower, upper):
            if not low <= value <= high:
                raise InputError(f"--deg: {name} = {np.degrees(value):g} deg is outside its "
                                 f"limits {np.degrees(low):g} .. {np.degrees(high):g} deg")
    clearance = 1e-3 * args.clearance
    distances = cell.geometry.pair_distances(joints[None])
    distance, pair = smallest_pair(distances)
    close = close_pairs(cell.geometry, distances[0], clearance)
    print(f"{cell.name}: {len(cell.geometry.names)} bodies, {len(cell.geometry.pairs)} pairs "
          f"checked, at {where}")
    print(f"  smallest distance {1e3 * distance[0]:.1f} mm: {cell.geometry.pair_name(pair[0])}")
    for item in close:
        state = "COLLIDES" if item["distance_mm"] <= 0 else "closer than the clearance"
        print(f"  {item['pair']}: {item['distance_mm']:.1f} mm ({state})")
    near = {name for item in close for name in item["pair"].split(" / ")}
    plot_bodies(png, cell.geometry, joints, f"{cell.name} at {where}\nsmallest distance "
                f"{1e3 * distance[0]:.0f} mm: {cell.geometry.pair_name(pair[0])}", near)
    print(f"wrote {png}")
    return 1 if close else 0


def verify_command(args: argparse.Namespace) -> int:
    """Simulate the welds of a plan folder and write the results; a summary on stdout."""
    from fsw_plan.cell.cell_file import load_cell
    from fsw_plan.output.plan_folder import plan_cell_file, read_plan_folder
    from fsw_plan.output.verification import write_verification
    from fsw_plan.weld.verify import verify_plan
    folder = args.plan_dir
    out = args.out if args.out is not None else folder / "verify"
    table, summary = read_plan_folder(folder)
    cell = load_cell(args.cell if args.cell is not None else plan_cell_file(folder, summary))
    if summary.get("cell") != cell.name:
        raise InputError(f"plan folder {folder} was planned in cell {summary.get('cell')!r}, "
                         f"not in {cell.name!r} ({cell.source}): give its cell file with --cell")
    truth, truth_path = load_stiffness_for(cell.robot, args.stiffness)
    model, model_path = ((truth, truth_path) if args.compensate is None
                         else load_stiffness_for(cell.robot, args.compensate))
    check_new_folder(out)
    profile = ForceProfile(fluctuation=args.fluctuation, spindle_hz=args.spindle_rpm / 60)
    started = time.perf_counter()
    welds, agreement = verify_plan(cell, table, folder, truth, model, profile,
                                   Progress(f"{PROGRAM} verify: welding", every_s=2.0))
    sources = {"plan_folder": path_seen_from(out, folder),
               "cell_file": path_seen_from(out, cell.source),
               "stiffness_file": path_seen_from(out, truth_path),
               "stiffness_sha256": file_sha256(truth_path),
               "compensation_stiffness_file": path_seen_from(out, model_path),
               "compensation_stiffness_sha256": file_sha256(model_path),
               "seconds": time.perf_counter() - started,
               "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    result = write_verification(out, welds, agreement, table, sources, profile)
    print(format_verification(result, out))
    return 0


def format_verification(summary: dict, out: Path) -> str:
    """The short report ``fsw-plan verify`` prints."""
    compensation = ("the true stiffness" if summary["compensation_stiffness_sha256"]
                    == summary["stiffness_sha256"] else summary["compensation_stiffness_file"])
    profile = summary["profile"]
    lines = [f"simulated weld of {summary['plan_folder']} on a robot of stiffness "
             f"{summary['stiffness_file']} (forging force +-{100 * profile['fluctuation']:g} % "
             f"at {60 * profile['spindle_hz']:g} rpm); compensation with {compensation}; "
             f"{summary['seconds']:.1f} s",
             "error of the tool tip against the seam over the weld (mm):",
             f"  {'weld':<20} {'across the seam':>17} {'along the seam':>17} {'total':>17}",
             f"  {'':<20} {'max':>8} {'RMS':>8} {'max':>8} {'RMS':>8} {'max':>8} {'RMS':>8}"]
    for name, weld in summary["welds"].items():
        error = weld["error_mm"]
        lines.append(f"  {name:<20} " + " ".join(
            f"{error[part]['max']:8.3g} {error[part]['rms']:8.3g}"
            for part in ("across_seam", "travel", "total")))
    nominal = summary["nominal_forces"]
    lines += [f"at the nominal forces the exact equilibrium's deviation (mean "
              f"{nominal['exact_mean_deviation_mm']:.3f} mm) differs from the first-order one by "
              f"at most {100 * nominal['first_order']['max_relative_difference']:.2f} %, from "
              f"the plan's prediction by at most "
              f"{100 * nominal['plan_prediction']['max_relative_difference']:.2f} %",
              f"wrote {out}/: weld.csv weld.mcap weld.png verify.json"]
    return "\n".join(lines)


def load_stiffness_for(robot: RobotModel, path: Path | None) -> tuple[JointStiffness, Path]:
    """The stiffness file ``path`` (default: the robot's nominal one), in the robot's joint order."""
    if path is None:
        path = nominal_stiffness_path(robot.source)
        if not path.is_file():
            raise InputError(f"robot {robot.source} ships no nominal stiffness ({path}); "
                             "give --stiffness FILE")
    stiffness = read_stiffness(path)
    order = robot.joint_order(stiffness.joint_names, f"stiffness file {path}")
    return stiffness.reordered(order), path


def evaluate_command(args: argparse.Namespace) -> int:
    from fsw_ident.model.robot import load_robot
    from fsw_plan.index.ellipsoid import ellipsoid_axes
    from fsw_plan.index.evaluate import pose_stiffness
    robot = load_robot(args.robot)
    if robot.n_joints != 6:
        raise InputError(f"robot {robot.source}: has {robot.n_joints} joints; "
                         "the Cartesian stiffness needs a 6-joint arm")
    stiffness, stiffness_path = load_stiffness_for(robot, args.stiffness)
    unit = "deg" if args.deg else "rad"
    q = parse_numbers(args.q, robot.n_joints, "--q", LARGEST_ANGLE)
    q = np.radians(q) if args.deg else q
    for index, angle in robot.limit_violations(q):
        scale = np.degrees if args.deg else float
        looks_like_degrees = (not args.deg and np.abs(q).max() > 2 * np.pi
                              and not robot.limit_violations(np.radians(q)))
        raise InputError(f"--q: {robot.joint_names[index]} = {scale(angle):g} {unit} is outside "
                         f"its limits {scale(robot.lower_limits[index]):g} .. "
                         f"{scale(robot.upper_limits[index]):g} {unit}"
                         + ("; these look like degrees: add --deg" if looks_like_degrees
                            else ""))
    normal = parse_numbers(args.normal, 3, "--normal", LARGEST_NORMAL)
    if np.linalg.norm(normal) == 0.0:
        raise InputError("--normal: the surface normal must not be zero")
    normal = normal / np.linalg.norm(normal)
    travel = None
    if args.travel is not None:
        travel = parse_numbers(args.travel, 3, "--travel")
        travel = travel - (travel @ normal) * normal
        if np.linalg.norm(travel) < 1e-9:
            raise InputError("--travel: the travel direction must not be along the normal")
        travel = travel / np.linalg.norm(travel)
    elif args.vf == "travel":
        raise InputError("--vf travel needs the travel direction: give --travel TX,TY,TZ")
    frame = robot.frame(args.frame).name
    jacobian = robot.jacobian(q, frame)
    condition = float(np.linalg.cond(jacobian))
    if not np.isfinite(condition) or condition > SINGULAR_CONDITION:
        raise InputError(f"--q: the pose is singular at frame {frame} (Jacobian condition number "
                         f"{condition:.3g}); the Cartesian stiffness is not defined there")
    joint_stiffness, wrench = stiffness.matrix(), None
    if args.wrench is not None:
        wrench = parse_numbers(args.wrench, 6, "--wrench", LARGEST_WRENCH)
        joint_stiffness = joint_stiffness - complementary_stiffness(
            robot.kinematic_hessian(q, frame), wrench)
        if np.linalg.eigvalsh(0.5 * (joint_stiffness + joint_stiffness.T)).min() <= 0:
            raise InputError("--wrench: under this load the arm is unstable at this pose (the "
                             "joint stiffness minus the load's complementary stiffness is not "
                             "positive definite)")
    result = pose_stiffness(jacobian, joint_stiffness, normal, args.kfd, args.vf, args.ratio,
                            travel=travel)
    semi_axes, directions = ellipsoid_axes(result.k_fd)
    _, position = robot.frame_pose(q, frame)
    report = {
        "robot": robot.name, "robot_file": str(robot.source),
        "stiffness_file": str(stiffness_path), "frame": frame,
        "q_rad": q.tolist(), "normal": normal.tolist(), "position_m": position.tolist(),
        "travel": None if travel is None else travel.tolist(),
        "kfd": args.kfd, "vf_variant": args.vf, "ratio": args.ratio,
        "wrench": None if wrench is None else wrench.tolist(),
        "jacobian_condition": condition,
        "K_fd": result.k_fd.tolist(),
        "semi_axes": (semi_axes / 1e3).tolist(),
        "semi_axis_directions": directions.T.tolist(),
        "lambda_t1": float(result.section.lambda_t1) / 1e3,
        "lambda_t2": float(result.section.lambda_t2) / 1e3,
        "lambda_t3": float(result.section.lambda_t3) / 1e3,
        "direction_t1": result.section.direction_t1.tolist(),
        "direction_t2": result.section.direction_t2.tolist(),
        "vf": float(result.vf),
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report, np.degrees(q) if args.deg else q, unit))
    return 0


def format_report(report: dict, q_shown: np.ndarray, unit: str) -> str:
    """The human-readable table of ``fsw-plan evaluate``."""
    def vector(values, digits=4):
        return "[" + ", ".join(f"{v:.{digits}g}" for v in values) + "]"

    k_fd = np.array(report["K_fd"]) / 1e3
    lines = [
        f"robot       {report['robot']} ({report['robot_file']}), frame {report['frame']}",
        f"stiffness   {report['stiffness_file']}",
        f"pose        q = {vector(q_shown, 6)} {unit}",
        f"tool point  {vector(report['position_m'], 5)} m, Jacobian condition "
        f"{report['jacobian_condition']:.3g}",
        f"normal      {vector(report['normal'])} (base frame)",
    ]
    if report["wrench"] is not None:
        lines.append(f"load        W = {vector(report['wrench'])} N, N*m (CCT stiffness included)")
    lines.append(f"K_fd ({report['kfd']} reading), N/mm:")
    lines += ["    " + "  ".join(f"{v:11.1f}" for v in row) for row in k_fd]
    lines += [
        "ellipsoid semi-axes, N/mm:  " + "  ".join(f"{v:.1f}" for v in report["semi_axes"]),
        "tangent-plane section, N/mm:",
        f"    lambda_t1 = {report['lambda_t1']:.1f}   along {vector(report['direction_t1'], 3)}",
        f"    lambda_t2 = {report['lambda_t2']:.1f}   along {vector(report['direction_t2'], 3)}",
        f"    lambda_t3 = {report['lambda_t3']:.1f}   along the normal",
        f"V_f ({report['vf_variant']}, ratio {report['ratio']:g}) = {report['vf']:.1f} N/mm",
    ]
    return "\n".join(lines)
