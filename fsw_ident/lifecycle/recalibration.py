"""Recalibration: has a joint's stiffness changed since the previous calibration?

Per joint, with the standard deviations the fits report (N*m/rad):

    z = (k_new - k_prev) / sqrt(std_new^2 + std_prev^2),   change = (k_new - k_prev) / k_prev

The standard deviations are the statistical ones (``k_theta_std``) when both calibrations used the
same F/T sensor (the same serial, or the same calibration file, among the stiffness files'
``sources``): the sensor's calibration error and the other systematic (Type B) terms are then
common to both and cancel in the difference. Otherwise each file's combined standard deviation
(``k_theta_std_combined``, statistical and Type B as the fit combined them) is used; a file
written before that field has its Type B term (``k_theta_std_type_b``, zero when absent) added
in quadrature to the statistical one. A previous value without
a standard deviation (the nominal stiffness, or a joint that came from a prior) counts as exact.

A joint **drifted** when both ``|z| > z_threshold`` (the change is beyond what the two fits' noise
explains; 3 by default) and ``|change| > max_change`` (it matters; 10 % by default; 0 makes every
significant change an alarm). With honest standard deviations a joint of unchanged stiffness
passes ``|z| > 3`` with probability 0.27 %, and the second condition makes a false alarm rarer
still; a joint the new logs do not identify is reported as such, never as unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_ident.model.stiffness_file import JointStiffness

#: Status of a joint after the comparison.
DRIFTED = "DRIFTED"
NOT_IDENTIFIED = "NOT IDENTIFIED"
SIGNIFICANT = "significant, within --max-change"
UNCERTAIN = "beyond --max-change, not significant"
UNCHANGED = "no significant change"


@dataclass(frozen=True)
class JointChange:
    """One joint's comparison: stiffness and standard deviations (N*m/rad; std NaN when
    unknown), relative change, z and status (one of the module's constants)."""

    name: str
    k_previous: float
    std_previous: float
    k_new: float
    std_new: float
    change: float
    z: float
    status: str


def diagonal_values(stiffness: JointStiffness, key: str) -> np.ndarray:
    """(n,) the diagonal of ``k_theta`` or of a metadata matrix/list ``key`` (NaN when absent)."""
    if key == "k_theta":
        values = stiffness.k_theta
    else:
        raw = stiffness.metadata.get(key)
        if raw is None:
            return np.full(len(stiffness.joint_names), np.nan)
        values = np.array([[np.nan if v is None else v for v in row] if isinstance(row, list)
                           else (np.nan if row is None else row) for row in raw], dtype=float)
    return np.diag(values).copy() if values.ndim == 2 else np.asarray(values, dtype=float)


def identified_joints(stiffness: JointStiffness) -> np.ndarray:
    """(n,) joints the file's data identified (``identified`` and not ``from_prior``; a file
    without these keys, e.g. a nominal one, counts as identified)."""
    n = len(stiffness.joint_names)
    identified = np.array(stiffness.metadata.get("identified", [True] * n), dtype=bool)
    from_prior = np.array(stiffness.metadata.get("from_prior", [False] * n), dtype=bool)
    return identified & ~from_prior


def load_test_entry(calibration, stiffness: JointStiffness) -> dict:
    """A load test's entry in a calibration history (:mod:`fsw_ident.lifecycle.history`) without
    its comparison: when its logs began (UTC), its k, standard deviations, 95 % intervals and
    which joints it identified, from ``calibration`` (a
    :class:`~fsw_ident.lifecycle.calibration.Calibration`) and its ``stiffness`` file."""
    import time

    from fsw_ident.lifecycle.calibration import json_numbers
    return {"created": stiffness.metadata["created"],
            "recorded": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                      time.gmtime(calibration.recording.wrench.first)),
            "k_theta": json_numbers(diagonal_values(stiffness, "k_theta")),
            "k_theta_std": json_numbers(diagonal_values(stiffness, "k_theta_std")),
            "k_theta_std_type_b": stiffness.metadata["k_theta_std_type_b"],
            "interval95": json_numbers(calibration.combined()[1]),
            "identified": identified_joints(stiffness).tolist(),
            "sources": stiffness.metadata["sources"]}


def sensor_identity(stiffness: JointStiffness) -> tuple[set[str], set[str]]:
    """The serials and calibration-file sha256 of the F/T sensor(s) in a file's ``sources``."""
    entries = [s for s in stiffness.metadata.get("sources", []) or []
               if isinstance(s, dict) and s.get("kind") == "sensor_calibration"]
    return ({s["serial"] for s in entries if s.get("serial")},
            {s["sha256"] for s in entries if s.get("sha256")})


def compared_basis(previous: JointStiffness, new: JointStiffness) -> str:
    """Which std a comparison of ``new`` with ``previous`` rests on, as the commands print it."""
    return ("statistical std: the same F/T sensor" if same_sensor(previous, new)
            else "statistical and Type B std: not known to be the same F/T sensor")


def change_entries(changes: list[JointChange]) -> list[dict]:
    """A history entry's ``changes``: each joint's relative change, z and status."""
    from fsw_ident.lifecycle.calibration import json_numbers
    return [{"joint": c.name, "change": json_numbers([c.change])[0],
             "z": json_numbers([c.z])[0], "status": c.status} for c in changes]


def same_sensor(previous: JointStiffness, new: JointStiffness) -> bool:
    """Both calibrations name the same F/T sensor (serial or calibration file)."""
    (serials_a, files_a), (serials_b, files_b) = sensor_identity(previous), sensor_identity(new)
    return bool(serials_a & serials_b or files_a & files_b)


def compared_std(stiffness: JointStiffness, statistical_only: bool) -> np.ndarray:
    """(n,) the standard deviation of each k_ii a comparison uses: the statistical one, or the
    combined one the fit wrote (for an older file: the Type B term added in quadrature, zero
    when it has none)."""
    std = diagonal_values(stiffness, "k_theta_std")
    if statistical_only:
        return std
    if stiffness.metadata.get("k_theta_std_combined") is not None:
        return diagonal_values(stiffness, "k_theta_std_combined")
    type_b = np.nan_to_num(diagonal_values(stiffness, "k_theta_std_type_b"), nan=0.0)
    return np.sqrt(std ** 2 + type_b ** 2)


def compare_calibrations(previous: JointStiffness, new: JointStiffness, z_threshold: float,
                         max_change: float) -> list[JointChange]:
    """Each joint of ``new`` against ``previous`` (both in the same joint order)."""
    k_prev, k_new = diagonal_values(previous, "k_theta"), diagonal_values(new, "k_theta")
    statistical_only = same_sensor(previous, new)
    std_prev = np.where(identified_joints(previous), compared_std(previous, statistical_only),
                        np.nan)
    std_new = compared_std(new, statistical_only)
    identified = identified_joints(new)
    changes = []
    for i, name in enumerate(new.joint_names):
        change = (k_new[i] - k_prev[i]) / k_prev[i]
        combined = np.sqrt(np.nansum([std_new[i] ** 2, std_prev[i] ** 2]))
        z = (k_new[i] - k_prev[i]) / combined if combined > 0 else np.nan
        if not identified[i] or not np.isfinite(z):
            status = NOT_IDENTIFIED
        elif abs(z) > z_threshold and abs(change) > max_change:
            status = DRIFTED
        elif abs(z) > z_threshold:
            status = SIGNIFICANT
        elif abs(change) > max_change:
            status = UNCERTAIN
        else:
            status = UNCHANGED
        changes.append(JointChange(name, float(k_prev[i]), float(std_prev[i]), float(k_new[i]),
                                   float(std_new[i]), float(change), float(z), status))
    return changes


def change_table(changes: list[JointChange]) -> str:
    """The comparison as a table for people."""
    lines = [f"{'joint':<10} {'previous':>11} {'+- std':>9} {'new':>11} {'+- std':>9} "
             f"{'change %':>9} {'z':>8}  status"]
    for c in changes:
        std_prev = "-" if not np.isfinite(c.std_previous) else f"{c.std_previous:.2e}"
        std_new = "-" if not np.isfinite(c.std_new) else f"{c.std_new:.2e}"
        z = "-" if not np.isfinite(c.z) else f"{c.z:8.2f}"
        lines.append(f"{c.name:<10} {c.k_previous:11.4e} {std_prev:>9} {c.k_new:11.4e} "
                     f"{std_new:>9} {100 * c.change:9.2f} {z:>8}  {c.status}")
    return "\n".join(lines)
