"""The Python API of the planner, for scripts and notebooks: the calls ``fsw-plan``, ``fsw-plan
verify`` and ``fsw-plan calibrate-cell`` make, with typed arguments, returning objects that know
their numbers (``to_json``, ``to_frame``) and can write the files the commands write. Errors are the
command line's: an :class:`fsw_ident.errors.UserError` whose message names the file and what is
wrong.

    import fsw_plan
    plan = fsw_plan.plan_seam(stiffness="k.json")     # the shipped cell and seam by default
    plan.to_frame()[["theta_p1_deg", "theta_p2_deg", "dev_mm"]]
    plan.write("plan-1")                              # plan.csv, plan.mcap, plots, summary.json
    weld = fsw_plan.verify_plan("plan-1", truth="k.json")
    weld.summary()["welds"]["plan compensated"]["error_mm"]["total"]
    cell = fsw_plan.calibrate_cell("cell.toml", ["points.csv"])   # the positioner, measured
    cell.to_frame()                                   # each correction with its std
    cell.write("calibrated.toml", report="calibration.json")

Above the output layer, below the command line, which builds on it (docs/architecture.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from fsw_ident.errors import InputError
from fsw_ident.files import (DEFAULT_CELL, DEFAULT_SEAM, file_sha256, json_text, path_seen_from,
                             run_time, time_text, write_text_atomic)
from fsw_plan.cell import cell_file
from fsw_plan.cell import seam as seam_file
from fsw_plan.cell.calibrated_cell_file import calibrated_cell_text
from fsw_plan.cell.calibration_points import (TOUCH_UP_SIGMA_MM, TRACKER_SIGMA_MM, PointRows,
                                              cell_measurements, read_calibration_points)
from fsw_plan.cell.calibration_recording import read_calibration_recording
from fsw_plan.cell.calibration_report import (parameter_lines, report_document, residual_lines,
                                              search_readings, seam_errors)
from fsw_plan.cell.cell_calibration import CellCalibration, calibrate
from fsw_plan.cell.cell_file import Cell
from fsw_plan.cell.positioner_chain import chain_geometry, table_pose
from fsw_plan.cell.robot_stiffness import load_stiffness_for, robot_warnings
from fsw_plan.cell.seam import Seam
from fsw_plan.output.plan_folder import (plan_folder_cell, plan_summary, plan_table,
                                         read_plan_folder, write_plan)
from fsw_plan.output.verification import (verification_sources, verify_summary, weld_table,
                                          write_verification)
from fsw_plan.search.planning import Plan, PlanSettings, plan_and_compare
from fsw_plan.search.weld_problem import ProblemSettings, WeldProblem
from fsw_plan.weld import verify as weld_verify
from fsw_plan.weld.simulation import ForceProfile
from fsw_plan.weld.verify import Weld

Progress = Callable[[float], None]


def load_cell(path: str | Path | None = None) -> Cell:
    """A cell file (TOML); by default the shipped ZK3000-500 with its two-axis positioner."""
    return cell_file.load_cell(DEFAULT_CELL if path is None else path)


def read_seam(path: str | Path | None = None) -> Seam:
    """A seam file (CSV from CAM, in the table frame); by default the shipped saddle S-curve."""
    return seam_file.read_seam(DEFAULT_SEAM if path is None else path)


@dataclass(frozen=True)
class SeamPlan:
    """A planned seam (:class:`fsw_plan.search.planning.Plan`), the same seam planned without
    collision checks to compare with (``blind``; None when not planned), and the stiffness
    file it was planned with."""

    plan: Plan
    blind: Plan | None
    stiffness_file: Path
    run_time: float = field(default_factory=run_time)     # s since 1970-01-01 UTC

    @property
    def created(self) -> str:
        """When the plan was made, as its summary records it."""
        return time_text(self.run_time)

    def sources(self, out: str | Path | None = None) -> dict:
        """The files the plan came from, as a plan folder ``out`` records them (relative to it
        where they lie beside it; absolute without ``out``), with their SHA-256."""
        cell, seam = self.plan.problem.cell, self.plan.problem.seam
        folder = None if out is None else Path(out)
        return {"cell_file": path_seen_from(folder, cell.source),
                "cell_sha256": file_sha256(cell.source),
                "seam_file": path_seen_from(folder, seam.source),
                "stiffness_file": path_seen_from(folder, self.stiffness_file),
                "stiffness_sha256": file_sha256(self.stiffness_file),
                "stiffness_warnings": self.stiffness_warnings(), "created": self.created}

    def stiffness_warnings(self) -> list[str]:
        """The stiffness file's mismatch with the cell's robot, when it was planned with one
        anyway (``force_robot``), else nothing."""
        return robot_warnings(self.plan.problem.cell.robot,
                              {self.stiffness_file: self.plan.problem.stiffness})

    def to_frame(self) -> pd.DataFrame:
        """The plan table, one row per seam point (the columns of ``plan.csv``)."""
        return plan_table(self.plan)

    def summary(self, out: str | Path | None = None) -> dict:
        """What ``summary.json`` holds (paths as :meth:`sources` gives them)."""
        return plan_summary(self.plan, self.to_frame(), self.sources(out), self.blind)

    def to_json(self) -> str:
        return json_text(self.summary(), indent=2) + "\n"

    def write(self, out: str | Path) -> dict:
        """Write the plan folder ``out`` (new; as ``fsw-plan --out``); returns its summary."""
        return write_plan(Path(out), self.plan, self.sources(out), round(self.run_time * 1e9),
                          self.blind)


def plan_seam(cell: Cell | str | Path | None = None,
              stiffness: str | Path | None = None,
              seam: Seam | str | Path | None = None, *,
              problem: ProblemSettings = ProblemSettings(),
              settings: PlanSettings = PlanSettings(), compare: bool = True,
              progress: Progress | None = None, force_robot: bool = False) -> SeamPlan:
    """Robot and positioner poses along a seam, as ``fsw-plan`` plans them.

    ``cell`` and ``seam``: loaded already, or their files (default: the shipped ones).
    ``stiffness``: the stiffness file to plan with (default: the robot's nominal one).
    ``problem``: the objective, weights, margins and clearance; ``settings``: the solver, its
    seed and budget. ``compare``: also plan without collision checks, to show what they cost.
    ``progress(fraction)`` is called as the planning goes on. A stiffness file for another
    robot is refused unless ``force_robot`` (the summary then records the mismatch).
    """
    if not isinstance(cell, Cell):
        cell = load_cell(cell)
    if not isinstance(seam, Seam):
        seam = read_seam(seam)
    joint_stiffness, stiffness_path = load_stiffness_for(cell.robot, stiffness, force_robot)
    report = progress or (lambda fraction: None)
    plan, blind = plan_and_compare(WeldProblem(cell, joint_stiffness, seam, problem), settings,
                                   compare, report)
    return SeamPlan(plan, blind, stiffness_path)


@dataclass(frozen=True)
class Verification:
    """The simulated welds of a plan (:data:`fsw_plan.weld.verify.CASES`), the first-order
    check at the nominal forces, and the files they came from."""

    welds: list[Weld]
    agreement: dict
    plan_table: pd.DataFrame
    profile: ForceProfile
    plan_folder: Path | None
    cell: Cell
    stiffness_file: Path
    compensation_file: Path
    seconds: float
    run_time: float = field(default_factory=run_time)     # s since 1970-01-01 UTC
    warnings: tuple[str, ...] = ()

    @property
    def created(self) -> str:
        """When the welds were simulated, as their summary records it."""
        return time_text(self.run_time)

    def sources(self, out: str | Path | None = None) -> dict:
        """The inputs as a verification folder ``out`` records them (absolute without it)."""
        return verification_sources(out, self.plan_folder, self.cell.source, self.stiffness_file,
                                    self.compensation_file, self.seconds, self.created,
                                    self.warnings)

    def to_frame(self) -> pd.DataFrame:
        """Every sample of every weld, one row each (the columns of ``weld.csv``)."""
        return weld_table(self.welds, self.plan_table)

    def summary(self, out: str | Path | None = None) -> dict:
        """What ``verify.json`` holds: each weld's error against the seam (max and RMS, mm)."""
        return verify_summary(self.welds, self.agreement, self.sources(out), self.profile)

    def to_json(self) -> str:
        return json_text(self.summary(), indent=2) + "\n"

    def write(self, out: str | Path) -> dict:
        """Write the verification folder ``out`` (new; as ``fsw-plan verify --out``)."""
        return write_verification(Path(out), self.welds, self.agreement, self.plan_table,
                                  self.sources(out), self.profile, self.cell,
                                  round(self.run_time * 1e9))


def verify_plan(plan: SeamPlan | str | Path, truth: str | Path,
                compensate: str | Path | None = None, *, cell: str | Path | None = None,
                profile: ForceProfile = ForceProfile(),
                progress: Progress | None = None, force_robot: bool = False) -> Verification:
    """A plan welded on a simulated robot whose stiffness is the file ``truth``, as ``fsw-plan
    verify`` welds it: uncompensated and compensated with ``compensate`` (default: the truth),
    for the plan and the cell's default poses.

    ``plan``: a plan folder (``cell``: its cell file, default the one it records) or a
    :class:`SeamPlan`. A stiffness file for another robot is refused unless ``force_robot``
    (the summary then records the mismatch).
    """
    if isinstance(plan, SeamPlan):
        folder, table, chosen = None, plan.to_frame(), plan.plan.problem.cell
    else:
        folder = Path(plan)
        table, summary = read_plan_folder(folder)
        chosen = plan_folder_cell(folder, summary, cell)
    truth_stiffness, truth_path = load_stiffness_for(chosen.robot, truth, force_robot)
    model, model_path = ((truth_stiffness, truth_path) if compensate is None
                         else load_stiffness_for(chosen.robot, compensate, force_robot))
    started = time.perf_counter()
    welds, agreement = weld_verify.verify_plan(chosen, table, folder or Path("the plan"),
                                               truth_stiffness, model, profile,
                                               progress or (lambda fraction: None))
    return Verification(welds, agreement, table, profile, folder, chosen, truth_path, model_path,
                        time.perf_counter() - started,
                        warnings=tuple(robot_warnings(chosen.robot, {truth_path: truth_stiffness,
                                                                     model_path: model})))


#: The reloaded file must give the fitted geometry to this (m) at every measured reading.
ROUND_TRIP_M = 1e-7
#: What the file and the report say of touch-ups, and of a table frame the points cannot fix.
TOUCH_UP_NOTE = ("the positions are the robot's kinematics of its tool tip (TCP touch-ups): "
                 "this calibration is no better than the robot's absolute accuracy")
TABLE_KEPT_NOTE = ("table frame and rotate zero kept from the input (fewer than three points of "
                   "known table coordinates, not on a line)")
#: Who the calibrated file says calibrated it.
CALIBRATED_BY = "fsw-plan calibrate-cell"


@dataclass(frozen=True)
class CalibratedCell:
    """A cell's positioner fitted to points measured on its table (:class:`CellCalibration`:
    the corrections, their stds and covariance, the residuals), the cell and measurement files
    it came from, its notes, and the seam's error of the input cell against the calibrated one
    with the calibrated cell's 2-sigma uncertainty (``seam_error``, ``seam_uncertainty``
    ``(1 + M, N)`` m: row 0 at the default positioner angles, the others over the search
    range, one column per seam point)."""

    calibration: CellCalibration
    cell: Cell
    seam: Seam
    files: tuple[PointRows, ...]
    notes: tuple[str, ...]
    seam_error: np.ndarray
    seam_uncertainty: np.ndarray
    run_time: float = field(default_factory=run_time)     # s since 1970-01-01 UTC

    def to_frame(self) -> pd.DataFrame:
        """One row per correction to the input cell: ``name``, ``unit`` (mm or deg),
        ``change`` and ``std``."""
        return pd.DataFrame(self.summary()["corrections"])

    def sources(self, out: str | Path | None = None) -> dict:
        """The cell and measurement files with their SHA-256, as a file ``out`` records them
        (relative to its folder where they lie beside it; absolute without ``out``)."""
        folder = None if out is None else Path(out).absolute().parent
        return {"cell_file": path_seen_from(folder, self.cell.source),
                "cell_sha256": file_sha256(self.cell.source),
                "measurements": [{"file": path_seen_from(folder, rows.source),
                                  "sha256": file_sha256(rows.source)} for rows in self.files]}

    def summary(self, report: str | Path | None = None, out: str | Path | None = None) -> dict:
        """What calibrate-cell's ``--report`` JSON holds (mm, deg): the sources and the
        calibrated file ``out`` as a report at ``report`` records them, the notes, each
        correction with its std, the points, the residuals and the seam's error."""
        folder = None if report is None else Path(report).absolute().parent
        return {**self.sources(report),
                **({} if out is None else {"out": path_seen_from(folder, Path(out))}),
                "notes": list(self.notes),
                **report_document(self.calibration, self.seam_error, self.seam_uncertainty)}

    def cell_text(self, out: str | Path) -> str:
        """The calibrated cell file's text, written at ``out``: the input's with the fitted
        geometry, a header naming the sources as seen from ``out`` with their SHA-256, the
        residuals and the notes."""
        sources, calibration = self.sources(out), self.calibration
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(self.run_time))
        header = [f"Calibrated by {CALIBRATED_BY} on {stamp} from {sources['cell_file']} "
                  f"(sha256 {sources['cell_sha256']})",
                  *(f"measurements {m['file']} (sha256 {m['sha256']})"
                    for m in sources["measurements"]),
                  *residual_lines(calibration), *self.notes,
                  *(["table frame fitted"] if calibration.table_frame_fitted else [])]
        return calibrated_cell_text(self.cell.source.read_text(encoding="utf-8"),
                                    self.cell.source, Path(out), calibration.geometry, header)

    def write(self, out: str | Path, report: str | Path | None = None,
              plot: str | Path | None = None) -> list[Path]:
        """Write the calibrated cell file ``out`` (checked by reading it back), and the JSON
        ``report`` and the PNG ``plot`` if given, each never over a file; on any failure none
        of them stays. Returns the paths written."""
        from fsw_plan.cell.calibration_plot import plot_calibration
        out = Path(out)
        written = []
        try:
            written.append(write_text_atomic(out, self.cell_text(out)))
            _check_round_trip(out, self.calibration.geometry,
                              self.calibration.measurements.readings)
            if report is not None:
                written.append(write_text_atomic(
                    report, json_text(self.summary(report, out), indent=1) + "\n",
                    option="--report"))
            if plot is not None:
                written.append(plot_calibration(
                    Path(plot), self.calibration, f"{self.cell.name}: calibrated from "
                    f"{', '.join(rows.source.name for rows in self.files)}"))
        except BaseException:
            for path in written:
                path.unlink(missing_ok=True)
            raise
        return written

    def report_lines(self) -> list[str]:
        """calibrate-cell's printed report: the corrections, the residuals, the seam before and
        after (mm), the notes."""
        calibration, error, uncertainty = self.calibration, self.seam_error, self.seam_uncertainty
        data, positioner = calibration.measurements, self.cell.positioner
        default = ", ".join(f"{v:g}" for v in np.degrees(positioner.default))
        return [f"{self.cell.name}: positioner calibrated from {len(data.point)} measurements of "
                f"{len(data.names)} points",
                "change from the input cell, +- its standard deviation:",
                *parameter_lines(calibration), *residual_lines(calibration),
                f"seam {path_seen_from(Path.cwd(), self.seam.source)} ({len(self.seam.points)} "
                "points), the input cell's error against the calibrated one / the calibrated "
                "cell's 2-sigma uncertainty (mm):",
                f"  at the default angles ({default} deg): max {1e3 * error[0].max():.3f} / "
                f"{1e3 * uncertainty[0].max():.3f}",
                f"  over the search range: max {1e3 * error.max():.3f} / "
                f"{1e3 * uncertainty.max():.3f}",
                *(f"note: {note}" for note in self.notes)]


def _check_round_trip(path: Path, geometry, readings: np.ndarray) -> None:
    """InputError unless the written cell file, read back, puts the table where the fit does
    at ``readings`` (to :data:`ROUND_TRIP_M`)."""
    rotation, origin = table_pose(geometry, readings)
    again_rotation, again_origin = load_cell(path).positioner.table_pose(readings)
    drift = max(np.abs(again_origin - origin).max(), np.abs(again_rotation - rotation).max())
    if drift > ROUND_TRIP_M:
        raise InputError(f"{path}: the written cell gives the table {drift:.2g} m off the fit "
                         "(not written)")


def calibrate_cell(cell: Cell | str | Path | None, measurements: list[str | Path], *,
                   sigma_mm: float = TRACKER_SIGMA_MM,
                   touch_up_sigma_mm: float = TOUCH_UP_SIGMA_MM,
                   seam: Seam | str | Path | None = None,
                   tracker_topic: str = "/tracker/point", joint_states_topic: str = "/joint_states",
                   tf_static_topic: str = "/tf_static") -> CalibratedCell:
    """The positioner of ``cell`` (loaded, or its file; default the shipped one) fitted to the
    ``measurements``, as ``fsw-plan calibrate-cell`` fits it: interchange CSVs, or ``.mcap``
    recordings of one tracker target each (its topics named by the ``*_topic`` arguments).
    ``sigma_mm`` and ``touch_up_sigma_mm``: the noise per coordinate of a row that gives none;
    ``seam``: where the input cell's error is measured (default: the shipped seam). Refusals
    are :class:`fsw_ident.errors.InputError` naming the file, line or sweep."""
    if not isinstance(cell, Cell):
        cell = load_cell(cell)
    if not isinstance(seam, Seam):
        seam = read_seam(seam)
    files = tuple(read_calibration_recording(path, cell, tracker_topic, joint_states_topic,
                                             tf_static_topic)
                  if Path(path).suffix.lower() == ".mcap" else read_calibration_points(path)
                  for path in measurements)
    data = cell_measurements(list(files), cell, 1e-3 * sigma_mm, 1e-3 * touch_up_sigma_mm)
    calibration = calibrate(chain_geometry(cell.positioner), cell.positioner.model.joint_names,
                            data)
    notes = ([TOUCH_UP_NOTE] if any(rows.touch_ups.any() for rows in files) else []) + (
        [] if calibration.table_frame_fitted else [TABLE_KEPT_NOTE])
    positioner = cell.positioner
    readings = np.concatenate([positioner.default[None], search_readings(
        positioner.search_lower, positioner.search_upper)])
    error, uncertainty = seam_errors(calibration, readings, seam.points)
    return CalibratedCell(calibration, cell, seam, files, tuple(notes), error, uncertainty)
