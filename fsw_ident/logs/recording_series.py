"""A recording's topics as whole time series, without plateaus: what a production weld gives
(the process force changes all the time, the robot moves along the seam).

A file is read whole (:func:`read_series`, :func:`fsw_ident.logs.mcap_reader.read_log`), or a
batch of chunks at a time (:class:`SeriesStream`, what monitoring and the fit of welds read: a
weld of minutes at the controller's rates takes some tens of MB, a cell that records every weld
of a shift hands its files in turn), cut into segments of time either way
(:func:`series_segments`, :meth:`SeriesStream.segments`: the same segments). The topics are
those of the log contract
(:class:`fsw_ident.logs.recording.TopicNames`), read as a load test's are: JointState topics
merged by joint name (the positioner's joints beside the robot's are left out), samples with a
value that is not usable dropped and counted, each topic on its header stamps unless they are
zero or on another clock (:func:`fsw_ident.logs.recording.clock_choice`).

May import: numpy, :mod:`fsw_ident.errors`, :mod:`fsw_ident.files`,
:mod:`fsw_ident.logs.mcap_reader`, :mod:`fsw_ident.logs.quantiles`,
:mod:`fsw_ident.logs.recording`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError, MissingTopic
from fsw_ident.files.provenance import file_sha256
from fsw_ident.files.readable import check_readable
from fsw_ident.logs.mcap_reader import read_log
from fsw_ident.logs.recording import (DEFLECTION_NEEDED, TIME_SOURCES, JointMatrix, SourceFile,
                                      TopicNames, VectorSeries, clock_choice, joint_series,
                                      sorted_finite, vector_series)


@dataclass
class RecordingSeries:
    """One file's topics as time series (s, SI units), the robot's joints in its order:
    ``joint_states`` motor-side angles, ``wrench`` in its frame, ``joint_deflection`` link minus
    motor angles (None: not recorded), ``tracker`` the target's position (None: not recorded)."""

    source: SourceFile
    joint_states: JointMatrix
    wrench: VectorSeries
    joint_deflection: JointMatrix | None
    tracker: VectorSeries | None
    dropped: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def first(self) -> float:
        """The first sample's time of the wrench, s (the recording's start)."""
        return float(self.wrench.stamp[0])


def _stamps(topic: str, groups, mode: str, warnings: list[str]) -> list[np.ndarray]:
    """Each group's times on the clock :func:`clock_choice` takes for the topic."""
    header = np.concatenate([group.stamp for group in groups])
    logged = np.concatenate([group.log_time for group in groups])
    zero = int(np.count_nonzero(header == 0))
    offset = float(np.median(header - logged))
    use_log, warning = clock_choice(mode, topic, zero, len(header), offset)
    if warning:
        warnings.append(warning)
    return [group.log_time if use_log else group.stamp for group in groups]


def _wanted(topics: TopicNames) -> dict[str, str]:
    """The topics a weld is read for, and their types (tf is not)."""
    return {name: kind for name, kind in topics.types().items()
            if name not in (topics.tf, topics.tf_static)}


def check_weld_topics(path: Path, present: dict, recorded: set[str], topics: TopicNames
                      ) -> None:
    """Refuse a file (one line naming it) without joint states or without a wrench among the
    topics ``recorded`` with messages (:class:`MissingTopic`), or without either deflection
    topic (with what the cell would need); ``present``: every topic's info, for the message."""
    listed = ", ".join(f"{name} ({info.message_type})" for name, info in
                       sorted(present.items())) or "none"
    for topic, what in ((topics.wrench, "the process force is"),
                        (topics.joint_states, "the robot's joints are")):
        if topic not in recorded:
            raise MissingTopic(f"{path}: no messages on topic {topic}, so {what} not known "
                               f"(topics present: {listed})")
    if topics.joint_deflection not in recorded and topics.tracker not in recorded:
        raise InputError(f"{path}: no deflection topic ({topics.joint_deflection} or "
                         f"{topics.tracker}; topics present: {listed}): "
                         + DEFLECTION_NEEDED.format(joint=topics.joint_deflection,
                                                    tracker=topics.tracker))


def read_series(path: str | Path, robot_joints: tuple[str, ...], robot_name: str,
                topics: TopicNames = TopicNames(), time_source: str = "auto",
                check_crc: bool = True) -> RecordingSeries:
    """Read one MCAP file's joint states, wrench and deflection topics whole.

    Refused (one line naming the file): a file without joint states or without a wrench
    (:class:`MissingTopic`), one without either deflection topic (with what the cell would
    need), joint topics that lack a joint of the robot."""
    path = Path(path)
    check_readable([path], "log")
    if time_source not in TIME_SOURCES:
        raise ValueError(f"time source {time_source!r} is not one of {TIME_SOURCES}")
    log = read_log(path, _wanted(topics), check_crc)
    decoded = {name: topic for name, topic in log.decoded.items() if topic.count}
    check_weld_topics(path, log.topics, set(decoded), topics)
    warnings, dropped = list(log.warnings), {}

    def joints(topic):
        groups = decoded[topic].groups
        series = joint_series(topic, groups, _stamps(topic, groups, time_source, warnings),
                              dropped)
        return series.for_joints(tuple(robot_joints), robot_name)

    def vectors(topic, payload):
        groups = decoded[topic].groups
        return vector_series(topic, groups, _stamps(topic, groups, time_source, warnings),
                             payload, dropped)

    series = RecordingSeries(
        SourceFile(path, file_sha256(path), path.stat().st_size), joints(topics.joint_states),
        vectors(topics.wrench, "wrench"),
        joints(topics.joint_deflection) if topics.joint_deflection in decoded else None,
        vectors(topics.tracker, "point") if topics.tracker in decoded else None,
        dropped, warnings)
    for topic, count in dropped.items():
        if count:
            series.warnings.append(f"{path}: {topic}: dropped {count} samples with NaN, "
                                   "infinite or huge values")
    return series


def _part(series, start: float, end: float):
    """A series' samples (JointMatrix or VectorSeries in time order, or None) from ``start`` to
    before ``end`` (s)."""
    if series is None:
        return None
    keep = slice(*np.searchsorted(series.stamp, [start, end]))    # sorted: views, no copies
    if isinstance(series, JointMatrix):
        return JointMatrix(series.topic, series.names, series.stamp[keep],
                           series.position[keep],
                           None if series.effort is None else series.effort[keep])
    return VectorSeries(series.topic, series.frame_id, series.stamp[keep], series.values[keep])


def series_part(series: RecordingSeries, start: float, end: float) -> RecordingSeries:
    """Every topic of ``series`` from ``start`` to before ``end`` (s)."""
    return RecordingSeries(series.source, _part(series.joint_states, start, end),
                           _part(series.wrench, start, end),
                           _part(series.joint_deflection, start, end),
                           _part(series.tracker, start, end), series.dropped, series.warnings)


def _topics_of(series: RecordingSeries) -> list:
    return [t for t in (series.joint_states, series.wrench, series.joint_deflection,
                        series.tracker) if t is not None]


def series_segments(series: RecordingSeries, segment_s: float, margin_s: float):
    """A recording read whole cut as :class:`SeriesStream` cuts it: ``(part, (start, end))``
    for the segments of ``segment_s`` from the wrench's first sample to the last sample of any
    topic, each part holding the samples from ``start - margin_s`` to before ``end +
    margin_s``."""
    origin = series.first
    last = max(float(t.stamp[-1]) for t in _topics_of(series) if len(t.stamp))
    number = 0
    while origin + number * segment_s <= last:
        start, end = origin + number * segment_s, origin + (number + 1) * segment_s
        yield series_part(series, start - margin_s, end + margin_s), (start, end)
        number += 1


class SeriesStream:
    """A weld's recording read a batch of chunks at a time (:class:`LogStream`), so that memory
    does not grow with its length: the topics of :func:`read_series`, cut into segments
    (:meth:`segments`) exactly as :func:`series_segments` cuts the file read whole.

    A first reading checks the topics (the refusals of :func:`read_series`), chooses each
    topic's clock over the whole file (:func:`clock_choice`, its median offset exact by
    :class:`fsw_ident.logs.quantiles.StreamQuantile`) and takes the file's SHA-256; the
    second decodes the batches and keeps each topic's samples only until the segments that
    need them are made. Samples are put in time order within the samples kept; one that comes
    after the segments that needed it were made (a topic recorded out of order by more than
    the margin) is left out and counted in a warning."""

    def __init__(self, path: str | Path, robot_joints: tuple[str, ...], robot_name: str,
                 topics: TopicNames = TopicNames(), time_source: str = "auto",
                 check_crc: bool = True):
        from fsw_ident.logs.mcap_reader import LogStream
        from fsw_ident.logs.quantiles import StreamQuantile
        self.path = Path(path)
        check_readable([self.path], "log")
        if time_source not in TIME_SOURCES:
            raise ValueError(f"time source {time_source!r} is not one of {TIME_SOURCES}")
        self.robot_joints, self.robot_name, self.topics = robot_joints, robot_name, topics
        self.check_crc = check_crc
        counts: dict[str, list] = {}
        with LogStream(self.path, _wanted(topics), check_crc) as stream:
            for batch in stream.batches():
                for name, decoded in batch.items():
                    for group in decoded.groups:
                        zero, total, offset = counts.setdefault(
                            name, [0, 0, StreamQuantile(0.5)])
                        counts[name][0] += int(np.count_nonzero(group.stamp == 0))
                        counts[name][1] += len(group.stamp)
                        offset.add(group.stamp - group.log_time)
            present, sha256 = stream.topics, stream.sha256
            self.warnings = list(stream.warnings)
        check_weld_topics(self.path, present, {name for name, c in counts.items() if c[1]},
                          topics)
        self.source = SourceFile(self.path, sha256, self.path.stat().st_size)
        self.use_log = {}
        for name, (zero, total, offset) in counts.items():
            median = offset.result()
            if median is None:                 # the median's rank lost: the whole topic's
                raise InputError(f"{self.path}: topic {name}: its stamps' offset from the log "
                                 "time changes too much to choose a clock in one reading; "
                                 "--time header or --time log chooses it")
            self.use_log[name], warning = clock_choice(time_source, name, zero, total, median)
            if warning:
                self.warnings.append(warning)
        self.dropped: dict[str, int] = {}
        self.first: float | None = None         # the wrench's first sample, s (segments')

    def _batch_series(self, batch) -> dict[str, object]:
        """One batch's samples of each topic, as :func:`read_series` makes a whole topic's."""
        t = self.topics
        out = {}
        for name, decoded in batch.items():
            groups = [g for g in decoded.groups if len(g.stamp)]
            if not groups or name not in self.use_log:
                continue
            stamps = [g.log_time if self.use_log[name] else g.stamp for g in groups]
            if name in (t.joint_states, t.joint_deflection):
                out[name] = joint_series(name, groups, stamps, self.dropped).for_joints(
                    tuple(self.robot_joints), self.robot_name)
            elif name in (t.wrench, t.tracker):
                payload = "wrench" if name == t.wrench else "point"
                frames = sorted({g.layout.frame_id for g in groups})
                stamp, (values,), left_out = sorted_finite(
                    np.concatenate(stamps), [np.concatenate([g.arrays[payload] for g in groups])])
                self.dropped[name] = self.dropped.get(name, 0) + left_out
                out[name] = VectorSeries(name, frames[0], stamp, values)
                if len(frames) > 1 or self._frames.setdefault(name, frames[0]) != frames[0]:
                    seen = ", ".join(sorted({*frames, self._frames[name]}))
                    raise InputError(f"topic {name}: header.frame_id changes within the "
                                     f"recording ({seen})")
        return out

    def segments(self, segment_s: float, margin_s: float):
        """``(part, (start, end))`` as :func:`series_segments` makes them of the file read
        whole, read a batch of chunks at a time."""
        from fsw_ident.logs.mcap_reader import LogStream
        t = self.topics
        names = [t.joint_states, t.wrench, t.joint_deflection, t.tracker]
        held: dict[str, list] = {}
        self._frames: dict[str, str] = {}
        late = 0
        origin = released = None
        latest: dict[str, float] = {}           # each topic's last sample so far
        number = 0
        with LogStream(self.path, _wanted(t), self.check_crc, digest=False,
                       crc_checked=True) as stream:
            batches = iter(stream.batches())
            ended = False
            while True:
                batch = next(batches, None)
                ended = batch is None
                for name, part in ({} if ended else self._batch_series(batch)).items():
                    if not len(part.stamp):
                        continue
                    if released is not None:
                        early = part.stamp < released
                        late += int(np.count_nonzero(early))
                        part = _part(part, released, np.inf)
                    held[name] = [_joined(held.get(name, []) + [part])]
                    latest[name] = max(latest.get(name, -np.inf), float(part.stamp[-1]))
                    if name == t.wrench and origin is None:
                        origin = self.first = float(part.stamp[0])
                if origin is None:
                    if ended:
                        break
                    continue
                reached = np.inf if ended else min(latest.values())
                while True:
                    start = origin + number * segment_s
                    end = start + segment_s
                    if start > max(latest.values()) or end + margin_s > reached:
                        break
                    whole = {name: parts[0] for name, parts in held.items()}
                    yield RecordingSeries(
                        self.source,
                        *[_part(whole.get(name), start - margin_s, end + margin_s)
                          for name in names], self.dropped, self.warnings), (start, end)
                    number += 1
                    released = start + segment_s - margin_s
                    held = {name: [_part(series, released, np.inf)]
                            for name, series in whole.items()}
                if ended:
                    break
        if late:
            self.warnings.append(f"{self.path}: {late} samples came after the segments that "
                                 "needed them (a topic recorded out of time order by more "
                                 f"than {margin_s:g} s) and were left out")
        for topic, count in self.dropped.items():
            if count:
                self.warnings.append(f"{self.path}: {topic}: dropped {count} samples with "
                                     "NaN, infinite or huge values")


def _joined(parts: list):
    """Held parts of one topic as one series in time order (a stable sort)."""
    first = parts[0]
    if len(parts) == 1:
        return first
    stamp = np.concatenate([p.stamp for p in parts])
    order = np.argsort(stamp, kind="stable") if np.any(np.diff(stamp) < 0) else slice(None)
    if isinstance(first, JointMatrix):
        effort = (None if any(p.effort is None for p in parts)
                  else np.concatenate([p.effort for p in parts])[order])
        return JointMatrix(first.topic, first.names, stamp[order],
                           np.concatenate([p.position for p in parts])[order], effort)
    return VectorSeries(first.topic, first.frame_id, stamp[order],
                        np.concatenate([p.values for p in parts])[order])
