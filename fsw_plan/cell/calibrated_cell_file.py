"""The calibrated cell file: the input cell's TOML with the positioner's measured geometry.

The text is the input's, edited with tomlkit so that its comments, its order and its other keys
stay: ``[positioner]``'s ``base_xyz_m`` and ``base_rpy_deg`` are replaced, the calibrated keys
of :mod:`fsw_plan.cell.cell_file` (``joint_xyz_m``, ``joint_rpy_deg``, ``zero_offsets_deg``,
``table_xyz_m``, ``table_rpy_deg``) set, the relative paths (URDFs, meshes) made relative to the
new file's folder, and a header comment says where the values come from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import tomlkit

from fsw_ident.files import path_seen_from
from fsw_plan.cell.positioner_chain import ChainGeometry

#: Decimals written: m to the nanometre, deg to 1e-9 deg (far below any measurement).
METRE_DECIMALS = 9
DEGREE_DECIMALS = 9


def _metres(vector) -> list[float]:
    return [round(float(v), METRE_DECIMALS) + 0.0 for v in vector]


def _rpy_deg(rotation) -> list[float]:
    return [round(float(v), DEGREE_DECIMALS) + 0.0
            for v in np.degrees(pin.rpy.matrixToRpy(np.asarray(rotation)))]


def geometry_keys(geometry: ChainGeometry) -> dict[str, list]:
    """The ``[positioner]`` keys that give ``geometry`` (m, deg)."""
    return {
        "base_xyz_m": _metres(geometry.base_translation),
        "base_rpy_deg": _rpy_deg(geometry.base_rotation),
        "joint_xyz_m": [_metres(t) for t in geometry.joint_translations],
        "joint_rpy_deg": [_rpy_deg(r) for r in geometry.joint_rotations],
        "zero_offsets_deg": [round(float(v), DEGREE_DECIMALS) + 0.0
                             for v in np.degrees(geometry.zero_offsets)],
        "table_xyz_m": _metres(geometry.table_translation),
        "table_rpy_deg": _rpy_deg(geometry.table_rotation),
    }


def _moved_path(value: str, source_folder: Path, out_folder: Path) -> str:
    """A path of the input file as the new file must give it: relative to the new file's
    folder where :func:`fsw_ident.files.path_seen_from` keeps it so, else absolute."""
    if Path(value).is_absolute():
        return value
    return path_seen_from(out_folder, (source_folder / value).resolve())


def _relocate(document, source: Path, out: Path) -> None:
    """Make the paths (URDFs, meshes) of a cell file's ``document`` (tomlkit), read from
    ``source``, the paths a file at ``out`` must give."""
    source_folder, out_folder = source.parent, out.parent
    for table in (document.get("robot"), document.get("positioner")):
        if table is not None and isinstance(table.get("urdf"), str):
            table["urdf"] = _moved_path(table["urdf"], source_folder, out_folder)
    for role in ("workpiece", "fixture"):
        for entry in document.get(role, []):
            if isinstance(entry.get("mesh"), str):
                entry["mesh"] = _moved_path(entry["mesh"], source_folder, out_folder)


def relocated_cell_text(source: Path, out: Path) -> str:
    """The text of the cell file ``source`` as a copy of it at ``out`` must read: the same
    cell, its paths seen from ``out``'s folder (a shipped file's as ``fsw-toolkit:data/...``)."""
    document = tomlkit.parse(Path(source).read_text(encoding="utf-8"))
    _relocate(document, Path(source), Path(out))
    return tomlkit.dumps(document)


def calibrated_cell_text(source_text: str, source: Path, out: Path, geometry: ChainGeometry,
                         header: list[str]) -> str:
    """The calibrated cell file's text (see the module docstring); ``header`` its comment
    lines, without the ``#``."""
    document = tomlkit.parse(source_text)
    positioner = document["positioner"]
    for key, value in geometry_keys(geometry).items():
        positioner[key] = value
    _relocate(document, source, out)
    lines = "".join(f"# {line}".rstrip() + "\n" for line in header)
    return lines + "\n" + tomlkit.dumps(document)
