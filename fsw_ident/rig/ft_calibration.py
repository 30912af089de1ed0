"""ATI-style F/T sensor calibration files (``.cal``, XML) and what the sensor's board stores.

A file looks like::

    <FTSensor Serial="FT24091" BodyStyle="Nano17" NumGages="6">
      <Calibration PartNumber="SI-25-0.25" ForceUnits="N" TorqueUnits="N-mm"
                   CountsPerForce="1000000" CountsPerTorque="1000">
        <UserAxis Name="Fx" values="g0 g1 g2 g3 g4 g5" max="25"/>   <!-- six rows, Fx..Tz -->
        ...
        <BasicTransform Dx="0" Dy="0" Dz="0" Rx="0" Ry="0" Rz="0"/>
      </Calibration>
    </FTSensor>

Each ``UserAxis`` row maps the six gauge readings (ADC counts) to that axis in the file's units;
``max`` is the rated range of the axis. ``CountsPerForce`` and ``CountsPerTorque`` (default
1,000,000) are the board's output resolution: over CAN it sends the matrix scaled by them
(``protocols/netcan.md``).

``AccuracyPercent`` (optional, on ``Calibration``; our addition, ATI's files do not carry it) is
the relative expanded uncertainty (95 %, coverage factor 2) of the calibration, in percent, from
the sensor's calibration certificate: a systematic scale error of every wrench the sensor
measures, and so of every identified stiffness (a Type B term of the fit's uncertainty).
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.files.readable import read_input
from fsw_ident.rig import netcan

AXES = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
_FORCE_NAMES = {"lbf": 1, "N": 2, "klbf": 3, "kN": 4, "kgf": 5, "kg": 5, "gf": 6, "g": 6}
_TORQUE_NAMES = {"lbf-in": 1, "lbf-ft": 2, "N-m": 3, "Nm": 3, "N-mm": 4, "Nmm": 4,
                 "kgf-cm": 5, "kg-cm": 5, "kN-m": 6}


@dataclass(frozen=True)
class SensorCalibration:
    """One calibration of a six-axis F/T sensor (matrix and ranges in the file's units)."""

    serial: str
    body_style: str
    part_number: str
    force_unit: int          # bus unit code, netcan.FORCE_UNITS
    torque_unit: int         # bus unit code, netcan.TORQUE_UNITS
    matrix: np.ndarray       # (6, 6) gauge counts -> file units
    rated: np.ndarray        # (6,) rated range of each axis, file units
    counts_per_force: int
    counts_per_torque: int
    source: Path | None = None
    accuracy_percent: float | None = None   # expanded (95 %) relative uncertainty, percent

    @property
    def to_si(self) -> np.ndarray:
        """(6,) factors from the file's units to N and N*m."""
        force = netcan.FORCE_UNITS[self.force_unit][1]
        torque = netcan.TORQUE_UNITS[self.torque_unit][1]
        return np.array([force] * 3 + [torque] * 3)

    @property
    def rated_si(self) -> np.ndarray:
        """(6,) rated range of each axis in N and N*m."""
        return self.rated * self.to_si

    def bus_matrix(self) -> np.ndarray:
        """The matrix as the board sends it: counts of output per gauge count."""
        scale = np.array([self.counts_per_force] * 3 + [self.counts_per_torque] * 3, float)
        return scale[:, None] * self.matrix


def read_calibration(path: str | Path) -> SensorCalibration:
    """Read and check an ATI-style ``.cal`` file."""
    path = Path(path)
    try:
        root = ElementTree.fromstring(read_input(path, "sensor calibration"))
    except ElementTree.ParseError as error:
        raise InputError(f"sensor calibration {path}: not valid XML ({error})") from None
    where = f"sensor calibration {path}"
    calibration = root.find("Calibration")
    if root.tag != "FTSensor" or calibration is None:
        raise InputError(f"{where}: expected <FTSensor> with a <Calibration> element")
    force = calibration.get("ForceUnits", "")
    torque = calibration.get("TorqueUnits", "")
    if force not in _FORCE_NAMES:
        raise InputError(f"{where}: unknown ForceUnits '{force}'")
    if torque not in _TORQUE_NAMES:
        raise InputError(f"{where}: unknown TorqueUnits '{torque}'")
    rows = {axis.get("Name"): axis for axis in calibration.iter()
            if axis.tag in ("UserAxis", "Axis")}
    matrix, rated = np.zeros((6, 6)), np.zeros(6)
    for k, name in enumerate(AXES):
        axis = rows.get(name)
        if axis is None:
            raise InputError(f"{where}: no UserAxis row for {name}")
        try:
            values = [float(v) for v in axis.get("values", "").split()]
            rated[k] = float(axis.get("max", "nan"))
        except ValueError:
            raise InputError(f"{where}: axis {name} has values that are not numbers") from None
        if len(values) != 6:
            raise InputError(f"{where}: axis {name} has {len(values)} values, expected 6")
        matrix[k] = values
    if not np.all(np.isfinite(matrix)) or not np.all(rated > 0):
        raise InputError(f"{where}: the matrix must be finite and every max positive")
    if np.linalg.cond(matrix) > 1e8:
        raise InputError(f"{where}: the calibration matrix is singular")
    try:
        counts = (int(calibration.get("CountsPerForce", "1000000")),
                  int(calibration.get("CountsPerTorque", "1000000")))
    except ValueError:
        raise InputError(f"{where}: CountsPerForce and CountsPerTorque must be integers") from None
    accuracy = calibration.get("AccuracyPercent")
    if accuracy is not None:
        try:
            accuracy = float(accuracy)
        except ValueError:
            accuracy = float("nan")
        if not 0 <= accuracy < 100:
            raise InputError(f"{where}: AccuracyPercent must be a percentage from 0 to 100")
    return SensorCalibration(root.get("Serial", ""), root.get("BodyStyle", ""),
                             calibration.get("PartNumber", ""), _FORCE_NAMES[force],
                             _TORQUE_NAMES[torque], matrix, rated, counts[0], counts[1], path,
                             accuracy)
