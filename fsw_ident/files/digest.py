"""The SHA-256 of a file, as outputs record the files they came from (robot, sensor, cell and
stiffness files; a log's is taken while it is read, :class:`fsw_ident.logs.mcap_reader.LogStream`)."""

from __future__ import annotations

import hashlib
from pathlib import Path


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (hex), as recorded for sources and compared files."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
