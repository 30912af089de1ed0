"""A calibration from production welds: weld recordings in, an identified stiffness out.

A weld recording (the robot moving along the seam under the process force, no load plateaus)
is read one file at a time and turned into the information its windows give on the joints'
compliance (:func:`fsw_ident.lifecycle.monitoring.read_welds`, the monitor's observation model),
about a reference stiffness: the prior's, else the robot's nominal one (with joint-side
encoders the reference cancels; with a tracker it predicts the link-side angles). The welds'
information adds up and is fitted by the load test's bounded least squares
(:func:`fsw_ident.fit.weld_fit.bounded_scale`). The stiffness file is the monitor's (its
uncertainty statistical and the F/T calibration's, its joints the welds do not identify taken
from the reference and marked ``from_prior``), with ``"kind": "weld fit"`` and the welds as its
sources.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsw_ident.errors import UnidentifiableError
from fsw_ident.files.provenance import file_sha256, path_seen_from
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.fit.systematic_uncertainty import Equipment
from fsw_ident.fit.weld_fit import bounded_scale
from fsw_ident.fit.weld_observations import SETUPS, WINDOW_S, WeldInformation
from fsw_ident.lifecycle.monitoring import implied_stiffness, read_welds, utc_text
from fsw_ident.logs.recording import TopicNames
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.stiffness_file import JointStiffness

#: The ``kind`` of a stiffness file fitted from welds.
WELD_FIT = "weld fit"


@dataclass
class WeldCalibration:
    """A fit of welds: the stiffness file's contents, the welds' information together, the
    joints that ended at a bound of the fit and the readings' warnings."""

    stiffness: JointStiffness
    information: WeldInformation
    at_bound: list[str]
    warnings: list[str]

    @property
    def reasons(self) -> dict[str, str]:
        """Why each joint the welds do not identify is not (joint name -> reason)."""
        return self.stiffness.metadata["not_identified"]

    def require_identified(self, remedy: str) -> None:
        """:class:`UnidentifiableError` naming the joints the welds do not identify, the first
        one's reason and ``remedy``; nothing when they identify every joint."""
        if self.reasons:
            raise UnidentifiableError(f"the welds cannot identify {', '.join(self.reasons)} "
                                      f"({next(iter(self.reasons.values()))}); {remedy}")


def calibrate_welds(paths: list[Path], robot: RobotModel, reference: JointStiffness,
                    reference_path: Path, equipment: Equipment = Equipment(),
                    settings: FitSettings = FitSettings(), topics: TopicNames = TopicNames(),
                    target_frame: str | None = None, setups: tuple[str, ...] = tuple(SETUPS),
                    time_source: str = "auto", check_crc: bool = True,
                    window_s: float = WINDOW_S, folder: Path | None = None) -> WeldCalibration:
    """Fit the joint stiffness of ``robot`` from weld recordings, about ``reference`` (diagonal,
    in the robot's joint order; read from ``reference_path``), each ``k`` within
    ``settings.k_bounds``; a joint is identified when its relative std is at most
    ``settings.max_relative_std``. The paths of its inputs as a file in ``folder`` records them
    (:func:`fsw_ident.files.path_seen_from`; absolute without a folder)."""
    read, warnings = read_welds(paths, robot, reference.compliance(), equipment, topics,
                                target_frame, setups, time_source, check_crc, window_s)
    total = read[0][1]
    for _, information, _ in read[1:]:
        total = total + information
    k_reference = np.diag(reference.matrix())
    scale, covariance, bound = bounded_scale(total, k_reference, settings.k_bounds)
    sources = {(s.get("kind"), s["path"], s["sha256"]): {**s, "path": path_seen_from(
        folder, Path(s["path"]))} for _, _, weld in read for s in weld}
    extra = {"kind": WELD_FIT, "k_bounds": list(settings.k_bounds), "window_s": window_s,
             "reference": {"path": path_seen_from(folder, Path(reference_path)),
                           "sha256": file_sha256(reference_path)},
             "recorded": utc_text(read[0][0]), "target_frame": target_frame,
             "at_bound": [robot.joint_names[i] for i in bound], "warnings": warnings}
    stiffness = implied_stiffness(reference, total, robot, equipment, settings.max_relative_std,
                                  list(sources.values()), extra, (scale, covariance))
    stiffness.metadata["robot"]["file"] = path_seen_from(folder, Path(robot.source))
    return WeldCalibration(stiffness, total, extra["at_bound"], warnings)
