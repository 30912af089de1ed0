"""One topic of a recording as the streamed reading reads it (:class:`_Topic`): its clock, order
and checks, and its samples as sorted blocks a batch at a time, or held whole; and what one
survey learnt for the next (:class:`_Hints`).

May import: numpy, :mod:`fsw_ident.logs.cdr`, :mod:`fsw_ident.logs.quantiles`,
:mod:`fsw_ident.logs.recording`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.logs.quantiles import StreamQuantile
from fsw_ident.logs.recording import (SourceFile, check_advancing, check_joint_group, clock_choice,
                                      usable, uses_log_time)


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


def _effort_kind(effort: np.ndarray) -> str:
    """What a group of JointState messages carry as efforts: ``"none"`` (no effort array),
    ``"finite"``, ``"not finite"`` (all NaN or infinite) or ``"partly"`` finite. As the reader
    that held whole topics: a topic with some messages without efforts has no efforts, one
    whose efforts are all finite has them, and one with some finite efforts and some not (and
    none missing) is held whole (its joints' efforts are then read one by one)."""
    if not effort.shape[1]:
        return "none"
    finite = usable(effort)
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
            if not np.all(usable(position)):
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
            finite = np.all(usable(values), axis=1)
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
