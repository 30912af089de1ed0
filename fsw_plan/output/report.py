"""A self-contained HTML report of a demo folder: one file, inline CSS, the PNG plots embedded as
base64 data URIs, no external resources, so that it opens offline in any browser.

Sections: identification (against the truth when the folder has one), the joint laws the fit
chose (against the truth's, the candidates' held-out table, the plot, the linear fit's refusal),
validation on the held-out log, the design's verdict, the cell's calibration, the welds (the
stiffness alone, then the cell file alone), the robot program, the monitored weld and the
calibration history, the plans, the commands that made it and the files. Each section shows
what the folder holds and says so when a file is missing, so any folder with some of the files of
:data:`fsw_plan.output.demo_results.FILES` can have a report: ``write_report(folder)``.
"""

from __future__ import annotations

import base64
from dataclasses import replace
from html import escape
from pathlib import Path
from typing import TYPE_CHECKING

from fsw_ident.errors import InputError
from fsw_ident.files import write_text_atomic
from fsw_plan.output.demo_results import (AGREEMENT_STD, CELL_CALIBRATION, CELL_WELDS,
                                          HISTORY, JOINT_MODEL_PLOT, LINEAR_STIFFNESS, OWN_PLAN,
                                          PLANS, PROGRAM_FOLDER, SETUP_UNITS, WELDS, DemoResults,
                                          chosen_model, describe, design_verdict, get,
                                          is_plan_folder, joint_law_rows, joint_results,
                                          nominal_stiffness, plan_comparison, read_results,
                                          residual_ratio, validation_rows, weld_rows)

if TYPE_CHECKING:                # annotations only: fsw-demo --help need not load pandas
    import pandas as pd

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6rem; }
h2 { font-size: 1.25rem; border-bottom: 1px solid #ccc; margin-top: 2rem; }
table { border-collapse: collapse; margin: 0.6rem 0; font-size: 0.92rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.55rem; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
td.text, th.text { text-align: left; } .bad { color: #b00020; font-weight: 600; } .good { color: #1b6e20; }
img { max-width: 100%; border: 1px solid #ddd; }
figure { margin: 0.8rem 0; } figcaption { font-size: 0.9rem; color: #444; }
td:not(.text) { white-space: nowrap; }
code { background: #f4f4f4; padding: 0 0.2rem; font-size: 0.88rem; }
.missing { color: #777; font-style: italic; }
table, figure { break-inside: avoid; page-break-inside: avoid; }
h2 { break-after: avoid; page-break-after: avoid; }
"""


#: The report's name in its folder.
REPORT = "report.html"


def write_report(folder: Path, out: Path | None = None, option: str = "--out") -> Path:
    """Write the report of the files of ``folder`` to ``out`` (default ``folder/report.html``),
    atomically; an existing file is never written over (InputError naming ``option``, the flag
    that changes the name), nor is a missing folder a report (InputError)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder (a folder of fsw-demo or fsw-plan --out)")
    return write_text_atomic(folder / REPORT if out is None else out,
                             render_report(read_results(folder)), option=option)


def render_report(results: DemoResults) -> str:
    """The report as one HTML document (str): of a demo folder, or of a plan folder (``fsw-plan
    --out``: its plan, plots and files)."""
    if OWN_PLAN in results.plan_summaries:
        summary = results.plan_summaries[OWN_PLAN]
        body = ["<h1>fsw-toolkit: a welding plan</h1>",
                _paragraph(f"Folder {results.folder.resolve().name}/: made by fsw-plan on "
                           f"{get(summary, 'created', default='?')} for the cell "
                           f"{get(summary, 'cell', default='?')}, seam "
                           f"{get(summary, 'seam_file', default='?')}, stiffness "
                           f"{get(summary, 'stiffness_file', default='?')}."),
                _plan(results, OWN_PLAN, summary, results.plan_tables[OWN_PLAN])]
        return _document(body + [_other_plots(results.folder, "\n".join(body)), _files(results)])
    body = ["<h1>fsw-toolkit: from the virtual rig to a welding plan</h1>", _intro(results),
            _identification(results), _joint_laws(results), _validation(results),
            _design(results),
            _cell_calibration(results), _welds(results), _cell_welds(results),
            _program(results), _monitoring(results),
            *[_plan(results, name, results.plan_summaries.get(name),
                    results.plan_tables.get(name)) for name in PLANS],
            _steps(results)]
    return _document(body + [_other_plots(results.folder, "\n".join(body)), _files(results)])


def _document(body: list[str]) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<title>fsw-toolkit report</title>\n"
            f"<style>{STYLE}</style>\n</head>\n<body>\n" + "\n".join(body) + "\n</body>\n</html>\n")


def table(headers: list[str], rows: list[list], text_columns: tuple[int, ...] = (0,)) -> str:
    """An HTML table; cells are escaped, ``text_columns`` aligned left, the rest right."""
    head = "".join(f"<th class=\"text\">{escape(str(h))}</th>" if i in text_columns
                   else f"<th>{escape(str(h))}</th>" for i, h in enumerate(headers))
    lines = [f"<table>\n<tr>{head}</tr>"]
    for row in rows:
        cells = "".join(f"<td class=\"text\">{escape(str(cell))}</td>" if i in text_columns
                        else f"<td>{escape(str(cell))}</td>" for i, cell in enumerate(row))
        lines.append(f"<tr>{cells}</tr>")
    return "\n".join(lines) + "\n</table>"


def image(folder: Path, name: str, caption: str) -> str:
    """``folder/name`` (a PNG) as a figure, the image a base64 data URI, its caption naming the
    file; a note if it is missing."""
    path = folder / name
    if not path.is_file():
        return _missing(name)
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f"<figure data-file=\"{escape(name)}\"><img src=\"data:image/png;base64,{data}\" "
            f"alt=\"{escape(caption)}\">\n<figcaption><code>{escape(name)}</code>: "
            f"{escape(caption)}</figcaption></figure>")


def _other_plots(folder: Path, shown: str) -> str:
    """A section of the folder's PNGs that no section of ``shown`` (the report so far) shows,
    each with what :func:`describe` says it is; "" when every plot is shown."""
    own_plan = is_plan_folder(folder)
    names = sorted(path.relative_to(folder).as_posix() for path in folder.rglob("*.png")
                   if not any(part.startswith(".") for part in path.relative_to(folder).parts))
    others = [name for name in names if f"data-file=\"{escape(name)}\"" not in shown]
    if not others:
        return ""
    return _section("Other plots of this folder", *[
        image(folder, name, describe(name, own_plan) or "a plot of this folder")
        for name in others])


def _paragraph(text: str) -> str:
    return f"<p>{escape(text)}</p>"


def _warnings(warnings: list[str]) -> list[str]:
    """Each warning an output records (a stiffness file for another robot used with
    --force-robot) as a paragraph marked bad."""
    return [f"<p class=\"bad\">Warning: {escape(warning)}</p>" for warning in warnings]


def _missing(name: str) -> str:
    return f"<p class=\"missing\">{escape(name)} is not in this folder.</p>"


def _section(title: str, *parts: str) -> str:
    return f"<section>\n<h2>{escape(title)}</h2>\n" + "\n".join(parts) + "\n</section>"


def _number(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _micrometres(millimetres: float | None) -> str:
    """An error given in mm, in um with the digits that show it: 1354, 15.5, 0.217, 3.1e-05."""
    if millimetres is None:
        return "-"
    value = 1e3 * millimetres
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def _intro(results: DemoResults) -> str:
    demo = results.demo
    if demo is None:
        return _paragraph(f"Folder {results.folder.resolve().name}/.")
    held = get(demo, "held_out_protocol")
    return _paragraph(
        f"Made by {get(demo, 'tool', default='fsw-toolkit')} on {get(demo, 'created', default='?')}"
        f" in {get(demo, 'seconds', default=float('nan')):.0f} s (seed {get(demo, 'seed')}"
        + (", quick settings" if get(demo, "quick") else "") + "). "
        f"The shipped robot was recorded with the protocol {get(demo, 'protocol')} on the "
        "virtual rig (the robot deflects by a true stiffness that is not the nominal one"
        + (", through gearboxes with catalogue-like lost motion, stiffening and a gravity "
           "compensator" if get(results.truth, "joint_models") else "")
        + "; the F/T sensor answers over a simulated CAN bus), its joint stiffness "
        + ("and each joint's law were fitted (and, for comparison, a linear fit), checked "
           if joint_law_rows(results) else "was fitted, checked ")
        + f"on a held-out recording ({held}, seed {get(demo, 'held_out_seed')}) the fit never "
        "saw; the cell's positioner, off its drawing in the simulated cell, was calibrated "
        "from a laser tracker's sweeps; the shipped seam was planned with the fitted stiffness "
        "in the calibrated cell and with the nominal stiffness in the nominal cell; both plans "
        "were welded on the simulated robot, with and without compensation, in their own cells "
        "and in the cell as it really is; and one production weld of the plan was recorded and "
        "monitored against the fitted stiffness.")


def _identification(results: DemoResults) -> str:
    title = "Identification"
    if results.stiffness is None:
        return _section(title, _missing("stiffness.json"))
    nominal = nominal_stiffness(results)
    rows = []
    for joint in joint_results(results):
        interval = ("-" if joint.interval95 is None else
                    "[" + ", ".join(_number(v, ".4e") for v in joint.interval95) + "]")
        status = "yes" if joint.identified else f"no: {joint.reason or 'unknown'}"
        if joint.agrees is False:
            status += f" (truth beyond {AGREEMENT_STD:g} std)"
        rows.append([joint.name, _number(joint.k, ".4e"), _number(joint.std, ".2e"), interval,
                     _number(joint.truth, ".4e"), _number(joint.z, ".2f"),
                     _number(nominal.get(joint.name), ".4e"), status])
    stiffness = results.stiffness
    plateaus = get(stiffness, "plateaus", default={})
    residuals = ", ".join(_in_units(setup, value) for setup, value in
                          get(stiffness, "residual_rms", default={}).items())
    facts = _paragraph(
        f"Model {get(stiffness, 'model', default='?')}, set-ups "
        f"{', '.join(get(stiffness, 'setups', default=[]))}, tracker target "
        f"{get(stiffness, 'target_frame', default='-')}; {plateaus.get('poses', '?')} poses, "
        f"{plateaus.get('loaded', '?')} loaded plateaus, {plateaus.get('samples_used', '?')} "
        f"samples; residual RMS {residuals or '-'}.")
    note = _paragraph(f"k and its standard deviation in N*m/rad; error/std = (identified - "
                      f"true) / std; the truth should lie within about {AGREEMENT_STD:g} std; "
                      "nominal: the robot's nominal stiffness (the paper's Table 1), what a "
                      "planner would use without an identification.")
    bases = [_paragraph(f"The truth of {joint.name} above is {joint.truth_basis}: a compensator "
                        "in parallel with the gearbox, whose stiffness static tests see only "
                        "summed with the gearbox's, so the fitted k of the joint is that sum at "
                        "the reference angle (its harmonic form follows the true spring to a few "
                        "tenths of a per cent, which can be several statistical std).")
             for joint in joint_results(results) if joint.truth_basis]
    return _section(title, facts, table(["joint", "k", "std", "95 % interval", "truth",
                                         "error/std", "nominal", "identified"], rows,
                                        (0, 3, 7)), note, *bases)


def _joint_laws(results: DemoResults) -> str:
    title = "The gearboxes' laws, chosen by the data (fsw-ident fit --model auto)"
    rows = joint_law_rows(results)
    if not rows:
        return _section(title, _missing("stiffness.json's joint_models"))
    chosen = chosen_model(results.stiffness)
    text = _paragraph(
        ("The simulated robot's gearboxes are not linear springs: its truth (truth.json, a copy "
         f"of {get(results.demo, 'truth_source', default='its truth file')}) has the stiffness "
         "of the identification table as each joint's high-load slope, with the effects a "
         "reducer catalogue gives. " if get(results.truth, "joint_models") else "")
        + "The fit tried each joint with each law (lost motion, multilinear, hysteresis, a "
        "compensator on joint 2), scored each candidate by held-out prediction (5 folds over the "
        "poses and 5 over the load steps: RMS of the held-out plateaus' errors over their "
        "scatter, about 1 for a model that predicts to the noise), and took the simplest one "
        "that predicts to the noise"
        + (f": {chosen.get('model')}, held out {chosen.get('by_pose', float('nan')):.2f} over "
           f"the poses and {chosen.get('by_load_step', float('nan')):.2f} over the load steps."
           if chosen else "."))
    laws = table(["joint", "chosen law", "fitted parameters (+- statistical std)", "true law",
                  "true parameters"],
                 [[r.joint, r.law, r.parameters or "-", r.true_law or "-",
                   r.true_parameters or "-"] for r in rows], (0, 1, 2, 3, 4))
    candidates = [[c.get("model", "?"), _number(c.get("by_pose"), ".3g"),
                   _number(c.get("by_load_step"), ".3g"), "chosen" if c.get("chosen") else ""]
                  for c in get(results.stiffness, "joint_model_choice", default=[])]
    parts = [text, laws]
    differ = [r.joint for r in rows if r.true_law is not None and r.law != r.true_law]
    if differ:
        parts.append(_paragraph(
            f"The chosen law is not the truth's for {', '.join(differ)}: compare the candidates "
            "below that give the joint the other law. Where their scores are alike, the "
            "recording's torque levels do not tell the two laws apart (both predict its "
            "plateaus alike; fsw-ident design says which steps would)."))
    if candidates:
        parts += [_paragraph("The candidates tried (held-out RMS / noise):"),
                  table(["model", "over the poses", "over the load steps", ""], candidates,
                        (0, 3))]
    parts += [image(results.folder, JOINT_MODEL_PLOT,
                    "per joint, the deflection beyond its high-load slope against the gearbox "
                    "torque at each plateau (dots: measured, joint side; crosses: the fitted "
                    "law)"), _linear_fit(results)]
    return _section(title, *parts)


def _linear_fit(results: DemoResults) -> str:
    """The linear fit of the same recording: its refusal, and its k beside the chosen laws'."""
    linear = results.linear_stiffness
    if linear is None:
        return _missing(LINEAR_STIFFNESS)
    refusal = next((step.get("refusal") for step in get(results.demo, "steps", default=[])
                    if step.get("output") == "fit-linear-refused.txt"), None)
    ratio = residual_ratio(linear)
    text = _paragraph(
        "A linear fit of the same recording (every joint a linear spring, as the paper's "
        "model has them) is refused"
        + (f": “{refusal.split(': error: ', 1)[-1]}”" if refusal else "")
        + f" Written all the same with --accept-residuals ({LINEAR_STIFFNESS}: residuals "
        f"{_number(ratio, '.3g')} times the plateaus' scatter), it is what a toolkit without "
        "joint laws would give; the weld below is compensated with it beside the chosen laws.")
    names = get(linear, "joint_names", default=[])
    k_linear = get(linear, "k_theta", default=[])
    chosen = {joint.name: joint for joint in joint_results(results)}
    rows = []
    for name, k in zip(names, k_linear):
        joint = chosen.get(name)
        rows.append([name, _number(joint and joint.k, ".4e"),
                     _number(k if isinstance(k, (int, float)) else None, ".4e"),
                     _number(joint and joint.truth, ".4e")])
    return text + "\n" + table(["joint", "k, chosen laws (N*m/rad)", "k, linear fit",
                                "truth"], rows)


def _in_units(key: str, value: float) -> str:
    """A residual RMS (SI; ``key`` the set-up, with or without its SI unit as a suffix:
    ``joint_deflection_rad``) in the unit people read it in: ``joint deflection 0.319 urad``."""
    setup = next((s for s in SETUP_UNITS if key in (s, f"{s}_rad", f"{s}_m")), key)
    name, scale, unit = SETUP_UNITS.get(setup, (setup, 1.0, "SI"))
    return f"{name} {value * scale:.3g} {unit}"


def _validation(results: DemoResults) -> str:
    title = "Validation on the held-out recording"
    rows = validation_rows(results.validation, results.linear_validation)
    if not rows:
        return _section(title, _missing("validation.json"))
    held_out = get(results.validation, "held_out")
    logs = ", ".join(get(results.validation, "logs", default=[]))
    laws = chosen_model(results.stiffness)
    text = _paragraph("Deflections predicted with the fitted "
                      + (f"stiffness and its joint laws ({laws.get('model')}: each plateau's "
                         "change between the gearbox torques of its pose's reference and of the "
                         "loaded plateau)" if laws else "stiffness")
                      + (f", with the linear fit ({LINEAR_STIFFNESS})"
                         if results.linear_validation else "")
                      + f" and with the nominal stiffness, against the measurement of {logs}"
                      + (" (held out: the fit never saw it)." if held_out else
                         " (NOT held out: the fit used it).")
                      + " An RMS/noise near 1 means the model explains the data to the noise.")
    cells = [[row.setup, row.model, e.plateaus, f"{e.rms:.3g}", f"{e.max:.3g}",
              f"{e.noise_rms:.3g}", f"{e.ratio:.2f}", f"{e.measured_rms:.4g}", row.unit]
             for row in rows for e in [row.errors]]
    return _section(title, text, table(["set-up", "stiffness", "plateaus", "RMS error",
                                        "max error", "noise RMS", "RMS/noise",
                                        "RMS measured", "unit"], cells, (0, 1, 8)),
                    image(results.folder, "stiffness.validation.png",
                          "predicted against measured deflections"))


def _design(results: DemoResults) -> str:
    title = "Experiment design: the verdict on the protocol, before it ran"
    designs = [d for d in (results.design, results.nano17) if d is not None]
    if not designs:
        return _section(title, _missing("design.json"))
    verdicts = "".join(f"<li>{escape(design_verdict(d))}</li>" for d in designs)
    names = get(designs[0], "joint_names", default=[])
    rows = [[name] + [_relative(d, i) for d in designs] for i, name in enumerate(names)]
    headers = ["joint"] + [f"rel. std, {Path(str(get(d, 'sensor', default='?'))).stem}"
                           for d in designs]
    return _section(title, f"<ul>{verdicts}</ul>", table(headers, rows, tuple(
        range(len(headers)))), _paragraph("Predicted relative standard deviation of each k from "
                                          "the information matrix of the protocol (the fit's own "
                                          "rows and weights, with the sensor's and the deflection "
                                          "measurement's noise)."))


def _relative(design: dict, index: int) -> str:
    relative = get(design, "relative_std", default=[])
    value = relative[index] if index < len(relative) else None
    reason = get(design, "not_identifiable", default={}).get(
        get(design, "joint_names", default=[])[index])
    shown = "unbounded" if value is None or value > 10 else f"{100 * value:.3g} %"
    return shown + (" (not identifiable)" if reason else "")


WELD_HEADERS = ["compensated"] + [f"{part} {stat} (\u00b5m)"
                                  for part in ("across", "along", "total")
                                  for stat in ("max", "RMS")]


def _weld_cells(rows) -> list[list]:
    """verify.json's errors of each row's welds (uncompensated and compensated, plan and
    default poses), one table row each: the row's label, whether compensated, um."""
    cells = []
    for row in rows:
        for weld, shown in (("plan", "no"), ("plan compensated", "yes"),
                            ("plan compared", "yes, with the linear fit"),
                            ("default", "no (default poses)"),
                            ("default compensated", "yes (default poses)"),
                            ("default compared", "yes, with the linear fit (default poses)")):
            errors = row.errors.get(weld)
            if errors is None:
                continue
            cells.append([row.label, shown] + [
                _micrometres(get(errors, part, stat))
                for part in ("across_seam", "travel", "total") for stat in ("max", "rms")])
    return cells


def _welds(results: DemoResults) -> str:
    title = "The weld on the simulated robot: nominal against fitted stiffness"
    rows = weld_rows(results)
    if not rows:
        return _section(title, _missing("weld/verify.json"))
    text = _paragraph(
        "fsw-plan verify: each plan's joint commands welded on the simulated robot (the truth "
        "of this demo) under the process force profile (plunge, dwell, traverse with the "
        "forging force fluctuating, exit), each sample at its exact static equilibrium; "
        "compensated: the commands corrected, to convergence, with the stiffness the plan was "
        "made with. Each plan is welded in the cell file it was made with, as if the cell were "
        "exactly as that file says: these welds differ in the stiffness alone (the next "
        "section welds them in the cell as it really is). With the fitted stiffness the "
        "compensated weld is off by what the identification error costs; with the nominal "
        "(Table 1) stiffness by what using Table 1 costs. The simulated robot has its gearboxes' "
        "laws (lost motion, a stiffness that grows with torque, a compensator), and so do the "
        "weld's statics; the fitted plan is compensated with the laws the fit chose and, for "
        f"the comparison, with the linear fit of the same recording ({LINEAR_STIFFNESS}, "
        "verify --compare). Errors in \u00b5m: across the seam "
        "(lateral and normal), along it, total.")
    images = [image(results.folder, f"{folder}/weld.png",
                    f"the plan {plan}/ made with the {label} stiffness, welded on the simulated "
                    f"robot (the truth), uncompensated and compensated with the {label} "
                    "stiffness" + (f" (compared: with {compared.removeprefix('../')})"
                                   if compared else "")
                    + ": the tool tip's error against the seam")
              for folder, (plan, label) in WELDS.items()
              for compared in [get(results.welds.get(folder), "compared_stiffness_file")]]
    warnings = [warning for folder in WELDS
                for warning in get(results.welds.get(folder), "stiffness_warnings", default=[])]
    return _section(title, *_warnings(warnings), text,
                    table(["plan and compensation with"] + WELD_HEADERS, _weld_cells(rows),
                          (0, 1)), *images)


def _cell_calibration(results: DemoResults) -> str:
    title = "The cell's calibration: where the positioner really is (fsw-plan calibrate-cell)"
    report = results.cell_calibration
    if report is None:
        return _section(title, _missing(CELL_CALIBRATION))
    residuals = get(report, "residuals", default={})
    seam = get(report, "seam", default={})
    files = ", ".join(get(m, "file", default="?") for m in get(report, "measurements",
                                                              default=[]))
    text = _paragraph(
        f"The cell file {get(report, 'cell_file')} is the positioner as its drawing has it; "
        f"the simulated cell of this demo ({get(results.demo, 'true_cell', default='-')}) has "
        "it off by millimetres and tenths of a degree. A laser tracker measured targets on the "
        f"table while each axis swept alone and at poses with both moved ({files}); the fit "
        "gave the positioner's base, its axes' directions and places, their zero offsets and "
        f"the table frame: {get(report, 'out')}. Residuals "
        f"{_number(get(residuals, 'rms_mm'), '.4f')} mm RMS, "
        f"{_number(get(residuals, 'scatter_ratio'), '.2f')} times the tracker's stated noise "
        f"({_number(get(residuals, 'stated_noise_mm'), '.3g')} mm per coordinate). On the seam "
        "the nominal cell is off the calibrated one by up to "
        f"{_number(get(seam, 'at_default_angles', 'input_cell_error_max_mm'), '.2f')} mm at "
        "the default positioner angles and "
        f"{_number(get(seam, 'over_search_range', 'input_cell_error_max_mm'), '.2f')} mm over "
        "the search range; the calibrated cell's own 2-sigma uncertainty there is "
        f"{_number(get(seam, 'over_search_range', 'calibrated_2sigma_max_mm'), '.3f')} mm.")
    rows = [[c.get("name", "?"), f"{_number(c.get('change'), '+.4f')} {c.get('unit', '')}",
             f"{_number(c.get('std'), '.4f')} {c.get('unit', '')}"]
            for c in get(report, "corrections", default=[])]
    points = [[p.get("name", "?"), ", ".join(f"{v:.1f}" for v in p.get("table_mm", [])),
               "fitted" if p.get("fitted") else "given", p.get("measurements", "-"),
               _number(p.get("residual_rms_mm"), ".4f")]
              for p in get(report, "points", default=[])]
    notes = [_paragraph(f"Note: {note}") for note in get(report, "notes", default=[])]
    return _section(title, text, *notes,
                    table(["correction to the nominal cell", "change", "std"], rows, (0,)),
                    table(["target", "on the table (mm)", "table coordinates", "measurements",
                           "residual RMS (mm)"], points, (0, 1, 2)),
                    image(results.folder, "cell-calibration.png",
                          "the measured points on their predicted sweeps, and the residuals"))


def _cell_welds(results: DemoResults) -> str:
    title = "The weld in the cell as it really is: nominal against calibrated cell"
    rows = weld_rows(results, CELL_WELDS)
    if not rows:
        return _section(title, _missing(f"{next(iter(CELL_WELDS))}/verify.json"))
    true_cell = get(results.demo, "true_cell", default="the true cell")
    text = _paragraph(
        f"fsw-plan verify --true-cell {true_cell}: both plans welded on the simulated robot in "
        "the simulated cell as it really is, both compensated with the fitted stiffness, so "
        "that they differ in the cell file their joints were computed with alone: the "
        "calibrated cell (plan/) and the nominal one, the drawing's (plan-nominal/). The "
        "compensation knows only the plan's cell; the error is against the seam where the true "
        "cell puts it. Errors in \u00b5m.")
    rows = [replace(row, label=f"{row.label} cell ({CELL_WELDS[row.folder][0]}/)")
            for row in rows]
    images = [image(results.folder, f"{folder}/weld.png",
                    f"the plan {plan}/, made with the {label} cell, welded in {true_cell} "
                    "uncompensated and compensated with the fitted stiffness")
              for folder, (plan, label) in CELL_WELDS.items()]
    return _section(title, text, table(["plan made with the"] + WELD_HEADERS, _weld_cells(rows),
                                       (0, 1)), *images)


def _monitoring(results: DemoResults) -> str:
    title = "A production weld, monitored: the calibration history (fsw-ident monitor)"
    history = results.history
    if history is None:
        return _section(title, _missing(f"{HISTORY}/index.json"))
    names = get(history, "joint_names", default=[])
    entries = get(history, "calibrations", default=[])
    rows = [[e.get("number", "-"), str(e.get("recorded", "-")), e.get("kind", "load test"),
             e.get("file", "-")]
            + [f"{k / 1e6:.4f}" if seen else f"({k / 1e6:.3f})"
               for k, seen in zip(e.get("k_theta", []), e.get("identified", []))]
            + [", ".join(e.get("drifted") or []) or "-"] for e in entries]
    changes = [[e.get("number", "-"), c.get("joint", "?"),
                _number(None if c.get("change") is None else 100 * c["change"], "+.2f"),
                _number(c.get("z"), ".2f"), c.get("status", "-")]
               for e in entries if e.get("kind") == "weld" for c in e.get("changes", [])]
    rates = ", ".join(get(results.demo, "weld_rates_hz", default=[])) or "the cell's rates"
    text = _paragraph(
        "fsw-plan record welded plan/ once on the simulated robot (truth.json), written as the "
        f"cell records it ({rates} Hz, in the plan's own cell); fsw-ident monitor compared the "
        "deflection the weld's measured process force causes with what the fitted stiffness "
        "predicts, and added the weld to the history that the fit began. k in MN*m/rad; in "
        "parentheses: not identified by that entry's data (a weld's force acts on the tool's "
        "axis, so it never turns joint_6: monitor says so, exit 3, and gives no verdict on it).")
    if joint_law_rows(results):
        compensated = [joint.name for joint in joint_results(results) if joint.truth_basis]
        text += "\n" + _paragraph(
            "Both commands are linear today: fsw-plan record welds the truth's k_theta alone (its "
            "high-load slopes: the recorded robot is a linear stand-in, without lost motion or a "
            "compensator), and fsw-ident monitor compares the weld with the fitted file's "
            "k_theta alone. So this step shows the monitoring of that stand-in, not of the "
            "gearboxes' laws"
            + (f"; {', '.join(compensated)}'s change is mostly the compensator the stand-in "
               "lacks (the fitted k_theta is the joint's whole stiffness at the reference angle, "
               "the stand-in's the gearbox's alone), not a change of the robot."
               if compensated else "."))
    plots = sorted(path.name for path in (results.folder / HISTORY).glob("history-*.png"))
    return _section(title, text,
                    table(["#", "recorded (UTC)", "kind", "file", *names, "drifted"], rows,
                          (1, 2, 3)),
                    table(["entry", "joint", "change %", "z", "status"], changes, (1, 4)),
                    *[image(results.folder, f"{HISTORY}/{name}",
                            "each k over the history's entries with its 95 % interval")
                      for name in plots[-1:]])


def _program(results: DemoResults) -> str:
    title = "The whole weld as a robot program (fsw-plan export)"
    program = results.program
    if program is None:
        return _section(title, _missing(f"{PROGRAM_FOLDER}/export.json"))
    clearance = get(program, "clearance", default={})
    chord = get(program, "chord_deviation_mm", default={})
    rows = [["targets, samples", f"{get(program, 'targets')}, {get(program, 'samples')}"],
            ["home to home", f"{_number(get(program, 'duration_s'), '.1f')} s"],
            ["clearance along the whole motion (swept)",
             f"{_number(clearance.get('min_mm'), '.1f')} mm ({clearance.get('pair', '-')}, "
             f"{clearance.get('phase', '-')}); required {clearance.get('required_mm', '-')} mm"],
            ["joint moves around an obstacle (OMPL)",
             ", ".join(get(program, "detours", default=[])) or "none"],
            ["largest chord deviation of the traverse",
             f"{_number(chord.get('max'), '.4f')} mm (tolerance {chord.get('tolerance', '-')} "
             "mm)"],
            ["compensated for", f"{get(program, 'forging_force_n')} N with "
             f"{get(program, 'compensation_stiffness_file')} (sha256 "
             f"{str(get(program, 'compensation_stiffness_sha256', default='-'))[:12]}...)"]]
    text = _paragraph(
        "From home to the approach pose above the first seam point, down, the plunge, dwell, "
        "traverse and exit of the force profile with the compensated commands, up and home; "
        "every move checked for collisions as swept, the joint moves timed within the joints' "
        "limits. The same motion is in every program folder (KRL, RAPID, ROS 2, CSV).")
    return _section(title, text, table(["", "value"], rows, (0, 1)),
                    image(results.folder, f"{PROGRAM_FOLDER}/motion.png",
                          "the whole motion: joints and clearance over time"))


def _plan(results: DemoResults, folder_name: str, summary: dict | None,
          plan_table: pd.DataFrame | None) -> str:
    title = ("The plan" if folder_name == OWN_PLAN
             else f"The plan of the seam {PLANS[folder_name]} ({folder_name}/)")
    if summary is None:
        return _section(title, _missing(f"{folder_name}/summary.json"))
    comparison = plan_comparison(plan_table, get(summary, "points"))
    step = get(summary, "largest_joint_step_deg", default={})
    outside = get(summary, "default_outside_margins", "points")
    rows = [["seam points", get(summary, "points")], ["planned", get(summary, "planned")],
            ["default poses cannot reach", get(summary, "default_unreachable")],
            ["solver, objective", f"{get(summary, 'solver')}, {get(summary, 'objective')}"],
            ["largest joint step between neighbours",
             f"{_number(step.get('value'), '.2f')} deg ({step.get('joint', '-')})"],
            ["planning time", f"{_number(get(summary, 'seconds'), '.1f')} s"]]
    if outside:
        rows.append(["default poses beyond the planner's joint margins (no smooth path "
                     "within them)", f"{outside} points"])
    if comparison is not None:
        c = comparison
        rows += [["predicted deviation across the seam where both reach, mean mm",
                  f"planned {_number(c.across_planned_mean, '.2f')}, default "
                  f"{_number(c.across_default_mean, '.2f')}"],
                 ["predicted deviation along the seam (travel) where both reach, mean mm",
                  f"planned {_number(c.along_planned_mean, '.2f')}, default "
                  f"{_number(c.along_default_mean, '.2f')}"],
                 [f"predicted tool deviation where both reach ({c.both} points), mm",
                  f"planned mean {c.deviation_planned_mean:.2f} (max "
                  f"{c.deviation_planned_max:.2f}), default mean "
                  f"{c.deviation_default_mean:.2f} (max {c.deviation_default_max:.2f})"],
                 ["mean V_f where both reach, N/mm",
                  f"planned {c.vf_planned:.0f}, default {c.vf_default:.0f} "
                  f"({100 * c.vf_gain:+.1f} %)"]]
    notes = ("Default poses: the cell's default positioner angles, as a programmer would set "
             "them without the planner, as one smooth path. Deviation: the tool tip's predicted "
             "displacement under the process forces (first order).")
    folder = results.folder
    which = "" if folder_name == OWN_PLAN else f" ({PLANS[folder_name]})"
    plots = {"deviation.png": "the predicted tool deviation along the seam, planned and default "
                              "poses",
             "joints.png": "the planned joint trajectory against the limits",
             "vf.png": "the stiffness index V_f along the seam, planned and default poses",
             "clearance.png": "the smallest distance between the cell's collision bodies along "
                              "the seam, planned and default poses"}
    prefix = "" if folder_name == OWN_PLAN else f"{folder_name}/"
    return _section(title, *_warnings(get(summary, "stiffness_warnings", default=[])),
                    table(["", "value"], rows, (0, 1)), _paragraph(notes),
                    *[image(folder, prefix + name, caption + which)
                      for name, caption in plots.items()
                      if name != "clearance.png" or (folder / prefix / name).is_file()])


def _steps(results: DemoResults) -> str:
    steps = get(results.demo, "steps", default=[])
    if not steps:
        return ""
    rows = [[i, f"{step.get('command', '')} > {step.get('output', '')}",
             step.get("exit_code", ""), _number(step.get("seconds"), ".1f")]
            for i, step in enumerate(steps, 1)]
    warnings = [warning for step in steps for warning in step.get("warnings", [])]
    return _section("The commands, as you would type them (in this folder)",
                    table(["step", "command", "exit code", "s"], rows, (1,)),
                    _paragraph("Exit code 3 of the Nano17 design is its verdict: the protocol "
                               "cannot identify some joints with that sensor; of the linear fit, "
                               "its refusal of residuals many times the noise; of monitor, that it "
                               "gives no verdict on a joint the weld never turns."),
                    *[_paragraph(f"Warning of a step: {warning}") for warning in warnings])


def _files(results: DemoResults) -> str:
    folder = results.folder
    names = sorted({path.relative_to(folder).as_posix() for path in folder.rglob("*")
                    if path.is_file()} | {"report.html"})
    own_plan = OWN_PLAN in results.plan_summaries
    rows = [[name, "this file" if name == "report.html" else _size(folder / name),
             describe(name, own_plan)] for name in names
            if not any(part.startswith(".") for part in name.split("/"))]
    return _section("The files of this folder", table(["file", "size", "what"], rows, (0, 2)))


def _size(path: Path) -> str:
    """A file's size as people read it: 812 B, 4.6 kB, 12.3 MB."""
    if not path.is_file():
        return "-"
    size = path.stat().st_size
    for unit, scale in (("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size} B"
