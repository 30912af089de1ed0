"""What a demo folder holds, read from its files in one place, and the numbers derived from them.

A demo folder (written by ``fsw-demo``, or put together by hand) may hold: ``stiffness.json``
(from ``fsw-ident fit``, with the joint laws ``--model auto`` chose), ``stiffness-linear.json``
(a linear fit of the same recording), ``truth.json`` (the true stiffness of a simulated robot,
with its joint laws),
``validation.json`` (``fsw-ident validate --json``), ``design.json`` and ``design-nano17.json``
(``fsw-ident design --json``), ``plan/summary.json`` and ``plan/plan.csv`` (``fsw-plan --out``),
``program-krl/export.json`` (``fsw-plan export``), ``cell-calibration.json`` (``fsw-plan
calibrate-cell --report``), ``history/index.json`` (a calibration history with monitored welds)
and ``demo.json`` (how the demo ran). Every
file is optional; a missing file or key gives ``None``, so that the summary and the report show
what is there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                # annotations only: fsw-demo --help need not load pandas
    import pandas as pd

from fsw_ident.errors import InputError
from fsw_ident.fit import ErrorSummary

#: Files of a demo folder (paths relative to it, or glob patterns), and what each one is.
FILES = {
    "report.html": "this report (self-contained: open it offline)",
    "demo.json": "how the demo ran: settings, the command of each step, times",
    "truth.json": "the true robot of the simulation: its joint stiffness (not the nominal one) "
                  "and its gearboxes' laws (a copy of data/samples/truth-gearbox.json)",
    "design.json": "fsw-ident design --json: the predicted uncertainty of the protocol",
    "design-nano17.json": "fsw-ident design --json: the same protocol with a Nano17, tracker only",
    "stiffness.json": "fsw-ident fit --model auto: the identified stiffness file with each "
                      "joint's law chosen by the data (use it with fsw-plan)",
    "stiffness.joint-models.png": "fsw-ident fit --plot: per joint, the deflection beyond its "
                                  "high-load slope against the gearbox torque, and the law",
    "stiffness-linear.json": "fsw-ident fit --accept-residuals: a linear fit of the same "
                             "recording (refused without the option), the welds' comparison",
    "fit-linear-refused.txt": "fsw-ident fit: the linear fit's refusal (what the data show of "
                              "each joint's law)",
    "fit-linear.txt": "fsw-ident fit --accept-residuals: the table the linear fit printed",
    "simulate.txt": "fsw-ident simulate: what it wrote (the recording for the fit)",
    "simulate-held-out.txt": "fsw-ident simulate: what it wrote (the held-out recording)",
    "ident/*.mcap": "the simulated recording the fit used (the log contract)",
    "ident/*.simulation.json": "what the simulation did: the truth, the seed, the bus",
    "held-out/*.mcap": "the held-out simulated recording (validation only)",
    "held-out/*.simulation.json": "what the held-out simulation did",
    "fit.txt": "fsw-ident fit: the table it printed",
    "validation.json": "fsw-ident validate --json on the held-out log",
    "validation-linear.json": "fsw-ident validate --json of the linear fit on the held-out log",
    "stiffness.validation.png": "fsw-ident validate: predicted against measured deflections",
    "*.stiffness.json": "a copy of the robot's nominal stiffness (the paper's Table 1): the "
                        "nominal plan's and its compensation's",
    "*.toml": "a copy of a shipped load-test protocol the demo ran (design, simulate)",
    "*.cal": "a copy of the shipped Nano17 sensor calibration (the design's counter-example)",
}

#: The demo's two plans (the default objective): folder -> the stiffness and the cell file they
#: are made with.
PLANS = {"plan": "with the fitted stiffness in the calibrated cell",
         "plan-nominal": "with the nominal (Table 1) stiffness in the nominal cell"}
#: The simulated welds of the plans on the robot's truth, each in the cell its plan was made for
#: (the stiffness alone): folder -> (plan folder, label of the stiffness the plan and its
#: compensation use).
WELDS = {"weld": ("plan", "fitted"), "weld-nominal": ("plan-nominal", "nominal (Table 1)")}
#: The same plans welded in the simulated cell as it really is (``verify --true-cell``), both
#: compensated with the fitted stiffness (the cell file alone): folder -> (plan folder, label of
#: the cell file the plan was made with).
CELL_WELDS = {"weld-true-cell": ("plan", "calibrated"),
              "weld-true-cell-nominal": ("plan-nominal", "nominal")}
#: The cell files of a demo folder: the nominal one (the drawing's), the simulated cell as it
#: really is, and the calibrated one.
CELL_FILES = {"cell.toml": "a copy of the shipped cell file: the nominal cell, from drawings",
              "true-cell.toml": "a copy of the shipped simulated cell as it really is "
                                "(data/samples/cell_calibration.truth.toml: its positioner off "
                                "the drawing)",
              "cell-calibrated.toml": "fsw-plan calibrate-cell: cell.toml with the positioner's "
                                      "fitted geometry"}


#: The robot programs of the plan with the fitted stiffness: folder -> ``fsw-plan export``'s
#: format (each compensated with the fitted stiffness).
PROGRAMS = {"program-krl": "krl", "program-rapid": "rapid", "program-ros2": "ros2",
            "program-csv": "csv"}
#: What each program folder holds besides its program (suffix -> description).
PROGRAM_FILES = {
    "/motion.png": "the whole motion: the joints and the swept clearance over time",
    "/export.json": "the motion's numbers: clearance along it, chord deviation, the stiffness "
                    "it was compensated with"}
#: The program's own files of each format (beside PROGRAM_FILES).
PROGRAM_OWN_FILES = {"krl": {"/fsw_weld.src": "the KUKA KRL program", "/fsw_weld.dat":
                             "its E6AXIS targets"},
                     "rapid": {"/FswWeld.mod": "the ABB RAPID module"},
                     "ros2": {"/trajectory.mcap": "the JointTrajectory and the tool's /tf",
                              "/goal.yaml": "the FollowJointTrajectory action's goal"},
                     "csv": {"/motion.csv": "every sample of the motion"}}

#: The files of a plan folder and of a weld folder: suffix -> description, with ``{what}`` the
#: plan's stiffness (plans) or the plan folder (welds).
PLAN_FILES = {
    ".txt": "fsw-plan: the summary it printed ({what})",
    "/plan.csv": "the plan {what}: one row per seam point, planned and default poses, V_f, "
                 "deviation",
    "/plan.mcap": "its joint trajectory (/joint_states) and the cell's scene (/tf, /tf_static, "
                  "/robot_description) for Foxglove's 3D panel or a ROS 2 viewer",
    "/summary.json": "its summary numbers",
    "/vf.png": "V_f along the seam, planned and default poses",
    "/deviation.png": "predicted tool deviation along the seam, planned and default poses",
    "/joints.png": "the planned joint trajectory",
    "/clearance.png": "the smallest distance between the cell's collision bodies along the "
                      "seam, planned and default poses",
    "/meshes/*": "a copy of a mesh of the cell, which plan.mcap's scene names"}
WELD_FILES = {
    ".txt": "fsw-plan verify: the summary it printed ({what}/)",
    "/weld.csv": "the simulated welds of {what}/ on the true robot: every sample, tool tip, "
                 "error in seam axes",
    "/weld.mcap": "the seam, the tool tips and the process force for Foxglove",
    "/weld.png": "the tool tip's error against the seam over the welds",
    "/verify.json": "the welds' errors, max and RMS",
    "/meshes/*": "a copy of a mesh of the cell, which weld.mcap's scene names"}

for _folder, _what, _files in ([(f, w, PLAN_FILES) for f, w in PLANS.items()]
                               + [(f, p, WELD_FILES) for f, (p, _) in WELDS.items()]):
    FILES.update({_folder + suffix: text.format(what=_what) for suffix, text in _files.items()})
for _folder, _format in PROGRAMS.items():
    FILES.update({_folder + suffix: text.format(what=_format.upper() if _format != "ros2"
                                                else "ROS 2")
                  for suffix, text in {**PROGRAM_FILES, **PROGRAM_OWN_FILES[_format]}.items()})
for _folder, (_plan, _cell) in CELL_WELDS.items():
    FILES.update({_folder + suffix: text.format(what=_plan).replace(
        "true robot", f"true robot in true-cell.toml (made with the {_cell} cell)")
        for suffix, text in WELD_FILES.items()})
FILES.update(CELL_FILES)
FILES.update({
    "cell-points.csv": "fsw-plan simulate-calibration: the tracker's points of three table "
                       "targets at the positioner's sweeps in true-cell.toml",
    "simulate-calibration.txt": "fsw-plan simulate-calibration: what it wrote",
    "calibrate-cell.txt": "fsw-plan calibrate-cell: the corrections, residuals and the seam's "
                          "error it printed",
    "cell-calibration.json": "fsw-plan calibrate-cell --report: the corrections, points, "
                             "residuals and the seam's error",
    "cell-calibration.png": "fsw-plan calibrate-cell --plot: the measured points on their "
                            "predicted sweeps, and the residuals",
    "welds/*.mcap": "fsw-plan record: the weld of plan/ on the simulated robot as the cell "
                    "records it (joint states, the wrench, the joint-side deflection)",
    "record.txt": "fsw-plan record: what it wrote",
    "monitor.txt": "fsw-ident monitor: the weld against the fitted stiffness, what it identifies",
    "history/index.json": "the calibration history: the fit's load test and the monitored weld",
    "history/calibration-*.json": "a stiffness file of the history (a load test's, or what a "
                                  "weld implies)",
    "history/history-*.png": "fsw-ident history: each k over the history's entries",
    "history.txt": "fsw-ident history: the table it printed"})
FILES["export.txt"] = ("fsw-plan export: the summary it printed (the whole weld home to home, "
                       "once for the four formats)")
FILES["seam-quick.csv"] = "--quick: every third point of the shipped seam, what the plans use"
#: The key of a plan folder's own plan in :attr:`DemoResults.plan_summaries`: a report of a plain
#: ``fsw-plan --out DIR`` folder shows that plan.
OWN_PLAN = "."
OWN_PLAN_FILES = {suffix.lstrip("/"): text.format(what="of this folder")
                  for suffix, text in PLAN_FILES.items() if suffix.startswith("/")}

#: Per deflection set-up of ``validate``: the name shown, the factor from SI and the unit.
SETUP_UNITS = {"joint_deflection": ("joint deflection", 1e6, "urad"),
               "tracker": ("tracker", 1e6, "um")}

#: How many standard deviations from the truth still count as agreement.
AGREEMENT_STD = 3.0


@dataclass(frozen=True)
class JointResult:
    """One joint's identified stiffness against the truth, N*m/rad (``None`` where unknown)."""

    name: str
    k: float | None
    std: float | None
    interval95: tuple[float, float] | None
    truth: float | None
    identified: bool
    reason: str | None
    truth_basis: str | None = None   # how ``truth`` was taken, when not the truth's k_theta

    @property
    def z(self) -> float | None:
        """(identified - true) / std, or ``None``."""
        if None in (self.k, self.std, self.truth) or not self.std > 0:
            return None
        return (self.k - self.truth) / self.std

    @property
    def agrees(self) -> bool | None:
        """Whether the truth lies within :data:`AGREEMENT_STD` standard deviations."""
        return None if self.z is None else abs(self.z) <= AGREEMENT_STD


@dataclass(frozen=True)
class PlanComparison:
    """Planned against default poses on the seam points both reach: V_f in N/mm, deviation mm
    (total and across the seam)."""

    points: int
    planned_points: int
    both: int
    vf_planned: float
    vf_default: float
    deviation_planned_mean: float
    deviation_default_mean: float
    deviation_planned_max: float
    deviation_default_max: float
    across_planned_mean: float | None = None
    across_default_mean: float | None = None
    along_planned_mean: float | None = None
    along_default_mean: float | None = None

    @property
    def vf_gain(self) -> float:
        """Relative gain of the mean V_f, planned over default."""
        return self.vf_planned / self.vf_default - 1.0


@dataclass(frozen=True)
class DemoResults:
    """The parsed files of a demo folder (``None`` for each file that is missing)."""

    folder: Path
    demo: dict | None
    stiffness: dict | None
    truth: dict | None
    validation: dict | None
    design: dict | None
    nano17: dict | None
    plan_summaries: dict[str, dict | None]          # by plan folder (:data:`PLANS`)
    plan_tables: dict[str, pd.DataFrame | None]
    welds: dict[str, dict | None]                   # verify.json by weld folder (:data:`WELDS`
                                                    # and :data:`CELL_WELDS`)
    program: dict | None = None                     # export.json of the first program folder
    cell_calibration: dict | None = None            # calibrate-cell --report
    history: dict | None = None                     # history/index.json
    linear_stiffness: dict | None = None            # stiffness-linear.json
    linear_validation: dict | None = None           # validate --json of it


def is_plan_folder(folder: Path) -> bool:
    """Whether ``folder`` is a folder written by ``fsw-plan --out`` (its plan and summary)."""
    return (folder / "plan.csv").is_file() and (folder / "summary.json").is_file()


def describe(relative: str, plan_folder: bool = False) -> str:
    """What the file at ``relative`` (a POSIX path inside a demo folder, or inside a plan folder
    when ``plan_folder``) is, or ``""``."""
    return next((text for pattern, text in (OWN_PLAN_FILES if plan_folder else FILES).items()
                 if PurePosixPath(relative).match(pattern)
                 and relative.count("/") == pattern.count("/")), "")


def read_results(folder: Path) -> DemoResults:
    """Read every known file of ``folder``; InputError if it is not a folder or a file is bad."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder")
    plans = [OWN_PLAN] if is_plan_folder(folder) else list(PLANS)
    return DemoResults(folder, _json(folder / "demo.json"), _json(folder / "stiffness.json"),
                       _json(folder / "truth.json"), _json(folder / "validation.json"),
                       _json(folder / "design.json"), _json(folder / "design-nano17.json"),
                       {name: _json(folder / name / "summary.json") for name in plans},
                       {name: _csv(folder / name / "plan.csv") for name in plans},
                       {name: _json(folder / name / "verify.json")
                        for name in {**WELDS, **CELL_WELDS}},
                       _json(folder / PROGRAM_FOLDER / "export.json"),
                       _json(folder / CELL_CALIBRATION), _json(folder / HISTORY / "index.json"),
                       _json(folder / LINEAR_STIFFNESS), _json(folder / LINEAR_VALIDATION))


#: calibrate-cell's report and the history folder in a demo folder.
CELL_CALIBRATION = "cell-calibration.json"
HISTORY = "history"
#: The linear fit of the demo's recording (``--accept-residuals``), which its fitted plan's weld
#: is compensated with beside the chosen joint laws (``verify --compare``), and the plot of the
#: chosen laws (``fit --plot``).
LINEAR_STIFFNESS = "stiffness-linear.json"
LINEAR_VALIDATION = "validation-linear.json"
JOINT_MODEL_PLOT = "stiffness.joint-models.png"


#: The program folder whose motion the report shows (every format's motion is the same).
PROGRAM_FOLDER = next(iter(PROGRAMS))


def _csv(path: Path) -> pd.DataFrame | None:
    import pandas as pd
    return pd.read_csv(path) if path.is_file() else None


def _json(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not a JSON file ({error})") from None


def get(document: dict | None, *keys, default=None):
    """``document[k1][k2]...``, or ``default`` where a level is missing or not a mapping."""
    for key in keys:
        if not isinstance(document, dict) or key not in document:
            return default
        document = document[key]
    return document


def _diagonal(values) -> np.ndarray | None:
    """A diagonal model's list as an array (``None`` becomes NaN); a full model's diagonal."""
    if values is None:
        return None
    array = np.array(values, dtype=float)
    return np.diag(array) if array.ndim == 2 else array


def nominal_stiffness(results: DemoResults) -> dict[str, float]:
    """The robot's nominal k per joint (N*m/rad) from ``ROBOT.stiffness.json`` in the folder (the
    demo copies it there), ``{}`` where it is missing or not diagonal."""
    robot = get(results.stiffness, "robot", "name")
    document = (_json(results.folder / f"{robot}.stiffness.json")
                if isinstance(robot, str) and "/" not in robot else None)
    names, values = get(document, "joint_names"), get(document, "k_theta")
    if not isinstance(names, list) or not isinstance(values, list) or len(names) != len(values) \
            or not all(isinstance(v, (int, float)) for v in values):
        return {}
    return dict(zip(names, map(float, values)))


def joint_results(results: DemoResults) -> list[JointResult]:
    """Per joint of the stiffness file: k, std, 95 % interval, the truth and the verdict."""
    stiffness = results.stiffness
    names = get(stiffness, "joint_names", default=[])
    k, std = _diagonal(get(stiffness, "k_theta")), _diagonal(get(stiffness, "k_theta_std"))
    intervals = get(stiffness, "interval95") or [None] * len(names)
    identified = get(stiffness, "identified") or [True] * len(names)
    reasons = get(stiffness, "not_identified") or {}
    true_k = _diagonal(get(results.truth, "k_theta"))
    truth = {} if true_k is None else dict(zip(get(results.truth, "joint_names", default=[]),
                                               true_k.tolist()))
    compensated = compensated_truth(results)
    return [JointResult(name, _number(k, i), _number(std, i),
                        tuple(intervals[i]) if intervals[i] is not None else None,
                        compensated.get(name, (truth.get(name),))[0], bool(identified[i]),
                        reasons.get(name), compensated.get(name, (None, None))[1])
            for i, name in enumerate(names)]


def compensated_truth(results: DemoResults) -> dict[str, tuple[float, str]]:
    """Per joint whose fitted law has a harmonic compensator: what the fit's ``k_theta`` of it is
    in the truth, and how it is taken. The harmonic form's stiffness is zero at its reference
    angle, so the fitted ``k_theta`` is the joint's whole stiffness there: the true gearbox's
    ``k`` plus the true compensator's stiffness at that angle (N*m/rad; ``k`` alone if the truth
    has no compensator on the joint)."""
    fitted = get(results.stiffness, "joint_models", "joints", default={})
    angles = {name: get(entry, "compensator", "reference_angle_rad")
              for name, entry in (fitted.items() if isinstance(fitted, dict) else [])}
    angles = {name: a for name, a in angles.items() if isinstance(a, (int, float))}
    if not angles or results.truth is None:
        return {}
    from fsw_ident.model import parse_stiffness
    truth = parse_stiffness(results.truth, "truth.json")
    if not truth.is_diagonal:
        return {}
    models = truth.nonlinear_joint_models("truth.json")
    values = {}
    for name, angle in angles.items():
        if name not in truth.joint_names:
            continue
        joint = truth.joint_names.index(name)
        k = float(truth.k_theta[joint])
        compensator = None if models is None else models.compensators.get(joint)
        if compensator is None:
            values[name] = (k, "the true gearbox's k (the truth has no compensator there)")
            continue
        stiffness = float(compensator.stiffness(np.array([float(angle)]))[0])
        values[name] = (k + stiffness,
                        f"the true gearbox's k {k:.4e} and its compensator's stiffness "
                        f"{stiffness:+.4e} at the fit's reference angle "
                        f"{np.degrees(angle):.2f} deg")
    return values


def _number(values: np.ndarray | None, index: int) -> float | None:
    if values is None or values[index] is None or not np.isfinite(values[index]):
        return None
    return float(values[index])


def plan_comparison(table: pd.DataFrame | None, points: int | None = None) -> PlanComparison | None:
    """Planned against default poses where both reach the seam point (``None`` if none does)."""
    if table is None or not {"vf", "vf_default", "dev_mm", "dev_default_mm"} <= set(table):
        return None
    both = table[np.isfinite(table["vf_default"]) & np.isfinite(table["vf"])]
    if both.empty:
        return None
    across = {"dev_across_mm", "dev_default_across_mm"} <= set(table)
    along = {"dev_travel_mm", "dev_default_travel_mm"} <= set(table)
    return PlanComparison(points if points is not None else len(table), len(table), len(both),
                          float(both["vf"].mean()), float(both["vf_default"].mean()),
                          float(both["dev_mm"].mean()), float(both["dev_default_mm"].mean()),
                          float(both["dev_mm"].max()), float(both["dev_default_mm"].max()),
                          float(both["dev_across_mm"].mean()) if across else None,
                          float(both["dev_default_across_mm"].mean()) if across else None,
                          float(both["dev_travel_mm"].abs().mean()) if along else None,
                          float(both["dev_default_travel_mm"].abs().mean()) if along else None)


@dataclass(frozen=True)
class WeldRow:
    """One plan's simulated welds on the true robot: the label of the stiffness (or of the cell
    file) it used, and per weld (``plan``, ``plan compensated``, ``default``, ``default
    compensated``) the errors (mm) of ``verify.json``: ``{"across_seam" | "travel" | "total":
    {"max", "rms"}}``."""

    folder: str
    label: str
    errors: dict[str, dict]


def weld_rows(results: DemoResults, welds: dict[str, tuple[str, str]] = WELDS) -> list[WeldRow]:
    """The welds of each plan of ``welds`` that the folder holds, each row labelled by the
    stiffness (:data:`WELDS`) or by the cell file (:data:`CELL_WELDS`) its plan was made with."""
    rows = []
    for folder, (_, label) in welds.items():
        welds = get(results.welds.get(folder), "welds")
        if welds:
            rows.append(WeldRow(folder, label, {name: weld.get("error_mm", {})
                                                for name, weld in welds.items()}))
    return rows


def fitted_label(validation: dict | None) -> str | None:
    """The key of the fitted file in ``validate --json``'s errors (the other one is nominal)."""
    labels = [label for label in get(validation, "errors", default={}) if label != "nominal"]
    return labels[0] if labels else None


@dataclass(frozen=True)
class ValidationRow:
    """One model's overall error on one set-up of the held-out log, in ``unit``."""

    setup: str
    model: str
    unit: str
    errors: ErrorSummary


def validation_rows(validation: dict | None, linear: dict | None = None) -> list[ValidationRow]:
    """Per set-up, the fitted file's row, the linear fit's (its ``validate --json``, when given)
    and the nominal stiffness's, from ``validate --json``."""
    errors, fitted = get(validation, "errors", default={}), fitted_label(validation)
    if fitted is None:
        return []
    linear_errors = get(linear, "errors", fitted_label(linear), default={})
    rows = []
    for setup in get(errors, fitted, default={}):
        name, scale, unit = SETUP_UNITS.get(setup, (setup, 1.0, "SI"))
        for model, overall in (("fitted", get(errors, fitted, setup, "overall")),
                               ("linear fit", get(linear_errors, setup, "overall")),
                               ("nominal", get(errors, "nominal", setup, "overall"))):
            if overall is None:
                continue
            rows.append(ValidationRow(name, model, unit, ErrorSummary(overall.get("plateaus"), *(
                scale * float(overall.get(key, np.nan)) for key in
                ("rms", "max", "noise_rms", "measured_rms")))))
    return rows


def design_verdict(design: dict | None) -> str | None:
    """One line: what a design document predicts (worst relative std, unidentifiable joints)."""
    if design is None:
        return None
    relative = [np.inf if r is None else r for r in get(design, "relative_std", default=[])]
    names = get(design, "joint_names", default=[])
    missing = get(design, "not_identifiable", default={})
    sensor = Path(str(get(design, "sensor", default="?"))).stem
    setups = ", ".join(get(design, "setups", default=[]))
    if missing:
        return f"{sensor} ({setups}): cannot identify {', '.join(missing)}"
    if not relative:
        return f"{sensor} ({setups}): no prediction"
    worst = int(np.argmax(relative))
    return (f"{sensor} ({setups}): identifies every joint, worst predicted std "
            f"{100 * relative[worst]:.2g} % ({names[worst]})")


@dataclass(frozen=True)
class JointLawRow:
    """One joint's law in a stiffness file and in the truth: each its name (``linear``,
    ``lost-motion``, ``multilinear``, with ``+ compensator`` where one acts) and its parameters
    as text (the file's units: rad, N*m, N*m/rad; the fitted ones +- their statistical std)."""

    joint: str
    law: str
    parameters: str
    true_law: str | None
    true_parameters: str | None


def law_text(entry: dict | None) -> tuple[str, str]:
    """A ``joint_models`` entry of one joint (``None``: a linear spring) as (its law's name,
    its parameters)."""
    if not isinstance(entry, dict):
        return "linear", ""
    std = entry.get("std") if isinstance(entry.get("std"), dict) else {}
    skipped = ("law", "compensator", "std", "interval95")
    values = [f"{key} {_with_std(value, std.get(key))}" for key, value in entry.items()
              if key not in skipped]
    compensator = entry.get("compensator")
    name = str(entry.get("law", "?"))
    if isinstance(compensator, dict):
        name += f" + compensator ({compensator.get('form', '?')})"
        values += [f"{key} {_with_std(value, std.get(key))}"
                   for key, value in compensator.items() if key != "form"]
    return name, ", ".join(values)


def _with_std(value, std) -> str:
    """A parameter (a number or a list of them) with its std where there is one."""
    if isinstance(value, list):
        stds = std if isinstance(std, list) and len(std) == len(value) else [None] * len(value)
        return "[" + ", ".join(_with_std(v, s) for v, s in zip(value, stds)) + "]"
    if not isinstance(value, (int, float)):
        return str(value)
    return f"{value:.4g}" + (f" +- {std:.2g}" if isinstance(std, (int, float)) else "")


def joint_law_rows(results: DemoResults) -> list[JointLawRow]:
    """Per joint of the fitted stiffness file: its law, and the truth's (``None`` without a
    truth); empty when the file has no ``joint_models`` section (a linear fit)."""
    fitted = get(results.stiffness, "joint_models", "joints")
    if not isinstance(fitted, dict):
        return []
    truth = get(results.truth, "joint_models", "joints", default={})
    rows = []
    for name in get(results.stiffness, "joint_names", default=[]):
        law, parameters = law_text(fitted.get(name))
        true_law, true_parameters = (law_text(truth.get(name)) if results.truth is not None
                                     else (None, None))
        base = get(fitted, name, "compensator", "base_distance_m")
        true_spring = get(truth, name, "compensator")
        if (isinstance(base, (int, float)) and get(true_spring, "form") == "spring"
                and get(true_spring, "base_distance_m") != base):
            scaled = spring_at_base(true_spring, base)
            true_parameters += (f" (the same torque at a base of {base:g} m: arm_distance_m "
                                f"{scaled['arm_distance_m']:.4g}, preload_n "
                                f"{scaled['preload_n']:.4g}, rate_n_per_m "
                                f"{scaled['rate_n_per_m']:.4g})")
        rows.append(JointLawRow(name, law, parameters, true_law, true_parameters))
    return rows


def spring_at_base(spring: dict, base_m: float) -> dict:
    """A spring compensator (the stiffness file's ``form: spring`` entry: distances m, forces N,
    rate N/m) with its geometry scaled so that its base distance is ``base_m``, and the same
    torque at every joint angle: the lengths scale by ``s = base_m / a``, the preload by ``1/s``
    and the rate by ``1/s^2`` (``tau = F a r sin(phi) / L``). Static tests see a spring's torque
    alone, so a fit gives its geometry at a fixed base."""
    scale = base_m / spring["base_distance_m"]
    return {**spring, "base_distance_m": base_m,
            "arm_distance_m": spring["arm_distance_m"] * scale,
            "preload_n": spring["preload_n"] / scale,
            "rate_n_per_m": spring["rate_n_per_m"] / scale ** 2}


def chosen_model(stiffness: dict | None) -> dict | None:
    """The candidate ``fit --model auto`` chose, from the file's ``joint_model_choice`` table
    (``model``, ``by_pose``, ``by_load_step``: held-out RMS / noise), or ``None``."""
    return next((row for row in get(stiffness, "joint_model_choice", default=[])
                 if isinstance(row, dict) and row.get("chosen")), None)


def residual_ratio(stiffness: dict | None) -> float | None:
    """The largest of a stiffness file's residuals over the plateaus' scatter (its set-ups')."""
    ratios = [value for value in get(stiffness, "scatter_ratio", default={}).values()
              if isinstance(value, (int, float))]
    return max(ratios) if ratios else None
