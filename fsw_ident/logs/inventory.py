"""What recordings hold, whatever they were recorded for (as ``ros2 bag info`` lists it): every
topic with its message type, message count, the log times of its first and last message and its
mean rate. Read from the files' indexes where they have them, without decoding a message.

May import: numpy, :mod:`fsw_ident.logs.mcap_reader`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from fsw_ident.logs.mcap_reader import LogStream


@dataclass(frozen=True)
class TopicEntry:
    """One topic over the files read: ``first_log_ns`` and ``last_log_ns`` are the recorder's
    log times (ns since the epoch) of its first and last message (None without messages)."""

    topic: str
    message_type: str
    count: int
    first_log_ns: int | None
    last_log_ns: int | None

    @property
    def rate_hz(self) -> float | None:
        """Messages per second between the first and the last (None below two messages)."""
        if self.count < 2 or self.last_log_ns == self.first_log_ns:
            return None
        return (self.count - 1) / (1e-9 * (self.last_log_ns - self.first_log_ns))

    def document(self) -> dict:
        """The JSON-ready entry (log times in ns and in s)."""
        return {"topic": self.topic, "type": self.message_type, "count": self.count,
                "first_log_time_ns": self.first_log_ns, "last_log_time_ns": self.last_log_ns,
                "first_log_time_s": None if self.first_log_ns is None else 1e-9 * self.first_log_ns,
                "last_log_time_s": None if self.last_log_ns is None else 1e-9 * self.last_log_ns,
                "rate_hz": self.rate_hz}


@dataclass(frozen=True)
class Inventory:
    """The topics of one or more files, sorted by name, and what the reading warned about."""

    topics: list[TopicEntry]
    warnings: list[str]


def recording_inventory(paths: Sequence[str | Path], check_crc: bool = True) -> Inventory:
    """Every topic of the MCAP files ``paths`` (a damaged file is refused as every reading
    refuses it)."""
    infos: dict[str, list] = {}
    warnings: list[str] = []
    for path in paths:
        with LogStream(path, {}, check_crc, digest=False, timed=True) as stream:
            for _ in stream.batches():          # nothing is decoded: the counts and times
                pass
            warnings += stream.warnings
            for info in stream.topics.values():
                infos.setdefault(info.topic, []).append(info)
    entries = []
    for topic in sorted(infos):
        parts = infos[topic]
        firsts = [i.first_log_ns for i in parts if i.first_log_ns is not None]
        lasts = [i.last_log_ns for i in parts if i.last_log_ns is not None]
        entries.append(TopicEntry(topic, parts[0].message_type, sum(i.count for i in parts),
                                  min(firsts, default=None), max(lasts, default=None)))
    return Inventory(entries, warnings)
