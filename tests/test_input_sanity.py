"""Input that reads correctly but looks wrong is said; the plots say what they show."""

import numpy as np
import pytest
from conftest import SEAM

from fsw_ident.cli.plots import history_figure, history_plot, validation_figure, validation_plot
from fsw_ident.fit.validation import SetupComparison
from fsw_plan.cell.seam import read_seam, seam_warnings

NAMES = [f"joint_{i}" for i in range(1, 7)]


def _scaled_seam(tmp_path, scale=1.0, flip=False):
    lines = SEAM.read_text().splitlines()
    rows = [[float(v) for v in line.split(",")] for line in lines[1:] if line.strip()]
    out = [lines[0]]
    for row in rows:
        row[:3] = [v * scale for v in row[:3]]
        if flip:
            row[3:6] = [-v for v in row[3:6]]
        out.append(",".join(f"{v:.9g}" for v in row))
    path = tmp_path / "seam.csv"
    path.write_text("\n".join(out) + "\n")
    return read_seam(path)


def test_the_shipped_seam_looks_right():
    assert seam_warnings(read_seam(SEAM)) == []


@pytest.mark.parametrize("scale, flip, message", [
    (1e-3, False, "is the file in metres?"),
    (1e3, False, "more than a robot cell"),
    (1.0, True, "normals point down, into the part on the table"),
])
def test_a_seam_in_metres_or_with_flipped_normals_is_said(tmp_path, scale, flip, message):
    warnings = seam_warnings(_scaled_seam(tmp_path, scale, flip))
    assert len(warnings) == 1 and message in warnings[0]


def _history_arrays(intervals: bool):
    k = np.array([1.25e7, 8.89e6, 8.21e6, 7.44e6, 3.67e6, 2.35e6]) * (
        1 + 1e-4 * np.arange(3)[:, None])
    interval = np.stack([k - 2e3, k + 2e3], axis=-1)
    if not intervals:
        interval[:] = np.nan
    return k, interval, np.zeros_like(k, dtype=bool)


def test_the_history_plot_has_plain_ticks_and_a_legend_of_what_is_drawn(tmp_path):
    k, interval, flagged = _history_arrays(intervals=True)
    labels = ["1: 2026-01-01", "2: 2026-04-01", "3: 2026-07-01"]
    figure = history_figure(NAMES, labels, k, interval, flagged)
    legend = [text.get_text() for text in figure.legends[0].get_texts()]
    assert legend == ["k with 95 % interval"]                 # no gray, no red: not drawn
    figure.savefig(tmp_path / "drawn.png")                 # tick labels are set when drawn
    for axes, name in zip(figure.axes, NAMES):
        assert axes.get_title() == name and axes.get_ylabel() == "k, MN*m/rad"
        assert axes.yaxis.get_offset_text().get_text() == ""   # no "+1.25e7" offset
    k, interval, flagged = _history_arrays(intervals=False)
    flagged[2, 1] = True
    legend = [t.get_text() for t in history_figure(NAMES, labels, k, interval,
                                                   flagged).legends[0].get_texts()]
    assert legend == ["no interval (prior or nominal)", "drift alarm"]
    path = history_plot(tmp_path / "h.png", NAMES, labels, k, interval, flagged)
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_the_validation_plot_has_a_residual_panel_beside_the_parity_plot(tmp_path):
    rng = np.random.default_rng(0)
    measured = rng.normal(size=(20, 3)) * 1e-4
    fitted = SetupComparison.of_finite("tracker", np.arange(20) // 5, measured,
                                       measured + 1e-6, np.full((20, 3), 2e-6))
    nominal = SetupComparison.of_finite("tracker", np.arange(20) // 5, measured,
                                        1.3 * measured, np.full((20, 3), 2e-6))
    figure = validation_figure({"k.json": [fitted], "nominal": [nominal]})
    parity, residual = figure.axes
    assert parity.get_ylabel() == "predicted change, um"
    assert residual.get_ylabel() == "predicted - measured, um"
    assert residual.get_title() == "tracker target: residuals"
    labels = [t.get_text() for t in residual.get_legend().get_texts()]
    assert labels[0].startswith("k.json (RMS error 1") and labels[1].startswith("nominal")
    path = validation_plot(tmp_path / "v.png", {"k.json": [fitted]})
    assert path.read_bytes()[:4] == b"\x89PNG"
