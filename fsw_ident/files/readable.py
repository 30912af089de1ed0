"""Input files checked before any work: each exists, is a file and can be read, or one line
names it and what is wrong; and an input file read by the same rule (every loader of the
toolkit's own formats reads through :func:`read_input`), and the number check every loader
makes of the values it reads (:func:`is_number`)."""

from __future__ import annotations

import math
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


def read_input(path: str | Path, what: str) -> bytes:
    """The bytes of the input file ``path``; InputError naming it (``what`` says which input:
    ``protocol``, ``sensor calibration``, ...) when it is missing, a folder or unreadable."""
    path = Path(path)
    check_readable([path], what)
    try:
        return path.read_bytes()
    except OSError as error:
        raise InputError(f"{what} {str(path)[:80]}: cannot be read "
                         f"({os.strerror(error.errno or 0).lower()})") from None


def is_number(value, largest: float = math.inf) -> bool:
    """Whether a value read from an input file is a number: an int or a float (a boolean is
    none), finite, at most ``largest`` in magnitude."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and abs(value) <= largest)
