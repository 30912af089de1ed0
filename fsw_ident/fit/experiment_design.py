"""Experiment design: how well a protocol identifies the joint stiffness, before it is run.

The model is the fit's own (:mod:`fsw_ident.fit.stiffness_fit`). The protocol's plateaus become the
observations the fit would see: noise-free deflections of an assumed stiffness (the robot's
nominal one), with the standard errors of the plateau means that the noise model predicts
(per-sample noise over the square root of the samples a plateau holds). The fit's design rows
and its generalized-least-squares whitening (the plateaus of a pose share their reference) give
the information matrix ``I = A_w^T A_w`` of the compliances ``c = 1/k``; then
``cov(c) = I^-1`` (variance factor 1: the noise model is taken as right) and the standard
deviation and 95 % interval of each ``k_i`` follow as in the fit (``std(k) = std(c) / c^2``).
The fit's own rules (:func:`fsw_ident.fit.stiffness_fit.diagnose`) name the joints the protocol
cannot identify. Because the rows are the fit's, the predicted standard deviations are what
repeated fits scatter by, as long as the noise model holds (tested against repeated simulated
fits).

Noise model (per sample, white; override any of it):

* wrench: each of the six strain gauges reads with ``gauge_noise_counts`` ADC counts of white
  noise (the simulated board's, :class:`fsw_ident.rig.ft_sensor.GaugeModel`) plus the rounding to
  counts (1/12 count^2); the sensor's calibration matrix (``.cal`` file) maps them to N and N*m;
* joint-side deflection: ``deflection_rad`` per sample (2 urad, secondary encoders);
* tracker: ``tracker_m`` per sample and axis (15 um, a laser tracker at a few metres).

Plateau lengths follow the plateau detection: each hold minus ``trim_s`` at both ends, minus half
the stillness window where a move begins or ends the hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_ident.errors import InputError
from fsw_ident.fit.observations import (Delta, Observations, load_torque_and_noise,
                                        predicted_joint_deflection)
from fsw_ident.fit.stiffness_fit import (FitSettings, compliance_basis, design_rows, diagnose,
                                         parameter_covariance, stiffness_uncertainty,
                                         whitened_design)
from fsw_ident.logs.plateaus import PlateauSettings, Pose, RobustMean, Segmentation
from fsw_ident.model.robot import RobotModel
from fsw_ident.rig.ft_calibration import SensorCalibration
from fsw_ident.rig.ft_sensor import GaugeModel
from fsw_ident.rig.load_test import LoadProtocol, MeasurementNoise

#: The deflection measurements a design can use, by the name of their design rows.
SETUP_ROWS = {"joint": ("joint_deflection",), "tracker": ("tracker",),
              "auto": ("joint_deflection", "tracker")}

CRITERIA = ("d-optimal", "worst")


@dataclass(frozen=True)
class NoiseModel:
    """Per-sample standard deviations: ``wrench`` (6,) N and N*m in the sensor frame,
    ``deflection_rad`` of the joint-side encoders, ``tracker_m`` per axis of the tracker."""

    wrench: np.ndarray
    deflection_rad: float = MeasurementNoise.deflection_rad
    tracker_m: float = MeasurementNoise.tracker_m


def sensor_noise(calibration: SensorCalibration,
                 gauge_noise_counts: float = GaugeModel.noise_counts) -> np.ndarray:
    """(6,) per-sample standard deviation of the wrench (N, N*m) of a sensor whose gauges read
    with white noise of ``gauge_noise_counts`` ADC counts and are rounded to whole counts."""
    variance = gauge_noise_counts ** 2 + 1.0 / 12.0
    return np.sqrt(calibration.matrix ** 2 @ np.full(6, variance)) * calibration.to_si


def loads_within_range(loads: np.ndarray, increments, rated: np.ndarray) -> np.ndarray:
    """(D,) factors (at most 1) that bring each load direction (D, 6) at its largest increment
    within the sensor's rated range (6,)."""
    peak = max(increments) * np.abs(loads)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(peak > 0, rated / peak, np.inf)
    return np.minimum(room.min(axis=1), 1.0)


@dataclass(frozen=True)
class _Plateau:
    pose: int
    start: float
    end: float
    load: np.ndarray
    is_reference: bool


def protocol_plateaus(protocol: LoadProtocol,
                      settings: PlateauSettings = PlateauSettings()) -> list[_Plateau]:
    """The holds of the protocol's schedule as the plateau detection finds them (times in s from
    the start): trimmed at both ends, and by half the stillness window next to a move."""
    times, poses, loads = protocol.schedule
    plateaus: list[_Plateau] = []
    pose = 0
    for j in range(len(times) - 1):
        moving = not np.allclose(poses[j], poses[j + 1])
        if moving:
            pose += 1
            continue
        if not np.allclose(loads[j], loads[j + 1]) or times[j + 1] <= times[j]:
            continue
        after_move = j > 0 and not np.allclose(poses[j - 1], poses[j])
        before_move = j + 2 < len(times) and not np.allclose(poses[j + 1], poses[j + 2])
        half = 0.5 * settings.still_window_s
        start = times[j] + settings.trim_s + (half if after_move else 0.0)
        end = times[j + 1] - settings.trim_s - (half if before_move else 0.0)
        first = not plateaus or plateaus[-1].pose != pose
        plateaus.append(_Plateau(pose, start, end, loads[j], first))
    return plateaus


def expected_observations(robot: RobotModel, protocol: LoadProtocol, k_theta: np.ndarray,
                          noise: NoiseModel, wrench_frame: str, target_frame: str | None,
                          setup: str = "auto",
                          settings: PlateauSettings = PlateauSettings()) -> Observations:
    """The observations a fit would see from ``protocol`` on a robot of stiffness ``k_theta``
    (n,) N*m/rad: noise-free deflections with the standard errors of the noise model. A stream
    the protocol does not record (rate 0) or ``setup`` leaves out is absent."""
    plateaus = protocol_plateaus(protocol, settings)
    rates = protocol.rates_hz
    duration = np.array([p.end - p.start for p in plateaus])
    if np.any(duration <= 0):
        raise InputError(f"the holds of {protocol.hold_s:g} s are too short for the plateau "
                         "detection")
    is_reference = np.array([p.is_reference for p in plateaus])
    plateau_pose = np.array([p.pose for p in plateaus])
    reference_of = np.array([np.flatnonzero(is_reference & (plateau_pose == p.pose))[0]
                             for p in plateaus])
    loaded = np.flatnonzero(~is_reference)
    reference = reference_of[loaded]

    def standard_error(sigma, rate):
        per_plateau = sigma / np.sqrt(np.maximum(np.floor(duration * rate), 1.0))
        return per_plateau[loaded], per_plateau[reference]

    wrench_rate = rates.get("wrench", 0.0)
    if wrench_rate <= 0:
        raise InputError("the protocol records no wrench (rates_hz.wrench is 0)")
    wrench_loaded, wrench_reference = (np.outer(se, noise.wrench) for se in
                                       standard_error(1.0, wrench_rate))
    load = np.array([p.load for p in plateaus])
    pose_of = plateau_pose[loaded]
    q = protocol.poses[pose_of]
    wrench = load[loaded] - load[reference]
    torque, torque_noise = load_torque_and_noise(
        robot, q, wrench_frame, wrench, np.sqrt(wrench_loaded ** 2 + wrench_reference ** 2))
    deflection = predicted_joint_deflection(np.diag(1.0 / np.asarray(k_theta)), torque)
    n = robot.n_joints
    wanted = SETUP_ROWS[setup]
    joint_deflection = target_jacobian = point = None
    if "joint_deflection" in wanted and rates.get("joint_deflection", 0.0) > 0:
        se_loaded, se_reference = standard_error(noise.deflection_rad, rates["joint_deflection"])
        joint_deflection = Delta(deflection, np.repeat(se_loaded[:, None], n, axis=1),
                                 np.repeat(se_reference[:, None], n, axis=1))
    if "tracker" in wanted and rates.get("tracker", 0.0) > 0 and target_frame is not None:
        target_jacobian = robot.jacobian(q, target_frame)[:, :3, :]
        se_loaded, se_reference = standard_error(noise.tracker_m, rates["tracker"])
        point = Delta(np.einsum("kri,ki->kr", target_jacobian, deflection),
                      np.repeat(se_loaded[:, None], 3, axis=1),
                      np.repeat(se_reference[:, None], 3, axis=1))
    if joint_deflection is None and point is None:
        raise InputError(f"setup {setup}: the protocol records no deflection it could use "
                         "(rates_hz.joint_deflection and rates_hz.tracker)")
    samples = np.floor(duration * wrench_rate).astype(int)
    segmentation = Segmentation(
        [Pose(plateaus[np.flatnonzero(plateau_pose == index)[0]].start,
              plateaus[np.flatnonzero(plateau_pose == index)[-1]].end, pose_q,
              [(p.start, p.end) for p in plateaus if p.pose == index])
         for index, pose_q in enumerate(protocol.poses)],
        np.asarray(noise.wrench, dtype=float), plateau_pose,
        np.array([(p.start, p.end) for p in plateaus]), is_reference,
        RobustMean(load, np.outer(noise.wrench, 1.0 / np.sqrt(np.maximum(samples, 1))).T,
                   samples, np.zeros_like(samples)))
    return Observations(robot.joint_names, wrench_frame,
                        target_frame if point is not None else None, pose_of, protocol.poses,
                        wrench, torque, torque_noise, target_jacobian, joint_deflection, None,
                        point, None, segmentation, int(samples.sum()), 0)


@dataclass
class Design:
    """The predicted identification quality of a protocol.

    ``k_theta`` (n,) the assumed stiffness, N*m/rad; ``k_std`` (n,) the predicted standard
    deviation of each identified k_i, N*m/rad; ``relative_std`` (n,); ``interval95`` (n, 2);
    ``reasons``: joint -> why the fit would not identify it; ``joint_motion`` (n,): the largest
    deflection of each joint at a plateau, rad; ``target_motion`` (n,): the largest motion of the
    tracker target that each joint's deflection causes, m (None without tracker);
    ``noise``: per set-up, the per-sample noise and the median standard error of a plateau's
    deflection change (rad or m); ``information``: (n, n) of the compliances, (N*m/rad)^2.
    """

    observations: Observations
    k_theta: np.ndarray
    k_std: np.ndarray
    relative_std: np.ndarray
    interval95: np.ndarray
    reasons: dict[str, str]
    joint_motion: np.ndarray
    target_motion: np.ndarray | None
    noise: dict[str, tuple[float, float]]
    equations: dict[str, int]
    information: np.ndarray

    @property
    def worst(self) -> tuple[str, float]:
        """The joint with the largest relative standard deviation, and that value."""
        index = int(np.nanargmax(np.where(np.isfinite(self.relative_std), self.relative_std,
                                          np.inf)))
        return self.observations.joint_names[index], float(self.relative_std[index])


def information_matrix(observations: Observations) -> tuple[np.ndarray, np.ndarray]:
    """The fit's whitened design (rows, n) of the diagonal compliances, with each set-up's
    noise as the model states it (scale 1), and the information matrix (n, n) it gives."""
    basis, _ = compliance_basis(len(observations.joint_names), "diagonal")
    rows = design_rows(observations, basis)
    matrix, _ = whitened_design(rows, {r.name: 1.0 for r in rows})
    return matrix, matrix.T @ matrix


def evaluate_design(observations: Observations, k_theta: np.ndarray, noise: NoiseModel,
                    settings: FitSettings = FitSettings()) -> Design:
    """Predicted standard deviations and verdicts for the observations of
    :func:`expected_observations` made with ``k_theta`` (n,) N*m/rad (diagonal model)."""
    n = len(observations.joint_names)
    _, pairs = compliance_basis(n, "diagonal")
    matrix, information = information_matrix(observations)
    dof = max(matrix.shape[0] - n, 1)
    covariance = parameter_covariance(information, 1.0)
    k_theta = np.asarray(k_theta, dtype=float)
    k_std, relative, interval = stiffness_uncertainty("diagonal", 1.0 / k_theta, covariance,
                                                      pairs, np.diag(k_theta), dof)
    reasons = diagnose(observations, matrix, list(range(n)), pairs, relative, settings,
                       np.zeros(n, dtype=bool))
    deflection = predicted_joint_deflection(np.diag(1.0 / k_theta), observations.torque)
    target_motion = None
    noise_levels = {}
    if observations.joint_deflection is not None:
        noise_levels["joint_deflection"] = (noise.deflection_rad,
                                            float(np.median(observations.joint_deflection.se)))
    if observations.point is not None:
        columns = np.linalg.norm(observations.target_jacobian, axis=1)          # (K, n)
        target_motion = np.abs(columns * deflection).max(axis=0)
        noise_levels["tracker"] = (noise.tracker_m, float(np.median(observations.point.se)))
    basis, _ = compliance_basis(n, "diagonal")
    equations = {r.name: int(r.used.size) for r in design_rows(observations, basis)}
    return Design(observations, k_theta, np.diag(k_std).copy(), relative, interval, reasons,
                  np.abs(deflection).max(axis=0), target_motion, noise_levels, equations,
                  information)


def pose_informations(observations: Observations) -> np.ndarray:
    """(P, n, n) information matrix of each pose alone (poses' errors are independent, so the
    information of a set of poses is the sum)."""
    return np.array([information_matrix(observations.subset(observations.pose == index))[1]
                     for index in range(len(observations.poses))])


def candidate_poses(robot: RobotModel, count: int, rng: np.random.Generator, wrench_frame: str,
                    margin_rad: float = np.radians(5.0), min_wrist_rad: float = np.radians(10.0),
                    min_height_m: float = 0.3) -> np.ndarray:
    """(count, n) joint angles drawn uniformly inside the limits (``margin_rad`` inside), away
    from the wrist singularity (``|q5| >= min_wrist_rad``, joint 5 the second-last) and with the
    wrench frame at least ``min_height_m`` above the robot's base plane."""
    low, high = robot.lower_limits + margin_rad, robot.upper_limits - margin_rad
    chosen: list[np.ndarray] = []
    for _ in range(100):
        q = rng.uniform(low, high, size=(4 * count, robot.n_joints))
        _, position = robot.frame_pose(q, wrench_frame)
        keep = (np.abs(q[:, -2]) >= min_wrist_rad) & (position[:, 2] >= min_height_m)
        chosen.extend(q[keep])
        if len(chosen) >= count:
            return np.array(chosen[:count])
    raise InputError(f"robot {robot.name}: found only {len(chosen)} candidate poses inside the "
                     "limits away from the wrist singularity and the floor")


def _score(information: np.ndarray, criterion: str) -> float:
    """Larger is better: log det (D-optimal) or minus the largest relative std."""
    if criterion == "d-optimal":
        sign, logdet = np.linalg.slogdet(information)
        return logdet if sign > 0 else -np.inf
    try:
        variance = np.diag(np.linalg.inv(information))
    except np.linalg.LinAlgError:
        return -np.inf
    return -float(np.sqrt(np.max(variance))) if np.all(variance > 0) else -np.inf


def choose_poses(informations: np.ndarray, k_theta: np.ndarray, count: int,
                 criterion: str = "d-optimal", passes: int = 3) -> list[int]:
    """Indices of ``count`` candidate poses (their informations (P, n, n)) that make the
    identification best: greedy selection, then exchanges of single poses until none improves.
    Works in relative parameters ``c_i / c_i,assumed`` so that "worst" compares relative
    standard deviations; a small ridge lets the greedy start from a rank-deficient first pose."""
    if criterion not in CRITERIA:
        raise InputError(f"unknown criterion '{criterion}' (choose from {', '.join(CRITERIA)})")
    if not 1 <= count <= len(informations):
        raise InputError(f"--poses {count}: choose between 1 and {len(informations)} poses")
    c = 1.0 / np.asarray(k_theta, dtype=float)
    relative = informations * np.outer(c, c)
    ridge = 1e-9 * float(np.median(np.trace(relative, axis1=1, axis2=2))) * np.eye(len(c))

    def score(members):
        return _score(relative[members].sum(axis=0) + ridge, criterion)

    chosen: list[int] = []
    for _ in range(count):
        remaining = [m for m in range(len(relative)) if m not in chosen]
        chosen.append(max(remaining, key=lambda m: score(chosen + [m])))
    for _ in range(passes):
        improved = False
        for position in range(count):
            others = chosen[:position] + chosen[position + 1:]
            best = max((m for m in range(len(relative)) if m not in others),
                       key=lambda m: score(others + [m]))
            current = score(chosen)
            if best != chosen[position] and score(others + [best]) > current + 1e-9 * abs(current):
                chosen[position] = best
                improved = True
        if not improved:
            break
    return chosen
