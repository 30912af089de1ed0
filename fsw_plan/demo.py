"""``fsw-demo``: the whole chain on the shipped cell, from the virtual rig to a welding plan.

One command runs, through the public commands: ``fsw-ident design`` on the identification
protocol (and the Nano17 counter-example), ``fsw-ident simulate`` of the protocol on the virtual
rig (the shipped robot with a true stiffness that is not the nominal one and catalogue-like
gearboxes: lost motion, a stiffness that grows with torque, a gravity compensator; the F/T
sensor over the simulated CAN bus), a second simulated recording with another seed held out for
validation, ``fsw-ident fit`` (each joint's law chosen by the data, ``--model auto``, into a
calibration history) and a linear fit of the same recording (refused, then written with
``--accept-residuals``), ``fsw-ident validate`` on the held-out log, the
cell's calibration (``fsw-plan simulate-calibration``: tracker sweeps of a simulated cell whose
positioner is off its drawing; ``fsw-plan calibrate-cell`` of the nominal cell file with them),
``fsw-plan`` of the shipped seam with the fitted stiffness in the calibrated cell and, for the
comparison, with the nominal (Table 1) stiffness in the nominal cell, ``fsw-plan verify`` of
both plans on the simulated robot's truth, each in its own cell (the weld's error with and
without compensation, each plan compensated with the stiffness it was made with; the fitted
plan also with the linear fit, ``--compare``) and both in
the simulated cell as it really is (compensated with the fitted stiffness: what the cell's
calibration buys), ``fsw-plan export`` of the fitted plan's whole weld as a KRL, RAPID, ROS 2
and CSV program, and one production weld of it recorded (``fsw-plan record``) and monitored
against the fitted stiffness (``fsw-ident monitor --history``, ``fsw-ident history``).
Everything goes
into one new folder with a self-contained ``report.html``; progress on stderr, a short summary on
stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import sys
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fsw_ident import __version__
from fsw_ident.cli import main as ident_main
from fsw_ident.cli import help_text, non_negative_int, run_command
from fsw_ident.errors import UserError
from fsw_ident.files import (DEFAULT_CELL, DEFAULT_SEAM, build_folder_atomic, check_new_folder,
                             data_path, json_text, path_seen_from, protocol_path, run_time)
from fsw_plan import cli as plan_cli
from fsw_plan.output.demo_results import (AGREEMENT_STD, CELL_CALIBRATION, CELL_WELDS, HISTORY,
                                          JOINT_MODEL_PLOT, LINEAR_STIFFNESS, LINEAR_VALIDATION,
                                          PLANS, PROGRAMS, WELDS, DemoResults, chosen_model,
                                          design_verdict, get, joint_law_rows, joint_results,
                                          plan_comparison, read_results, residual_ratio,
                                          validation_rows, weld_rows)
from fsw_plan.output.report import write_report
from fsw_plan.search.solvers import GaSettings

PROGRAM = "fsw-demo"
DEFAULT_OUT = Path("demo")
#: The simulated robot's truth: truth.json's stiffness as the high-load slopes, with
#: catalogue-like gearboxes (its copy in the demo folder is truth.json).
TRUTH = data_path("samples", "truth-gearbox.json")
NOMINAL = data_path("robots", "zk3000_500.stiffness.json")
NOMINAL_NAME = NOMINAL.name          # its copy in the demo folder
SEAM = DEFAULT_SEAM
QUICK_SEAM = "seam-quick.csv"
NANO17 = data_path("sensors", "nano17_si-25-0.25.cal")
TARGET_FRAME = "tracker_target"
#: The simulated cell as it really is (its positioner off the drawing), and the cell files'
#: names in the demo folder: the nominal one (the shipped drawing's), the true and the calibrated.
TRUE_CELL = data_path("samples", "cell_calibration.truth.toml")
CELLS = {"plan": "cell-calibrated.toml", "plan-nominal": "cell.toml"}
#: The rates of the demo's weld recording (Hz; the cell's are 500 and 1000): a fifth of the data,
#: still ten samples per period of the spindle's 10 Hz.
WELD_RATES = ("joint_states=100", "wrench=100", "joint_deflection=100")
#: The recorded weld starts this long after the load test (s): the history's time axis.
WELD_AFTER_S = 86400.0


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs: protocol files (shipped names), the GA's size and which seam points
    are planned (every ``seam_every``-th of the shipped seam)."""

    protocol: str
    held_out_protocol: str
    generations: int
    population: int
    seam_every: int = 1


#: The full demo: the shipped static identification protocol (8 poses, about 13 min of simulated
#: recording), the short recalibration protocol held out, the paper's GA size.
FULL = DemoSettings("static-full.toml", "recalibration-short.toml", GaSettings.generations,
                    GaSettings.population)
#: ``--quick``: the short joint-law protocol for the fit (5 poses, about 5 min of recording: the
#: recalibration protocol's 3 poses and positive loads cannot tell the gearboxes' laws apart),
#: the sample protocol held out, a small GA, every third seam point.
QUICK = DemoSettings("gearbox-short.toml", "sample.toml", 20, 20, 3)


class StepFailed(UserError):
    """A step's command did not end as expected; its own message is already on stderr."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


@dataclass(frozen=True)
class Step:
    """One command of the demo: ``program`` is a CLI's ``main``, its stdout goes to ``output``."""

    title: str
    tool: str
    program: Callable[[list[str]], int]
    argv: list[str]
    output: str
    expected: tuple[int, ...] = (0,)
    quiet: bool = False          # its stderr (an expected refusal) is not shown
    beside: bool = False         # runs at the same time as its neighbours marked so

    @property
    def command(self) -> str:
        """The step as a user would type it."""
        return " ".join([self.tool, *self.argv])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description=help_text(__doc__.split("\n\n")[0]),
        epilog="exit codes: 0 done, 2 bad input (e.g. --out is not empty; nothing written); "
               "a failing step's exit code otherwise (its message above; nothing written)")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="new folder for everything (default: ./demo); never written over")
    parser.add_argument("--seed", type=non_negative_int, default=0,
                        help="seed of the recording and the GA; the held-out recording uses "
                             "seed + 1 (default: 0)")
    parser.add_argument("--quick", action="store_true",
                        help="short protocol, small GA, every third seam point: the same "
                             "conclusions in a fraction of the time (the README's Set up gives "
                             "both times)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    return run_command(PROGRAM, lambda: demo_command(args))


def demo_command(args: argparse.Namespace) -> int:
    """Run the demo into ``args.out``; the summary on stdout."""
    out = args.out.absolute()
    check_new_folder(out)                    # before anything runs
    settings = QUICK if args.quick else FULL
    steps = demo_steps(settings, args.seed, run_time() + WELD_AFTER_S)
    print(f"{PROGRAM}: {len(steps)} steps into {args.out}/"
          + (" (quick settings)" if args.quick else ""), file=sys.stderr, flush=True)
    start = time.monotonic()
    build_folder_atomic(out, lambda folder: run_demo(folder, steps, settings, args, start))
    results = read_results(out)
    print(format_summary(results, args.out))
    return 0


def _protocol_name(file: str) -> str:
    with open(protocol_path(file), "rb") as stream:
        return tomllib.load(stream)["name"]


def demo_inputs(settings: DemoSettings) -> dict[Path, str]:
    """The shipped files the demo's commands read, and their names in the demo folder: the
    commands then name them relative to it, and the folder can be moved and run again."""
    return {TRUTH: "truth.json", NOMINAL: NOMINAL_NAME,
            protocol_path(settings.protocol): settings.protocol,
            protocol_path(settings.held_out_protocol): settings.held_out_protocol,
            NANO17: NANO17.name}


#: The cell files the demo copies into its folder (their paths made relative to it): the nominal
#: cell and the simulated true one, and their names there.
CELL_INPUTS = {DEFAULT_CELL: CELLS["plan-nominal"], TRUE_CELL: "true-cell.toml"}


def demo_steps(settings: DemoSettings, seed: int, weld_start: float) -> list[Step]:
    """The commands of the demo, with paths relative to the demo folder (its inputs are copied
    into it: :func:`demo_inputs`, :data:`CELL_INPUTS`); the recorded weld starts at
    ``weld_start`` (s since the epoch)."""
    protocol, held_out = settings.protocol, settings.held_out_protocol
    name = _protocol_name(settings.protocol)
    held_out_name = _protocol_name(settings.held_out_protocol)
    ident, plan = ("fsw-ident", ident_main), ("fsw-plan", plan_cli.main)
    seam = ["--seam", QUICK_SEAM] if settings.seam_every > 1 else []
    linear_fit = ["fit", f"ident/{name}.mcap", "--target-frame", TARGET_FRAME, "--model",
                  "diagonal", "-o", LINEAR_STIFFNESS]
    return [
        Step(f"design: predicted uncertainty of {name} (its sensor, encoders and tracker)",
             *ident, ["design", "--protocol", protocol, "--json"], "design.json"),
        Step("design: the same protocol with a Nano17 sensor and the tracker alone",
             *ident, ["design", "--protocol", protocol, "--sensor", NANO17.name, "--setup",
                      "tracker", "--json"], "design-nano17.json", expected=(0, 3), quiet=True),
        Step(f"simulate: {name} on the virtual rig (the true robot truth.json, its gearboxes' "
             f"laws included, seed {seed})",
             *ident, ["simulate", "--protocol", protocol, "--truth", "truth.json", "--out",
                      "ident", "--seed", str(seed)], "simulate.txt"),
        Step(f"simulate: held-out recording {held_out_name} (seed {seed + 1})",
             *ident, ["simulate", "--protocol", held_out, "--truth", "truth.json", "--out",
                      "held-out", "--seed", str(seed + 1)], "simulate-held-out.txt"),
        Step(f"fit: joint stiffness and each joint's law (chosen by the data: the default "
             f"--model auto) from ident/{name}.mcap, the first entry of the cell's calibration "
             "history",
             *ident, ["fit", f"ident/{name}.mcap", "--target-frame", TARGET_FRAME, "-o",
                      "stiffness.json", "--plot", JOINT_MODEL_PLOT, "--history", HISTORY],
             "fit.txt"),
        Step("fit: a linear fit of the same recording (every joint a linear spring): refused",
             *ident, linear_fit, "fit-linear-refused.txt", expected=(3,), quiet=True),
        Step("fit: the linear fit written all the same (--accept-residuals), to compensate a "
             "weld with", *ident, [*linear_fit, "--accept-residuals"], "fit-linear.txt"),
        Step("validate: stiffness.json against the held-out log",
             *ident, ["validate", "stiffness.json", f"held-out/{held_out_name}.mcap", "--json",
                      "--plot", "stiffness.validation.png"],
             "validation.json"),
        Step("validate: the linear fit against the same held-out log", *ident,
             ["validate", LINEAR_STIFFNESS, f"held-out/{held_out_name}.mcap", "--json"],
             LINEAR_VALIDATION),
        Step(f"simulate-calibration: tracker sweeps of the positioner in true-cell.toml (seed "
             f"{seed})", *plan, ["simulate-calibration", CELL_INPUTS[TRUE_CELL], "--out",
                                 "cell-points.csv", "--seed", str(seed)],
             "simulate-calibration.txt"),
        Step(f"calibrate-cell: {CELLS['plan-nominal']} fitted to the tracker's points",
             *plan, ["calibrate-cell", CELLS["plan-nominal"], "cell-points.csv", "--out",
                     CELLS["plan"], "--report", CELL_CALIBRATION, "--plot",
                     "cell-calibration.png"], "calibrate-cell.txt"),
    ] + [Step(f"plan: the shipped seam {label} ({CELLS[folder]}; GA {settings.population} x "
              f"{settings.generations})",
              *plan, ["--cell", CELLS[folder],
                      "--stiffness", "stiffness.json" if folder == "plan" else NOMINAL_NAME,
                      *seam, "--out", folder, "--seed", str(seed),
                      "--generations", str(settings.generations),
                      "--population", str(settings.population), "--no-blind-comparison"],
              f"{folder}.txt", beside=True)
         for folder, label in PLANS.items()
         ] + [Step(f"verify: {plan_folder}/ welded on the simulated robot (truth.json) in its "
                   f"own cell, compensated with the {label} stiffness"
                   + (" and, compared, with the linear fit" if plan_folder == "plan" else ""),
                   *plan, ["verify", plan_folder, "--stiffness", "truth.json", "--compensate",
                           "stiffness.json" if plan_folder == "plan" else NOMINAL_NAME,
                           *(["--compare", LINEAR_STIFFNESS] if plan_folder == "plan" else []),
                           "--out", folder], f"{folder}.txt")
              for folder, (plan_folder, label) in WELDS.items()
              ] + [Step(f"verify: {plan_folder}/ (the {label} cell's) welded in the simulated "
                        "cell as it really is (true-cell.toml), compensated with the fitted "
                        "stiffness", *plan,
                        ["verify", plan_folder, "--stiffness", "truth.json", "--compensate",
                         "stiffness.json", "--true-cell", CELL_INPUTS[TRUE_CELL], "--out",
                         folder], f"{folder}.txt")
                   for folder, (plan_folder, label) in CELL_WELDS.items()
                   ] + [Step("export: plan/ as KRL, RAPID, ROS 2 and CSV programs, the whole weld "
                             "home to home (compensated with the fitted stiffness)",
                             *plan, ["export", "plan", "--format", ",".join(PROGRAMS.values()),
                                     "--compensate", "stiffness.json", "--out", "."],
                             "export.txt"),
                        Step("record: plan/ welded once on the simulated robot (truth.json), "
                             "recorded as the cell records it (at 100 Hz)",
                             *plan, ["record", "plan", "--stiffness", "truth.json", "--out",
                                     "welds", "--rate", *WELD_RATES, "--start",
                                     _iso_time(weld_start), "--seed", str(seed)], "record.txt"),
                        Step("monitor: the weld against the fitted stiffness, into the history",
                             *ident, ["monitor", "welds/weld-001.mcap", "--stiffness",
                                      "stiffness.json", "--history", HISTORY], "monitor.txt",
                             expected=(0, 3), quiet=True),
                        Step("history: the load test and the weld on one time axis",
                             *ident, ["history", HISTORY], "history.txt")]


def _iso_time(seconds: float) -> str:
    """A time (s since the epoch) as ISO 8601 in UTC, to the second."""
    return time.strftime("%Y-%m-%dT%H:%M:%S+00:00", time.gmtime(seconds))


def run_demo(folder: Path, steps: list[Step], settings: DemoSettings, args: argparse.Namespace,
             start: float) -> None:
    """Run the steps in ``folder`` (as the working folder, so that the paths the files record
    stay valid when it is renamed or moved), then write ``demo.json`` and ``report.html``."""
    with contextlib.chdir(folder):
        _run_steps(steps, settings, args, start)


def _run_steps(steps: list[Step], settings: DemoSettings, args: argparse.Namespace,
               start: float) -> None:
    from fsw_plan.cell.calibrated_cell_file import relocated_cell_text
    for source, name in demo_inputs(settings).items():
        shutil.copyfile(source, name)
    for source, name in CELL_INPUTS.items():
        Path(name).write_text(relocated_cell_text(source, Path(name).absolute()),
                              encoding="utf-8")
    if settings.seam_every > 1:
        lines = SEAM.read_text().splitlines()
        Path(QUICK_SEAM).write_text("\n".join(lines[:1] + lines[1::settings.seam_every]) + "\n")
    records = []
    for group in step_groups(steps):
        for number in group:
            print(f"[{number + 1}/{len(steps)}] {steps[number].title}"
                  + (" (at the same time as the steps beside it)" if len(group) > 1 else ""),
                  file=sys.stderr, flush=True)
        records += (run_steps_beside([steps[number] for number in group]) if len(group) > 1
                    else [run_step(steps[group[0]])])
    demo = {"tool": f"fsw-toolkit {__version__}", "seed": args.seed, "quick": args.quick,
            "protocol": settings.protocol, "held_out_protocol": settings.held_out_protocol,
            "held_out_seed": args.seed + 1, "truth_file": "truth.json",
            "truth_source": path_seen_from(Path.cwd(), TRUTH),
            "linear_stiffness_file": LINEAR_STIFFNESS,
            "target_frame": TARGET_FRAME, "true_cell": CELL_INPUTS[TRUE_CELL],
            "true_cell_source": path_seen_from(Path.cwd(), TRUE_CELL),
            "cells": CELLS, "weld_rates_hz": list(WELD_RATES),
            "ga": {"population": settings.population, "generations": settings.generations},
            "seam": path_seen_from(Path.cwd(), SEAM), "seam_every": settings.seam_every,
            "steps": records, "seconds": time.monotonic() - start,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    Path("demo.json").write_text(json_text(demo, indent=2) + "\n")
    print("[report] report.html", file=sys.stderr, flush=True)
    write_report(Path("."))


def step_groups(steps: list[Step]) -> list[list[int]]:
    """Indices of the steps in the order they run: each neighbouring run of steps marked
    ``beside`` (independent of each other) as one group, every other step alone."""
    groups: list[list[int]] = []
    for number, step in enumerate(steps):
        if step.beside and groups and steps[groups[-1][-1]].beside:
            groups[-1].append(number)
        else:
            groups.append([number])
    return groups


def run_steps_beside(steps: list[Step]) -> list[dict]:
    """Run independent steps at the same time, one process each (the machine's cores: the
    planner computes on one core at a time outside its collision checks); their progress is
    not shown, a failing step's messages are; their collision checks share the cores
    (:func:`fsw_plan.cell.collision.share_cores`). The results do not depend on it: each step is
    seeded and reads only files written before."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(len(steps), mp_context=multiprocessing.get_context("spawn"),
                             initializer=_share_cores, initargs=(len(steps),)) as pool:
        outcomes = list(pool.map(_run_quietly, steps))
    for record, messages, failure in outcomes:
        if failure is not None:
            sys.stderr.write(messages)
            raise StepFailed(*failure)
    for record, _, _ in outcomes:       # their warnings, which their hidden stderr held
        for warning in record["warnings"]:
            print(warning, file=sys.stderr, flush=True)
    return [record for record, _, _ in outcomes]


def _share_cores(processes: int) -> None:
    """A step process's share of the cores for its collision checks (the steps beside each
    other are plans)."""
    from fsw_plan.cell.collision import share_cores
    share_cores(processes)


def _run_quietly(step: Step):
    """:func:`run_step` with its stderr kept: the record, the messages and, if it failed, the
    failure's message and exit code (else None)."""
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        try:
            return run_step(step), "", None
        except StepFailed as failure:
            return None, stderr.getvalue(), (str(failure), failure.exit_code)


def run_step(step: Step) -> dict:
    """Run one step, its stdout into ``step.output`` (a ``.txt`` summary with the warnings the
    step gave on stderr after it, and the refusal it ended with when its non-zero exit code is
    expected); the record holds the warnings (none of a ``quiet`` step) and that refusal
    (``None`` when it gave none). StepFailed on an unexpected exit code."""
    stdout, kept = io.StringIO(), io.StringIO()
    stderr = kept if step.quiet else _Both(sys.stderr, kept)
    began = time.monotonic()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = step.program(list(step.argv))
    lines = kept.getvalue().splitlines()
    warnings = [] if step.quiet else [line for line in lines if ": warning: " in line]
    refusal = next((line for line in reversed(lines) if ": error: " in line), None) \
        if code != 0 else None
    text = stdout.getvalue()
    if step.output.endswith(".txt"):        # a printed summary, not a JSON document
        text += "".join(f"{line}\n" for line in warnings + ([refusal] if refusal else []))
    Path(step.output).write_text(text)
    if code not in step.expected:
        expected = "" if step.expected == (0,) else \
            f", expected {' or '.join(map(str, step.expected))}"
        raise StepFailed(f"step failed (exit {code}{expected}): {step.command}; nothing "
                         "written", code or 1)
    return {"title": step.title, "command": step.command, "exit_code": code,
            "output": step.output, "seconds": round(time.monotonic() - began, 2),
            "warnings": warnings, "refusal": refusal}


class _Both(io.TextIOBase):
    """A step's stderr: what it writes goes to the demo's stderr as it comes (a terminal
    stays one, for progress in place) and is kept, for its warnings."""

    def __init__(self, shown, kept: io.StringIO):
        self.shown, self.kept = shown, kept

    def write(self, text: str) -> int:
        self.kept.write(text)
        return self.shown.write(text)

    def flush(self) -> None:
        self.shown.flush()

    def isatty(self) -> bool:
        return self.shown.isatty()


def format_summary(results: DemoResults, out: Path) -> str:
    """The short summary printed at the end: identification, design, validation, plan, files."""
    seconds = get(results.demo, "seconds")
    lines = [f"{PROGRAM}: the chain from the virtual rig to a welding plan"
             + (f" in {seconds:.0f} s" if seconds is not None else ""), ""]
    lines += _identification_lines(results) + [""] + _joint_law_lines(results)
    lines += _design_lines(results)
    lines += _validation_lines(results) + [""] + _calibration_lines(results)
    lines += _plan_lines(results) + [""] + _monitoring_lines(results) + [""]
    lines += [f"report: {out / 'report.html'} (self-contained, opens offline)",
              f"files:  {out}/ (the fitted stiffness {out / 'stiffness.json'}, "
              f"the plan {out / 'plan'}/, its weld {out / 'weld'}/)"]
    return "\n".join(lines)


def _identification_lines(results: DemoResults) -> list[str]:
    lines = ["identified stiffness (N*m/rad) against the truth of the simulated robot:",
             f"  {'joint':<9} {'identified':>11} {'+- std':>9} {'true':>11} {'error/std':>9}"]
    for joint in joint_results(results):
        if not joint.identified or joint.k is None:
            lines.append(f"  {joint.name:<9} not identified: {joint.reason}")
            continue
        verdict = {None: "", True: f"within {AGREEMENT_STD:g} std",
                   False: f"NOT within {AGREEMENT_STD:g} std"}[joint.agrees]
        lines.append(f"  {joint.name:<9} {joint.k:11.4e} {_g(joint.std, '9.2e')} "
                     f"{_g(joint.truth, '11.4e')} {_g(joint.z, '9.2f')}  {verdict}"
                     + (" (*)" if joint.truth_basis else ""))
    lines += [f"  (*) {joint.name}'s k is its whole stiffness at its compensator's reference "
              f"angle; true: {joint.truth_basis}" for joint in joint_results(results)
              if joint.truth_basis]
    return lines


def _joint_law_lines(results: DemoResults) -> list[str]:
    """Each joint's law as the fit chose it against the truth's, how well the choice predicts
    held-out plateaus, and the linear fit's residuals; then the fitted plan's weld compensated
    with each (the total error's max and RMS, mm)."""
    rows = joint_law_rows(results)
    if not rows:
        return []
    chosen = chosen_model(results.stiffness)
    lines = ["joint laws chosen by the fit (--model auto)"
             + (f", held-out RMS / noise {chosen['by_pose']:.2f} over the poses and "
                f"{chosen['by_load_step']:.2f} over the load steps:" if chosen else ":")]
    lines += [f"  {row.joint:<9} {row.law:<34}"
              + ("" if row.true_law is None else f" truth: {row.true_law}") for row in rows]
    ratio = residual_ratio(results.linear_stiffness)
    if ratio is not None:
        lines.append(f"linear fit of the same recording ({LINEAR_STIFFNESS}): residuals "
                     f"{ratio:.3g} times the plateaus' scatter, refused; written with "
                     "--accept-residuals")
    welds = get(results.welds.get("weld"), "welds", default={})
    compensated = [(label, get(welds, weld, "error_mm", "total"))
                   for weld, label in (("plan compensated", "the chosen joint laws"),
                                       ("plan compared", "the linear fit"))]
    if any(errors for _, errors in compensated):
        lines += ["plan/ welded on the true robot (its gearboxes' laws), compensated with "
                  "(total error of the tool tip, mm, max / RMS):"]
        lines += [f"  {label:<22} {_g(get(errors, 'max'), '8.4f')} / "
                  f"{_g(get(errors, 'rms'), '7.4f')}" for label, errors in compensated]
    return lines + [""]


def _g(value: float | None, spec: str) -> str:
    width = int(spec.split(".")[0])
    return "-".rjust(width) if value is None else format(value, spec)


def _design_lines(results: DemoResults) -> list[str]:
    lines = []
    for label, design in (("design", results.design), ("counter-example", results.nano17)):
        verdict = design_verdict(design)
        if verdict is not None:
            lines.append(f"{label + ':':<16} {verdict}")
    return lines


def _validation_lines(results: DemoResults) -> list[str]:
    rows = validation_rows(results.validation, results.linear_validation)
    lines = ["validation on the held-out log (RMS error of the predicted deflections):"]
    shown = {"linear fit": "linear fit", "nominal": "nominal stiffness"}
    for setup in dict.fromkeys(row.setup for row in rows):
        fitted, *others = [row for row in rows if row.setup == setup]
        line = (f"  {setup:<17} fitted {fitted.errors.rms:.3g} {fitted.unit} (noise "
                f"{fitted.errors.noise_rms:.3g} {fitted.unit})")
        lines.append(line + "".join(f", {shown[row.model]} {row.errors.rms:.3g} {row.unit}"
                                    for row in others))
    return lines if rows else []


def _plan_lines(results: DemoResults) -> list[str]:
    lines = []
    for folder, label in PLANS.items():
        summary = results.plan_summaries.get(folder)
        c = plan_comparison(results.plan_tables.get(folder), get(summary, "points"))
        if c is None:
            lines.append(f"{folder}: no seam point reached by both the planned and the default "
                         "poses")
            continue
        lines += [f"{folder}/, {label}: {c.planned_points} of {c.points} points; predicted tool "
                  f"deviation against the default poses on the {c.both} points both reach:",
                  f"  across the seam  planned mean {_g(c.across_planned_mean, '4.2f')} mm, "
                  f"default mean {_g(c.across_default_mean, '4.2f')} mm",
                  f"  along the seam   planned mean {_g(c.along_planned_mean, '4.2f')} mm, "
                  f"default mean {_g(c.along_default_mean, '4.2f')} mm",
                  f"  total            planned mean {c.deviation_planned_mean:.2f} mm (max "
                  f"{c.deviation_planned_max:.2f}), default mean "
                  f"{c.deviation_default_mean:.2f} mm (max {c.deviation_default_max:.2f})"]
    rows = weld_rows(results)
    if rows:
        lines += ["", "the welds on the simulated robot (fsw-plan verify with the truth), each in "
                  "its own cell: error of the tool tip against the seam, mm (max / RMS):"]
        lines += _weld_table(rows, "plan and compensation with", " stiffness")
    rows = weld_rows(results, CELL_WELDS)
    if rows:
        lines += ["", "the same plans welded in the cell as it really is (verify --true-cell "
                  f"{get(results.demo, 'true_cell', default='-')}), compensated with the fitted "
                  "stiffness, mm (max / RMS):"]
        lines += _weld_table(rows, "plan made with the", " cell")
    return lines


def _weld_table(rows, heading: str, suffix: str) -> list[str]:
    """The welds of ``rows`` (:func:`weld_rows`), uncompensated and compensated, one line each:
    max / RMS across, along and in total (mm); ``suffix`` after each row's label."""
    lines = [f"  {heading:<30} {'weld':<13} {'across the seam':>17} {'along the seam':>17} "
             f"{'total':>17}"]
    for row in rows:
        for weld, shown in (("plan", "uncompensated"), ("plan compensated", "compensated")):
            errors = row.errors.get(weld, {})
            lines.append(f"  {row.label + suffix:<30} {shown:<13} "
                         + " ".join(f"{_g(get(errors, part, 'max'), '8.4f')} /"
                                    f"{_g(get(errors, part, 'rms'), '7.4f')}"
                                    for part in ("across_seam", "travel", "total")))
    return lines


def _calibration_lines(results: DemoResults) -> list[str]:
    """The cell's calibration in two lines: its residuals, and how far the nominal cell was."""
    report = results.cell_calibration
    if report is None:
        return []
    residuals, seam = get(report, "residuals", default={}), get(report, "seam", default={})
    return [f"cell calibration ({get(report, 'out')}): residuals "
            f"{_g(get(residuals, 'rms_mm'), '0.4f')} mm RMS, "
            f"{_g(get(residuals, 'scatter_ratio'), '0.2f')} x the tracker's noise; the nominal "
            f"cell {get(report, 'cell_file')} put the seam up to "
            f"{_g(get(seam, 'over_search_range', 'input_cell_error_max_mm'), '0.2f')} mm off "
            "(over the positioner's search range)"]


def _monitoring_lines(results: DemoResults) -> list[str]:
    """The monitored weld's entry in the history: each joint's change and its status."""
    welds = [e for e in get(results.history, "calibrations", default=[])
             if e.get("kind") == "weld"]
    if not welds:
        return []
    changes = ", ".join(
        f"{c.get('joint')} {_g(None if c.get('change') is None else 100 * c['change'], '+0.2f')}"
        f" % ({c.get('status')})" for c in welds[-1].get("changes", []))
    return [f"monitored weld ({welds[-1].get('file')} in {HISTORY}/, against the fitted "
            f"stiffness): {changes}"]
