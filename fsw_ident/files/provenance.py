"""What outputs record of the files they came from (robot, sensor, cell and stiffness files): the
SHA-256 of the bytes (a log's is taken while it is read,
:class:`fsw_ident.logs.mcap_reader.LogStream`) and the path as the output's folder sees it."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (hex), as recorded for sources and compared files."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def path_seen_from(folder: Path | None, path: Path) -> str:
    """``path`` as an output folder's files record it: relative to ``folder`` when it lies in
    the folder or beside it (in its parent's tree: the folder moves with its inputs, as a demo
    or a project folder does), absolute otherwise (a shipped or system file, which stays, or
    any file when there is no output folder yet: ``folder`` None)."""
    if folder is None:
        return str(Path(path).resolve())
    path, folder = Path(path).absolute(), Path(folder).absolute()
    if path.is_relative_to(folder.parent):
        return os.path.relpath(path, folder)
    return str(path.resolve())
