"""Input files checked before any work: each exists, is a file and can be read, or one line
names it and what is wrong."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from fsw_ident.errors import InputError


def check_readable(paths: Sequence[Path], what: str) -> None:
    """InputError (one line naming the file) unless every path is a file this process can read;
    checked before anything is computed or any output is considered."""
    for path in paths:
        try:
            path.stat()
        except FileNotFoundError:
            raise InputError(f"{what} {path}: no such file") from None
        except OSError as error:              # a name too long, a loop of links, ...
            raise InputError(f"{what} {str(path)[:80]}: cannot be read "
                             f"({os.strerror(error.errno or 0).lower()})") from None
        if path.is_dir():
            raise InputError(f"{what} {path}: is a folder, not a file")
        if not os.access(path, os.R_OK):
            raise InputError(f"{what} {path}: cannot be read (permission denied)")
