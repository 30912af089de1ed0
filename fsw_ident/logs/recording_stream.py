"""Reading a recording a batch of chunks at a time, so that memory does not grow with the log.

The files are read twice, each time a batch of chunks at a time in time order
(:class:`fsw_ident.logs.mcap_reader.LogStream`):

1. the survey: every topic's messages counted and checked (frames, joint names), its clock
   chosen (header stamps or log time) and the statistics of the whole recording the plateau
   search needs: the joint states' median sample period (the pose search's window) and the
   wrench's noise level, both exact (:mod:`fsw_ident.logs.quantiles`);
2. the plateaus: poses are found as the joint states go by (:class:`PoseFinder`); the samples
   of every topic are kept from the start of a pose to its end only, the pose's steady
   segments and the robust means on them are computed, and its samples dropped. If the
   sorted blocks of the whole recording take at most :data:`KEPT_BYTES`, the survey keeps them
   and this reading takes them instead of the files: a short recording is decoded once. A
   longer one is read again, without comparing its CRCs again.

Each batch's samples are put in time order (a stable sort, as the reader that held whole topics
sorted them): the same order, as long as no batch of a topic starts before the previous one
ended. A topic that does, and a JointState topic whose messages name different joints or carry
NaN positions (several publishers, a dropped encoder), is held whole instead, as before; a
recording of such topics takes memory in proportion to them. The survey takes the clock, the
order and where each statistic's rank lies from the first batch; when the whole recording says
otherwise, it is read again knowing that.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.errors import InputError
from fsw_ident.logs.mcap_reader import LogStream
from fsw_ident.logs.mcap_topics import TopicInfo
from fsw_ident.logs.plateaus import (TRIM, PlateauSettings, Pose, PoseFinder, RobustMean,
                                Segmentation, choose_min_hold, noise_from, plateau_rows,
                                robust_means, second_differences, shortest_hold,
                                steady_segments, window_samples)
from fsw_ident.logs.quantiles import StreamQuantile
from fsw_ident.logs.recording import (TIME_SOURCES, PlateauStatistics, Recording, SourceFile,
                                 TopicNames, TopicSummary, check_advancing, check_joint_group,
                                 clock_choice, clock_mismatches, joined_series, joint_series,
                                 missing_joints, transform_series, uses_log_time, vector_series)

#: Readings the survey may take: one, one more for the topics found to need holding, two for
#: the clocks (a lost median offset, then a changed clock) and two for the lost statistics.
_ATTEMPTS = 8

#: The most bytes of sorted blocks the survey keeps for the plateau reading, which then reads
#: no file again: a recording of up to 16 min at the static-full rates (139 kB of blocks per
#: second of recording) is decompressed and decoded once. A longer one is read twice, its
#: blocks let go as soon as they pass this.
KEPT_BYTES = 128 << 20
#: Files larger than this in all are read twice from the start, nothing kept: blocks kept until
#: they pass :data:`KEPT_BYTES` would raise the memory's high-water mark for nothing (the 1 h
#: fit's peak: 442 MB, against 362 MB without; the static-full recordings take 1.26 bytes of
#: file per byte of blocks, the 15 min one 156 MB).
KEPT_FILES_BYTES = 2 * KEPT_BYTES


class _Again(Exception):
    """The survey's first look was wrong: read again with what it learnt."""


class _Held(Exception):
    """A topic found to need holding whole: the rest of this reading skips it."""


@dataclass
class _Hints:
    """What a survey learnt for the next: clocks (topic -> log time), topics to hold whole,
    the bins of the statistics' ranks, the files (with their SHA-256, from the first)."""

    clock: dict[str, bool] = field(default_factory=dict)
    held: set[str] = field(default_factory=set)
    bins: dict[tuple, tuple[int, int] | str] = field(default_factory=dict)
    sources: list[SourceFile] | None = None


def _quantile(hints: _Hints, key: tuple, probability: float,
              squares: bool = False) -> StreamQuantile:
    """The statistic ``key``'s quantile, with the bins a previous survey found for it."""
    return StreamQuantile(probability, hints.bins.get(key), squares=squares)


def _results(quantiles: dict[tuple, StreamQuantile], hints: _Hints) -> dict[tuple, float]:
    """The statistics' values; if the window lost any of their ranks, a new survey with the
    bins of every one lost (all found in one reading, not one reading each)."""
    values = {key: quantile.result() for key, quantile in quantiles.items()}
    lost = {key: quantiles[key].hint for key, value in values.items() if value is None}
    if lost:
        hints.bins.update(lost)
        raise _Again
    return values


class _Differences:
    """Differences of order ``order`` down a stream of blocks, across the blocks' seams."""

    def __init__(self, order: int):
        self.order, self.tail = order, None

    def add(self, values: np.ndarray) -> np.ndarray:
        rows = values if self.tail is None else np.concatenate([self.tail, values])
        self.tail = rows[-self.order:]
        if len(rows) <= self.order:
            return rows[:0]
        return np.diff(rows, axis=0) if self.order == 1 else second_differences(rows)


def _effort_kind(effort: np.ndarray) -> str:
    """What a group of JointState messages carry as efforts: ``"none"`` (no effort array),
    ``"finite"``, ``"not finite"`` (all NaN or infinite) or ``"partly"`` finite. As the reader
    that held whole topics: a topic with some messages without efforts has no efforts, one
    whose efforts are all finite has them, and one with some finite efforts and some not (and
    none missing) is held whole (its joints' efforts are then read one by one)."""
    if not effort.shape[1]:
        return "none"
    finite = np.isfinite(effort)
    return "finite" if finite.all() else "not finite" if not finite.any() else "partly"


class _Topic:
    """One topic as it is read: its clock, order and checks, and its samples as sorted
    blocks (``(stamp, values)``; a JointState topic's values are ``(position, effort)``)."""

    def __init__(self, topic: str, payload: str | None, hints: _Hints, mode: str):
        self.topic, self.payload, self.mode = topic, payload, mode
        self.held = topic in hints.held
        self.use_log = hints.clock.get(topic)
        self.hints = hints
        self.groups: list[tuple[int, list]] = []          # held: (file, messages) in turn
        self.zero = self.total = 0
        self.offset = _quantile(hints, ("offset", topic), 0.5)
        self.frames: set[str] = set()
        self.names: tuple[str, ...] | None = None
        self.efforts: set[str] = set()    # of its messages' efforts: see _effort_kind
        self.last = -np.inf
        self.count, self.first, self.final, self.zero_steps, self.dropped = 0, np.inf, -np.inf, 0, 0
        self.newly_held = False       # found in this reading: its samples so far are not kept

    def _hold(self) -> None:
        self.hints.held.add(self.topic)
        raise _Held

    def survey(self, groups: list[cdr.DecodedGroup], file: int):
        """Count and check a batch's messages (of the ``file``-th file given); its sorted
        block, or None if held."""
        header = np.concatenate([g.stamp for g in groups])
        log = np.concatenate([g.log_time for g in groups])
        zero = int(np.count_nonzero(header <= 0))
        self.total += len(header)
        self.zero += zero
        self.offset.add(header - log)
        for group in groups:
            if self.payload is None:
                check_joint_group(self.topic, group)
            else:
                self.frames.add(group.layout.frame_id)
        if self.use_log is None:
            self.use_log = uses_log_time(self.mode, zero, float(np.median(header - log)))
        if self.held:
            self.groups.append((file, groups))
            return None
        if self.newly_held:
            return None
        try:
            block = self.block(groups)
        except _Held:
            self.newly_held = True
            return None
        stamp = block[0]
        if len(stamp):
            self.zero_steps += int(np.count_nonzero(np.diff(stamp) == 0)) + int(
                self.count > 0 and stamp[0] == self.final)
            self.count += len(stamp)
            self.first, self.final = min(self.first, stamp[0]), stamp[-1]
        return block

    def block(self, groups: list[cdr.DecodedGroup]):
        """A batch's samples on the topic's clock, finite, in time order."""
        stamp = np.concatenate([g.log_time if self.use_log else g.stamp for g in groups])
        if self.payload is None:
            names = groups[0].layout.names
            self.names = self.names or names
            if any(g.layout.names != self.names for g in groups):
                self._hold()
            position = np.concatenate([g.arrays["position"] for g in groups])
            if not np.all(np.isfinite(position)):
                self._hold()
            kinds = {_effort_kind(g.arrays["effort"]) for g in groups}
            self.efforts |= kinds
            if "none" not in self.efforts and ("partly" in kinds
                                               or self.efforts == {"finite", "not finite"}):
                self._hold()
            effort = (np.concatenate([g.arrays["effort"] for g in groups])
                      if self.efforts == {"finite"} else None)
            values = (position, effort)
        else:
            values = np.concatenate([g.arrays[self.payload] for g in groups])
            finite = np.all(np.isfinite(values), axis=1)
            if not finite.all():
                self.dropped += int(np.count_nonzero(~finite))
                stamp, values = stamp[finite], values[finite]
            values = (values,)
        if len(stamp) and stamp.min() < self.last:
            self._hold()                  # this batch starts before the last one ended
        if np.any(np.diff(stamp) < 0):
            order = np.argsort(stamp, kind="stable")
            stamp = stamp[order]
            values = tuple(None if v is None else v[order] for v in values)
        if len(stamp):
            self.last = stamp[-1]
        return stamp, values

    @property
    def has_effort(self) -> bool:
        return self.efforts == {"finite"}

    def choose_clock(self, offset: float, warnings: list[str],
                     offsets: dict[str, float]) -> bool:
        """Check the clock taken from the first batch against the whole topic's (its median
        offset of header stamps from log times, s); False if it was the wrong one."""
        self.offset = None                    # its values are not needed any more
        use_log, warning = clock_choice(self.mode, self.topic, self.zero, self.total, offset)
        if use_log != self.use_log:
            self.hints.clock[self.topic] = use_log
            return False
        if warning:
            warnings.append(warning)
        if not use_log:
            offsets[self.topic] = offset
        return True

    def check(self) -> None:
        """Refuse a streamed topic with no finite sample or whose times do not advance."""
        check_advancing(self.topic, self.count, self.dropped, self.zero_steps)


class _Kept:
    """The sorted blocks of every batch the survey reads, ``{topic: block}`` in turn, while
    they add up to at most ``budget`` bytes; once they pass it, or if the files take more than
    :data:`KEPT_FILES_BYTES` (``files_bytes``), none (``batches`` None)."""

    def __init__(self, budget: int, files_bytes: int):
        self.budget, self.size = budget, 0
        self.batches: list[dict[str, tuple]] | None = (
            [] if files_bytes <= KEPT_FILES_BYTES else None)

    def add(self, blocks: dict[str, tuple]) -> None:
        if self.batches is None:
            return
        self.size += sum(block[0].nbytes + sum(v.nbytes for v in block[1] if v is not None)
                         for block in blocks.values())
        if self.size > self.budget:
            self.batches = None
        else:
            self.batches.append(blocks)

    def take(self):
        """The kept batches in turn, each let go once taken."""
        batches, self.batches = self.batches[::-1], []
        while batches:
            yield batches.pop()


@dataclass
class _Survey:
    """What the first reading found."""

    topics: dict[str, _Topic]
    present: dict[str, tuple[str, int]]
    warnings: list[str]
    sources: list[SourceFile]
    transforms: list
    held: dict[str, tuple]              # topic -> its whole sorted block (held topics)
    summaries: dict[str, TopicSummary]
    dropped: dict[str, int]
    pose_topic: str
    pose_columns: list[int] | None      # columns of the pose joints (None: wrench only)
    pose_joints: tuple[str, ...]
    window: int                         # of the pose search, samples of the pose topic
    pose_count: int                     # samples of the pose topic
    noise: np.ndarray
    kept: _Kept


def read_recording(paths: list[str | Path], topics: TopicNames = TopicNames(),
                   require_deflection: bool = True, require_joints: bool = True,
                   time_source: str = "auto", check_crc: bool = True,
                   robot_joints: tuple[str, ...] | None = None, robot_name: str = "",
                   settings: PlateauSettings = PlateauSettings(),
                   other_joints: bool = False,
                   robot_frames: frozenset[str] = frozenset()) -> Recording:
    """Read the log contract's topics from one or more MCAP files, a batch of chunks at a time
    (see the module docstring), and find the poses and plateaus of the test.

    Poses are found on ``robot_joints`` (default: every joint of the joint states); a robot
    joint the joint states lack is refused, unless ``other_joints``: then poses are found on
    the joints there are. ``time_source``: ``auto`` (header stamps unless missing or on another
    clock), ``header`` or ``log`` (see :mod:`fsw_ident.logs.recording`). ``check_crc``: a file
    whose CRCs do not match is refused (default), or read with a warning. ``robot_frames``: the
    robot model's frames; tf transforms between two of them (the robot's own motion, as
    robot_state_publisher broadcasts it) are not kept, as nothing reads them.
    """
    if not paths:
        raise InputError("no log files given")
    paths = [Path(path) for path in paths]
    if time_source not in TIME_SOURCES:
        raise ValueError(f"time source {time_source!r} is not one of {TIME_SOURCES}")
    hints = _Hints()
    order = _time_order(paths, topics.types(), check_crc)
    for _ in range(_ATTEMPTS):
        try:
            survey = _survey(paths, order, topics, require_deflection, require_joints,
                             time_source, check_crc, robot_joints, robot_name, other_joints,
                             settings, hints, robot_frames)
            break
        except _Again:
            continue
    else:
        raise InputError(f"{paths[0]}: the recording's statistics did not settle in "
                         f"{_ATTEMPTS} readings (its topics change their clocks, order or "
                         "noise too often)")
    statistics = _plateaus(paths, order, topics, check_crc, survey, robot_joints, robot_name,
                           settings)
    summaries = survey.summaries
    recording = Recording(
        joint_states=summaries.get(topics.joint_states), wrench=summaries[topics.wrench],
        joint_deflection=summaries.get(topics.joint_deflection),
        tracker=summaries.get(topics.tracker), sources=survey.sources, topics=survey.present,
        plateaus=statistics, pose_joints=survey.pose_joints, dropped=survey.dropped,
        warnings=survey.warnings, transforms=survey.transforms,
        time_source={topic: "log" if t.use_log else "header" for topic, t in
                     survey.topics.items()})
    for topic, count in survey.dropped.items():
        if count:
            recording.warnings.append(f"{topic}: dropped {count} samples with NaN or infinite "
                                      "values")
    return recording


def _survey(paths, order: list[int], topics: TopicNames, require_deflection, require_joints, mode, check_crc,
            robot_joints, robot_name, other_joints, settings, hints: _Hints,
            robot_frames: frozenset[str]) -> _Survey:
    wanted = topics.types()
    payloads = {topics.joint_states: None, topics.wrench: "wrench",
                topics.joint_deflection: None, topics.tracker: "point"}
    state = {topic: _Topic(topic, payload, hints, mode) for topic, payload in payloads.items()}
    tf_groups: dict[str, list] = {topics.tf: [], topics.tf_static: []}
    periods = {topic: _quantile(hints, ("period", topic), 0.5)
               for topic in (topics.joint_states, topics.wrench)}
    wrench_median = [_quantile(hints, ("median", k), 0.5) for k in range(6)]
    wrench_trim = [_quantile(hints, ("trim", k), 1 - TRIM, squares=True) for k in range(6)]
    steps = {topic: _Differences(1) for topic in periods}
    seconds = _Differences(2)
    infos: list[dict[str, TopicInfo]] = [{} for _ in paths]
    warnings: list[list[str]] = [[] for _ in paths]
    sources: list[SourceFile | None] = [None] * len(paths)
    digest = hints.sources is None          # the files' SHA-256 in the first reading only
    kept = _Kept(KEPT_BYTES, sum(Path(path).stat().st_size for path in paths))
    for number in order:
        with LogStream(paths[number], wanted, check_crc, digest=digest) as stream:
            for batch in stream.batches():
                blocks = {}
                for topic, decoded in batch.items():
                    if topic in tf_groups:       # kept as compact series, batch by batch
                        tf_groups[topic].append((number, transform_series(
                            topic, decoded.groups, robot_frames)))
                        continue
                    block = state[topic].survey(decoded.groups, number)
                    if topic == topics.joint_states:
                        periods.pop(topics.wrench, None)    # the poses' topic: not the wrench
                    if block is None:
                        continue
                    blocks[topic] = block
                    if topic in periods:
                        periods[topic].add(steps[topic].add(block[0]))
                    if topic == topics.wrench:
                        _noise_statistics(seconds.add(block[1][0]), wrench_median, wrench_trim)
                kept.add(blocks)
            infos[number] = stream.topics
            warnings[number] = stream.warnings
            sources[number] = (SourceFile(stream.path, stream.sha256, stream.size) if digest
                               else hints.sources[number])
    hints.sources = sources
    warnings = [warning for file_warnings in warnings for warning in file_warnings]
    tf_groups = {topic: _in_file_order(parts) for topic, parts in tf_groups.items()}
    present: dict[str, tuple[str, int]] = {}
    for info in infos:
        for name, topic_info in info.items():
            kind, count = present.get(name, (topic_info.message_type, 0))
            present[name] = (kind, count + topic_info.count)
    where = paths[0] if len(paths) == 1 else f"{len(paths)} log files"

    def has(topic):
        return present.get(topic, ("", 0))[1] > 0

    def require(topic):
        if not has(topic):
            listed = ", ".join(f"{name} ({kind})" for name, (kind, _) in sorted(present.items()))
            raise InputError(f"{where}: no messages on topic {topic} "
                             f"(topics present: {listed or 'none'})")

    if require_joints:
        require(topics.joint_states)
    require(topics.wrench)
    if require_deflection and not (has(topics.joint_deflection) or has(topics.tracker)):
        require(topics.joint_deflection)
    read = {topic: t for topic, t in state.items() if has(topic)}
    if any(t.newly_held for t in read.values()):
        raise _Again                  # read again, holding them from the start
    offsets: dict[str, float] = {}
    found = _results({("offset", topic): t.offset for topic, t in read.items()}, hints)
    chosen = [t.choose_clock(found[("offset", topic)], warnings, offsets)
              for topic, t in read.items()]
    if not all(chosen):
        raise _Again
    held, summaries, dropped = {}, {}, {}
    for topic, t in read.items():
        if t.held:
            held[topic], summaries[topic] = _held(t, dropped)
        else:
            t.check()
            dropped[topic] = t.dropped
            summaries[topic] = TopicSummary(topic, next(iter(sorted(t.frames)), ""), t.count,
                                            float(t.first), float(t.final), t.names or ())
    for topic in (topics.wrench, topics.tracker):
        if topic in read and len(read[topic].frames) > 1:
            raise InputError(f"{topic}: header.frame_id changes within the recording "
                             f"({', '.join(sorted(read[topic].frames))})")
    warnings += clock_mismatches(offsets)
    pose_topic = topics.joint_states if topics.joint_states in read else topics.wrench
    pose_joints, columns = (), None
    if pose_topic == topics.joint_states:
        names = summaries[pose_topic].names
        pose_joints = tuple(robot_joints) if robot_joints is not None else names
        error = missing_joints(pose_topic, pose_joints, names, robot_name)
        if error and not other_joints:
            raise InputError(error)
        if error:
            pose_joints = names
        columns = [names.index(name) for name in pose_joints]
    # the statistics of held topics: from their whole blocks
    period = periods[pose_topic]
    if pose_topic in held:
        held[pose_topic] = _pose_block(held[pose_topic], columns)
        period.add(np.diff(held[pose_topic][0]))
    if topics.wrench in held:
        _noise_statistics(second_differences(held[topics.wrench][1][0]), wrench_median,
                          wrench_trim)
    stamp = held[pose_topic][0] if pose_topic in held else None
    pose_summary = summaries[pose_topic]
    count, first, last = ((len(stamp), stamp[0], stamp[-1]) if stamp is not None else
                          (pose_summary.count, pose_summary.first, pose_summary.last))
    wanted = {("period", pose_topic): period} if count > 1 else {}
    wrench_count = summaries[topics.wrench].count
    if wrench_count >= 4:
        wanted.update({("median", k): q for k, q in enumerate(wrench_median)})
        wanted.update({("trim", k): q for k, q in enumerate(wrench_trim)})
    found = _results(wanted, hints)
    step = found[("period", pose_topic)] if count > 1 else 1.0
    window = window_samples(step, count, settings.still_window_s, first, last)  # or refuses
    if wrench_count < 4:
        noise = np.full(6, np.inf)
    else:
        medians = np.array([found[("median", k)] for k in range(6)])
        limits = [found[("trim", k)] for k in range(6)]
        trimmed = [q.square_sum_at_most(limit) for q, limit in zip(wrench_trim, limits)]
        noise = noise_from(medians, np.array([t[0] for t in trimmed]),
                           np.array([t[1] for t in trimmed]))
    transforms = [series for topic in (topics.tf, topics.tf_static) if has(topic)
                  for series in joined_series(tf_groups[topic])]
    return _Survey(read, present, warnings, sources, transforms, held, summaries, dropped,
                   pose_topic, columns, pose_joints, window, count, noise, kept)


def _time_order(paths: list[Path], wanted: dict[str, str], check_crc: bool) -> list[int]:
    """The files' numbers in the order of their first log times (a file with neither a summary
    nor a complete chunk last, in the order given)."""
    if len(paths) == 1:
        return [0]
    starts = []
    for path in paths:
        with LogStream(path, wanted, check_crc, digest=False) as stream:
            starts.append(stream.first_log_time())
    return sorted(range(len(paths)), key=lambda k: (starts[k] is None, starts[k] or 0, k))


def _in_file_order(parts: list[tuple[int, list]]) -> list:
    """Groups read file by file in time order, put in the order the files were given (as the
    reader that held whole recordings concatenated them)."""
    return [group for _, groups in sorted(parts, key=lambda part: part[0]) for group in groups]


def _noise_statistics(second: np.ndarray, medians, trims) -> None:
    """Feed the wrench's absolute second differences (N, 6) to the noise statistics."""
    for k in range(6):
        medians[k].add(second[:, k])
        trims[k].add(second[:, k])


def _held(t: _Topic, dropped: dict[str, int]):
    """A held topic's whole sorted block and summary, as the in-memory reader made them."""
    groups = _in_file_order(t.groups)
    stamps = [g.log_time if t.use_log else g.stamp for g in groups]
    if t.payload is None:
        series = joint_series(t.topic, groups, stamps, dropped)
        return ("joints", series), TopicSummary(t.topic, "", len(series.stamp),
                                                float(series.stamp[0]), float(series.stamp[-1]),
                                                series.names)
    series = vector_series(t.topic, groups, stamps, t.payload, dropped)
    return ((series.stamp, (series.values,)),
            TopicSummary(t.topic, series.frame_id, len(series.stamp), float(series.stamp[0]),
                         float(series.stamp[-1])))


def _pose_block(held, columns):
    """A held topic's block for the poses: a JointState topic on the pose joints (columns of
    its names)."""
    if held[0] != "joints":
        return held
    return _joint_block(held[1], tuple(held[1].names[k] for k in columns))


def _joint_block(series, joints: tuple[str, ...]):
    matrix = series.for_joints(joints, "")
    return matrix.stamp, (matrix.position, matrix.effort)


class _Buffer:
    """A topic's samples from the start of the earliest pose not done yet; ``final``: the time
    of the topic's last sample (s, from the survey), after which it has nothing more to give."""

    def __init__(self, width: int, final: float = np.inf):
        self.width, self.final = width, final
        self.stamps: list[np.ndarray] = []
        self.values: list[np.ndarray] = []
        self.last = -np.inf
        self.finished = False

    def add(self, stamp: np.ndarray, values: np.ndarray) -> None:
        if len(stamp):
            self.stamps.append(stamp)
            self.values.append(values)
            self.last = float(stamp[-1])

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self.stamps) != 1:
            self.stamps = [np.concatenate(self.stamps) if self.stamps else np.zeros(0)]
            self.values = [np.concatenate(self.values) if self.values else
                           np.zeros((0, self.width))]
        return self.stamps[0], self.values[0]

    def passed(self, time: float) -> bool:
        return self.finished or self.last > time or self.last >= self.final

    def trim(self, time: float) -> None:
        """Drop the samples before ``time``."""
        stamp, values = self.arrays()
        first = int(np.searchsorted(stamp, time, side="left"))
        if first:
            self.stamps, self.values = [stamp[first:]], [values[first:]]


def _plateaus(paths: list[Path], order: list[int], topics: TopicNames, check_crc: bool,
              survey: _Survey, robot_joints, robot_name: str,
              settings: PlateauSettings) -> PlateauStatistics:
    """The second reading: poses, their steady segments and the robust means on them."""
    read, held = survey.topics, survey.held
    finder = PoseFinder(survey.window, survey.pose_count, settings)
    joints = survey.pose_joints
    def last(topic):
        return survey.summaries[topic].last

    buffers = {topics.wrench: _Buffer(6, last(topics.wrench))}
    columns: dict[str, list[int] | None] = {}
    deflection_error = None
    if topics.joint_deflection in read:
        names = survey.summaries[topics.joint_deflection].names
        wanted = tuple(robot_joints) if robot_joints is not None else joints
        deflection_error = missing_joints(topics.joint_deflection, wanted, names, robot_name)
        if not deflection_error:
            columns[topics.joint_deflection] = [names.index(name) for name in wanted]
            buffers[topics.joint_deflection] = _Buffer(len(wanted), last(topics.joint_deflection))
            if topics.joint_deflection in held:
                held[topics.joint_deflection] = _joint_block(held[topics.joint_deflection][1],
                                                             wanted)
                columns[topics.joint_deflection] = list(range(len(wanted)))
    if topics.tracker in read:
        buffers[topics.tracker] = _Buffer(3, last(topics.tracker))
    effort = None
    pose_js = survey.pose_columns is not None
    if pose_js:
        states = read[topics.joint_states]
        has_effort = (held[topics.joint_states][1][1] is not None
                      if topics.joint_states in held else states.has_effort)
        if has_effort:
            effort = _Buffer(len(joints), last(topics.joint_states))
    pose_columns = (list(range(len(joints))) if topics.joint_states in held
                    else survey.pose_columns)

    def feed(topic, block):
        stamp, values = block
        if topic == survey.pose_topic:
            finder.add(stamp, values[0][:, pose_columns] if pose_js
                       else np.zeros((len(stamp), 1)))
            if effort is not None:
                effort.add(stamp, values[1][:, pose_columns])
        if topic in buffers:
            chosen = columns.get(topic)
            buffers[topic].add(stamp, values[0] if chosen is None else values[0][:, chosen])

    everyone = list(buffers.values()) + ([effort] if effort is not None else [])
    results: list[tuple] = []
    floor = shortest_hold(settings)

    def process(final: bool) -> None:
        while len(results) < len(finder.poses):
            pose = finder.poses[len(results)]
            if not (final or all(b.passed(pose.end) for b in everyone)):
                break
            results.append(_pose_statistics(pose, buffers[topics.wrench], buffers, effort,
                                            topics, survey.noise, floor, settings))
        waiting = [p.start for p in finder.poses[len(results):]]
        keep = min([finder.keep_from()] + waiting)
        for buffer in everyone:
            buffer.trim(keep)

    for topic, block in held.items():
        feed(topic, block)
    for topic in held:
        for buffer in ([buffers.get(topic)] + ([effort] if topic == topics.joint_states else [])):
            if buffer is not None:
                buffer.finished = True
    streamed = {topic for topic in read if topic not in held}
    if streamed and survey.kept.batches is not None:     # the whole recording, from the survey
        for blocks in survey.kept.take():
            for topic, block in blocks.items():
                feed(topic, block)
            process(final=False)
    elif streamed:
        for t in read.values():
            t.last = -np.inf
        for number in order:
            with LogStream(paths[number], topics.types(), check_crc, digest=False,
                           crc_checked=True) as stream:
                for batch in stream.batches():
                    for topic, decoded in batch.items():
                        if topic in streamed:
                            feed(topic, read[topic].block(decoded.groups))
                    process(final=False)
    finder.finish()
    for buffer in everyone:
        buffer.finished = True
    process(final=True)
    return _assemble(finder.poses, results, survey.noise, settings, deflection_error,
                     {topic: b.width for topic, b in buffers.items()},
                     None if effort is None else effort.width, topics)


def _pose_statistics(pose: Pose, wrench: _Buffer, buffers, effort, topics, noise, floor,
                     settings: PlateauSettings):
    """A pose's steady segments, those that may be plateaus (held at least ``floor``) and
    the robust means of every topic on them."""
    stamp, values = wrench.arrays()
    segments = steady_segments(stamp, values, pose.start, pose.end, noise, settings)
    candidates = [(begin, finish) for begin, finish in segments if finish - begin >= floor]
    spans = np.array([(begin + settings.trim_s, finish - settings.trim_s)
                      for begin, finish in candidates], dtype=float).reshape(-1, 2)
    means = {topics.wrench: robust_means(stamp, values, spans, settings.spike_sigma,
                                         floor=noise)}
    for topic, buffer in buffers.items():
        if topic != topics.wrench:
            means[topic] = robust_means(*buffer.arrays(), spans, settings.spike_sigma)
    if effort is not None:
        means["effort"] = robust_means(*effort.arrays(), spans, settings.spike_sigma)
    return segments, np.array([finish - begin for begin, finish in candidates]), means


def _stack(means: list[RobustMean], selected: list[np.ndarray], width: int) -> RobustMean:
    def join(name, shape, dtype):
        parts = [getattr(m, name)[rows] for m, rows in zip(means, selected)]
        return np.concatenate(parts) if parts else np.zeros(shape, dtype=dtype)
    return RobustMean(join("mean", (0, width), float), join("se", (0, width), float),
                      join("used", (0,), int), join("rejected", (0,), int))


def _assemble(poses, results, noise, settings, deflection_error, widths, effort_width,
              topics: TopicNames) -> PlateauStatistics:
    """The plateaus of the whole recording, once the minimum hold is chosen."""
    steady = [segments for segments, _, _ in results]
    min_hold, notes = choose_min_hold(steady, settings)
    pose_index, spans, reference = plateau_rows(poses, steady, min_hold, settings)
    selected = [lengths >= min_hold if len(lengths) else np.zeros(0, dtype=bool)
                for _, lengths, _ in results]

    def of(topic, width):
        return _stack([means[topic] for _, _, means in results], selected, width)

    segmentation = Segmentation(poses, noise, pose_index, spans, reference,
                                of(topics.wrench, 6),
                                [[finish - begin for begin, finish in segments]
                                 for segments in steady], min_hold, notes)
    return PlateauStatistics(
        segmentation,
        of(topics.joint_deflection, widths[topics.joint_deflection])
        if topics.joint_deflection in widths else None,
        of(topics.tracker, 3) if topics.tracker in widths else None,
        None if effort_width is None else of("effort", effort_width), deflection_error)
