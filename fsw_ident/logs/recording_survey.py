"""The survey, the first reading of a recording (see :mod:`fsw_ident.logs.recording_stream`):
every topic's messages counted and checked, its clock chosen, the statistics of the whole
recording the plateau search needs, and the sorted blocks kept for the plateau reading while
they fit in :data:`KEPT_BYTES`.

May import: numpy, :mod:`fsw_ident.errors`, :mod:`fsw_ident.logs.mcap_reader`,
:mod:`fsw_ident.logs.mcap_topics`, :mod:`fsw_ident.logs.plateaus`,
:mod:`fsw_ident.logs.quantiles`, :mod:`fsw_ident.logs.recording`,
:mod:`fsw_ident.logs.recording_topic`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError, MissingTopic
from fsw_ident.logs.mcap_reader import LogStream
from fsw_ident.logs.mcap_topics import TopicInfo
from fsw_ident.logs.plateaus import TRIM, noise_from, second_differences, window_samples
from fsw_ident.logs.quantiles import StreamQuantile
from fsw_ident.logs.recording import (DEFLECTION_NEEDED, SourceFile, TopicNames, TopicSummary,
                                      clock_mismatches, joined_series, joint_series,
                                      missing_joints, transform_series, vector_series)
from fsw_ident.logs.recording_topic import _Hints, _quantile, _Topic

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


def _survey(paths, order: list[int], topics: TopicNames, require_deflection, require_joints,
            mode, check_crc, robot_joints, robot_name, other_joints, settings, hints: _Hints,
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

    def require(topic, need=""):
        if not has(topic):
            listed = ", ".join(f"{name} ({kind or 'no schema'})"
                               for name, (kind, _) in sorted(present.items()))
            raise MissingTopic(f"{where}: no messages on topic {topic} "
                               f"(topics present: {listed or 'none'})" + need)

    if require_joints:
        require(topics.joint_states)
    require(topics.wrench)
    if require_deflection and not (has(topics.joint_deflection) or has(topics.tracker)):
        require(topics.joint_deflection, ": " + DEFLECTION_NEEDED.format(
            joint=topics.joint_deflection, tracker=topics.tracker))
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
