"""A static load test recording: the log contract's topics as time-sorted arrays.

Topics (overridable, see :class:`TopicNames`):

* ``/joint_states`` ``sensor_msgs/msg/JointState``: motor-side angles (rad), efforts (N*m).
* ``/ft_sensor/wrench`` ``geometry_msgs/msg/WrenchStamped``: the wrench the load exerts on the
  robot, N and N*m in ``header.frame_id`` (a frame of the robot model), not necessarily tared.
* ``/joint_deflection`` ``sensor_msgs/msg/JointState``: link side minus motor side (rad).
* ``/tracker/point`` ``geometry_msgs/msg/PointStamped``: a target's absolute position (m).

Times are the messages' header stamps in seconds. Samples with a NaN or infinite value are dropped
and counted.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsw_ident import cdr
from fsw_ident.errors import InputError
from fsw_ident.mcap_log import DecodedTopic, LogFile, read_log


@dataclass(frozen=True)
class TopicNames:
    """Topic names of the log contract."""

    joint_states: str = "/joint_states"
    wrench: str = "/ft_sensor/wrench"
    joint_deflection: str = "/joint_deflection"
    tracker: str = "/tracker/point"

    def types(self) -> dict[str, str]:
        return {self.joint_states: cdr.JOINT_STATE, self.wrench: cdr.WRENCH_STAMPED,
                self.joint_deflection: cdr.JOINT_STATE, self.tracker: cdr.POINT_STAMPED}


@dataclass
class JointSeries:
    """JointState samples: ``stamp`` (N,) s, ``position`` (N, n), ``effort`` (N, n) or None."""

    topic: str
    names: tuple[str, ...]
    stamp: np.ndarray
    position: np.ndarray
    effort: np.ndarray | None


@dataclass
class VectorSeries:
    """Stamped vectors in one frame: ``values`` (N, 6) for a wrench, (N, 3) for a point."""

    topic: str
    frame_id: str
    stamp: np.ndarray
    values: np.ndarray


@dataclass
class SourceFile:
    """A log file a recording was read from."""

    path: Path
    sha256: str
    size: int


@dataclass
class Recording:
    """The topics of the log contract of one or more MCAP files."""

    joint_states: JointSeries
    wrench: VectorSeries
    joint_deflection: JointSeries | None
    tracker: VectorSeries | None
    sources: list[SourceFile]
    topics: dict[str, tuple[str, int]]          # every topic of the files: (type, messages)
    dropped: dict[str, int] = field(default_factory=dict)   # non-finite samples per topic
    warnings: list[str] = field(default_factory=list)


def read_recording(paths: list[str | Path], topics: TopicNames = TopicNames(),
                   require_deflection: bool = True) -> Recording:
    """Read and merge the log contract's topics from one or more MCAP files."""
    if not paths:
        raise InputError("no log files given")
    logs = [read_log(path, topics.types()) for path in paths]
    present: dict[str, tuple[str, int]] = {}
    for log in logs:
        for name, info in log.topics.items():
            kind, count = present.get(name, (info.message_type, 0))
            present[name] = (kind, count + info.count)
    where = paths[0] if len(paths) == 1 else f"{len(paths)} log files"

    def require(topic):
        if present.get(topic, ("", 0))[1] == 0:
            listed = ", ".join(f"{name} ({kind})" for name, (kind, _) in sorted(present.items()))
            raise InputError(f"{where}: no messages on topic {topic} "
                             f"(topics present: {listed or 'none'})")

    require(topics.joint_states)
    require(topics.wrench)
    has_deflection = present.get(topics.joint_deflection, ("", 0))[1] > 0
    has_tracker = present.get(topics.tracker, ("", 0))[1] > 0
    if require_deflection and not (has_deflection or has_tracker):
        require(topics.joint_deflection)
    dropped: dict[str, int] = {}
    recording = Recording(
        joint_states=_joint_series(logs, topics.joint_states, dropped),
        wrench=_vector_series(logs, topics.wrench, "wrench", dropped),
        joint_deflection=(_joint_series(logs, topics.joint_deflection, dropped)
                          if has_deflection else None),
        tracker=_vector_series(logs, topics.tracker, "point", dropped) if has_tracker else None,
        sources=[_source(log.path) for log in logs],
        topics=present,
        dropped=dropped,
        warnings=[warning for log in logs for warning in log.warnings],
    )
    for topic, count in dropped.items():
        if count:
            recording.warnings.append(f"{topic}: dropped {count} samples with NaN or infinite "
                                      "values")
    return recording


def _groups(logs: list[LogFile], topic: str):
    for log in logs:
        decoded: DecodedTopic | None = log.decoded.get(topic)
        if decoded is not None:
            yield from decoded.groups


def _sorted_finite(topic, stamp, arrays, dropped):
    if np.any(np.diff(stamp) < 0):
        order = np.argsort(stamp, kind="stable")
        stamp = stamp[order]
        arrays = [None if a is None else a[order] for a in arrays]
    finite = np.isfinite(stamp)
    for a in arrays:
        if a is not None:
            finite &= np.all(np.isfinite(a), axis=1)
    dropped[topic] = int(np.count_nonzero(~finite))
    if dropped[topic] == 0:
        return stamp, arrays
    return stamp[finite], [None if a is None else a[finite] for a in arrays]


def _joint_series(logs, topic, dropped) -> JointSeries:
    groups = list(_groups(logs, topic))
    names = groups[0].layout.names
    stamps, positions, efforts = [], [], []
    with_effort = all(group.arrays["effort"].shape[1] > 0 for group in groups)
    for group in groups:
        if set(group.layout.names) != set(names) or len(group.layout.names) != len(names):
            raise InputError(f"{topic}: the joint names change within the recording "
                             f"({', '.join(names)} and {', '.join(group.layout.names)})")
        order = [group.layout.names.index(name) for name in names]
        if group.arrays["position"].shape[1] != len(names):
            raise InputError(f"{topic}: messages with {len(names)} joint names carry "
                             f"{group.arrays['position'].shape[1]} positions")
        stamps.append(group.stamp)
        positions.append(group.arrays["position"][:, order])
        if with_effort:
            if group.arrays["effort"].shape[1] != len(names):
                raise InputError(f"{topic}: messages with {len(names)} joint names carry "
                                 f"{group.arrays['effort'].shape[1]} efforts")
            efforts.append(group.arrays["effort"][:, order])
    stamp, (position, effort) = _sorted_finite(
        topic, np.concatenate(stamps), [np.concatenate(positions),
                                        np.concatenate(efforts) if with_effort else None], dropped)
    return JointSeries(topic, names, stamp, position, effort)


def _vector_series(logs, topic, payload, dropped) -> VectorSeries:
    groups = list(_groups(logs, topic))
    frames = sorted({group.layout.frame_id for group in groups})
    if len(frames) > 1:
        raise InputError(f"{topic}: header.frame_id changes within the recording "
                         f"({', '.join(frames)})")
    stamp, (values,) = _sorted_finite(
        topic, np.concatenate([g.stamp for g in groups]),
        [np.concatenate([g.arrays[payload] for g in groups])], dropped)
    return VectorSeries(topic, frames[0], stamp, values)


def _source(path: Path) -> SourceFile:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return SourceFile(Path(path), digest.hexdigest(), Path(path).stat().st_size)
