"""PNG plots for people: predicted against measured deflection with its residuals (validate),
each joint's deflection beyond its high-load slope against its torque (fit --plot) and each k_i
over the calibrations of a history (history). Rendered with matplotlib's Agg canvas (no
display needed) and written atomically, never over an existing file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fsw_ident.errors import InputError
from fsw_ident.files.png import save_png
from fsw_ident.fit.joint_model_fit import law_data, plateau_branches, torque_rises
from fsw_ident.fit.validation import DISPLAY, SetupComparison
from fsw_ident.lifecycle.calibration import Calibration
from fsw_ident.model.joint_laws import JointModels

_TITLES = {"joint_deflection": "joint-side deflection", "tracker": "tracker target"}


def joint_model_plot(path: Path, calibration: Calibration) -> Path:
    """Write :func:`joint_model_figure` as a PNG to ``path`` (never over an existing file)."""
    return save_png(joint_model_figure(calibration), path)


def joint_model_figure(calibration: Calibration) -> Figure:
    """Per joint, the measured joint-side deflection change of each plateau beyond its high-load
    slope (``dtheta - dtau / k``, urad) against the gearbox torque at the plateau (N*m), a colour
    per pose, and what the fitted law predicts for it (crosses; a linear spring predicts zero):
    a soft zone bends near zero torque, a second slope leans, a compensator shifts whole poses,
    hysteresis splits the plateaus reached by a rising torque (^) from those reached by a
    falling one (v)."""
    o = calibration.observations
    if o.joint_deflection is None:
        raise InputError("--plot: the joint models' plot needs joint-side deflections "
                         "(/joint_deflection)")
    result = calibration.result
    fit = calibration.joint_models
    models = fit.models if fit is not None else JointModels.linear(result.k_theta)
    data = law_data(calibration.linear_observations, o, calibration.robot,
                    result.supported_compliance)
    reference, loaded = data.reference_torque, data.reference_torque + data.torque
    compensated = loaded + models.link_torque(data.loaded_angle) - models.link_torque(
        data.reference_angle)
    slope = data.torque / result.k_theta
    beyond = 1e6 * (o.joint_deflection.value - slope)
    loaded_branch, reference_branch = plateau_branches(data, models.friction_torque)
    predicted = 1e6 * (models.deflection(compensated, loaded_branch)
                       - models.deflection(reference, reference_branch) - slope)
    rises = torque_rises(data)
    names = result.joint_names
    figure = Figure(figsize=(13.0, 7.5))
    for joint, name in enumerate(names):
        axes = figure.add_subplot(2, (len(names) + 1) // 2, joint + 1)
        for pose in np.unique(o.pose):
            rows = o.pose == pose
            colour = None
            for marker, direction in (("^", rises[:, joint]), ("v", ~rises[:, joint])):
                shown = rows & direction
                points = axes.scatter(loaded[shown, joint], beyond[shown, joint], s=12,
                                      alpha=0.7, marker=marker, color=colour,
                                      label=f"pose {pose + 1}" if marker == "^" else None)
                colour = points.get_facecolor()[0]
            axes.scatter(loaded[rows, joint], predicted[rows, joint], s=18, marker="x",
                         color=colour, linewidths=0.8)
        law = models.laws[joint].kind + (" + hysteresis" if models.laws[joint].friction_torque
                                          else "") + (" + compensator"
                                                      if joint in models.compensators else "")
        axes.axhline(0.0, color="black", linewidth=0.8)
        axes.set_title(f"{name}: {law}", fontsize=9)
        axes.set_xlabel("gearbox torque at the plateau, N*m", fontsize=8)
        axes.set_ylabel("dtheta - dtau/k, urad (x: the law)", fontsize=8)
        axes.grid(alpha=0.3)
    figure.axes[0].legend(fontsize=7)
    figure.tight_layout()
    return figure


def validation_plot(path: Path, comparisons: dict[str, list[SetupComparison]]) -> Path:
    """Write :func:`validation_figure` as a PNG to ``path`` (never over an existing file)."""
    return save_png(validation_figure(comparisons), path)


def validation_figure(comparisons: dict[str, list[SetupComparison]]) -> Figure:
    """Per set-up, two panels: predicted against measured deflection changes, one marker per
    stiffness (``comparisons``: label -> its comparisons), with the line of perfect agreement;
    below it the residual (predicted - measured) against the measured change, which shows the
    gap between stiffnesses that the parity plot's common scale hides."""
    setups = list(dict.fromkeys(c.setup for cs in comparisons.values() for c in cs))
    figure = Figure(figsize=(5.5 * len(setups), 9.0))
    for column, setup in enumerate(setups, start=1):
        parity = figure.add_subplot(2, len(setups), column)
        residual = figure.add_subplot(2, len(setups), len(setups) + column)
        scale, unit = DISPLAY[setup]
        extent = 0.0
        for (label, items), marker in zip(comparisons.items(), "o^sv"):
            for c in items:
                if c.setup != setup:
                    continue
                measured, predicted = scale * c.measured.ravel(), scale * c.predicted.ravel()
                error = np.sqrt(np.mean((predicted - measured) ** 2))
                text = f"{label} (RMS error {error:.3g} {unit})"
                parity.scatter(measured, predicted, s=12, marker=marker, alpha=0.7, label=text)
                residual.scatter(measured, predicted - measured, s=12, marker=marker,
                                 alpha=0.7, label=text)
                extent = max(extent, np.abs(measured).max(), np.abs(predicted).max())
        parity.plot([-extent, extent], [-extent, extent], color="black", linewidth=0.8)
        residual.axhline(0.0, color="black", linewidth=0.8)
        parity.set_xlabel(f"measured change, {unit}")
        parity.set_ylabel(f"predicted change, {unit}")
        parity.set_title(_TITLES[setup])
        residual.set_xlabel(f"measured change, {unit}")
        residual.set_ylabel(f"predicted - measured, {unit}")
        residual.set_title(f"{_TITLES[setup]}: residuals")
        for axes in (parity, residual):
            axes.legend(fontsize=8)
            axes.grid(alpha=0.3)
    figure.tight_layout()
    return figure


def history_plot(path: Path, joint_names: list[str], labels: list[str], k_theta: np.ndarray,
                 interval95: np.ndarray, flagged: np.ndarray) -> Path:
    """Write :func:`history_figure` as a PNG to ``path`` (never over an existing file)."""
    return save_png(history_figure(joint_names, labels, k_theta, interval95, flagged), path)


def history_figure(joint_names: list[str], labels: list[str], k_theta: np.ndarray,
                   interval95: np.ndarray, flagged: np.ndarray) -> Figure:
    """Each k_i (shown in MN*m/rad, plain tick labels) over the calibrations (``labels``), with
    its 95 % interval (N, n, 2; NaN where there is none) and the calibrations where it drifted
    marked in red; the legend names only what is drawn."""
    n = len(joint_names)
    figure = Figure(figsize=(11.0, 2.2 * ((n + 1) // 2) + 0.6))
    x = np.arange(len(labels))
    k_theta, interval95 = k_theta / 1e6, interval95 / 1e6
    drawn = {}                                   # legend: label -> handle, what is drawn
    for i, name in enumerate(joint_names):
        axes = figure.add_subplot((n + 1) // 2, 2, i + 1)
        k = k_theta[:, i]
        low, high = interval95[:, i, 0], interval95[:, i, 1]
        has = np.isfinite(low) & np.isfinite(high)
        if has.any():
            axes.errorbar(x[has], k[has], yerr=[k[has] - low[has], high[has] - k[has]],
                          fmt="o-", capsize=3, markersize=4, label="k with 95 % interval")
        if (~has).any():
            axes.plot(x[~has], k[~has], "s", color="gray", label="no interval (prior or nominal)")
        if flagged[:, i].any():
            axes.plot(x[flagged[:, i]], k[flagged[:, i]], "o", color="red", markersize=9,
                      fillstyle="none", label="drift alarm")
        axes.ticklabel_format(axis="y", style="plain", useOffset=False)
        axes.set_title(name, fontsize=9)
        axes.set_ylabel("k, MN*m/rad", fontsize=8)
        axes.set_xticks(x, labels, rotation=30, fontsize=7, ha="right")
        axes.grid(alpha=0.3)
        for handle, label in zip(*axes.get_legend_handles_labels()):
            drawn.setdefault(label, handle)
    figure.legend(list(drawn.values()), list(drawn), loc="upper center", ncol=len(drawn),
                  fontsize=8, frameon=False)
    figure.tight_layout(rect=(0, 0, 1, 1 - 0.35 / figure.get_figheight()))
    return figure
