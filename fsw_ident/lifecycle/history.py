"""A calibration history: one stiffness file per calibration and an index, in one folder.

Layout of ``DIR``:

* ``calibration-0001.json``, ``calibration-0002.json``, ...: stiffness files, never overwritten;
* ``index.json``: ``{"format": "fsw-ident calibration history", "version": 1, "robot": NAME,
  "joint_names": [...], "calibrations": [entry, ...]}``, one entry per calibration in order:
  ``number``, ``file``, ``created``, ``recorded`` (first sample of the logs, UTC), ``k_theta``,
  ``k_theta_std``, ``interval95``, ``identified``, ``previous`` (what it was compared with),
  ``changes`` (per joint: change, z, status) and ``drifted`` (joint names) (their order is
  the order appended; :meth:`History.in_recorded_order` puts them on the recorded time's
  axis); a monitored weld's
  entry (``fsw-ident monitor --history``) has ``"kind": "weld"`` and the stiffness the weld
  implies as its file, and is never the calibration a recalibration compares with;
* ``.lock``: the lock file. A writer holds an exclusive ``flock`` on it while it numbers, writes
  the calibration file and replaces the index (a temporary file and a rename, so a reader sees
  the old index or the new one, never half of one); another writer waits for it, up to a
  timeout, then fails with one line. A calibration file written before a crash but missing from
  the index keeps its number (the next one takes a higher number) and is reported.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from fsw_ident.errors import InputError
from fsw_ident.files.atomic_write import os_error, write_text_atomic
from fsw_ident.files.json_text import json_text
from fsw_ident.model.stiffness_file import JointStiffness, read_stiffness, write_stiffness

INDEX = "index.json"
LOCK = ".lock"
FORMAT = "fsw-ident calibration history"
VERSION = 1
_FILE = re.compile(r"^calibration-(\d{4,})\.json$")
_ENTRY_KEYS = ("number", "file", "k_theta", "k_theta_std", "interval95", "identified")
#: The ``kind`` of a monitored weld's entry (``fsw-ident monitor``); a load test's has none.
WELD = "weld"


@dataclass
class History:
    """The index of a history folder: ``robot``, ``joint_names`` and the entries (dicts)."""

    folder: Path
    robot: str | None
    joint_names: list[str] | None
    entries: list[dict]

    def latest_file(self) -> str | None:
        """The file of the last calibration by a load test (not a monitored weld), or None."""
        files = [entry["file"] for entry in self.entries if entry.get("kind") != WELD]
        return files[-1] if files else None

    def latest(self) -> tuple[Path, JointStiffness] | None:
        """The path and stiffness of the last calibration by a load test (a monitored weld's
        entry is no calibration to compare with), or None for a history without one."""
        latest = self.latest_file()
        if latest is None:
            return None
        path = self.folder / latest
        return path, read_stiffness(path)

    def in_recorded_order(self) -> list[dict]:
        """The entries on one time axis, load tests and welds alike: by their ``recorded``
        time (the first sample of their logs, UTC), not the order they were appended in; an
        entry whose recorded time is missing or unreadable after them; equal times in the
        order appended."""
        def key(entry):
            recorded = recorded_time(entry.get("recorded"))
            return (recorded is None, recorded or 0.0, entry["number"])
        return sorted(self.entries, key=key)

    def orphans(self) -> list[str]:
        """Calibration files in the folder that the index does not list (an interrupted write)."""
        listed = {entry["file"] for entry in self.entries}
        return sorted(p.name for p in self.folder.iterdir()
                      if _FILE.match(p.name) and p.name not in listed)


def recorded_time(text) -> float | None:
    """An entry's ``recorded`` (ISO 8601, ``Z`` or an offset; no zone: UTC) as seconds since
    the epoch, or None when it is missing or not such a time."""
    if not isinstance(text, str):
        return None
    try:
        when = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        return None
    return (when if when.tzinfo else when.replace(tzinfo=timezone.utc)).timestamp()


def recorded_utc(entry: dict) -> str:
    """An entry's recorded time as UTC, ``YYYY-MM-DDTHH:MM:SSZ`` (as given when it is not a
    time, ``-`` when it has none)."""
    when = recorded_time(entry.get("recorded"))
    if when is None:
        return str(entry.get("recorded") or "-")
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(when))


def read_history(folder: Path, must_exist: bool = True) -> History:
    """Read and check a history's index. A folder that does not exist, or exists empty, is an
    empty history unless ``must_exist``; a folder with other files and no index is refused."""
    folder = Path(folder)
    index = folder / INDEX
    if not index.is_file():
        if folder.exists() and not folder.is_dir():
            raise InputError(f"history {folder}: is not a folder")
        # a crash during the first calibration leaves its file (an orphan) and maybe a hidden
        # temporary file: still an empty history
        present = [p.name for p in folder.iterdir()
                   if p.name != LOCK and not _FILE.match(p.name) and not p.name.startswith(".")
                   ] if folder.is_dir() else []
        if present:
            raise InputError(f"history {folder}: has no {INDEX} but holds other files "
                             f"({', '.join(sorted(present)[:3])}); not a calibration history")
        if must_exist:
            raise InputError(f"history {folder}: no calibrations yet (no {INDEX}); "
                             "fsw-ident recalibrate --history starts one")
        return History(folder, None, None, [])
    where = f"history index {index}"
    try:
        document = json.loads(index.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise InputError(f"{where}: corrupt, not valid JSON (line {error.lineno}: "
                         f"{error.msg})") from None
    except RecursionError:
        raise InputError(f"{where}: nested too deeply to be a history index") from None
    except (OSError, ValueError) as error:           # UnicodeDecodeError, huge integers
        raise InputError(f"{where}: cannot be read ({error})") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise InputError(f"{where}: not a calibration history index (no \"format\": "
                         f"\"{FORMAT}\")")
    if document.get("version") != VERSION:
        raise InputError(f"{where}: version {document.get('version')!r}, this tool reads "
                         f"version {VERSION}")
    entries = document.get("calibrations")
    if not isinstance(entries, list):
        raise InputError(f"{where}: 'calibrations' must be a list")
    names = document.get("joint_names")
    if entries and (not isinstance(names, list) or not names
                    or not all(isinstance(name, str) for name in names)):
        raise InputError(f"{where}: 'joint_names' must be a list of joint names")
    for position, entry in enumerate(entries, start=1):
        missing = [key for key in _ENTRY_KEYS if not isinstance(entry, dict) or key not in entry]
        if missing:
            raise InputError(f"{where}: calibration {position} lacks {', '.join(missing)}")
        if entry["number"] != position or not _FILE.match(str(entry["file"])):
            raise InputError(f"{where}: calibration {position} is numbered "
                             f"{entry['number']!r} with file {entry['file']!r}")
        if not (folder / entry["file"]).is_file():
            raise InputError(f"{where}: calibration {position}: {entry['file']} is missing")
        for key in ("k_theta", "k_theta_std", "identified"):
            if not isinstance(entry[key], list) or len(entry[key]) != len(names):
                raise InputError(f"{where}: calibration {position}: {key} must have one value "
                                 f"per joint ({len(names)})")
        if not all(isinstance(k, (int, float)) and not isinstance(k, bool) and 0 < k < 1e300
                   for k in entry["k_theta"]):
            raise InputError(f"{where}: calibration {position}: k_theta must be positive "
                             "finite numbers")
    return History(folder, document.get("robot"), document.get("joint_names"), entries)


def history_for_robot(folder: Path, robot_name: str) -> History:
    """:func:`read_history` of a history that may not exist yet, refused (InputError) when it
    is another robot's."""
    history = read_history(folder, must_exist=False)
    if history.robot is not None and history.robot != robot_name:
        raise InputError(f"history {folder}: is the history of robot {history.robot}, not "
                         f"{robot_name}")
    return history


def _open_lock(path: Path):
    """The lock file, created if absent; never through a symbolic link (a dangling ``.lock``
    link would otherwise create its target)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    except OSError as error:
        if path.is_symlink():
            raise InputError(f"history {path.parent}: {LOCK} is a symbolic link; links are "
                             "never followed, remove it") from None
        raise os_error(path, error) from None
    return os.fdopen(fd, "r+b")


@contextmanager
def locked(folder: Path, timeout_s: float,
           on_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """Hold the history's lock (an exclusive ``flock`` on ``DIR/.lock``); wait for another
    holder up to ``timeout_s`` s (``on_wait`` is called once when waiting starts), then fail."""
    with _open_lock(Path(folder) / LOCK) as stream:
        deadline = time.monotonic() + timeout_s
        waited = False
        while True:
            try:
                fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise InputError(f"history {folder}: another recalibration has held "
                                     f"{LOCK} for more than {timeout_s:g} s; nothing written, "
                                     "try again (or raise --lock-timeout)") from None
                if not waited and on_wait is not None:
                    on_wait()
                waited = True
                time.sleep(0.05)
        try:
            yield
        finally:
            fcntl.flock(stream.fileno(), fcntl.LOCK_UN)


def append_calibration(folder: Path, stiffness: JointStiffness, robot_name: str,
                       entry: dict, timeout_s: float = 60.0,
                       on_wait: Callable[[], None] | None = None,
                       compared_with_latest: str | None = None) -> Path:
    """Add a calibration to the history under its lock: the stiffness file under the next
    number, then the index with ``entry`` (the caller's summary; number and file are set here);
    :func:`append_entries` of one."""
    return append_entries(folder, [(stiffness, entry)], robot_name, timeout_s, on_wait,
                          compared_with_latest)[0]


def append_entries(folder: Path, items: list[tuple[JointStiffness, dict]], robot_name: str,
                   timeout_s: float = 60.0, on_wait: Callable[[], None] | None = None,
                   compared_with_latest: str | None = None) -> list[Path]:
    """Add calibrations (or monitored welds) to the history under its lock: their stiffness
    files under the next numbers, then the index with their ``entry`` (the caller's summary;
    number and file are set here) in one replacement. If anything fails before the index is
    replaced, the files written are removed again: nothing is left that the index does not
    list. Creates the folder (not its parents) for the first calibration. Returns the files'
    paths.

    ``compared_with_latest``: the file name of the history's latest calibration the caller
    compared with; if another recalibration added one meanwhile, nothing is written and an
    InputError says to run again (so no calibration is ever compared with an outdated one)."""
    folder = Path(folder)
    if not folder.parent.is_dir():
        raise InputError(f"history {folder}: folder {folder.parent} does not exist")
    created = not folder.exists()
    try:
        folder.mkdir(exist_ok=True)
    except OSError as error:
        raise os_error(folder, error) from None
    try:
        return _append_locked(folder, items, robot_name, timeout_s, on_wait,
                              compared_with_latest)
    except BaseException:
        if created:             # the first entries failed: no empty history is left
            with suppress(OSError):
                if [path.name for path in folder.iterdir()] == [LOCK]:
                    (folder / LOCK).unlink()
                    folder.rmdir()
        raise


def _append_locked(folder: Path, items: list[tuple[JointStiffness, dict]], robot_name: str,
                   timeout_s: float, on_wait: Callable[[], None] | None,
                   compared_with_latest: str | None) -> list[Path]:
    """:func:`append_entries` in an existing folder."""
    with locked(folder, timeout_s, on_wait):
        history = read_history(folder, must_exist=False)
        names = [list(stiffness.joint_names) for stiffness, _ in items]
        if history.robot is not None and history.robot != robot_name:
            raise InputError(f"history {folder}: is the history of robot {history.robot}, "
                             f"not {robot_name}")
        for joints in names:
            expected = history.joint_names if history.joint_names is not None else names[0]
            if joints != expected:
                raise InputError(f"history {folder}: its joints are {', '.join(expected)}, "
                                 f"not {', '.join(joints)}")
        latest = history.latest_file()
        if compared_with_latest is not None and latest != compared_with_latest:
            raise InputError(f"history {folder}: another recalibration added {latest} while this "
                             f"one compared with {compared_with_latest}; nothing written, run "
                             "again to compare with it")
        taken = [int(_FILE.match(name).group(1)) for name in history.orphans()]
        number = max([len(history.entries)] + taken)
        entries, written = list(history.entries), []
        try:
            for stiffness, entry in items:
                number += 1
                path = folder / f"calibration-{number:04d}.json"
                write_stiffness(path, stiffness)
                written.append(path)
                entries.append({**entry, "number": len(entries) + 1, "file": path.name})
            index = {"format": FORMAT, "version": VERSION, "robot": robot_name,
                     "joint_names": names[0], "calibrations": entries}
            write_text_atomic(folder / INDEX, json_text(index, indent=2) + "\n",
                              overwrite=True)
        except BaseException:
            for path in written:
                with suppress(OSError):
                    path.unlink()
            raise
    return written
