"""What ``fsw-plan verify`` writes of its welds (:mod:`fsw_plan.weld.verify`), into a new folder:
``weld.csv`` (every sample of every weld), ``weld.mcap`` (the seam and each weld's tool tip as
``geometry_msgs/msg/PointStamped`` in the table frame, the process force as
``geometry_msgs/msg/WrenchStamped``, and the cell's scene with the compensated plan's commands,
:mod:`fsw_plan.output.scene`, its meshes in ``meshes/``: open it in Foxglove), ``weld.png`` and
``verify.json``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from fsw_ident.files import build_folder_atomic, file_sha256, json_text, path_seen_from
from fsw_ident.logs import LogWriter, TopicData, cdr
from fsw_plan.cell.cell_file import Cell
from fsw_plan.index.deflection import AXES, seam_axes
from fsw_plan.output.plan_folder import SIGN_CONVENTION
from fsw_plan.output.scene import copy_meshes, table_frame, write_scene
from fsw_plan.weld.simulation import COMPENSATION_TOLERANCE, PHASES, ForceProfile
from fsw_plan.weld.verify import Weld, error_stats


def weld_table(welds: list[Weld], table: pd.DataFrame) -> pd.DataFrame:
    """Every sample of every weld, one row each."""
    parts = []
    for weld in welds:
        rows = weld.poses.rows[weld.schedule.point]
        part = {"weld": weld.name, "phase": np.array(PHASES)[weld.schedule.phase],
                "index": table["index"].to_numpy()[rows], "time_s": weld.schedule.time_s,
                "s_mm": table["s_mm"].to_numpy()[rows]}
        for k, axis in enumerate(AXES):
            part[f"force_{axis}_n"] = weld.schedule.force_seam[:, k]
        for k, axis in enumerate("xyz"):
            part[f"tool_{axis}_mm"] = 1e3 * weld.tool_table[:, k]
        for k, axis in enumerate(AXES):
            part[f"err_{axis}_mm"] = 1e3 * weld.error[:, k]
        part["err_across_mm"] = 1e3 * np.hypot(weld.error[:, 1], weld.error[:, 2])
        part["err_mm"] = 1e3 * np.linalg.norm(weld.error, axis=1)
        for j in range(6):
            part[f"command_{j + 1}_deg"] = np.degrees(weld.command[:, j])
        parts.append(pd.DataFrame(part))
    return pd.concat(parts, ignore_index=True)


def verify_summary(welds: list[Weld], agreement: dict, sources: dict,
                   profile: ForceProfile) -> dict:
    return {
        **sources,
        "profile": {"plunge_s": profile.plunge_s, "dwell_s": profile.dwell_s,
                    "exit_s": profile.exit_s, "fluctuation": profile.fluctuation,
                    "spindle_hz": profile.spindle_hz},
        "compensation_tolerance_m": COMPENSATION_TOLERANCE,
        "welds": {weld.name: {"points": int(len(weld.poses.rows)),
                              "samples": int(len(weld.error)),
                              "compensation_iterations": weld.iterations,
                              "error_mm": error_stats(weld.error)} for weld in welds},
        "nominal_forces": agreement,
    }


def verification_sources(out: str | Path | None, plan_folder: Path | None, cell_file: Path,
                         stiffness_file: Path, compensation_file: Path, seconds: float,
                         created: str, warnings: tuple[str, ...] = (),
                         true_cell_file: Path | None = None,
                         compared_file: Path | None = None) -> dict:
    """The inputs of a verification as its folder ``out`` records them (relative to it where
    they lie beside it; absolute without ``out``), with the stiffness files' SHA-256 (and the
    true cell's, when the weld was in one; the compared compensation's, when there was one),
    and the ``warnings`` about them (a stiffness file for another robot used with
    --force-robot)."""
    folder = None if out is None else Path(out)

    def seen(path):
        return None if path is None else path_seen_from(folder, path)

    true_cell = {} if true_cell_file is None else {
        "true_cell_file": seen(true_cell_file), "true_cell_sha256": file_sha256(true_cell_file)}
    compared = {} if compared_file is None else {
        "compared_stiffness_file": seen(compared_file),
        "compared_stiffness_sha256": file_sha256(compared_file)}
    return {"plan_folder": seen(plan_folder), "cell_file": seen(cell_file), **true_cell,
            "stiffness_file": seen(stiffness_file),
            "stiffness_sha256": file_sha256(stiffness_file),
            "compensation_stiffness_file": seen(compensation_file),
            "compensation_stiffness_sha256": file_sha256(compensation_file), **compared,
            "stiffness_warnings": list(warnings), "seconds": seconds, "created": created}


def write_verification(out: Path, welds: list[Weld], agreement: dict, table: pd.DataFrame,
                       sources: dict, profile: ForceProfile, cell: Cell, start_ns: int) -> dict:
    """Write the verification folder ``out`` (see the module docstring), the welds in ``cell``
    stamped from ``start_ns`` (ns since 1970-01-01 UTC: the run's time); returns its summary."""
    samples = weld_table(welds, table)
    summary = verify_summary(welds, agreement, sources, profile)

    def fill(folder: Path) -> None:
        (folder / "weld.csv").write_text(samples.to_csv(index=False, float_format="%.9g"))
        copy_meshes(cell, folder)
        _write_weld_log(folder / "weld.mcap", welds, table, cell, start_ns)
        _plot_welds(folder / "weld.png", samples, _weld_title(sources))
        (folder / "verify.json").write_text(json_text(summary, indent=2) + "\n")

    build_folder_atomic(out, fill)
    return summary


def _topic_name(name: str) -> str:
    return "/weld/" + name.replace(" ", "_")


#: The weld whose commands the scene of ``weld.mcap`` shows, first found first.
SCENE_WELDS = ("plan compensated", "plan")


def _write_weld_log(path: Path, welds: list[Weld], table: pd.DataFrame, cell: Cell,
                    start_ns: int) -> None:
    start = min(weld.schedule.time_s[0] for weld in welds)
    frame = table_frame(cell)
    topics = []
    for weld in welds:
        stamps = start_ns + np.rint((weld.schedule.time_s - start) * 1e9).astype(np.int64)
        topics.append(TopicData(_topic_name(weld.name) + "/tool", cdr.POINT_STAMPED, stamps,
                                frame, {"point": weld.tool_table}))
        if weld.name == "plan":
            rows = weld.poses.rows[weld.schedule.point]
            seam = 1e-3 * table[["x_mm", "y_mm", "z_mm"]].to_numpy(float)[rows]
            axes = seam_axes(table[["nx", "ny", "nz"]].to_numpy(float)[rows],
                             table[["tx", "ty", "tz"]].to_numpy(float)[rows])
            force = np.einsum("kj,kji->ki", weld.schedule.force_seam, axes)
            topics.append(TopicData("/weld/seam", cdr.POINT_STAMPED, stamps, frame,
                                    {"point": seam}))
            topics.append(TopicData("/weld/process_force", cdr.WRENCH_STAMPED, stamps, frame,
                                    {"wrench": np.concatenate([force, np.zeros_like(force)],
                                                              1)}))
    shown = next(weld for name in SCENE_WELDS for weld in welds if weld.name == name)
    joints = np.concatenate([shown.command,
                             shown.poses.positioner[shown.schedule.point]], 1)
    stamps = start_ns + np.rint((shown.schedule.time_s - start) * 1e9).astype(np.int64)
    with LogWriter(path, metadata={"content": "fsw-plan verify: simulated weld",
                                   "cell": cell.name}) as writer:
        write_scene(writer, cell, joints, stamps)
        writer.write_interleaved(topics)


#: Line style of each weld in the plot.
STYLES = {"default": ("tab:gray", "-"), "default compensated": ("tab:gray", "--"),
          "plan": ("tab:blue", "-"), "plan compensated": ("tab:blue", "--"),
          "default compared": ("tab:orange", ":"), "plan compared": ("tab:red", ":")}


def _weld_title(sources: dict) -> str:
    """What the welds are of, for the plot's title: the plan, the truth and the compensation."""
    plan = sources.get("plan_folder") or "the plan"
    compared = sources.get("compared_stiffness_file")
    return (f"{plan} welded on a robot of stiffness {sources['stiffness_file']}, compensated "
            f"with {sources['compensation_stiffness_file']}"
            + ("" if compared is None else f";\ncompared: compensated with {compared}"))


def _plot_welds(path: Path, samples: pd.DataFrame, title: str) -> None:
    figure = Figure(figsize=(9, 10), layout="constrained")
    panels = figure.subplots(4, 1, sharex=True)
    for name, weld in samples.groupby("weld", sort=False):
        color, style = STYLES[name]
        for axes, axis in zip(panels, AXES):
            axes.plot(weld["time_s"], weld[f"err_{axis}_mm"], color=color, linestyle=style,
                      label=name)
        loaded = weld[weld["force_normal_n"] > 0]           # no force, no error: left out
        if name.endswith(("compensated", "compared")):
            panels[3].semilogy(loaded["time_s"], loaded["err_mm"].clip(lower=1e-12),
                               color=color, linestyle=style, label=name)
    for axes, axis in zip(panels, AXES):
        axes.set_ylabel(f"{axis} error (mm)")
        axes.set_title(f"{axis}: {SIGN_CONVENTION[axis]}", fontsize="small", loc="left")
        axes.axhline(0.0, color="black", linewidth=0.6)
    figure.suptitle("Tool tip minus seam point in the simulated weld (seam axes; one sample per "
                    f"seam point)\n{title}", fontsize="medium")
    panels[3].set_ylabel("total error (mm)")
    panels[3].set_title("the compensated welds (log scale)", fontsize="small", loc="left")
    panels[3].set_xlabel("time (s): plunge and dwell before 0, traverse from 0, exit at the end")
    for axes in panels:
        axes.grid(alpha=0.3)
    figure.legend(*panels[0].get_legend_handles_labels(), loc="outside lower center", ncol=4,
                  fontsize="small")
    figure.savefig(path, dpi=110)
