"""Calibration points from a recording: a laser tracker's target fixed on the table
(``/tracker/point``, ``geometry_msgs/msg/PointStamped``, m) while the positioner, its joints on
``/joint_states`` (found by name among any others), holds still at several angles.

One MCAP file is one target, named after the file (its table coordinates unknown, so fitted).
A pose is a stretch of at least :data:`STILL_S` in which every positioner joint stays within
:data:`STILL_RAD` of where the stretch began; its tracker samples, less :data:`TRIM` of the
stretch at each end, are averaged, and the joints' median is its reading. Both topics are
read on their header stamps (one clock). The tracker's frame must be fixed to the robot's base:
one of the robot's frames (its base link, usually), or the tracker's own frame where the
recording's ``/tf_static`` (``tf2_msgs/msg/TFMessage``) holds its registration, a transform (or
a chain of them) that connects it to such a frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.logs import (cdr, joint_series, read_log, transform_series, vector_series,
                            with_tf_frames)
from fsw_plan.cell.calibration_points import PointRows

#: A pose holds every positioner joint within this of its first reading (rad: 0.006 deg) ...
STILL_RAD = 1e-4
#: ... for at least this long (s).
STILL_S = 1.0
#: Share of a pose left out at each end before its tracker samples are averaged.
TRIM = 0.2
#: Tracker samples a pose needs.
MIN_SAMPLES = 3


def still_poses(stamp: np.ndarray, joints: np.ndarray) -> list[tuple[float, float]]:
    """The ``(start, end)`` times (s) of the stretches in which ``joints (N, n)`` (rad, at
    ``stamp (N,)`` s in order) stay within :data:`STILL_RAD` of the stretch's first sample for
    :data:`STILL_S` or longer."""
    found, first = [], 0
    for index in range(1, len(stamp) + 1):
        if index < len(stamp) and np.max(np.abs(joints[index] - joints[first])) <= STILL_RAD:
            continue
        if stamp[index - 1] - stamp[first] >= STILL_S:
            found.append((float(stamp[first]), float(stamp[index - 1])))
        first = index
    return found


def read_calibration_recording(path: str | Path, cell, tracker_topic: str = "/tracker/point",
                               joints_topic: str = "/joint_states",
                               tf_static_topic: str = "/tf_static") -> PointRows:
    """One target's rows from one MCAP file (see the module docstring) in the robot's base
    frame; InputError naming the file and the topic when it cannot be read as one."""
    path = Path(path)
    where = f"recording {path}"
    log = read_log(path, {tracker_topic: cdr.POINT_STAMPED, joints_topic: cdr.JOINT_STATE,
                          tf_static_topic: cdr.TF_MESSAGE})
    for topic in (tracker_topic, joints_topic):
        if topic not in log.decoded or not log.decoded[topic].count:
            raise InputError(f"{where}: no {topic} messages")
    joint_groups = log.decoded[joints_topic].groups
    positioner = cell.positioner.model
    series = joint_series(joints_topic, joint_groups, [g.stamp for g in joint_groups], {})
    missing = [name for name in positioner.joint_names if name not in series.names]
    if missing:
        raise InputError(f"{where}: {joints_topic} has no positioner joint "
                         f"{', '.join(missing)} (its joints: {', '.join(series.names)})")
    joints = series.for_joints(positioner.joint_names, positioner.name)
    point_groups = log.decoded[tracker_topic].groups
    tracker = vector_series(tracker_topic, point_groups, [g.stamp for g in point_groups],
                            "point", {})
    static = log.decoded.get(tf_static_topic)
    transforms = [] if static is None else transform_series(tf_static_topic, static.groups)
    try:
        robot, _ = with_tf_frames(cell.robot, transforms, [tracker.frame_id])
    except InputError as error:
        raise InputError(f"{where}: {error}") from None
    frame = robot.frames.get(tracker.frame_id)
    if frame is None or frame.parent != -1:
        registered = "" if static is None else f", and {tf_static_topic} does not fix it to one"
        raise InputError(f"{where}: {tracker_topic} is in frame {tracker.frame_id!r}, not a "
                         f"frame fixed to the robot's base ({', '.join(_base_frames(cell))})"
                         f"{registered}; register the tracker to the robot's base first (its "
                         f"transform in {tf_static_topic})")
    in_base = tracker.values @ frame.rotation.T + frame.translation
    readings, measured, lines = [], [], []
    for start, end in still_poses(joints.stamp, joints.position):
        margin = TRIM * (end - start)
        inside = (tracker.stamp >= start + margin) & (tracker.stamp <= end - margin)
        if inside.sum() < MIN_SAMPLES:
            continue
        during = (joints.stamp >= start) & (joints.stamp <= end)
        readings.append(np.median(joints.position[during], axis=0))
        measured.append(in_base[inside].mean(axis=0))
        lines.append(f"{where} pose at {start:.3f} .. {end:.3f} s")
    if not readings:
        raise InputError(f"{where}: no pose of the positioner held {STILL_S:g} s or more with "
                         f"{MIN_SAMPLES} {tracker_topic} samples")
    count = len(readings)
    return PointRows(path, (path.stem,) * count, np.full((count, 3), np.nan),
                     np.array(readings), np.array(measured), np.full((count, 6), np.nan),
                     np.full(count, np.nan), tuple(lines))


def _base_frames(cell) -> list[str]:
    return [name for name, frame in cell.robot.frames.items() if frame.parent == -1]
