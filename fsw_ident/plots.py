"""PNG plots for people: predicted against measured deflection (validate) and each k_i over the
calibrations of a history (history). Rendered with matplotlib's Agg canvas (no display needed)
and written atomically."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fsw_ident.atomic_write import write_bytes_atomic
from fsw_ident.validation import DISPLAY, SetupComparison

_TITLES = {"joint_deflection": "joint-side deflection", "tracker": "tracker target"}


def _save(figure: Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return write_bytes_atomic(path, buffer.getvalue(), overwrite=True)


def validation_plot(path: Path, comparisons: dict[str, list[SetupComparison]]) -> Path:
    """Predicted against measured deflection changes, one panel per set-up, one marker per
    stiffness (``comparisons``: label -> its comparisons), with the line of perfect agreement."""
    setups = list(dict.fromkeys(c.setup for cs in comparisons.values() for c in cs))
    figure = Figure(figsize=(5.5 * len(setups), 5.0))
    for column, setup in enumerate(setups, start=1):
        axes = figure.add_subplot(1, len(setups), column)
        scale, unit = DISPLAY[setup]
        extent = 0.0
        for (label, items), marker in zip(comparisons.items(), "o^sv"):
            for c in items:
                if c.setup != setup:
                    continue
                measured, predicted = scale * c.measured.ravel(), scale * c.predicted.ravel()
                error = np.sqrt(np.mean((predicted - measured) ** 2))
                axes.scatter(measured, predicted, s=12, marker=marker, alpha=0.7,
                             label=f"{label} (RMS error {error:.3g} {unit})")
                extent = max(extent, np.abs(measured).max(), np.abs(predicted).max())
        axes.plot([-extent, extent], [-extent, extent], color="black", linewidth=0.8)
        axes.set_xlabel(f"measured change, {unit}")
        axes.set_ylabel(f"predicted change, {unit}")
        axes.set_title(_TITLES[setup])
        axes.legend(fontsize=8)
        axes.grid(alpha=0.3)
    figure.tight_layout()
    return _save(figure, path)


def history_plot(path: Path, joint_names: list[str], labels: list[str], k_theta: np.ndarray,
                 interval95: np.ndarray, flagged: np.ndarray) -> Path:
    """Each k_i (N*m/rad) over the calibrations (``labels``), with its 95 % interval (N, n, 2;
    NaN where there is none) and the calibrations where it drifted marked in red."""
    n = len(joint_names)
    figure = Figure(figsize=(11.0, 2.2 * ((n + 1) // 2) + 0.6))
    x = np.arange(len(labels))
    for i, name in enumerate(joint_names):
        axes = figure.add_subplot((n + 1) // 2, 2, i + 1)
        k = k_theta[:, i]
        low, high = interval95[:, i, 0], interval95[:, i, 1]
        has = np.isfinite(low) & np.isfinite(high)
        axes.errorbar(x[has], k[has], yerr=[k[has] - low[has], high[has] - k[has]], fmt="o-",
                      capsize=3, markersize=4, label="k with 95 % interval")
        axes.plot(x[~has], k[~has], "s", color="gray", label="no interval (prior or nominal)")
        axes.plot(x[flagged[:, i]], k[flagged[:, i]], "o", color="red", markersize=9,
                  fillstyle="none", label="drift alarm")
        axes.set_title(name, fontsize=9)
        axes.set_ylabel("N*m/rad", fontsize=8)
        axes.set_xticks(x, labels, rotation=30, fontsize=7, ha="right")
        axes.grid(alpha=0.3)
        if i == 0:
            axes.legend(fontsize=7)
    figure.tight_layout()
    return _save(figure, path)
