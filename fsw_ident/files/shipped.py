"""Where the data and protocols shipped with the toolkit lie: ``fsw_ident/data`` and
``fsw_ident/protocols`` in an installed wheel, the repository's ``data/`` and ``protocols/`` in a
source checkout or an editable install."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent


def _shipped(folder: str, parts: tuple[str, ...]) -> Path:
    installed = _PACKAGE / folder
    root = installed if installed.is_dir() else _PACKAGE.parent / folder
    return root.joinpath(*parts)


def data_path(*parts: str) -> Path:
    """Path of a shipped data file, e.g. ``data_path("robots", "zk3000_500.urdf")``."""
    return _shipped("data", parts)


def protocol_path(*parts: str) -> Path:
    """Path of a shipped protocol, e.g. ``protocol_path("static-full.toml")``."""
    return _shipped("protocols", parts)


#: The shipped robot (ZK3000-500 stand-in) and its nominal stiffness (the paper's Table 1).
DEFAULT_ROBOT = data_path("robots", "zk3000_500.urdf")
DEFAULT_PROTOCOL = protocol_path("static-full.toml")
DEFAULT_SENSOR = data_path("sensors", "omega160_si-2500-400.cal")
#: The shipped cell (the robot on its base, a two-axis positioner) and seam (a saddle S-curve).
DEFAULT_CELL = data_path("cells", "zk3000_500_positioner.toml")
DEFAULT_SEAM = data_path("seams", "saddle_s_curve.csv")
