"""Tables for people: what ``fsw-ident fit`` found and what ``fsw-ident inspect`` sees."""

from __future__ import annotations

import numpy as np

from fsw_ident.calibration import Calibration
from fsw_ident.effort_check import effort_summary
from fsw_ident.plateaus import Segmentation
from fsw_ident.recording import Recording

_UNITS = {"rad": (1e6, "urad"), "m": (1e6, "um")}


def fit_table(calibration: Calibration, nominal: dict[str, float] | None = None) -> str:
    """The fit's result as a table: joint, k, std, relative %, 95 % interval, nominal."""
    r, o = calibration.result, calibration.observations
    setups = ", ".join(name if name != "tracker" else f"tracker at {o.target_frame}"
                       for name in r.equations)
    lines = [f"{len(calibration.recording.sources)} log file(s): {len(o.poses)} poses, "
             f"{len(o.segmentation.plateau_pose)} plateaus ({o.loaded} loaded), "
             f"{o.samples_used} samples used, {o.samples_rejected} rejected as outliers",
             f"model {r.model}, set-ups: {setups}, wrench in {o.wrench_frame}",
             "",
             f"{'joint':<10} {'k N*m/rad':>12} {'+- std':>10} {'rel %':>7} "
             f"{'95 % interval':>27} {'nominal':>11}  note"]
    diagonal_k = r.k_theta if r.model == "diagonal" else np.diag(r.k_theta)
    diagonal_std = r.k_std if r.model == "diagonal" else np.diag(r.k_std)
    for i, name in enumerate(r.joint_names):
        low, high = r.interval95[i]
        interval = f"[{low:.4e}, {high:.4e}]" if np.isfinite(high) else f"[{low:.4e}, inf]"
        reference = (nominal or {}).get(name)
        note = "from prior" if r.from_prior[i] else ("NOT IDENTIFIED" if name in r.reasons
                                                      else "")
        if name in r.at_bound:
            note = (note + " at bound").strip()
        relative = 100 * r.relative_std[i]
        relative = f"{relative:7.2f}" if relative < 1000 else f"{'>1000':>7}"
        lines.append(f"{name:<10} {diagonal_k[i]:12.4e} {diagonal_std[i]:10.2e} "
                     f"{relative} {interval:>27} "
                     f"{'-' if reference is None else f'{reference:.4e}':>11}  {note}")
    for name, reason in r.reasons.items():
        lines.append(f"  {name}: {reason}")
    residuals = []
    for key, value in r.residual_rms.items():
        setup, unit = key.rsplit("_", 1)
        scale, label = _UNITS[unit]
        residuals.append(f"{setup} {scale * value:.3g} {label}")
    lines += ["", f"residual RMS: {', '.join(residuals)}; degrees of freedom "
                  f"{r.degrees_of_freedom}; condition number {r.condition_number:.3g}",
              effort_summary(calibration.effort_check)]
    lines += [f"warning: {warning}" for warning in r.warnings()]
    return "\n".join(lines)


def recording_table(recording: Recording, segmentation: Segmentation) -> str:
    """Topics, rates, frames, then the poses and plateaus found: a first look at a log."""
    start = recording.wrench.stamp[0]
    series = {recording.joint_states.topic: (recording.joint_states.stamp, ""),
              recording.wrench.topic: (recording.wrench.stamp, recording.wrench.frame_id)}
    if recording.joint_deflection is not None:
        series[recording.joint_deflection.topic] = (recording.joint_deflection.stamp, "")
    if recording.tracker is not None:
        series[recording.tracker.topic] = (recording.tracker.stamp, recording.tracker.frame_id)
    lines = [", ".join(f"{s.path} ({s.size / 1e6:.1f} MB)" for s in recording.sources), "",
             f"{'topic':<24} {'type':<34} {'messages':>9} {'rate Hz':>9} {'duration s':>11}  frame"]
    for topic, (kind, count) in sorted(recording.topics.items()):
        stamp, frame = series.get(topic, (None, ""))
        if stamp is not None and len(stamp) > 1:
            duration = stamp[-1] - stamp[0]
            rate = f"{(len(stamp) - 1) / duration:9.1f}" if duration > 0 else f"{'-':>9}"
            span = f"{duration:11.1f}"
        else:
            rate, span = f"{'-':>9}", f"{'-':>11}"
        lines.append(f"{topic:<24} {kind:<34} {count:9d} {rate} {span}  {frame}")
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
