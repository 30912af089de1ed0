"""A static load test recording: the log contract's topics, summarized, and the plateau
statistics a static test needs of them (read a batch of chunks at a time, without holding the
samples: :mod:`fsw_ident.logs.recording_stream`).

Topics (overridable, see :class:`TopicNames`):

* ``/joint_states`` ``sensor_msgs/msg/JointState``: motor-side angles (rad), efforts (N*m).
* ``/ft_sensor/wrench`` ``geometry_msgs/msg/WrenchStamped``: the wrench the load exerts on the
  robot, N and N*m in ``header.frame_id``, not necessarily tared.
* ``/joint_deflection`` ``sensor_msgs/msg/JointState``: link side minus motor side (rad).
* ``/tracker/point`` ``geometry_msgs/msg/PointStamped``: a target's absolute position (m).
* ``/tf``, ``/tf_static`` ``tf2_msgs/msg/TFMessage``: transforms between frames (see
  :mod:`fsw_ident.logs.frames`).

JointState topics are read as real cells write them: the messages may carry other joints too
(positioner, gripper), in any order, from several publishers in turn; they are merged by joint
name, each joint its own time series (:class:`JointSeries`, held whole when the joints change
from message to message). A NaN or infinite position drops that joint's sample only; efforts are
optional per joint (``joint_state_broadcaster`` fills missing interfaces with NaN) and velocities
are not used.

Times: each message's header stamp in seconds, unless it is missing (zero) or on another clock
than the recorder's log time (e.g. time since a device powered on, detected by comparison with
the log time): then that topic's log time is used, with a warning. ``time="header"`` or ``"log"``
forces one or the other. Header stamps of two topics that differ from the log time by different
amounts (a clock offset between devices) are named in a warning.

May import: numpy, :mod:`fsw_ident.errors`, :mod:`fsw_ident.logs.cdr`,
:mod:`fsw_ident.logs.plateaus`; never the reading of recordings, which imports this.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.logs import cdr
from fsw_ident.logs.plateaus import RobustMean, Segmentation

#: Header stamps further than this from the log time are on another clock, s.
OTHER_CLOCK_S = 5.0
#: Two topics whose header stamps are off the log time by amounts this far apart are named, s.
CLOCK_MISMATCH_S = 0.05
TIME_SOURCES = ("auto", "header", "log")


#: What a cell needs to measure the deflection under a load (the refusal's words: a load
#: test's, a weld's).
DEFLECTION_NEEDED = ("the deflection under the load must be measured: link-side "
                     "(secondary) encoders publishing {joint} (link minus motor angle, "
                     "sensor_msgs/msg/JointState), or a laser tracker following a target on the "
                     "tool publishing {tracker} (geometry_msgs/msg/PointStamped)")


@dataclass(frozen=True)
class TopicNames:
    """Topic names of the log contract."""

    joint_states: str = "/joint_states"
    wrench: str = "/ft_sensor/wrench"
    joint_deflection: str = "/joint_deflection"
    tracker: str = "/tracker/point"
    tf: str = "/tf"
    tf_static: str = "/tf_static"

    def types(self) -> dict[str, str]:
        return {self.joint_states: cdr.JOINT_STATE, self.wrench: cdr.WRENCH_STAMPED,
                self.joint_deflection: cdr.JOINT_STATE, self.tracker: cdr.POINT_STAMPED,
                self.tf: cdr.TF_MESSAGE, self.tf_static: cdr.TF_MESSAGE}


@dataclass
class JointSamples:
    """One joint's samples: ``stamp`` (N,) s, ``position`` (N,) rad; ``effort_stamp`` (M,) s and
    ``effort`` (M,) N*m, the samples with a finite effort (M = 0: none logged)."""

    stamp: np.ndarray
    position: np.ndarray
    effort_stamp: np.ndarray
    effort: np.ndarray


@dataclass
class JointMatrix:
    """Some joints' samples on one time base: ``stamp`` (N,) s, ``position`` (N, n) rad,
    ``effort`` (N, n) N*m or None (some joint has no effort logged)."""

    topic: str
    names: tuple[str, ...]
    stamp: np.ndarray
    position: np.ndarray
    effort: np.ndarray | None


class JointSeries:
    """A JointState topic merged by joint name: every joint seen, in order of first appearance.

    Held as one matrix when every message names the same joints in the same order with finite
    positions (the common case, read without copies per joint), else joint by joint.
    """

    def __init__(self, topic: str, joints: dict[str, JointSamples] | None = None,
                 matrix: JointMatrix | None = None):
        self.topic, self._joints, self._matrix = topic, joints, matrix

    @property
    def names(self) -> tuple[str, ...]:
        return self._matrix.names if self._matrix is not None else tuple(self._joints)

    @property
    def stamp(self) -> np.ndarray:
        """The times of the joint sampled most often, s."""
        if self._matrix is not None:
            return self._matrix.stamp
        return max(self._joints.values(), key=lambda j: len(j.stamp)).stamp

    def for_joints(self, names: tuple[str, ...], robot_name: str) -> JointMatrix:
        """The joints ``names`` on one time base: the stamps of the one sampled most often,
        the others interpolated linearly (within the span all of them cover). Efforts only if
        every one of them has some."""
        error = missing_joints(self.topic, names, self.names, robot_name)
        if error:
            raise InputError(error)
        if self._matrix is not None:
            m = self._matrix
            order = [m.names.index(name) for name in names]
            return JointMatrix(self.topic, tuple(names), m.stamp, m.position[:, order],
                               None if m.effort is None else m.effort[:, order])
        samples = [self._joints[name] for name in names]
        stamp = max(samples, key=lambda j: len(j.stamp)).stamp
        first = max(j.stamp[0] for j in samples)
        last = min(j.stamp[-1] for j in samples)
        stamp = stamp[(stamp >= first) & (stamp <= last)]
        position = np.column_stack([_on(stamp, j.stamp, j.position) for j in samples])
        effort = None
        if all(len(j.effort) for j in samples):
            effort = np.column_stack([_on(stamp, j.effort_stamp, j.effort) for j in samples])
        return JointMatrix(self.topic, tuple(names), stamp, position, effort)


def missing_joints(topic: str, wanted, present, robot_name: str) -> str | None:
    """The error for a joint topic lacking some of the robot's joints ``wanted`` (None if it
    has them all), listing the joints ``present``."""
    missing = [name for name in wanted if name not in present]
    if not missing:
        return None
    return (f"topic {topic}: no samples of joint(s) {', '.join(missing)} of robot {robot_name} "
            f"(joints present: {', '.join(present) or 'none'})")


def _on(stamp: np.ndarray, own_stamp: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` sampled at ``own_stamp``, at the times ``stamp`` (as is when they agree)."""
    if len(own_stamp) == len(stamp) and np.array_equal(own_stamp, stamp):
        return values
    return np.interp(stamp, own_stamp, values)


@dataclass
class VectorSeries:
    """Stamped vectors in one frame: ``values`` (N, 6) for a wrench, (N, 3) for a point."""

    topic: str
    frame_id: str
    stamp: np.ndarray
    values: np.ndarray


@dataclass
class TransformSeries:
    """The transforms of one ``(parent, child)`` pair on a tf topic: ``values`` (N, 7), the
    child's origin in the parent (m) and its rotation as a quaternion x y z w; ``stamp`` (N,),
    each transform's own header stamp (s: a TFMessage's transforms may be stamped apart), and
    ``log_time`` (N,), its message's log time (s)."""

    topic: str
    parent: str
    child: str
    stamp: np.ndarray
    values: np.ndarray
    log_time: np.ndarray


@dataclass
class SourceFile:
    """A log file a recording was read from."""

    path: Path
    sha256: str
    size: int


@dataclass
class TopicSummary:
    """A topic as read: its name and frame, the samples kept (finite, in time order), the
    first and last of their times (s) and, for a JointState topic, every joint seen."""

    topic: str
    frame_id: str
    count: int
    first: float
    last: float
    names: tuple[str, ...] = ()


@dataclass
class PlateauStatistics:
    """What a static test needs of a recording: the poses and plateaus with the wrench's robust
    means (``segmentation``), and the robust means of the other topics on the same plateaus
    (None: not logged, or with ``joint_deflection_error`` the deflection lacks joints)."""

    segmentation: Segmentation
    joint_deflection: RobustMean | None
    tracker: RobustMean | None
    effort: RobustMean | None
    joint_deflection_error: str | None = None


@dataclass
class Recording:
    """The topics of the log contract of one or more MCAP files: each topic's summary and the
    plateau statistics (the samples themselves are not kept)."""

    joint_states: TopicSummary | None
    wrench: TopicSummary
    joint_deflection: TopicSummary | None
    tracker: TopicSummary | None
    sources: list[SourceFile]
    topics: dict[str, tuple[str, int]]          # every topic of the files: (type, messages)
    plateaus: PlateauStatistics
    pose_joints: tuple[str, ...] = ()           # the joints poses were found on
    dropped: dict[str, int] = field(default_factory=dict)   # non-finite samples per topic
    warnings: list[str] = field(default_factory=list)
    transforms: list[TransformSeries] = field(default_factory=list)   # /tf, then /tf_static
    time_source: dict[str, str] = field(default_factory=dict)        # topic -> header or log


def clock_choice(mode: str, topic: str, zero: int, total: int, offset: float
                 ) -> tuple[bool, str | None]:
    """Whether ``topic`` is read on its log time (else its header stamps), and the warning
    that says why: ``zero`` of its ``total`` header stamps are zero, ``offset`` is the median
    of header stamp minus log time (s)."""
    if mode == "header" and zero:
        raise InputError(f"topic {topic}: header.stamp is zero in {zero} of {total} "
                         "messages (--time log reads the log time instead)")
    use_log = uses_log_time(mode, zero, offset)
    if mode == "auto" and zero:
        return use_log, (f"{topic}: header.stamp is zero in {zero} of {total} messages; the "
                         "log time is used instead")
    if mode == "auto" and use_log:
        return use_log, (f"{topic}: header.stamp is {offset:+.4g} s from the log time, on "
                         "another clock (e.g. the device's time since power-on); the log time "
                         "is used instead (--time header keeps the stamps)")
    return use_log, None


def uses_log_time(mode: str, zero: int, offset: float) -> bool:
    """:func:`clock_choice`'s choice alone (no refusal, no warning)."""
    return mode == "log" or (mode == "auto" and (zero > 0 or abs(offset) > OTHER_CLOCK_S))


def clock_mismatches(offsets: dict[str, float]) -> list[str]:
    """Warnings for topics read on their header stamps (median header minus log time,
    ``offsets``, s) whose clocks disagree."""
    if len(offsets) < 2:
        return []
    reference = min(offsets, key=lambda topic: abs(offsets[topic]))
    warnings = []
    for topic, offset in offsets.items():
        difference = offset - offsets[reference]
        if abs(difference) > CLOCK_MISMATCH_S:
            warnings.append(
                f"{topic}: header stamps are {abs(difference):.3g} s "
                f"{'ahead of' if difference > 0 else 'behind'} those of {reference} "
                "(compared with the log time): the devices' clocks disagree")
    return warnings


#: The largest magnitude a logged value may have (N, N*m, m, rad): beyond any measurement of
#: the log contract, and small enough that squares and sums of them stay finite. A value
#: beyond it (a sensor's 1e300) is no sample, as NaN and infinity are none.
LARGEST_VALUE = 1e12


def usable(values: np.ndarray) -> np.ndarray:
    """Which values are samples: finite and at most :data:`LARGEST_VALUE` in magnitude."""
    return np.isfinite(values) & (np.abs(values) <= LARGEST_VALUE)


def sorted_finite(stamp, arrays):
    """The samples in time order without those with a value that is not :func:`usable` (NaN,
    infinite or beyond :data:`LARGEST_VALUE`), and how many were left out."""
    if np.any(np.diff(stamp) < 0):
        order = np.argsort(stamp, kind="stable")
        stamp = stamp[order]
        arrays = [None if a is None else a[order] for a in arrays]
    finite = np.isfinite(stamp)
    for a in arrays:
        if a is not None:
            finite &= np.all(usable(a), axis=1)
    if np.all(finite):
        return stamp, arrays, 0
    return (stamp[finite], [None if a is None else a[finite] for a in arrays],
            int(np.count_nonzero(~finite)))


def check_stamps(topic: str, stamp: np.ndarray, left_out: int) -> None:
    """:func:`check_advancing` of a topic's sorted stamps (``left_out`` samples not finite)."""
    check_advancing(topic, len(stamp), left_out, int(np.count_nonzero(np.diff(stamp) == 0)))


def check_advancing(topic: str, count: int, left_out: int, repeated: int) -> None:
    """Refuse a topic with no finite sample (``count`` finite, ``left_out`` not), or whose
    times do not advance: most of its sorted samples (``repeated`` of them) at the time of the
    one before (a median step of zero) leave no sample period to search plateaus with."""
    if count == 0:
        raise InputError(f"topic {topic}: none of its {left_out} samples has finite values "
                         f"(all NaN, infinite or beyond {LARGEST_VALUE:g})")
    if repeated > (count - 1) // 2:
        raise InputError(f"topic {topic}: {repeated} of {count} samples have the time of "
                         "the one before: its times do not advance (--time header or --time "
                         "log reads the other clock)")


def check_joint_group(topic: str, group: cdr.DecodedGroup) -> None:
    """Refuse JointState messages whose arrays do not match their joint names."""
    names = group.layout.names
    position, effort = group.arrays["position"], group.arrays["effort"]
    if position.shape[1] != len(names):
        raise InputError(f"{topic}: messages with {len(names)} joint names carry "
                         f"{position.shape[1]} positions")
    if effort.shape[1] not in (0, len(names)):
        raise InputError(f"{topic}: messages with {len(names)} joint names carry "
                         f"{effort.shape[1]} efforts")
    if len(set(names)) != len(names):
        raise InputError(f"{topic}: a message names a joint twice ({', '.join(names)})")


def joint_series(topic: str, groups: list[cdr.DecodedGroup], stamps: list[np.ndarray],
                 dropped: dict[str, int]) -> JointSeries:
    """A JointState topic's messages (``stamps``: each group's times on its clock) merged by
    joint name; the samples left out are counted in ``dropped``."""
    for group in groups:
        check_joint_group(topic, group)
    matrix = as_matrix(topic, groups, stamps)
    if matrix is not None:
        dropped[topic] = dropped.get(topic, 0)
        return JointSeries(topic, matrix=matrix)
    parts: dict[str, tuple[list, list, list, list]] = {}
    for group, stamp in zip(groups, stamps):
        position, effort = group.arrays["position"], group.arrays["effort"]
        for column, name in enumerate(group.layout.names):
            times, positions, effort_times, efforts = parts.setdefault(name, ([], [], [], []))
            times.append(stamp)
            positions.append(position[:, column])
            if effort.shape[1]:
                effort_times.append(stamp)
                efforts.append(effort[:, column])
    joints = {}
    for name, (times, positions, effort_times, efforts) in parts.items():
        stamp, (position,), left_out = sorted_finite(np.concatenate(times),
                                                      [np.concatenate(positions)[:, None]])
        if len(stamp):
            check_stamps(f"{topic} ({name})", stamp, left_out)
        dropped[topic] = dropped.get(topic, 0) + left_out
        effort_stamp, effort = np.zeros(0), np.zeros((0, 1))
        if efforts:
            effort_stamp, (effort,), _ = sorted_finite(np.concatenate(effort_times),
                                                        [np.concatenate(efforts)[:, None]])
        if len(stamp):
            joints[name] = JointSamples(stamp, position[:, 0], effort_stamp, effort[:, 0])
    if not joints:                   # no joint has a finite sample: refused as any topic is
        check_advancing(topic, 0, dropped[topic], 0)
    return JointSeries(topic, joints=joints)


def as_matrix(topic, groups, stamps) -> JointMatrix | None:
    """All messages as one matrix, if they name the same joints in one order, their positions
    are finite and their efforts either all finite or all missing; else None."""
    names = groups[0].layout.names
    if any(group.layout.names != names for group in groups):
        return None
    position = np.concatenate([group.arrays["position"] for group in groups])
    if not np.all(usable(position)):
        return None
    effort = None
    if all(group.arrays["effort"].shape[1] for group in groups):
        effort = np.concatenate([group.arrays["effort"] for group in groups])
        finite = usable(effort)
        if np.all(~finite):
            effort = None
        elif not np.all(finite):
            return None
    stamp, (position, effort), _ = sorted_finite(np.concatenate(stamps), [position, effort])
    check_stamps(topic, stamp, 0)
    return JointMatrix(topic, names, stamp, position, effort)


def vector_series(topic: str, groups: list[cdr.DecodedGroup], stamps: list[np.ndarray],
                  payload: str, dropped: dict[str, int]) -> VectorSeries:
    """A vector topic's messages (``stamps``: each group's times on its clock) in time order,
    without those with non-finite values (counted in ``dropped``)."""
    frames = sorted({group.layout.frame_id for group in groups})
    if len(frames) > 1:
        raise InputError(f"{topic}: header.frame_id changes within the recording "
                         f"({', '.join(frames)})")
    stamp, (values,), dropped[topic] = sorted_finite(
        np.concatenate(stamps), [np.concatenate([g.arrays[payload] for g in groups])])
    check_stamps(topic, stamp, dropped[topic])
    return VectorSeries(topic, frames[0], stamp, values)


def transform_series(topic: str, groups: list[cdr.DecodedGroup],
                     skipped: frozenset[str] = frozenset()) -> list[TransformSeries]:
    """The transforms of a tf topic, per (parent, child) pair, each with its own stamp and its
    message's log time; a pair of two ``skipped`` frames is left out."""
    pairs: dict[tuple[str, str], tuple[list, list, list]] = {}
    for group in groups:
        for k, pair in enumerate(group.layout.transforms):
            if pair[0] in skipped and pair[1] in skipped:
                continue
            stamps, values, log_times = pairs.setdefault(pair, ([], [], []))
            stamps.append(group.stamps[:, k])
            values.append(group.arrays[f"transform_{k}"])
            log_times.append(group.log_time)
    return [TransformSeries(topic, parent, child, *map(np.concatenate, parts))
            for (parent, child), parts in pairs.items()]


def joined_series(parts: list[TransformSeries]) -> list[TransformSeries]:
    """The series of each pair among ``parts`` (read in turn) as one, in their order."""
    pairs: dict[tuple[str, str, str], list[TransformSeries]] = {}
    for series in parts:
        pairs.setdefault((series.topic, series.parent, series.child), []).append(series)
    return [TransformSeries(topic, parent, child, np.concatenate([s.stamp for s in run]),
                            np.concatenate([s.values for s in run]),
                            np.concatenate([s.log_time for s in run]))
            for (topic, parent, child), run in pairs.items()]
