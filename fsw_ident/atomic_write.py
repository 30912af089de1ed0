"""Write files and folders so that a reader sees the old content or the new, never half of it."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from fsw_ident.errors import InputError


def write_text_atomic(path: str | Path, text: str, overwrite: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically: see :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"), overwrite)


def write_bytes_atomic(path: str | Path, data: bytes, overwrite: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    With ``overwrite=False`` an existing file is never replaced (InputError instead), and the
    check and the rename are one step (a hard link), so two writers cannot both succeed.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"cannot write {path}: folder {path.parent} does not exist")
    if not overwrite and path.exists():
        raise InputError(f"{path} exists already; it is never overwritten, choose another name")
    fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)          # as an ordinary new file, not mkstemp's 0600
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        if overwrite:
            os.replace(temporary, path)
        else:
            try:
                os.link(temporary, path)
            except FileExistsError:
                raise InputError(f"{path} exists already; it is never overwritten, "
                                 "choose another name") from None
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return path


def check_new_folder(path: str | Path, option: str = "--out") -> None:
    """InputError unless ``path`` can become a new output folder: absent or empty, its parent
    an existing folder. ``option`` names the flag to change in the message."""
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise InputError(f"{path} exists and is not an empty folder; it is never written over, "
                         f"choose another {option}")
    if not path.parent.is_dir():
        raise InputError(f"cannot write {path}: folder {path.parent} does not exist")


def build_folder_atomic(path: str | Path, fill: Callable[[Path], None]) -> Path:
    """Build the folder ``path`` atomically: ``fill(temporary)`` writes into a new temporary
    sibling, which is then renamed to ``path`` (absent or empty: see :func:`check_new_folder`).
    On any error the temporary folder is removed, so a reader sees a complete folder or none."""
    path = Path(path)
    check_new_folder(path)
    temporary = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        fill(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o777 & ~umask)   # as an ordinary new folder, not mkdtemp's 0700
        if path.exists():
            path.rmdir()
        os.rename(temporary, path)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return path
