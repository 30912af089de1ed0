"""Where the data shipped with the toolkit lies: ``fsw_ident/data`` in an installed wheel, the
repository's ``data/`` folder in a source checkout or an editable install."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_path(*parts: str) -> Path:
    """Path of a shipped data file, e.g. ``data_path("robots", "zk3000_500.urdf")``."""
    installed = _PACKAGE / "data"
    root = installed if installed.is_dir() else _PACKAGE.parent / "data"
    return root.joinpath(*parts)


#: The shipped robot (ZK3000-500 stand-in) and its nominal stiffness (the paper's Table 1).
DEFAULT_ROBOT = data_path("robots", "zk3000_500.urdf")
