"""``fsw-plan evaluate``: the Cartesian stiffness K_fd, its ellipsoid, the section by the weld
surface's tangent plane and the stiffness index V_f at one robot pose."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fsw_ident.cli import add_force_robot, number_in, parse_numbers
from fsw_ident.errors import InputError
from fsw_ident.files import DEFAULT_ROBOT, json_text
from fsw_plan.cell.robot_stiffness import deflection_model, load_stiffness_for, robot_warnings
from fsw_plan.cli.program import PROGRAM
from fsw_plan.index.cartesian import KFD_READINGS, complementary_stiffness
from fsw_plan.index.joint_deflection import (is_laws, joint_deflection, loaded_stiffness,
                                            taught_torque)
from fsw_plan.index.stiffness_index import FORWARD_TO_NORMAL_RATIO, VF_VARIANTS

#: Jacobian condition number above which a pose counts as singular (K is not defined there).
SINGULAR_CONDITION = 1e6
#: Limits of the options (stated in --help): the largest magnitude of a wrench component (N,
#: N*m), of a joint angle (rad or deg) and of a normal's component on the command line.
LARGEST_WRENCH = 1e9
LARGEST_ANGLE = 1e4
LARGEST_NORMAL = 1e6


def add_parser(commands) -> None:
    """Add ``evaluate`` to the sub-commands."""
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
    add_force_robot(evaluate)
    evaluate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate the stiffness chain at the pose; a table (or one JSON object) on stdout."""
    from fsw_ident.model import load_robot
    from fsw_plan.index.ellipsoid import ellipsoid_axes
    from fsw_plan.index.evaluate import pose_stiffness
    robot = load_robot(args.robot)
    if robot.n_joints != 6:
        raise InputError(f"robot {robot.source}: has {robot.n_joints} joints; "
                         "the Cartesian stiffness needs a 6-joint arm")
    stiffness, stiffness_path = load_stiffness_for(robot, args.stiffness, args.force_robot)
    warnings = robot_warnings(robot, {stiffness_path: stiffness})
    for warning in warnings:
        print(f"{PROGRAM} evaluate: warning: {warning}", file=sys.stderr)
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
    wrench = (None if args.wrench is None
              else parse_numbers(args.wrench, 6, "--wrench", LARGEST_WRENCH))
    joints = deflection_model(stiffness, f"stiffness file {stiffness_path}")
    turn, joint_stiffness = loaded_joints(robot, q, jacobian, stiffness, joints, wrench)
    tangent = np.diag(joint_stiffness).copy()
    if wrench is not None:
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
        "stiffness_file": str(stiffness_path), "stiffness_warnings": warnings, "frame": frame,
        "q_rad": q.tolist(), "normal": normal.tolist(), "position_m": position.tolist(),
        "travel": None if travel is None else travel.tolist(),
        "kfd": args.kfd, "vf_variant": args.vf, "ratio": args.ratio,
        "wrench": None if wrench is None else wrench.tolist(),
        "jacobian_condition": condition,
        "joint_laws": is_laws(joints),
        "joint_stiffness_nm_per_rad": tangent.tolist(),
        "deflection_mm": None if wrench is None else (1e3 * jacobian[:3] @ turn).tolist(),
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
        print(json_text(report))
    else:
        print(format_report(report, np.degrees(q) if args.deg else q, unit))
    return 0


def loaded_joints(robot, q: np.ndarray, jacobian: np.ndarray, stiffness, joints,
                  wrench: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The joints' turn ``(n,)`` rad under ``wrench`` (N, N*m at the frame, base axes; None: no
    load) from the pose taught under the arm's weight alone, the Jacobian ``(6, n)`` held, and
    the joint stiffness ``(n, n)`` N*m/rad the paper's quantities are taken from: with joint
    laws (``joints``) each joint's tangent stiffness at the loaded state
    (:mod:`fsw_plan.index.joint_deflection`), else the file's ``K_theta``."""
    load = np.zeros(robot.n_joints) if wrench is None else jacobian.T @ wrench
    if not is_laws(joints):
        return load @ joints.T, stiffness.matrix()
    from fsw_ident.model import gravity_torque
    taught = taught_torque(gravity_torque(robot, q[None])[0], joints, q)
    turn, loaded = joint_deflection(joints, taught, load, q)
    return turn, np.diag(loaded_stiffness(joints, taught, loaded, q))


def format_report(report: dict, q_shown: np.ndarray, unit: str) -> str:
    """The human-readable table of ``fsw-plan evaluate``."""
    def vector(values, digits=4):
        return "[" + ", ".join(f"{v:.{digits}g}" for v in values) + "]"

    k_fd = np.array(report["K_fd"]) / 1e3
    lines = [
        f"robot       {report['robot']} ({report['robot_file']}), frame {report['frame']}",
        f"stiffness   {report['stiffness_file']}"
        + "".join(f" (warning: {warning})" for warning in report["stiffness_warnings"]),
        f"pose        q = {vector(q_shown, 6)} {unit}",
        f"tool point  {vector(report['position_m'], 5)} m, Jacobian condition "
        f"{report['jacobian_condition']:.3g}",
        f"normal      {vector(report['normal'])} (base frame)",
    ]
    if report["joint_laws"]:
        lines.append("joints      the file's laws: tangent stiffness at the loaded state (the "
                     "arm's weight" + (" and W" if report["wrench"] is not None else "")
                     + f"), {vector(report['joint_stiffness_nm_per_rad'])} N*m/rad")
    if report["wrench"] is not None:
        lines.append(f"load        W = {vector(report['wrench'])} N, N*m (CCT stiffness included)")
        lines.append(f"deflection  {vector(report['deflection_mm'])} mm under W (base axes, "
                     "from the taught pose, the Jacobian held)")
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
