"""A calibration run: logs and a robot in, an identified stiffness and its file document out."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident import __version__
from fsw_ident.errors import CheckFailed, InputError, UnidentifiableError
from fsw_ident.files.provenance import file_sha256, path_seen_from
from fsw_ident.fit.compensator_split import split_compensator
from fsw_ident.fit.joint_model_choice import (Choice, choose_joint_models, describe_fit,
                                              joint_model_option)
from fsw_ident.fit.joint_model_fit import (JointModelFit, WhitenedColumns, fit_joint_models,
                                           law_data, search_shapes)
from fsw_ident.fit.joint_residuals import describe_misfits, joint_misfits
from fsw_ident.fit.observations import Observations, build_observations
from fsw_ident.fit.relinearization import relinearized_fit
from fsw_ident.fit.stiffness_fit import SCATTER_WARNING, FitResult, FitSettings, fit_stiffness
from fsw_ident.fit.systematic_uncertainty import (Budget, Equipment, combined_uncertainty,
                                                  systematic_budget)
from fsw_ident.logs.effort_check import effort_consistency
from fsw_ident.logs.frames import recording_frames
from fsw_ident.logs.plateaus import PlateauSettings
from fsw_ident.logs.recording import Recording, TopicNames
from fsw_ident.logs.recording_stream import read_recording
from fsw_ident.model.joint_laws import joint_models_document
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.stiffness_file import JointStiffness
from fsw_ident.rig.ft_calibration import SensorCalibration

if TYPE_CHECKING:                # an annotation only
    import pandas as pd

SETUPS = ("auto", "joint", "tracker")


@dataclass
class Calibration:
    """Everything one fit knows: its inputs, observations (``linear_observations`` with the
    Jacobians at the commanded angles, ``observations`` at the deflected arm), result and the
    effort check."""

    robot: RobotModel
    recording: Recording
    linear_observations: Observations
    observations: Observations
    result: FitResult
    effort_check: dict | None
    prior_path: Path | None
    equipment: Equipment
    budget: Budget
    frame_notes: list[str]
    #: each joint's law beyond the linear spring, when fitted (``result`` is then its slopes)
    joint_models: JointModelFit | None = None
    #: the candidates of ``--model auto``, when the laws were chosen from the data
    choice: Choice | None = None

    def combined(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) combined (statistical and Type B) standard deviation of each k_ii and its
        (n, 2) 95 % interval, N*m/rad."""
        return combined_uncertainty(self.result, self.budget)

    @property
    def warnings(self) -> list[str]:
        """What bears on the result: the recording's, the frames', the segmentation's and the
        fit's warnings (stderr and the stiffness file carry them)."""
        return (self.recording.warnings + self.frame_notes + self.observations.notes
                + self.result.warnings())

    def stiffness(self, folder: Path | None = None) -> JointStiffness:
        """The stiffness file contents (contract keys plus everything the fit knows), the paths
        of its robot, recordings, prior and sensor as a file in ``folder`` records them
        (:func:`fsw_ident.files.path_seen_from`; absolute without a folder)."""
        r, o = self.result, self.observations

        def seen(path):
            return path_seen_from(folder, Path(path))

        sensor = ([] if self.equipment.sensor is None else
                  [{**self.equipment.sensor, "path": seen(self.equipment.sensor["path"])}])
        combined_std, combined_interval = self.combined()
        metadata = {
            "model": r.model,
            "k_theta_std": json_numbers(r.k_std),
            "k_theta_std_type_b": (json_numbers(self.budget.total(r))
                                   if any(v is not None for v in self.budget.inputs.values())
                                   else None),
            "k_theta_std_combined": json_numbers(combined_std),
            "relative_std": json_numbers(r.relative_std),
            "interval95": json_numbers(combined_interval),
            "interval95_statistical": json_numbers(r.interval95),
            "type_b": {name: {"input": self.budget.inputs[name],
                              "k_theta_std": json_numbers(self.budget.k_std[name])}
                       for name in self.budget.k_std},
            "identified": r.identified.tolist(),
            "from_prior": r.from_prior.tolist(),
            "not_identified": r.reasons,
            "at_bound": r.at_bound,
            "units": "N*m/rad",
            "robot": {"name": self.robot.name, "file": seen(self.robot.source),
                      "sha256": file_sha256(self.robot.source)},
            "setups": list(r.equations),
            "wrench_frame": o.wrench_frame,
            "target_frame": o.target_frame,
            "residual_rms": r.residual_rms,
            "scatter_ratio": r.scatter_ratio,
            "equations": r.equations,
            "degrees_of_freedom": r.degrees_of_freedom,
            "condition_number": r.condition_number,
            "plateaus": {"poses": len(o.poses), "plateaus": int(len(o.segmentation.plateau_pose)),
                         "compared": o.count, "loaded": o.loaded,
                         "samples_used": o.samples_used,
                         "samples_rejected": o.samples_rejected},
            "effort_check": self.effort_check,
            "prior": None if self.prior_path is None else seen(self.prior_path),
            "sources": [{"path": seen(s.path), "sha256": s.sha256, "bytes": s.size}
                        for s in self.recording.sources] + sensor,
            "dropped_samples": self.recording.dropped,
            "time_source": self.recording.time_source,
            "warnings": self.warnings,
            **({} if self.joint_models is None else {"joint_models": joint_models_document(
                self.joint_models.models, r.joint_names, self.joint_models.uncertainty)}),
            **({} if self.choice is None else {
                "joint_model_choice": self.choice.table(r.joint_names)}),
            "tool": f"fsw-toolkit {__version__}",
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        return JointStiffness(r.joint_names, r.k_theta, metadata)

    def to_json(self) -> str:
        """The stiffness file's text (:meth:`stiffness`)."""
        return self.stiffness().to_json()

    def to_frame(self) -> pd.DataFrame:
        """One row per joint: the identified ``k_theta``, its uncertainties and intervals
        (:meth:`JointStiffness.to_frame`)."""
        return self.stiffness().to_frame()

    def require_identified(self, remedy: str) -> None:
        """:class:`UnidentifiableError` naming the joints the data cannot identify, the first
        one's reason and ``remedy``; nothing when the data identify every joint."""
        reasons = self.result.reasons
        if reasons:
            raise UnidentifiableError(f"the data cannot identify {', '.join(reasons)} "
                                      f"({next(iter(reasons.values()))}); {remedy}")


def json_numbers(values: np.ndarray) -> list:
    """Nested lists of floats with NaN and infinity as null (JSON has neither)."""
    return [json_numbers(v) if np.ndim(v) else (float(v) if np.isfinite(v) else None)
            for v in values]


#: What the fit assumes of the equipment unless told (docs/identification.md, the uncertainty
#: budget): an F/T calibration good to 1 % (95 %), a laser tracker's 6 um/m, 26-bit link-side
#: encoders, the gravity torque change of the robot model known to 20 %.
EQUIPMENT_DEFAULTS = {"ft_accuracy_percent": 1.0, "tracker_mpe_ppm": 6.0,
                      "encoder_resolution_urad": 2e6 * np.pi / 2 ** 26,
                      "gravity_uncertainty": 0.2}


def equipment_uncertainty(sensor: SensorCalibration | None = None,
                          ft_accuracy_percent: float | None = None,
                          tracker_mpe_ppm: float = EQUIPMENT_DEFAULTS["tracker_mpe_ppm"],
                          encoder_resolution_urad: float = EQUIPMENT_DEFAULTS[
                              "encoder_resolution_urad"],
                          gravity_uncertainty: float = EQUIPMENT_DEFAULTS["gravity_uncertainty"]
                          ) -> Equipment:
    """The standard uncertainties (GUM 4.3) from what the equipment's documents state: the F/T
    calibration's expanded 95 % uncertainty in percent (default: the ``.cal`` file's
    ``AccuracyPercent``, else :data:`EQUIPMENT_DEFAULTS`) counts half; the tracker's maximum
    permissible error per metre (um/m) is a rectangular bound, ``a / sqrt 3``; the encoders'
    resolution in urad; the gravity model's relative standard uncertainty. ``sensor`` also
    identifies the F/T sensor (serial, file and its sha256) in the stiffness file's sources."""
    accuracy = ft_accuracy_percent
    identity = None
    if sensor is not None:
        if accuracy is None:
            accuracy = sensor.accuracy_percent
        if sensor.source is not None:
            identity = {"kind": "sensor_calibration", "path": str(sensor.source),
                        "sha256": file_sha256(sensor.source),
                        "bytes": Path(sensor.source).stat().st_size, "serial": sensor.serial}
    if accuracy is None:
        accuracy = EQUIPMENT_DEFAULTS["ft_accuracy_percent"]
    return Equipment(ft_scale=accuracy / 200.0,
                     tracker_scale=1e-6 * tracker_mpe_ppm / np.sqrt(3.0),
                     encoder_resolution_rad=1e-6 * encoder_resolution_urad,
                     gravity_model=gravity_uncertainty, sensor=identity)


def select_setup(recording: Recording, setup: str, topics: TopicNames) -> Recording:
    """Keep the deflection data of ``setup`` (auto: all present, joint or tracker) in
    ``recording`` (changed in place, and returned)."""
    if setup == "joint":
        if recording.joint_deflection is None:
            raise InputError(f"--setup joint: no messages on topic {topics.joint_deflection}")
        recording.tracker = None
    elif setup == "tracker":
        if recording.tracker is None:
            raise InputError(f"--setup tracker: no messages on topic {topics.tracker}")
        recording.joint_deflection = None
    return recording


def calibrate(paths: list[Path], robot: RobotModel, topics: TopicNames = TopicNames(),
              target_frame: str | None = None, setup: str = "auto",
              fit_settings: FitSettings = FitSettings(),
              plateau_settings: PlateauSettings = PlateauSettings(),
              prior: JointStiffness | None = None, prior_path: Path | None = None,
              equipment: Equipment = Equipment(), time_source: str = "auto",
              accept_residuals: bool = False, check_crc: bool = True,
              force_robot: bool = False) -> Calibration:
    """Read the logs, find the plateaus and fit; with ``prior``, joints the data cannot
    identify are taken from it (and marked so). ``equipment``: the systematic errors to assess
    (Type B, :mod:`fsw_ident.fit.systematic_uncertainty`). A ``prior`` for another robot
    (:meth:`JointStiffness.for_robot`) is refused unless ``force_robot``.

    Refuses (:class:`CheckFailed`) a fit whose residuals are many times the plateaus' own
    scatter (a frame, clock or model error), unless ``accept_residuals``: then the warning goes
    into the result. ``check_crc``: see :func:`fsw_ident.logs.recording_stream.read_recording`.
    """
    recording = read_test_recording(paths, robot, topics, setup, plateau_settings, time_source,
                                    check_crc)
    return calibrate_recording(recording, robot, target_frame, fit_settings, prior, prior_path,
                               equipment, accept_residuals, force_robot=force_robot)


def read_test_recording(paths: list[Path], robot: RobotModel, topics: TopicNames = TopicNames(),
                        setup: str = "auto",
                        plateau_settings: PlateauSettings = PlateauSettings(),
                        time_source: str = "auto", check_crc: bool = True) -> Recording:
    """The logs read as a load test's (poses and plateaus on the robot's joints, in bounded
    memory), with the deflection data of ``setup``."""
    return select_setup(read_recording(paths, topics, time_source=time_source,
                                       check_crc=check_crc, robot_joints=robot.joint_names,
                                       robot_name=robot.name, settings=plateau_settings,
                                       robot_frames=frozenset(robot.frames)), setup, topics)


def without_load_plateaus(recording: Recording) -> bool:
    """What a production weld's recording is, the robot moving under a force that never rests:
    no loaded plateau (where the robot stands still, at a weld's plunge, dwell and exit, the
    force ramps or fluctuates), and not because the holds are shorter than the minimum hold
    (a load test that a shorter one reads)."""
    segmentation = recording.plateaus.segmentation
    hold = segmentation.readable_hold_s
    short_holds = hold is not None and hold < segmentation.min_hold_s
    return not np.any(~np.asarray(segmentation.is_reference, dtype=bool)) and not short_holds


def calibrate_recording(recording: Recording, robot: RobotModel, target_frame: str | None = None,
                        fit_settings: FitSettings = FitSettings(),
                        prior: JointStiffness | None = None, prior_path: Path | None = None,
                        equipment: Equipment = Equipment(),
                        accept_residuals: bool = False,
                        observations: Observations | None = None,
                        force_robot: bool = False) -> Calibration:
    """:func:`calibrate` of a recording read already (with the robot's joints and the plateau
    settings); ``observations``: those built from it already, if any. A prior for another robot
    is refused unless ``force_robot``."""
    for joint, _ in fit_settings.joint_laws:              # a misnamed joint before any fit
        joint_index(list(robot.joint_names), joint)
    robot, frame_notes = recording_frames(robot, recording, target_frame)
    if observations is None:
        observations = first_observations(recording, robot, target_frame)
    if observations.count == 0:
        segmentation = observations.segmentation
        raise InputError(f"found {len(segmentation.poses)} pose(s) but no loaded plateau of at "
                         f"least {segmentation.min_hold_s:.2f} s (--min-hold): "
                         + segmentation.no_plateau_reason())
    if sag_unknown(recording):
        # register (or check the labelled frame) with the gravity sag a first fit predicts
        first = fit_stiffness(observations, fit_settings)
        observations = build_observations(recording, robot, target_frame,
                                          first.supported_compliance)
    result = fit_stiffness(observations, fit_settings)
    prior_k, prior_joints = None, frozenset()
    if result.reasons and prior is not None:
        missing = [name for name in result.reasons if name not in prior.joint_names]
        if missing:
            raise InputError(f"prior {prior_path}: has no value for {', '.join(missing)}")
        prior_k = prior.for_robot(robot, f"prior {prior_path}", force_robot).k_theta
        prior_joints = frozenset(result.reasons)
        result = fit_stiffness(observations, fit_settings, prior_k, prior_joints)
    if prior_joints and fit_settings.joint_laws:
        raise InputError("--prior supplies joints the data cannot identify "
                         f"({', '.join(sorted(prior_joints))}), and joint laws are fitted only "
                         "with every joint identified: leave out --joint-model")
    if prior_joints and fit_settings.choose_laws:
        frame_notes = frame_notes + [
            "no joint law chosen: --prior supplies joints the data cannot identify "
            f"({', '.join(sorted(prior_joints))}), and joint laws are fitted only with every "
            "joint identified; fitted as linear springs"]
        fit_settings = replace(fit_settings, choose_laws=False)
    deflected, result = relinearized_fit(observations, robot, fit_settings, result, prior_k,
                                         prior_joints)
    budget = systematic_budget(deflected, result, equipment)
    joint_fit = choice = hint = misfit = None
    if fit_settings.joint_laws or fit_settings.choose_laws:
        joint_fit, choice = fit_laws(observations, deflected, robot, fit_settings, result)
        if joint_fit is not None:
            joint_fit, notes = split_compensator(deflected, joint_fit, robot)
            deflected = replace(deflected, notes=deflected.notes + notes)
        misfit = misfit_hint(observations, deflected, robot, fit_settings, result, joint_fit,
                             choice)
    elif max(result.scatter_ratio.values()) > LAW_CHECK_RATIO:
        hint = joint_model_hint(observations, deflected, robot, fit_settings, result)
        if accept_residuals and hint:
            frame_notes = frame_notes + [f"the gearboxes are not linear springs: {hint}"]
    calibration = Calibration(robot, recording, observations, deflected,
                              result if joint_fit is None else joint_fit.result,
                              effort_consistency(deflected.effort, deflected.torque), prior_path,
                              equipment, budget, frame_notes, joint_fit, choice)
    if not accept_residuals:
        check_residuals(calibration, hint, misfit)
    elif misfit and set_up_cause(calibration, above_law_check(calibration.result)) is None:
        calibration.frame_notes = frame_notes + [f"a joint follows none of the joint laws: "
                                                 f"{misfit}"]
    return calibration


def fit_laws(observations: Observations, deflected: Observations, robot: RobotModel,
             settings: FitSettings, linear: FitResult
             ) -> tuple[JointModelFit | None, Choice | None]:
    """The joint laws of ``settings`` fitted (named ones as named; with ``choose_laws`` the
    others chosen by held-out prediction) after the linear fit ``linear``; (None, choice) when
    every joint stays linear. The Type B budget stays the linear fit's (its relative terms)."""
    if settings.model != "diagonal":
        raise InputError("joint laws beyond the linear spring need the diagonal model "
                         "(--model diagonal or auto)")
    names = list(observations.joint_names)
    named = {joint_index(names, joint): law for joint, law in settings.joint_laws}
    laws = {joint: law for joint, law in named.items() if law != "linear"}
    data = law_data(observations, deflected, robot, linear.supported_compliance)
    choice = None
    if settings.choose_laws:
        free = [j for j, name in enumerate(names) if linear.identified[j] and j not in named]
        choice = choose_joint_models(deflected, data, free, laws)
        laws = choice.laws
    if not laws:
        return None, choice
    return fit_joint_models(deflected, data, laws, settings, linear), choice


def joint_index(names: list[str], joint: str) -> int:
    """The index of ``joint``, ``jN`` (the N-th joint) or a joint's name; InputError naming
    ``--joint-model`` otherwise."""
    if joint in names:
        return names.index(joint)
    if joint[:1] == "j" and joint[1:].isdigit() and 1 <= int(joint[1:]) <= len(names):
        return int(joint[1:]) - 1
    raise InputError(f"--joint-model: '{joint}' is not a joint of the robot (j1 .. "
                     f"j{len(names)}, or one of {', '.join(names)})")


def joint_model_hint(observations: Observations, deflected: Observations, robot: RobotModel,
                     settings: FitSettings, linear: FitResult) -> str | None:
    """When the linear fit's residuals are above the scatter: the joints whose laws the data
    show (chosen as ``--model auto`` would) and the option that fits them, if such laws bring
    the residuals near the scatter (and, for residuals of only a few times the scatter,
    identify every joint); else None."""
    if settings.model != "diagonal":
        return None
    try:
        joint_fit, _ = fit_laws(observations, deflected, robot,
                                replace(settings, choose_laws=True), linear)
    except InputError:
        return None
    if joint_fit is None or max(joint_fit.result.scatter_ratio.values()) > SCATTER_WARNING:
        return None
    hint = describe_fit(joint_fit, observations.joint_names)
    reasons = joint_fit.result.reasons
    if reasons:
        if max(linear.scatter_ratio.values()) <= SCATTER_WARNING:
            return None                # a few times the scatter, and no law the data identify
        name, reason = next(iter(reasons.items()))
        hint += f" (but these data do not identify {name} with it: {reason})"
    return hint


def misfit_hint(observations: Observations, deflected: Observations, robot: RobotModel,
                settings: FitSettings, linear: FitResult, joint_fit: JointModelFit | None,
                choice: Choice | None) -> str | None:
    """When the fit with its joint laws (``joint_fit``, None: all linear, the ``linear`` fit)
    leaves residuals above :data:`LAW_CHECK_RATIO` times the plateaus' scatter: the joints
    that carry them and what their data show (:mod:`fsw_ident.fit.joint_residuals`), what was
    tried (``choice``: ``--model auto``'s candidates) and what to do; None when no joint
    explains them."""
    if not above_law_check(linear if joint_fit is None else joint_fit.result):
        return None
    laws = {} if joint_fit is None else joint_fit.laws
    columns = WhitenedColumns(deflected, law_data(observations, deflected, robot,
                                                  linear.supported_compliance))
    misfits = joint_misfits(columns, laws, search_shapes(columns, laws), settings.k_bounds)
    if not misfits:
        return None
    names = observations.joint_names
    model = ", ".join(f"{names[j]}={law}" for j, law in sorted(laws.items())) or "all linear"
    if choice is None:
        tried = f"the laws asked for ({model})"
    else:
        chosen = next(c for c in choice.candidates if c.laws == choice.laws)
        tried = (f"--model auto chose {model}, which predicts held-out plateaus to "
                 f"{chosen.held_out_ratio:.3g} times the noise")
        blamed = {m.joint for m in misfits}
        close = [c for c in choice.candidates if c.held_out_ratio <= LAW_CHECK_RATIO
                 and c.held_out_ratio < chosen.held_out_ratio
                 and set(c.laws.items()) - set(laws.items())
                 and {j for j, law in c.laws.items() if laws.get(j) != law} <= blamed]
        if close:            # a law on the joint near the noise, though not enough better
            closest = min(close, key=lambda c: c.held_out_ratio)
            extra = {j: law for j, law in closest.laws.items() if laws.get(j) != law}
            tried += (f"; {closest.describe(names)} comes closer, "
                      f"{closest.held_out_ratio:.3g}: {joint_model_option(extra)}")
    return (f"{describe_misfits(misfits, names)}; an effect none of the joint laws follows "
            f"({tried}): check that joint's gearbox and its mounting")


def sag_unknown(recording: Recording) -> bool:
    """A tracker without joint-side deflections: the unloaded poses' gravity sag, which the
    tracker frame's check needs, is known only after a first fit."""
    return recording.tracker is not None and recording.joint_deflection is None


def first_observations(recording: Recording, robot: RobotModel,
                       target_frame: str | None) -> Observations:
    """The observations a first fit starts from: the tracker frame checked only where the
    gravity sag is measured (a softer arm's sag alone can exceed the registration's tolerance;
    :func:`calibrate_recording` checks it again with the sag)."""
    return build_observations(recording, robot, target_frame,
                              check_tracker_frame=not sag_unknown(recording))


#: A linear fit whose residuals are above this many times the plateaus' scatter is checked for
#: joint laws beyond the linear spring (:func:`joint_model_hint`): a soft zone seen only by the
#: tracker, or a compensator, leaves residuals of a few times the scatter, not many.
LAW_CHECK_RATIO = 1.5


def check_residuals(calibration: Calibration, joint_hint: str | None = None,
                    misfit: str | None = None) -> None:
    """Refuse a fit whose residuals are more than :data:`SCATTER_WARNING` times the plateaus'
    scatter, naming the likeliest cause; or more than :data:`LAW_CHECK_RATIO` times when
    ``joint_hint`` (the joint laws the data show, from :func:`joint_model_hint`) or ``misfit``
    (a joint none of the fitted laws follows, from :func:`misfit_hint`) explains them and no
    set-up cause does: the stiffness would be biased."""
    ratios = {setup: ratio for setup, ratio in calibration.result.scatter_ratio.items()
              if ratio > SCATTER_WARNING}
    above = above_law_check(calibration.result)
    found = ", ".join(f"{setup} {ratio:.1f} times" for setup, ratio in above.items())
    if not ratios and joint_hint:
        raise CheckFailed(f"the residuals are above the plateaus' own scatter ({found}) and a "
                          f"joint law beyond the linear spring predicts held-out plateaus better: "
                          f"{joint_hint}; no stiffness file written (--accept-residuals writes "
                          "the linear one)")
    if not ratios and misfit and set_up_cause(calibration, above) is None:
        raise CheckFailed(f"the residuals are above the plateaus' own scatter ({found}) with "
                          f"the joint laws fitted: {misfit}; no stiffness file written "
                          "(--accept-residuals writes it with this warning inside)")
    if not ratios:
        return
    found = ", ".join(f"{setup} {ratio:.0f} times" for setup, ratio in ratios.items())
    raise CheckFailed(f"the residuals are many times the plateaus' own scatter ({found}): "
                      f"{residual_cause(calibration, ratios, joint_hint, misfit)}; no stiffness "
                      "file written (--accept-residuals writes it with this warning inside)")


def above_law_check(result: FitResult) -> dict[str, float]:
    """The set-ups whose residuals are above :data:`LAW_CHECK_RATIO` times the plateaus'
    scatter, and their ratios."""
    return {setup: ratio for setup, ratio in result.scatter_ratio.items()
            if ratio > LAW_CHECK_RATIO}


def set_up_cause(calibration: Calibration, ratios: dict[str, float]) -> str | None:
    """A cause of residuals beyond the scatter (``ratios``: the set-ups' above it) in the
    set-up rather than the joints, from what else was seen: the clocks, the wrench frame, the
    tracker's frames; None when none shows."""
    clocks = [w for w in calibration.recording.warnings if "clocks disagree" in w]
    if clocks:
        return f"the topics' time stamps disagree ({clocks[0]})"
    o, check = calibration.observations, calibration.effort_check
    if check is not None and not check["consistent"]:
        return (f"the wrench frame '{o.wrench_frame}' (the logged efforts do not match the "
                f"wrench: {100 * check['relative_rms']:.0f} % RMS) or the robot model")
    if "tracker" in ratios and "joint_deflection" in calibration.result.scatter_ratio \
            and "joint_deflection" not in ratios:
        return (f"the tracker's frames: --target-frame '{o.target_frame}' or the tracker frame "
                "(the joint-side deflections fit)")
    return None


def residual_cause(calibration: Calibration, ratios: dict[str, float],
                   joint_hint: str | None = None, misfit: str | None = None) -> str:
    """The likeliest cause of residuals far beyond the scatter, from what else was seen."""
    cause = set_up_cause(calibration, ratios)
    if cause:
        return cause
    if joint_hint:
        return f"the gearboxes are not linear springs ({joint_hint})"
    if misfit:
        return misfit
    o = calibration.observations
    return (f"a frame (the wrench frame '{o.wrench_frame}'"
            + (f", --target-frame '{o.target_frame}'" if o.target_frame else "")
            + "), the robot model or the time stamps"
            + (", or joints coupled beyond a diagonal K_theta (--model full)"
               if calibration.result.model == "diagonal" else ""))
