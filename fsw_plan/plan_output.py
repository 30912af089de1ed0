"""What ``fsw-plan`` writes: the plan table, the joint trajectory, plots and a summary.

Everything goes into a new folder, built under a temporary name beside it and renamed at the
end, so a reader sees a complete plan or none. Files: ``plan.csv`` (one row per planned seam
point), ``plan.mcap`` (``/joint_states``, ``sensor_msgs/msg/JointState`` of robot and positioner,
timed by the travel speed), ``vf.png``, ``deviation.png``, ``joints.png`` and ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from fsw_ident import cdr
from fsw_ident.atomic_write import build_folder_atomic
from fsw_ident.mcap_log import TopicData, write_log
from fsw_plan.deflection import seam_axes
from fsw_plan.planning import Plan

#: Where the trajectory's stamps start (ns): 1 s, so that no viewer mistakes it for "unset".
TRAJECTORY_START_NS = 1_000_000_000
AXES = ("travel", "lateral", "normal")


def plan_table(plan: Plan) -> pd.DataFrame:
    """One row per planned point: seam, planned and default joints, V_f, deviations, command."""
    problem, planned, default = plan.problem, plan.planned, plan.default
    seam = problem.seam
    rows = plan.rows
    arc = seam.arc_length[rows]
    table = {"index": rows, "line": seam.lines[rows], "s_mm": 1e3 * arc,
             "time_s": (arc - arc[0]) / problem.cell.process.travel_speed}
    for axis, name in enumerate(("x_mm", "y_mm", "z_mm")):
        table[name] = 1e3 * seam.points[rows, axis]
    table["theta_p1_deg"], table["theta_p2_deg"] = np.degrees(planned.positioner).T
    if problem.dimension == 3:
        table["spindle_deg"] = np.degrees(planned.x[:, 2])
    for joint in range(6):
        table[f"theta_{joint + 1}_deg"] = np.degrees(planned.q[:, joint])
    table["vf"] = planned.vf
    table["vf_default"] = _on_rows(default.vf, plan.default_rows, len(rows))
    table["dev_mm"] = 1e3 * np.linalg.norm(planned.deviation, axis=1)
    table["dev_default_mm"] = 1e3 * _on_rows(np.linalg.norm(default.deviation, axis=1),
                                             plan.default_rows, len(rows))
    for axis, name in enumerate(AXES):
        table[f"dev_{name}_mm"] = 1e3 * planned.deviation[:, axis]
    for axis, name in enumerate(AXES):
        table[f"dev_default_{name}_mm"] = 1e3 * _on_rows(default.deviation[:, axis],
                                                         plan.default_rows, len(rows))
    offset = -(planned.deviation[:, None, :] @ seam_axes(seam.normals[rows],
                                                         seam.tangents[rows]))[:, 0]
    for axis, name in enumerate(("cmd_x_mm", "cmd_y_mm", "cmd_z_mm")):
        table[name] = 1e3 * (seam.points[rows, axis] + offset[:, axis])
    for joint in range(6):
        table[f"default_theta_{joint + 1}_deg"] = np.degrees(
            _on_rows(default.q[:, joint], plan.default_rows, len(rows)))
    return pd.DataFrame(table)


def _on_rows(values: np.ndarray, where: np.ndarray, count: int) -> np.ndarray:
    out = np.full(count, np.nan)
    out[where] = values
    return out


def plan_summary(plan: Plan, table: pd.DataFrame, sources: dict) -> dict:
    """The numbers a reader wants first, as JSON-ready values."""
    problem, planned = plan.problem, plan.planned
    names = (problem.cell.positioner.model.joint_names + problem.cell.robot.joint_names)
    steps = np.degrees(planned.steps) if len(planned.q) > 1 else np.zeros((1, 8))
    worst = np.unravel_index(np.argmax(steps), steps.shape)
    default_steps = np.degrees(plan.default.steps) if len(plan.default.q) > 1 else np.zeros(1)
    both = table["vf_default"].notna()

    def stats(column):
        values = table[column].to_numpy()
        values = values[np.isfinite(values)]
        return {"mean": float(values.mean()), "min": float(values.min()),
                "max": float(values.max())} if values.size else None

    settings = plan.settings
    return {
        **sources,
        "cell": problem.cell.name, "robot": problem.cell.robot.name,
        "solver": settings.solver, "seed": settings.seed,
        "objective": problem.settings.objective, "kfd": problem.settings.kfd,
        "vf_variant": problem.settings.vf_variant,
        "vf_ratio": problem.cell.process.forward_to_normal,
        "spindle_range_deg": float(np.degrees(problem.settings.spindle_range)),
        "min_wrist_angle_deg": float(np.degrees(problem.settings.min_wrist_angle)),
        "limit_margin_deg": float(np.degrees(problem.settings.limit_margin)),
        "ik": "closed form (OPW)" if problem.cell.ik.closed_form else "numerical",
        "points": int(problem.seam.count), "planned": int(len(plan.rows)),
        "unreachable": [{"index": int(i), "line": int(problem.seam.lines[i])}
                        for i in plan.unreachable],
        "default_unreachable": int(len(plan.rows) - len(plan.default_rows)),
        "vf_n_per_mm": {"planned": stats("vf"), "default": stats("vf_default"),
                        "mean_gain_where_both": float(table["vf"][both].mean()
                                                      / table["vf_default"][both].mean() - 1)
                        if both.any() else None},
        "deviation_mm": {"planned": stats("dev_mm"), "default": stats("dev_default_mm"),
                         **{f"planned_{a}_max_abs": float(table[f"dev_{a}_mm"].abs().max())
                            for a in AXES}},
        "largest_joint_step_deg": {"value": float(steps[worst]), "joint": names[worst[1]],
                                   "between_indices": [int(plan.rows[worst[0]]),
                                                       int(plan.rows[worst[0] + 1])]},
        "default_largest_joint_step_deg": float(default_steps.max()),
        "path_fitness_share_min": float(np.min(planned.fitness / planned.best_fitness)),
        "evaluations_per_point": int(plan.solver.evaluations),
        "seconds": plan.seconds,
        "duration_s": float(table["time_s"].iloc[-1]),
    }


def write_plan(out: Path, plan: Plan, sources: dict) -> dict:
    """Write the plan folder ``out`` (see the module docstring); returns the summary."""
    table = plan_table(plan)
    summary = plan_summary(plan, table, sources)

    def fill(folder: Path) -> None:
        (folder / "plan.csv").write_text(table.to_csv(index=False, float_format="%.9g"))
        _write_trajectory(folder / "plan.mcap", plan, table)
        _plot_vf(folder / "vf.png", table)
        _plot_deviation(folder / "deviation.png", table)
        _plot_joints(folder / "joints.png", plan, table)
        (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    build_folder_atomic(out, fill)
    return summary


def _write_trajectory(path: Path, plan: Plan, table: pd.DataFrame) -> None:
    cell = plan.problem.cell
    names = cell.robot.joint_names + cell.positioner.model.joint_names
    position = np.concatenate([plan.planned.q, plan.planned.positioner], 1)
    stamps = TRAJECTORY_START_NS + np.rint(table["time_s"].to_numpy() * 1e9).astype(np.int64)
    empty = np.zeros((len(stamps), 0))
    write_log(path, [TopicData("/joint_states", cdr.JOINT_STATE, stamps, "",
                               {"position": position, "velocity": empty, "effort": empty},
                               names)],
              metadata={"content": "fsw-plan joint trajectory", "cell": cell.name})


def _plot_vf(path: Path, table: pd.DataFrame) -> None:
    figure = Figure(figsize=(8, 3.6), layout="constrained")
    axes = figure.subplots()
    axes.plot(table["s_mm"], table["vf_default"], label="default poses", color="tab:gray")
    axes.plot(table["s_mm"], table["vf"], label="planned poses", color="tab:blue")
    axes.set_xlabel("distance along the seam (mm)")
    axes.set_ylabel("stiffness index V_f (N/mm)")
    axes.set_title("Stiffness index along the seam")
    axes.grid(alpha=0.3)
    axes.legend()
    figure.savefig(path, dpi=110)


def _plot_deviation(path: Path, table: pd.DataFrame) -> None:
    figure = Figure(figsize=(8, 7), layout="constrained")
    panels = figure.subplots(3, 1, sharex=True)
    for axes, name in zip(panels, AXES):
        axes.plot(table["s_mm"], table[f"dev_default_{name}_mm"], color="tab:gray",
                  label="default poses")
        axes.plot(table["s_mm"], table[f"dev_{name}_mm"], color="tab:blue",
                  label="planned poses")
        axes.set_ylabel(f"{name} (mm)")
        axes.grid(alpha=0.3)
    panels[0].set_title("Predicted tool deviation under the process forces (seam axes)")
    panels[0].legend()
    panels[-1].set_xlabel("distance along the seam (mm)")
    figure.savefig(path, dpi=110)


def _plot_joints(path: Path, plan: Plan, table: pd.DataFrame) -> None:
    figure = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    for name in ("theta_p1_deg", "theta_p2_deg"):
        top.plot(table["s_mm"], table[name], label=name)
    top.set_ylabel("positioner (deg)")
    top.legend(fontsize="small")
    for joint in range(6):
        bottom.plot(table["s_mm"], table[f"theta_{joint + 1}_deg"],
                    label=plan.problem.cell.robot.joint_names[joint])
    bottom.set_ylabel("robot (deg)")
    bottom.set_xlabel("distance along the seam (mm)")
    bottom.legend(fontsize="small", ncol=3)
    for axes in (top, bottom):
        axes.grid(alpha=0.3)
    top.set_title("Planned joint trajectory")
    figure.savefig(path, dpi=110)
