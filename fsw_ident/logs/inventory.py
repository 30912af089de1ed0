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
    merged: dict[str, TopicEntry] = {}
    warnings: list[str] = []
    for path in paths:
        with LogStream(path, {}, check_crc, digest=False, timed=True) as stream:
            for _ in stream.batches():
                pass
            warnings += stream.warnings
            for info in stream.topics.values():
                seen = merged.get(info.topic)
                times = [t for t in (info.first_log_ns, info.last_log_ns,
                                     seen and seen.first_log_ns, seen and seen.last_log_ns)
                         if t is not None]
                merged[info.topic] = TopicEntry(
                    info.topic, seen.message_type if seen else info.message_type,
                    info.count + (seen.count if seen else 0),
                    min(times) if times else None, max(times) if times else None)
    return Inventory([merged[topic] for topic in sorted(merged)], warnings)
