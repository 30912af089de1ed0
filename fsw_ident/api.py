"""The Python API of the identification, for scripts and notebooks: the calls ``fsw-ident fit``
makes, with typed arguments, returning objects that know their numbers (``to_json``,
``to_frame``). Errors are the command line's: an :class:`fsw_ident.errors.UserError` whose
message names the file, topic or joint.

    import fsw_ident
    robot = fsw_ident.load_robot()                     # the shipped robot; or a URDF or MDH TOML
    calibration = fsw_ident.fit_recordings(["logs/a.mcap"], robot,
                                           target_frame="tracker_target")
    print(calibration.to_frame())                      # k_theta, std, 95 % interval per joint
    fsw_ident.write_stiffness("k.json", calibration.stiffness())

Above the life cycle, below the command line (docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from fsw_ident.files.readable import check_readable
from fsw_ident.files.shipped import DEFAULT_ROBOT
from fsw_ident.fit.stiffness_fit import FitSettings
from fsw_ident.fit.systematic_uncertainty import Equipment
from fsw_ident.lifecycle.calibration import Calibration, calibrate, equipment_uncertainty
from fsw_ident.logs.plateaus import PlateauSettings
from fsw_ident.logs.recording import TopicNames
from fsw_ident.model import robot as robot_model
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.stiffness_file import read_stiffness
from fsw_ident.rig.ft_calibration import read_calibration


def load_robot(path: str | Path | None = None) -> RobotModel:
    """A robot from a ``.urdf`` file or a modified-DH ``.toml`` table; by default the shipped
    ZK3000-500 stand-in (``data/robots/zk3000_500.urdf``)."""
    return robot_model.load_robot(DEFAULT_ROBOT if path is None else path)


def fit_recordings(paths: Sequence[str | Path], robot: RobotModel | str | Path | None = None, *,
                   target_frame: str | None = None, setup: str = "auto",
                   fit: FitSettings = FitSettings(choose_laws=True),
                   plateaus: PlateauSettings = PlateauSettings(),
                   sensor: str | Path | None = None, equipment: Equipment | None = None,
                   prior: str | Path | None = None, topics: TopicNames = TopicNames(),
                   time_source: str = "auto", accept_residuals: bool = False) -> Calibration:
    """The joint stiffness identified from static load test recordings (MCAP, the log
    contract), as ``fsw-ident fit`` identifies it.

    ``robot``: a model, or its file (default: the shipped robot). ``target_frame``: the frame
    whose origin the tracker measures (default: the wrench frame). ``setup``: ``auto`` (every
    deflection measurement present), ``joint`` or ``tracker``. ``fit``: by default each joint's
    law chosen from the data, as the command's default ``--model auto`` chooses it
    (``FitSettings()``: linear springs only). ``sensor``: the F/T sensor's
    ``.cal`` file (its identity goes into the sources, its accuracy into the Type B
    uncertainty); ``equipment``: the Type B inputs themselves instead (default: from
    ``sensor`` and :data:`fsw_ident.lifecycle.calibration.EQUIPMENT_DEFAULTS`). ``prior``: a
    stiffness file whose values stand in for the joints the data cannot identify.

    Raises :class:`fsw_ident.errors.UnidentifiableError` when the data cannot identify a joint
    and no ``prior`` supplies it, and :class:`fsw_ident.errors.CheckFailed` when the residuals
    are many times the plateaus' scatter (unless ``accept_residuals``: the warning then goes
    into the result).
    """
    if not isinstance(robot, RobotModel):
        robot = load_robot(robot)
    if equipment is None:
        equipment = equipment_uncertainty(None if sensor is None else read_calibration(sensor))
    paths = [Path(path) for path in paths]
    check_readable(paths, "log")
    prior_path = None if prior is None else Path(prior)
    calibration = calibrate(paths, robot, topics, target_frame, setup,
                            fit, plateaus, None if prior_path is None
                            else read_stiffness(prior_path), prior_path, equipment, time_source,
                            accept_residuals)
    calibration.require_identified("prior= takes such joints from a previous calibration")
    return calibration
