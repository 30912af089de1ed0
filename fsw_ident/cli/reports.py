"""Tables for people: what ``fsw-ident fit`` found, what ``fsw-ident inspect`` sees, and the
results of ``validate``, ``fit --cv``, ``design`` and ``history``."""

from __future__ import annotations

import numpy as np

from fsw_ident.fit.experiment_design import Design
from fsw_ident.fit.joint_law_design import JointLawVerdict
from fsw_ident.fit.validation import DISPLAY, CrossValidation, ErrorSummary
from fsw_ident.lifecycle.calibration import Calibration
from fsw_ident.lifecycle.history import History, recorded_utc
from fsw_ident.lifecycle.weld_calibration import WeldCalibration
from fsw_ident.logs.effort_check import effort_summary
from fsw_ident.logs.inventory import Inventory
from fsw_ident.logs.plateaus import Segmentation
from fsw_ident.logs.recording import Recording
from fsw_ident.model.joint_laws import joint_models_document

_UNITS = {"rad": (1e6, "urad"), "m": (1e6, "um")}


def fit_table(calibration: Calibration, nominal: dict[str, float] | None = None) -> str:
    """The fit's result as a table: joint, k, statistical std, relative %, Type B std, the 95 %
    interval of both combined, nominal; then the Type B terms."""
    r, o = calibration.result, calibration.observations
    type_b = calibration.budget.total(r)
    combined_interval = calibration.combined()[1]
    setups = ", ".join(name if name != "tracker" else f"tracker at {o.target_frame}"
                       for name in r.equations)
    lines = [f"{len(calibration.recording.sources)} log file(s): {len(o.poses)} poses, "
             f"{len(o.segmentation.plateau_pose)} plateaus ({o.loaded} loaded), "
             f"{o.samples_used} samples used, {o.samples_rejected} rejected as outliers",
             f"model {r.model}, set-ups: {setups}, wrench in {o.wrench_frame}",
             "",
             f"{'joint':<10} {'k N*m/rad':>12} {'+- std':>10} {'rel %':>7} {'+- type B':>10} "
             f"{'95 % interval':>27} {'nominal':>11}  note"]
    diagonal_k = r.k_theta if r.model == "diagonal" else np.diag(r.k_theta)
    diagonal_std = r.k_std if r.model == "diagonal" else np.diag(r.k_std)
    for i, name in enumerate(r.joint_names):
        interval = _interval(*combined_interval[i])
        reference = (nominal or {}).get(name)
        note = "from prior" if r.from_prior[i] else ("NOT IDENTIFIED" if name in r.reasons
                                                      else "")
        if name in r.at_bound:
            note = (note + " at bound").strip()
        relative = 100 * r.relative_std[i]
        relative = f"{relative:7.2f}" if relative < 1000 else f"{'>1000':>7}"
        lines.append(f"{name:<10} {diagonal_k[i]:12.4e} {diagonal_std[i]:10.2e} "
                     f"{relative} {type_b[i]:10.2e} {interval:>27} "
                     f"{'-' if reference is None else f'{reference:.4e}':>11}  {note}")
    for name, reason in r.reasons.items():
        lines.append(f"  {name}: {reason}")
    residuals = []
    for key, value in r.residual_rms.items():
        setup, unit = key.rsplit("_", 1)
        scale, label = _UNITS[unit]
        residuals.append(f"{setup} {scale * value:.3g} {label}")
    lines += ["", "+- std: statistical (the data's scatter); +- type B: the equipment's "
              "systematic errors; the interval combines both",
              "type B terms (largest relative std over the joints): " + ", ".join(
                  f"{name.replace('_', ' ')} "
                  + ("not assessed" if calibration.budget.inputs[name] is None
                     else _largest_share(std, diagonal_k))
                  for name, std in calibration.budget.k_std.items()),
              f"residual RMS: {', '.join(residuals)}; degrees of freedom "
                  f"{r.degrees_of_freedom}; condition number {r.condition_number:.3g}",
              effort_summary(calibration.effort_check)]
    lines += [f"warning: {warning}" for warning in r.warnings()]
    return "\n".join(lines)


def joint_model_table(calibration: Calibration) -> str:
    """The joint laws beyond the linear spring, each parameter with its statistical std, and
    with ``--model auto`` the candidates' held-out RMS over the noise; empty when every joint is
    a linear spring and nothing was chosen."""
    lines = []
    names = calibration.result.joint_names
    if calibration.choice is not None:
        lines += ["joint models tried (held-out RMS / noise, cross-validated over the poses "
                  "and over the load steps; the better scores):",
                  f"  {'model':<60} {'poses':>8} {'steps':>8}"]
        lines += [f"  {row['model']:<60} {row['by_pose']:8.3g} {row['by_load_step']:8.3g}"
                  + ("  chosen" if row["chosen"] else "")
                  for row in calibration.choice.table(names)]
    fit = calibration.joint_models
    if fit is not None:
        document = joint_models_document(fit.models, names, fit.uncertainty)["joints"]
        lines += ["joint models (k above is each joint's high-load slope; +- statistical std):"]
        for name, entry in document.items():
            std = entry.get("std", {})
            values = [f"{key} {_value_and_std(entry[key], std.get(key))}"
                      for key in entry if key not in ("law", "compensator", "std", "interval95")]
            compensator = entry.get("compensator")
            if compensator is not None:
                values += [f"compensator {compensator['form']}"] + [
                    f"{key} {_value_and_std(value, std.get(key))}"
                    for key, value in compensator.items() if key != "form"]
            lines.append(f"  {name}: {entry['law']}" + (", " if values else "")
                         + ", ".join(values))
    return "\n".join(lines)


def _value_and_std(value, std) -> str:
    """A parameter (a number or a list) with its std, if any."""
    if isinstance(value, list):
        stds = std if isinstance(std, list) else [None] * len(value)
        return "[" + ", ".join(_value_and_std(v, s) for v, s in zip(value, stds)) + "]"
    return f"{value:.4g}" + ("" if std is None else f" +- {std:.2g}")


def _largest_share(std: np.ndarray, k: np.ndarray) -> str:
    """The largest relative standard deviation of a Type B term over the joints, as text."""
    relative = std / k
    relative = relative[np.isfinite(relative)]
    return f"{100 * relative.max():.2g} %" if relative.size else "-"


_TOPIC_HEADER = f"{'topic':<24} {'type':<34} {'messages':>9} {'rate Hz':>9} {'duration s':>11}"


def _topic_row(topic: str, kind: str, messages: int, samples: int, span_s: float) -> str:
    """A topic's row under :data:`_TOPIC_HEADER`: its rate from ``samples`` over ``span_s``,
    the time from the first to the last."""
    if samples > 1:
        rate = f"{(samples - 1) / span_s:9.1f}" if span_s > 0 else f"{'-':>9}"
        span = f"{span_s:11.1f}"
    else:
        rate, span = f"{'-':>9}", f"{'-':>11}"
    return f"{topic:<24} {kind:<34} {messages:9d} {rate} {span}"


def inventory_table(paths: list, inventory: Inventory) -> str:
    """Every topic of recordings that are not a load test, as ``ros2 bag info`` lists them."""
    lines = [", ".join(str(path) for path in paths), "", _TOPIC_HEADER + "  first log time s"]
    for entry in inventory.topics:
        span = (1e-9 * (entry.last_log_ns - entry.first_log_ns)
                if entry.first_log_ns is not None else 0.0)
        first = "" if entry.first_log_ns is None else f"{1e-9 * entry.first_log_ns:.3f}"
        lines.append(_topic_row(entry.topic, entry.message_type or "(no schema)", entry.count,
                                entry.count, span) + f"  {first}")
    if not inventory.topics:
        lines.append("(none: the files hold no topics, so no messages)")
    return "\n".join(lines)


def recording_table(recording: Recording, segmentation: Segmentation) -> str:
    """Topics, rates, frames, then the poses and plateaus found: a first look at a log."""
    start = recording.wrench.first
    series = {summary.topic: summary for summary in (
        recording.wrench, recording.joint_states, recording.joint_deflection, recording.tracker)
        if summary is not None}
    lines = [", ".join(f"{s.path} ({s.size / 1e6:.1f} MB)" for s in recording.sources), "",
             _TOPIC_HEADER + "  frame"]
    for topic, (kind, count) in sorted(recording.topics.items()):
        summary = series.get(topic)
        frame = summary.frame_id if summary is not None else ""
        samples, span = ((summary.count, summary.last - summary.first) if summary is not None
                         else (0, 0.0))
        lines.append(_topic_row(topic, kind, count, samples, span) + f"  {frame}")
    lines += ["", f"{len(segmentation.poses)} poses, {len(segmentation.plateau_pose)} plateaus; "
                  "wrench noise (std) "
                  + ", ".join(f"{v:.3g}" for v in segmentation.wrench_noise) + " (N, N*m)"]
    for index, pose in enumerate(segmentation.poses):
        mine = np.flatnonzero(segmentation.plateau_pose == index)
        angles = ", ".join(f"{v:.2f}" for v in np.degrees(pose.q))
        lines.append(f"pose {index + 1}: t = {max(pose.start - start, 0.0):.1f} .. "
                     f"{pose.end - start:.1f} s, "
                     f"q = [{angles}] deg, {len(mine)} plateaus")
        if len(mine):
            reference = segmentation.wrench.mean[mine[0]]
            change = segmentation.wrench.mean[mine[1:]] - reference
            forces = " ".join(f"{v:.0f}" for v in np.linalg.norm(change[:, :3], axis=1))
            moments = " ".join(f"{v:.0f}" for v in np.linalg.norm(change[:, 3:], axis=1))
            lines.append(f"    load |dF| N:   {forces or '(none)'}")
            lines.append(f"    load |dM| N*m: {moments or '(none)'}")
    lines += [f"warning: {warning}" for warning in recording.warnings]
    return "\n".join(lines)


def weld_fit_table(calibration: WeldCalibration, nominal: dict[str, float] | None = None,
                   from_prior: bool = False) -> str:
    """A fit of welds as a table: joint, k, statistical std, relative %, Type B std, the 95 %
    interval of both combined, nominal; then why each joint not identified is not (with
    ``from_prior``, such a joint is the prior's)."""
    info, metadata = calibration.information, calibration.stiffness.metadata
    stiffness = calibration.stiffness
    noise = ", ".join(f"{name} {value:.3g} {'rad' if name == 'joint_deflection' else 'm'}"
                      for name, value in sorted(info.sigma.items()))
    lines = [f"{info.welds} weld recording(s), no load plateaus: fitted from the traverse's "
             f"samples, {info.samples} in {info.windows} windows of {metadata['window_s']:g} s "
             f"({info.rejected} left out); noise {noise}",
             f"model diagonal, about the reference {metadata['reference']['path']}",
             "",
             f"{'joint':<10} {'k N*m/rad':>12} {'+- std':>10} {'rel %':>7} {'+- type B':>10} "
             f"{'95 % interval':>27} {'nominal':>11}  note"]
    columns = zip(stiffness.joint_names, stiffness.k_theta, metadata["k_theta_std"],
                  metadata["relative_std"], metadata["k_theta_std_type_b"],
                  metadata["interval95"], metadata["from_prior"])
    for name, k, std, relative, type_b, interval, prior in columns:
        reference = (nominal or {}).get(name)
        note = ("from prior" if from_prior else "NOT IDENTIFIED") if prior else ""
        if name in calibration.at_bound:
            note = (note + " at bound").strip()
        known = std is not None
        lines.append(f"{name:<10} {k:12.4e} {std if known else np.nan:10.2e} "
                     f"{100 * relative if known else np.nan:7.2f} "
                     f"{type_b if known else np.nan:10.2e} "
                     f"{_interval(*interval) if known else '-':>27} "
                     f"{'-' if reference is None else f'{reference:.4e}':>11}  {note}")
    lines += [f"  {name}: {reason}" for name, reason in calibration.reasons.items()]
    lines += ["", "+- std: statistical (the windows' scatter); +- type B: the F/T calibration's "
              "scale; the interval combines both"]
    return "\n".join(lines)


def _interval(low: float, high: float) -> str:
    return f"[{low:.4e}, {high:.4e}]" if np.isfinite(high) else f"[{low:.4e}, inf]"


def _relative(value: float) -> str:
    return f"{100 * value:8.2f}" if np.isfinite(value) and value < 10 else f"{'>1000':>8}"


def validation_table(summaries: dict[str, dict[str, tuple[dict[int, ErrorSummary],
                                                            ErrorSummary]]]) -> str:
    """Prediction errors per set-up, per pose and overall, for each stiffness (``summaries``:
    label -> set-up -> (per pose, overall))."""
    labels = list(summaries)
    setups = list(dict.fromkeys(s for by_setup in summaries.values() for s in by_setup))
    lines = []
    for setup in setups:
        scale, unit = DISPLAY[setup]
        group = f"{'':<8} {'':>8} {'':>10}"
        head = f"{'pose':<8} {'plateaus':>8} {'noise RMS':>10}"
        for label in labels:
            group += f" | {label[:29]:<29}"
            head += f" | {'RMS':>9} {'max':>9} {'RMS/noise':>9}"
        lines += ["", f"{setup.replace('_', ' ')}, {unit}:", group.rstrip(), head]
        first = summaries[labels[0]][setup]
        rows = [(f"{pose + 1}", pose) for pose in first[0]] + [("all", None)]
        for name, pose in rows:
            base = first[1] if pose is None else first[0][pose]
            line = f"{name:<8} {base.plateaus:8d} {scale * base.noise_rms:10.4g}"
            for label in labels:
                by_pose, overall = summaries[label][setup]
                s = overall if pose is None else by_pose[pose]
                line += f" | {scale * s.rms:9.4g} {scale * s.max:9.4g} {s.ratio:9.2f}"
            lines.append(line)
        measured = first[1].measured_rms
        lines.append(f"RMS measured change {scale * measured:.4g} {unit}; the file's RMS error "
                     f"is {100 * first[1].rms / measured:.2f} % of it")
    return "\n".join(lines).lstrip("\n")


def cross_validation_table(cv: CrossValidation, joint_names: tuple[str, ...],
                           k_std: np.ndarray) -> str:
    """Each fold's k_i, the spread over the folds and the held-out prediction errors."""
    lines = [f"cross-validation by pose, {len(cv.folds)} folds (poses held out: "
             + "; ".join(",".join(str(p + 1) for p in fold) for fold in cv.folds) + ")",
             f"{'joint':<10} " + " ".join(f"{'fold ' + str(f + 1):>11}"
                                          for f in range(len(cv.folds)))
             + f" {'jackknife std':>14} {'fit std':>10}"]
    jackknife = cv.jackknife_std
    for i, name in enumerate(joint_names):
        values = " ".join(f"{cv.k_theta[f, i]:11.4e}" if cv.identified[f, i] else f"{'n/i':>11}"
                          for f in range(len(cv.folds)))
        lines.append(f"{name:<10} {values} {jackknife[i]:14.3e} {k_std[i]:10.3e}")
    for f, held in enumerate(cv.held_out):
        parts = []
        for setup, s in held.items():
            scale, unit = DISPLAY[setup]
            parts.append(f"{setup} RMS {scale * s.rms:.4g} {unit} ({s.ratio:.2f} x noise)")
        lines.append(f"fold {f + 1} held out: " + ", ".join(parts))
    return "\n".join(lines)


def joint_law_table(verdicts: list[JointLawVerdict]) -> str:
    """Per joint, what the protocol shows of its law (its zone, the plateaus within it, both
    signs, the torque levels, one level reached loading and unloading), the laws it tells from
    the linear spring, and the steps proposed where it cannot."""
    lines = ["joint laws the protocol tells apart (zone: +-3 % of the rated torque; "
             "lost motion only where the torque comes near zero):",
             f"  {'joint':<10} {'zone N*m':>9} {'near 0':>7} {'both signs':>11} {'levels':>7} "
             f"{'load+unload':>12}  tells apart"]
    for v in verdicts:
        told = [law for law, yes in v.distinguishes.items() if yes]
        lines.append(f"  {v.joint:<10} {v.zone_nm:9.4g} {v.near_zero:7d} "
                     f"{'yes' if v.both_signs else 'no':>11} {v.levels:7d} "
                     f"{'yes' if v.loading_and_unloading else 'no':>12}  "
                     + (", ".join(told) or "none")
                     + ("" if v.reaches_zone else " (never near zero torque)"))
    for v in verdicts:
        if v.missing:
            lines.append(f"  {v.joint}: cannot tell {', '.join(v.missing)} from a linear "
                         f"spring; add {'; '.join(v.proposals)}")
    return "\n".join(lines)


def design_table(design: Design, nominal_label: str) -> str:
    """The predicted quality of a protocol: per joint the predicted std, relative std, 95 %
    interval, the largest deflection and target motion, and the verdict."""
    noise = []
    for setup, (sample, plateau) in design.noise.items():
        scale, unit = (1e6, "urad") if setup == "joint_deflection" else (1e6, "um")
        noise.append(f"{setup.replace('_', ' ')} {scale * sample:.3g} {unit} per sample, "
                     f"{scale * plateau:.3g} {unit} per plateau change")
    lines = ["measurement noise: " + "; ".join(noise),
             f"{'joint':<10} {nominal_label[:11]:>11} {'pred. std':>10} {'rel %':>8} "
             f"{'95 % interval':>27} {'max dtheta':>11} {'target':>9}  verdict",
             f"{'':<10} {'N*m/rad':>11} {'N*m/rad':>10} {'':>8} {'':>27} {'urad':>11} "
             f"{'um':>9}"]
    for i, name in enumerate(design.observations.joint_names):
        target = ("-" if design.target_motion is None
                  else f"{1e6 * design.target_motion[i]:.3g}")
        verdict = "NOT IDENTIFIABLE" if name in design.reasons else "identifiable"
        lines.append(f"{name:<10} {design.k_theta[i]:11.4e} {design.k_std[i]:10.3e} "
                     f"{_relative(design.relative_std[i])} "
                     f"{_interval(*design.interval95[i]):>27} "
                     f"{1e6 * design.joint_motion[i]:11.4g} {target:>9}  {verdict}")
    names = design.observations.joint_names
    for name, reason in design.reasons.items():
        i = names.index(name)
        evidence = []
        if "joint_deflection" in design.noise:
            evidence.append(f"it deflects by at most {1e6 * design.joint_motion[i]:.3g} urad "
                            f"against {1e6 * design.noise['joint_deflection'][1]:.3g} urad of "
                            "noise per plateau change")
        if design.target_motion is not None:
            evidence.append(f"its deflection moves the target by at most "
                            f"{1e6 * design.target_motion[i]:.3g} um against "
                            f"{1e6 * design.noise['tracker'][1]:.3g} um")
        lines.append(f"  {name}: {reason}; " + "; ".join(evidence))
    return "\n".join(lines)


def history_table(history: History) -> str:
    """The calibrations of a history, one line each in the order they were recorded: k_i and
    what changed."""
    names = history.joint_names or []
    lines = [f"history {history.folder}: robot {history.robot}, "
             f"{len(history.entries)} calibration(s)",
             f"{'#':>3} {'recorded (UTC)':<20} {'kind':<9} {'file':<22} "
             + " ".join(f"{name:>11}" for name in names) + "  drifted"]
    for entry in history.in_recorded_order():
        k = " ".join(f"{v:11.4e}" if flag else f"{'(' + format(v, '.3e') + ')':>11}"
                     for v, flag in zip(entry["k_theta"], entry["identified"]))
        drifted = ", ".join(entry.get("drifted") or []) or "-"
        lines.append(f"{entry['number']:>3} {recorded_utc(entry):<20} "
                     f"{entry.get('kind', 'load test'):<9} {entry['file']:<22} {k}  {drifted}")
    lines.append("(k in N*m/rad; in parentheses: not identified by that calibration's logs)")
    return "\n".join(lines)
