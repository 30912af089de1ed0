"""Frames: the robot model's frames, those that ``/tf`` and ``/tf_static`` connect to them, and
the registration of a tracker whose frame neither knows.

Conventions (tf2's): a transform ``parent -> child`` holds the child's origin in the parent (m)
and its rotation (quaternion x y z w), so that ``p_parent = R p_child + t``. A frame that is not
in the model but reaches one of its frames through a chain of transforms (in either direction)
becomes a frame of the model, rigidly attached where that chain ends: a tracker's frame hangs
from the base, a sensor's from a link. Only transforms that hold still over the recording are
used; ``/tf`` transforms between two frames of the model (the robot's own joint motion, from
``robot_state_publisher``) are not needed and not read.

Tracker registration (Horn/Kabsch): the rotation and translation that best map the tracker's
points on the unloaded plateaus (one per pose, in the tracker's frame) onto the target's position
by forward kinematics at those poses (with the link-side angles: the measured or predicted
gravity sag included). It needs at least three target positions that are not on one line.
The same registration checks a tracker frame that is known: points labelled in a frame that is
in fact rotated give a registered rotation away from the identity.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from fsw_ident.errors import CheckFailed, InputError
from fsw_ident.logs.recording import Recording, TransformSeries
from fsw_ident.model.robot import Frame, RobotModel

#: A transform that moves more than this over the recording is not a fixed frame (m, rad).
STILL_TRANSLATION_M = 1e-5
STILL_ROTATION_RAD = 1e-5
#: Smallest spread of the target positions across the line through them for a registration, m.
MIN_SPREAD_M = 1e-3
#: A labelled tracker frame rotated by more than this from the registration is a mismatch, deg.
#: (An uncalibrated heavy arm's forward kinematics are good to a few mm over a few m, 0.1 deg.)
FRAME_MISMATCH_DEG = 1.0
#: Registration residual (RMS) beyond which the points do not fit the target's kinematics, m.
REGISTRATION_TOLERANCE_M = 5e-3


def quaternion_matrix(quaternion: np.ndarray) -> np.ndarray:
    """``(3, 3)`` or ``(N, 3, 3)`` rotation matrices of quaternions ``(4,)`` or ``(N, 4)`` in tf
    order x y z w (normalized first)."""
    return Rotation.from_quat(np.asarray(quaternion, dtype=float)).as_matrix()


def rotation_angle(rotation: np.ndarray) -> float:
    """The angle of a rotation matrix, rad."""
    return float(Rotation.from_matrix(rotation).magnitude())


@dataclass(frozen=True)
class Edge:
    """A fixed transform: ``p_parent = rotation @ p_child + translation``, from ``topic``."""

    parent: str
    child: str
    rotation: np.ndarray
    translation: np.ndarray
    topic: str
    motion: tuple[float, float]     # largest deviation from the median: m, rad


def transform_edge(series: TransformSeries) -> Edge:
    """The median of a pair's transforms, and how far they stray from it."""
    values = series.values
    if not np.all(np.isfinite(values)):
        raise InputError(f"topic {series.topic}: transform {series.parent} -> {series.child} "
                         "has NaN or infinite values")
    norms = np.linalg.norm(values[:, 3:], axis=1)
    worst = norms[np.argmax(np.abs(norms - 1))]
    if abs(worst - 1) > 1e-3:
        raise InputError(f"topic {series.topic}: transform {series.parent} -> {series.child} "
                         f"has a rotation quaternion of norm {worst:.6g}, not 1")
    quaternions = values[:, 3:] * np.sign(values[:, 3:] @ values[0, 3:])[:, None]
    translation = np.median(values[:, :3], axis=0)
    rotation = quaternion_matrix(np.median(quaternions, axis=0))
    moved = float(np.max(np.linalg.norm(values[:, :3] - translation, axis=1)))
    turned = max(rotation_angle(rotation.T @ r) for r in quaternion_matrix(quaternions[::max(
        1, len(quaternions) // 100)]))
    return Edge(series.parent, series.child, rotation, translation, series.topic,
                (moved, turned))


def with_tf_frames(robot: RobotModel, transforms: list[TransformSeries],
                   wanted: list[str]) -> tuple[RobotModel, list[str]]:
    """The robot with those of the ``wanted`` frames that are not its own but that tf connects
    to one of its frames; and a note for each frame added. A wanted frame tf does not reach is
    left out (the caller names it)."""
    unknown = [name for name in dict.fromkeys(wanted) if name and name not in robot.frames]
    if not unknown:
        return robot, []
    neighbours: dict[str, list[tuple[str, Edge]]] = {}
    for series in transforms:
        if series.parent in robot.frames and series.child in robot.frames:
            continue
        edge = transform_edge(series)
        neighbours.setdefault(series.parent, []).append((series.child, edge))
        neighbours.setdefault(series.child, []).append((series.parent, edge))
    frames, notes = dict(robot.frames), []
    for name in unknown:
        path = _path_to_model(name, neighbours, robot.frames)
        if path is None:
            continue
        rotation, translation = np.eye(3), np.zeros(3)    # name in the frame reached so far
        for frame, edge in path:
            moved, turned = edge.motion
            if moved > STILL_TRANSLATION_M or turned > STILL_ROTATION_RAD:
                raise InputError(f"topic {edge.topic}: transform {edge.parent} -> {edge.child} "
                                 f"moves during the recording ({1e3 * moved:.3g} mm, "
                                 f"{np.degrees(turned):.3g} deg); frame {name} needs a fixed "
                                 "one")
            if edge.parent == frame:       # stepping from the child up to its parent
                rotation, translation = (edge.rotation @ rotation,
                                         edge.rotation @ translation + edge.translation)
            else:                          # from the parent down to the child
                rotation, translation = (edge.rotation.T @ rotation,
                                         edge.rotation.T @ (translation - edge.translation))
        anchor = robot.frames[path[-1][0]]
        frames[name] = Frame(name, anchor.parent, anchor.rotation @ rotation,
                             anchor.rotation @ translation + anchor.translation)
        notes.append(f"frame {name} is not in robot {robot.name}: taken from "
                     + ", ".join(f"{e.topic} {e.parent} -> {e.child}" for _, e in path)
                     + f" (fixed to {path[-1][0]})")
    return replace(robot, frames=frames), notes


def recording_frames(robot: RobotModel, recording: Recording, target_frame: str | None
                     ) -> tuple[RobotModel, list[str]]:
    """The robot with the frames of the recording (wrench, tracker) and the target frame that
    tf connects to it (see :func:`with_tf_frames`), and the notes on them."""
    wanted = [recording.wrench.frame_id, target_frame or ""]
    if recording.tracker is not None:
        wanted.append(recording.tracker.frame_id)
    return with_tf_frames(robot, recording.transforms, wanted)


def _path_to_model(start: str, neighbours, model_frames) -> list[tuple[str, Edge]] | None:
    """``[(frame reached, edge taken), ...]`` from ``start`` to the nearest model frame."""
    came: dict[str, tuple[str, Edge] | None] = {start: None}
    queue = deque([start])
    while queue:
        frame = queue.popleft()
        if frame in model_frames:
            path = []
            while came[frame] is not None:
                previous, edge = came[frame]
                path.append((frame, edge))
                frame = previous
            return path[::-1]
        for other, edge in neighbours.get(frame, []):
            if other not in came:
                came[other] = (frame, edge)
                queue.append(other)
    return None


@dataclass(frozen=True)
class Registration:
    """``target ~ rotation @ source + translation``; ``residual_rms`` (m) over the points."""

    rotation: np.ndarray
    translation: np.ndarray
    residual_rms: float
    points: int


def register_points(source: np.ndarray, target: np.ndarray, where: str) -> Registration:
    """The rigid transform that best maps points ``source`` (P, 3) onto ``target`` (P, 3)
    (least squares, Kabsch/Horn). Refused when the targets do not fix it: fewer than three
    that are not on one line."""
    source, target = np.asarray(source, float), np.asarray(target, float)
    spread = (np.linalg.svd(target - target.mean(axis=0), compute_uv=False)
              if len(target) >= 3 else np.zeros(2))
    if len(target) < 3 or spread[1] < MIN_SPREAD_M:
        raise CheckFailed(f"{where}: the tracker frame cannot be registered: it needs the target "
                          f"at 3 or more poses not on one line, the recording has {len(target)} "
                          f"pose(s)" + (f" within {1e3 * spread[1]:.2g} mm of a line"
                                        if len(target) >= 3 else ""))
    source_mean, target_mean = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((target - target_mean).T @ (source - source_mean))
    d = np.sign(np.linalg.det(u @ vt))
    rotation = u @ np.diag([1.0, 1.0, d]) @ vt
    translation = target_mean - rotation @ source_mean
    residual = target - (source @ rotation.T + translation)
    return Registration(rotation, translation,
                        float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1)))), len(target))


def check_registration(registration: Registration, labelled: str | None, where: str,
                       scatter_m: float) -> None:
    """Refuse points that do not fit the kinematics (residual beyond
    :data:`REGISTRATION_TOLERANCE_M`) or, for a ``labelled`` frame, a rotation away from it."""
    details = (f"registration residual {1e3 * registration.residual_rms:.3g} mm RMS over "
               f"{registration.points} poses, the plateaus' own scatter {1e6 * scatter_m:.3g} um")
    if registration.residual_rms > REGISTRATION_TOLERANCE_M:
        raise CheckFailed(f"{where}: the tracker points do not follow the target's kinematics "
                          f"({details}): check --target-frame and the robot model")
    angle = np.degrees(rotation_angle(registration.rotation))
    if labelled is not None and angle > FRAME_MISMATCH_DEG:
        raise CheckFailed(f"{where}: frame mismatch: the points labelled '{labelled}' are "
                          f"rotated {angle:.3g} deg from it ({details}); they are in another "
                          "frame (record its transform in /tf_static, or label them with a "
                          "frame the robot model does not have, to be registered)")
