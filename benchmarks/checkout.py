"""Another checkout's code, for the benchmarks that time an earlier version of the toolkit
against this one: each run a fresh interpreter with that checkout first on its path."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def environment(code: Path) -> dict[str, str]:
    """This process's environment with the checkout ``code`` first on Python's path."""
    return dict(os.environ, PYTHONPATH=str(code))


def check_imports_from(code: Path, package: str) -> None:
    """Refuse (SystemExit) unless the interpreter, given :func:`environment`, imports
    ``package`` from the checkout ``code``: an installed copy found first would time this
    version against itself."""
    found = subprocess.run([sys.executable, "-c", f"import {package}; print({package}.__file__)"],
                           env=environment(code), cwd=code.parent, capture_output=True,
                           text=True, check=True).stdout.strip()
    if not Path(found).resolve().is_relative_to(code.resolve()):
        raise SystemExit(f"--baseline {code}: python imports {package} from {found}")
