"""Monitoring production welds: has a joint's stiffness changed since the current calibration?

Each weld's recording (:mod:`fsw_ident.logs.recording_series`) is compared with the deflection
the current stiffness predicts under the measured process force
(:mod:`fsw_ident.fit.weld_observations`): per joint, the scale ``s`` of its compliance the weld
implies and the covariance from the information matrix on the weld's own poses and forces. The
implied stiffness ``k = k_current / s`` becomes a stiffness file like a calibration's (the
joints the weld does not identify carried over from the current one and marked ``from_prior``),
and is compared with the current stiffness by recalibration's own rule
(:func:`fsw_ident.lifecycle.recalibration.compare_calibrations`: drifted when ``|z|`` exceeds its
threshold and the change exceeds ``max_change``). The welds' information adds up: the welds
together are compared the same way, and say per joint whether they identify it, which change
they resolve and how many more welds like them would resolve ``max_change``
(:func:`identifiability`).

Type B: the F/T sensor's calibration error scales every torque, so each implied k by the same
factor (``Equipment.ft_scale``, relative); a tracker's length error scales its deflections
likewise (``tracker_scale``) when the tracker is the only deflection measured.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from fsw_ident import __version__
from fsw_ident.files.json_text import json_text
from fsw_ident.files.provenance import file_sha256
from fsw_ident.fit.systematic_uncertainty import Equipment
from fsw_ident.fit.weld_observations import (SETUPS, TORQUE_SIGNIFICANCE, WINDOW_S,
                                             WeldInformation, streamed_weld_information)
from fsw_ident.lifecycle.calibration import json_numbers
from fsw_ident.lifecycle.recalibration import JointChange, compare_calibrations
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_series import SeriesStream
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.stiffness_file import JointStiffness

#: More welds than this to resolve a change: the welds do not see the joint.
MAX_WELDS = 1000
#: The identifiability of a joint.
IDENTIFIED = "identified"
WEAK = "weakly seen"
UNSEEN = "not seen"


@dataclass(frozen=True)
class JointVisibility:
    """What the welds tell of one joint: its status (:data:`IDENTIFIED`, :data:`WEAK`,
    :data:`UNSEEN`), the relative standard deviation of its compliance, the change they resolve
    (``z_threshold`` standard deviations, relative), how many more welds like them would resolve
    ``max_change`` (None: more than :data:`MAX_WELDS`, or no number) and the RMS of the torque
    that turns it (N*m, within the windows)."""

    name: str
    status: str
    relative_std: float
    resolved_change: float
    more_welds: int | None
    torque_rms: float
    resolvable: bool = True       # False: what more welds do not reduce exceeds max_change
    #: how the process force lies to the joint's axis (m, rad; :func:`force_line_summary`)
    line_distance: float = np.nan
    line_angle: float = np.nan
    #: the RMS of the torque within the windows (N*m) the process force would need to turn the
    #: joint by to identify it (``max_relative_std``) and to resolve ``max_change``, in as
    #: many welds (:func:`needed_torque`); NaN: not known
    torque_to_identify: float = np.nan
    torque_to_resolve: float = np.nan


@dataclass
class WeldComparison:
    """One weld's (or several welds', ``sources``) comparison with the current stiffness."""

    sources: list[dict]
    recorded: str
    information: WeldInformation
    implied: JointStiffness
    changes: list[JointChange]


@dataclass
class Monitoring:
    """The welds' comparisons, that of all of them together and what they identify."""

    welds: list[WeldComparison]
    pooled: WeldComparison
    visibility: list[JointVisibility]
    warnings: list[str]


def utc_text(seconds: float) -> str:
    """A time (s since the epoch) as UTC, ``YYYY-MM-DDTHH:MM:SSZ``."""
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(seconds))


def _interval(k: np.ndarray, relative: np.ndarray, quantile: float) -> np.ndarray:
    """(n, 2) the 95 % interval of ``k = 1 / c`` when ``c`` has the relative standard
    deviation ``relative`` (infinite above where ``c`` may reach zero)."""
    low = k / (1.0 + quantile * relative)
    with np.errstate(divide="ignore"):
        high = np.where(quantile * relative < 1.0, k / (1.0 - quantile * relative), np.inf)
    return np.column_stack([low, high])


def _type_b(equipment: Equipment, information: WeldInformation) -> float:
    """The relative Type B standard uncertainty of every implied k (see the module)."""
    tracker_only = set(information.sigma) == {"tracker"}
    return float(np.hypot(equipment.ft_scale or 0.0,
                          (equipment.tracker_scale or 0.0) if tracker_only else 0.0))


def implied_stiffness(current: JointStiffness, information: WeldInformation, robot: RobotModel,
                      equipment: Equipment, max_relative_std: float, sources: list[dict],
                      extra: dict, estimate: tuple[np.ndarray, np.ndarray] | None = None
                      ) -> JointStiffness:
    """The stiffness a weld implies (a stiffness file's contents, diagonal): ``k_current / s``
    where the welds identify the joint (relative std of ``s`` at most ``max_relative_std``),
    the current k marked ``from_prior`` where they do not. ``estimate``: ``s`` and its
    covariance (default: the information's own, :meth:`WeldInformation.scale`)."""
    scale, covariance = information.scale() if estimate is None else estimate
    std = np.sqrt(np.diag(covariance))
    k_current = np.diag(current.matrix())
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = std / np.abs(scale)
    identified = np.isfinite(relative) & (scale > 0) & (relative <= max_relative_std)
    k = np.where(identified, k_current / np.where(identified, scale, 1.0), k_current)
    type_b = _type_b(equipment, information)
    statistical = np.where(identified, k * relative, np.nan)
    combined_relative = np.hypot(relative, type_b)
    quantile = float(stats.norm.ppf(0.975))
    nan_pairs = np.full((len(k), 2), np.nan)
    reasons = {name: (f"the welds leave it uncertain by {100 * relative[i]:.3g} %"
                      if information.turned[i] and np.isfinite(relative[i])
                      else "the welds' process force does not turn it beyond the wrench's "
                           "noise" + _line_text(information, i))
               for i, name in enumerate(current.joint_names) if not identified[i]}
    metadata = {
        "kind": "weld",
        "model": "diagonal",
        "k_theta_std": json_numbers(statistical),
        "k_theta_std_type_b": json_numbers(np.where(identified, k * type_b, np.nan)),
        "k_theta_std_combined": json_numbers(np.where(identified, k * combined_relative,
                                                      np.nan)),
        "relative_std": json_numbers(np.where(identified, relative, np.nan)),
        "interval95": json_numbers(np.where(identified[:, None],
                                            _interval(k, combined_relative, quantile),
                                            nan_pairs)),
        "interval95_statistical": json_numbers(np.where(identified[:, None],
                                                        _interval(k, relative, quantile),
                                                        nan_pairs)),
        "compliance_scale": json_numbers(scale),
        "compliance_scale_std": json_numbers(std),
        "identified": identified.tolist(),
        "from_prior": (~identified).tolist(),
        "not_identified": reasons,
        "units": "N*m/rad",
        "robot": {"name": robot.name, "file": str(robot.source),
                  "sha256": file_sha256(robot.source)},
        "setups": sorted(information.sigma),
        "noise": information.sigma,
        "samples": {"used": information.samples, "rejected": information.rejected,
                    "windows": information.windows, "welds": information.welds},
        "sources": sources,
        **extra,
        "tool": f"fsw-toolkit {__version__}",
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    return JointStiffness(tuple(current.joint_names), k, metadata)


def identifiability(information: WeldInformation, z_threshold: float, max_change: float,
                    max_relative_std: float, floor: np.ndarray) -> list[JointVisibility]:
    """Per joint, what the welds of ``information`` identify: :data:`IDENTIFIED` when the
    relative std of its compliance is at most ``max_relative_std``; the change it resolves,
    ``z_threshold`` times the std a comparison sees (the statistical one and ``floor (n,)``,
    what more welds do not reduce: the F/T calibration's and the current stiffness's relative
    std, in quadrature); how many more welds like these would resolve ``max_change`` (the
    statistical std falls as one over the root of their number); :data:`UNSEEN` when more than
    :data:`MAX_WELDS` would be needed to identify it, or the force does not turn it
    (:attr:`WeldInformation.turned`); the torque a seam would need to turn each joint by
    (:func:`needed_torque`)."""
    scale, covariance = information.scale()
    std = np.sqrt(np.diag(covariance))
    welds = information.welds
    out = []
    for i, name in enumerate(information.joint_names):
        relative = std[i] / abs(scale[i]) if np.isfinite(std[i]) and scale[i] != 0 else np.inf
        room = (max_change / z_threshold) ** 2 - floor[i] ** 2
        needed = welds * relative ** 2 / room if room > 0 and np.isfinite(relative) else np.inf
        more = None if needed > welds + MAX_WELDS else max(int(np.ceil(needed - 1e-9)) - welds,
                                                           0)
        if (not information.turned[i] or not np.isfinite(relative)
                or welds * relative ** 2 > MAX_WELDS * max_relative_std ** 2):
            status = UNSEEN            # more than MAX_WELDS for even max_relative_std
        elif relative <= max_relative_std:
            status = IDENTIFIED
        else:
            status = WEAK
        needed = [needed_torque(information, i, target) for target in
                  (max_relative_std, np.sqrt(room) if room > 0 else np.nan)]
        out.append(JointVisibility(name, status, float(relative),
                                   float(z_threshold * np.hypot(relative, floor[i])), more,
                                   float(information.torque_rms[i]), bool(room > 0),
                                   *_line(information, i), *needed))
    return out


def _line_text(information: WeldInformation, joint: int) -> str:
    """How the process force lies to a joint's axis, in words ("" when not known)."""
    distance, angle = _line(information, joint)
    if not np.isfinite(distance):
        return ""
    return (f" (its line passes {1e3 * distance:.3g} mm from the axis at "
            f"{np.degrees(angle):.0f} deg to it)")


def _line(information: WeldInformation, joint: int) -> tuple[float, float]:
    if information.line_distance is None:
        return np.nan, np.nan
    return float(information.line_distance[joint]), float(information.line_angle[joint])


def needed_torque(information: WeldInformation, joint: int, relative_std: float) -> float:
    """The RMS of the torque within the windows (N*m) that the process force would need to turn
    ``joint`` by to leave its compliance's relative std at ``relative_std`` in as many welds
    like these, and beyond the wrench's noise: the joint's own information (as if no other
    joint shared it) grows as the square of its torque, so ``torque_rms * r0 / relative_std``
    with ``r0 = 1 / sqrt(I_ii)``, at least :data:`TORQUE_SIGNIFICANCE` times the noise's. NaN
    when it cannot be said."""
    own = information.information[joint, joint]
    if not (np.isfinite(relative_std) and relative_std > 0 and own > 0):
        return np.nan
    return float(max(information.torque_rms[joint] / (np.sqrt(own) * relative_std),
                     TORQUE_SIGNIFICANCE * information.torque_noise_rms[joint]))


def compare_welds(infos: list[WeldInformation], welds: list[tuple[list[dict], str]],
                  current: JointStiffness, robot: RobotModel, equipment: Equipment,
                  z_threshold: float, max_change: float, max_relative_std: float,
                  extra: dict) -> tuple[list[WeldComparison], WeldComparison,
                                        list[JointVisibility]]:
    """The comparisons of each weld's information (``welds``: its sources and when it was
    recorded), of all of them together, and their identifiability."""
    def compare(information, sources, recorded):
        implied = implied_stiffness(current, information, robot, equipment, max_relative_std,
                                    sources, {**extra, "recorded": recorded})
        return WeldComparison(sources, recorded, information, implied,
                              compare_calibrations(current, implied, z_threshold, max_change))

    each = [compare(info, sources, recorded) for info, (sources, recorded) in zip(infos, welds)]
    total = infos[0]
    for info in infos[1:]:
        total = total + info
    pooled = compare(total, list({json_text(s): s for sources, _ in welds
                                  for s in sources}.values()), welds[-1][1])
    k = np.diag(current.matrix())
    compared = [c.std_previous for c in pooled.changes]
    floor = np.hypot(np.nan_to_num(np.array(compared) / k, nan=0.0),
                     _type_b(equipment, total))
    return each, pooled, identifiability(total, z_threshold, max_change, max_relative_std,
                                         floor)


def read_welds(paths: list[Path], robot: RobotModel, compliance: np.ndarray,
               equipment: Equipment = Equipment(), topics: TopicNames = TopicNames(),
               target_frame: str | None = None, setups: tuple[str, ...] = tuple(SETUPS),
               time_source: str = "auto", check_crc: bool = True, window_s: float = WINDOW_S
               ) -> tuple[list[tuple[float, WeldInformation, list[dict]]], list[str]]:
    """Each weld recording's information on the scales of ``compliance`` (n, n) rad/(N*m), one
    file at a time and each a batch of chunks at a time (bounded memory), in the order of
    their first samples: (its first sample's time in s, its
    information, its sources: the file and the F/T sensor's calibration), and the readings'
    warnings."""
    read, warnings = [], []
    for path in paths:
        stream = SeriesStream(path, tuple(robot.joint_names), robot.name, topics, time_source,
                              check_crc)
        information = streamed_weld_information(stream, robot, compliance, target_frame,
                                                setups, window_s)
        warnings += stream.warnings
        source = {"path": str(stream.source.path), "sha256": stream.source.sha256,
                  "bytes": stream.source.size}
        read.append((stream.first, information, [source] + (
            [] if equipment.sensor is None else [equipment.sensor])))
    read.sort(key=lambda item: item[0])
    return read, warnings


def monitor_welds(paths: list[Path], robot: RobotModel, current: JointStiffness,
                  current_path: Path, equipment: Equipment = Equipment(),
                  z_threshold: float = 3.0, max_change: float = 0.10,
                  max_relative_std: float = 0.3, topics: TopicNames = TopicNames(),
                  target_frame: str | None = None, setups: tuple[str, ...] = tuple(SETUPS),
                  time_source: str = "auto", check_crc: bool = True,
                  window_s: float = WINDOW_S) -> Monitoring:
    """Read the weld recordings one at a time, in the order of their first samples, and compare
    each, and all of them together, with ``current`` (in the robot's joint order)."""
    read, warnings = read_welds(paths, robot, current.compliance(), equipment, topics,
                                target_frame, setups, time_source, check_crc, window_s)
    extra = {"current": {"path": str(current_path), "sha256": file_sha256(current_path)},
             "window_s": window_s}
    each, pooled, visibility = compare_welds(
        [information for _, information, _ in read],
        [(sources, utc_text(first)) for first, _, sources in read], current, robot, equipment,
        z_threshold, max_change, max_relative_std, extra)
    return Monitoring(each, pooled, visibility, warnings)
